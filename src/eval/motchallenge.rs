//! MOTChallenge text files (MOT15 layout), ground truth and results alike:
//! `frame, id, x, y, w, h, conf[, world_x, world_y[, world_z]]`, frames 1-based, boxes in
//! pixels with (x, y) the top-left corner, fields separated by commas and/or whitespace.
//! Unused world fields are -1, as in MOTChallenge.
use super::distance::{Point, XywhBox};
use super::frame_data::{Detection, Frame, Sequence, TrackId};
use super::EvalError;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotRow {
    pub frame: i64,
    pub id: TrackId,
    pub bbox: XywhBox,
    pub confidence: f64,
    /// Ground-plane position, when the file gives one (MOT15's world x, y).
    pub world: Option<Point>,
}

const FIELD_NAMES: [&str; 10] = [
    "frame", "id", "x", "y", "width", "height", "conf", "world_x", "world_y", "world_z",
];
/// py-motmetrics' `loadtxt` drops rows below this confidence (`min_confidence=-1`).
const MIN_CONFIDENCE: f64 = -1.0;

/// Reads a MOTChallenge file. Rows with confidence below −1 are dropped, as py-motmetrics'
/// loader does; blank lines are skipped.
pub fn read_motchallenge(path: &Path) -> Result<Vec<MotRow>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut rows = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        if fields.is_empty() {
            continue;
        }
        let error = |field: &str, message: String| EvalError::Parse {
            path: path.to_owned(),
            line: index + 1,
            field: field.to_owned(),
            message,
        };
        if !(7..=FIELD_NAMES.len()).contains(&fields.len()) {
            return Err(error(
                "row",
                format!(
                    "expected 7 to 10 fields (frame, id, x, y, w, h, conf[, world x, y, z]), found {}",
                    fields.len()
                ),
            ));
        }
        let number = |k: usize| -> Result<f64, EvalError> {
            let value: f64 = fields[k]
                .parse()
                .map_err(|_| error(FIELD_NAMES[k], format!("`{}` is not a number", fields[k])))?;
            if value.is_finite() {
                Ok(value)
            } else {
                Err(error(
                    FIELD_NAMES[k],
                    format!("`{}` is not finite", fields[k]),
                ))
            }
        };
        let integer = |k: usize| -> Result<i64, EvalError> {
            let value = number(k)?;
            if value.fract() == 0.0 && value.abs() < 2f64.powi(53) {
                Ok(value as i64)
            } else {
                Err(error(
                    FIELD_NAMES[k],
                    format!("`{}` is not an integer", fields[k]),
                ))
            }
        };
        let row = MotRow {
            frame: integer(0)?,
            id: integer(1)?,
            bbox: XywhBox {
                x: number(2)?,
                y: number(3)?,
                w: number(4)?,
                h: number(5)?,
            },
            confidence: number(6)?,
            world: if fields.len() >= 9 {
                let (x, y) = (number(7)?, number(8)?);
                (x != -1.0 || y != -1.0).then_some(Point { x, y })
            } else {
                None
            },
        };
        if row.confidence >= MIN_CONFIDENCE {
            rows.push(row);
        }
    }
    Ok(rows)
}

/// Writes rows as `frame,id,x,y,w,h,conf,world_x,world_y,-1`, numbers in their shortest
/// exact form, so that reading the file back gives the same values.
pub fn write_motchallenge(path: &Path, rows: &[MotRow]) -> Result<(), EvalError> {
    let io_error = |source| EvalError::Io {
        path: path.to_owned(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io_error)?);
    for r in rows {
        let (wx, wy) = r.world.map_or((-1.0, -1.0), |p| (p.x, p.y));
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},-1",
            r.frame, r.id, r.bbox.x, r.bbox.y, r.bbox.w, r.bbox.h, r.confidence, wx, wy
        )
        .map_err(io_error)?;
    }
    out.flush().map_err(io_error)
}

/// Pairs ground truth and predictions frame by frame over every frame that either file
/// mentions, in increasing order, as py-motmetrics' `compare_to_groundtruth` does.
/// Rows keep their file order within a frame.
pub fn box_sequence(gt: &[MotRow], pred: &[MotRow]) -> Sequence<XywhBox> {
    sequence_of(gt, pred, |r| Some(r.bbox))
}

/// Like [`box_sequence`], on the rows' world positions; rows without one are skipped.
pub fn world_sequence(gt: &[MotRow], pred: &[MotRow]) -> Sequence<Point> {
    sequence_of(gt, pred, |r| r.world)
}

fn sequence_of<G>(
    gt: &[MotRow],
    pred: &[MotRow],
    geometry: impl Fn(&MotRow) -> Option<G>,
) -> Sequence<G> {
    let mut frames: BTreeMap<i64, Frame<G>> = BTreeMap::new();
    for (rows, is_gt) in [(gt, true), (pred, false)] {
        for row in rows {
            let Some(geometry) = geometry(row) else {
                continue;
            };
            let frame = frames
                .entry(row.frame)
                .or_insert_with(|| Frame::empty(row.frame));
            let side = if is_gt {
                &mut frame.gt
            } else {
                &mut frame.pred
            };
            side.push(Detection {
                id: row.id,
                geometry,
            });
        }
    }
    Sequence {
        frames: frames.into_values().collect(),
    }
}
