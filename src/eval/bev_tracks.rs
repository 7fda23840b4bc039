//! BEV track files (CSV): `frame,id,x,y,height,radius,score`, one tracked cylinder per row,
//! x and y its foot point on the ground in metres, `frame` the dataset's own frame number.
//! `mcmot track` writes them as `<out>/tracks_bev.csv`; ground truth may use the same layout.
use super::distance::Point;
use super::frame_data::{Detection, Frame, Sequence, TrackId};
use super::EvalError;
use crate::geometry::Cylinder;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

pub const BEV_HEADER: &str = "frame,id,x,y,height,radius,score";
const FIELD_NAMES: [&str; 7] = ["frame", "id", "x", "y", "height", "radius", "score"];

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BevTrackRow {
    pub frame: i64,
    pub id: TrackId,
    pub cylinder: Cylinder,
    pub score: f64,
}

pub fn read_bev_tracks(path: &Path) -> Result<Vec<BevTrackRow>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
        path: path.to_owned(),
        source,
    })?;
    let error = |line: usize, field: &str, message: String| EvalError::Parse {
        path: path.to_owned(),
        line,
        field: field.to_owned(),
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, header)) if header.trim() == BEV_HEADER => {}
        Some((index, header)) => {
            return Err(error(
                index + 1,
                "header",
                format!("expected `{BEV_HEADER}`, found `{}`", header.trim()),
            ))
        }
        None => {
            return Err(error(
                1,
                "header",
                format!("empty file, expected `{BEV_HEADER}`"),
            ))
        }
    }
    let mut rows = Vec::new();
    for (index, line) in lines {
        let line_number = index + 1;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != FIELD_NAMES.len() {
            return Err(error(
                line_number,
                "row",
                format!(
                    "expected {} fields ({BEV_HEADER}), found {}",
                    FIELD_NAMES.len(),
                    fields.len()
                ),
            ));
        }
        let number = |k: usize| -> Result<f64, EvalError> {
            match fields[k].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(error(
                    line_number,
                    FIELD_NAMES[k],
                    format!("`{}` is not a finite number", fields[k]),
                )),
            }
        };
        let integer = |k: usize| -> Result<i64, EvalError> {
            fields[k].parse::<i64>().map_err(|_| {
                error(
                    line_number,
                    FIELD_NAMES[k],
                    format!("`{}` is not an integer", fields[k]),
                )
            })
        };
        rows.push(BevTrackRow {
            frame: integer(0)?,
            id: integer(1)?,
            cylinder: Cylinder {
                x: number(2)?,
                y: number(3)?,
                height: number(4)?,
                radius: number(5)?,
            },
            score: number(6)?,
        });
    }
    Ok(rows)
}

/// Writes the header and one row per track, numbers in their shortest exact form.
pub fn write_bev_tracks(path: &Path, rows: &[BevTrackRow]) -> Result<(), EvalError> {
    let io_error = |source| EvalError::Io {
        path: path.to_owned(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io_error)?);
    writeln!(out, "{BEV_HEADER}").map_err(io_error)?;
    for r in rows {
        let c = &r.cylinder;
        writeln!(
            out,
            "{},{},{},{},{},{},{}",
            r.frame, r.id, c.x, c.y, c.height, c.radius, r.score
        )
        .map_err(io_error)?;
    }
    out.flush().map_err(io_error)
}

/// Ground-plane rows grouped by frame number.
pub fn points_by_frame(rows: &[BevTrackRow]) -> BTreeMap<i64, Vec<Detection<Point>>> {
    let mut frames: BTreeMap<i64, Vec<Detection<Point>>> = BTreeMap::new();
    for r in rows {
        frames.entry(r.frame).or_default().push(Detection {
            id: r.id,
            geometry: Point {
                x: r.cylinder.x,
                y: r.cylinder.y,
            },
        });
    }
    frames
}

/// Pairs two BEV files over every frame either mentions, in increasing order.
pub fn bev_sequence(gt: &[BevTrackRow], pred: &[BevTrackRow]) -> Sequence<Point> {
    let (mut gt, mut pred) = (points_by_frame(gt), points_by_frame(pred));
    let numbers: std::collections::BTreeSet<i64> = gt.keys().chain(pred.keys()).copied().collect();
    Sequence {
        frames: numbers
            .into_iter()
            .map(|number| Frame {
                number,
                gt: gt.remove(&number).unwrap_or_default(),
                pred: pred.remove(&number).unwrap_or_default(),
            })
            .collect(),
    }
}
