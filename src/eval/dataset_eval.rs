//! The WILDTRACK protocol on a dataset split (docs/design.md §10): ground-plane points at 1 m and
//! 0.5 m in py-motmetrics' semantics, plus 2D scores per camera at IoU 0.5 and their sum.
//!
//! A prediction directory holds `tracks_bev.csv` (see [`super::bev_tracks`]; `frame` is the
//! dataset's own frame number) and, optionally, `mot/<camera id>.txt` MOTChallenge files. In
//! those, the frame column is the frame's index among all the dataset's frames plus one
//! ([`mot_frame_number`]), so it is 1-based and contiguous as TrackEval expects, whatever the
//! dataset's own numbering (WILDTRACK's is 0, 5, 10, …). Without `mot/`, the camera boxes are
//! the BEV tracks projected into each camera under the visibility rule.
use super::bev_tracks::{points_by_frame, read_bev_tracks, write_bev_tracks, BevTrackRow};
use super::clear_mod::{mod_counts, ModCounts};
use super::motchallenge::{read_motchallenge, write_motchallenge, MotRow};
use super::{evaluate, Detection, Euclidean, Frame, Iou, Mode, Point, Scores, Sequence, XywhBox};
use crate::dataset::{Dataset, Split};
use crate::geometry::BBox;
use anyhow::{bail, Context, Result};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The protocol's main ground-plane threshold, metres: a track within 1 m of a person matches.
/// Validation and threshold tuning score at it.
pub const MAIN_BEV_THRESHOLD: f64 = 1.0;
/// The ground-plane match thresholds of the protocol, in metres.
pub const BEV_THRESHOLDS: [f64; 2] = [MAIN_BEV_THRESHOLD, 0.5];
/// The 2D match threshold per camera.
pub const CAMERA_MIN_IOU: f64 = 0.5;
pub const BEV_TRACKS_FILE: &str = "tracks_bev.csv";
pub const MOT_DIR: &str = "mot";

/// The MOTChallenge frame number of the dataset frame at `index` (in the whole dataset).
pub fn mot_frame_number(index: usize) -> i64 {
    index as i64 + 1
}

/// What a tracker produced for a dataset: BEV tracks, and boxes per camera in scene order.
#[derive(Debug, Clone, PartialEq)]
pub struct Predictions {
    pub bev: Vec<BevTrackRow>,
    pub cameras: Vec<Vec<MotRow>>,
}

/// Scores of one dataset split.
#[derive(Debug, Clone)]
pub struct DatasetScores {
    /// One per [`BEV_THRESHOLDS`] entry.
    pub bev: Vec<(f64, Scores)>,
    /// MVDet's detection scores (MODA, MODP) of the BEV tracks, one per [`BEV_THRESHOLDS`]
    /// entry; the papers report them at 0.5 m.
    pub bev_detection: Vec<(f64, ModCounts)>,
    /// Per camera, in scene order, with its id.
    pub cameras: Vec<(String, Scores)>,
    /// The camera counts summed (thesis §2.1.2).
    pub cameras_combined: Scores,
}

impl DatasetScores {
    /// Whose semantics the tracking metrics follow.
    pub fn mode(&self) -> Mode {
        self.cameras_combined.mode
    }
}

/// Projects BEV tracks into every camera: a box wherever the visibility rule holds (in front,
/// ≥ 25% of the box inside the image), clipped to the image, with the track's score and foot.
pub fn project_tracks(dataset: &Dataset, tracks: &[BevTrackRow]) -> Result<Vec<Vec<MotRow>>> {
    let index_of = frame_indices(dataset);
    let mut per_camera = vec![Vec::new(); dataset.cameras.len()];
    for track in tracks {
        let index = *index_of.get(&track.frame).with_context(|| {
            format!(
                "track {} is at frame {}, which the dataset does not have",
                track.id, track.frame
            )
        })?;
        for (camera, rows) in dataset.cameras.iter().zip(&mut per_camera) {
            if let Some(bbox) = track.cylinder.visible_box(camera) {
                rows.push(MotRow {
                    frame: mot_frame_number(index),
                    id: track.id,
                    bbox: xywh(&bbox),
                    confidence: track.score,
                    world: Some(Point {
                        x: track.cylinder.x,
                        y: track.cylinder.y,
                    }),
                });
            }
        }
    }
    Ok(per_camera)
}

/// Writes `tracks_bev.csv` and `mot/<camera id>.txt` (the tracks projected) into `dir`.
pub fn write_predictions(dir: &Path, dataset: &Dataset, tracks: &[BevTrackRow]) -> Result<()> {
    let mot_dir = dir.join(MOT_DIR);
    std::fs::create_dir_all(&mot_dir)
        .with_context(|| format!("cannot create {}", mot_dir.display()))?;
    write_bev_tracks(&dir.join(BEV_TRACKS_FILE), tracks)?;
    for (camera, rows) in dataset.cameras.iter().zip(project_tracks(dataset, tracks)?) {
        write_motchallenge(&mot_dir.join(format!("{}.txt", camera.name)), &rows)?;
    }
    Ok(())
}

/// Reads a prediction directory; camera files that are absent are projected from the tracks.
pub fn read_predictions(dir: &Path, dataset: &Dataset) -> Result<Predictions> {
    let bev_file = dir.join(BEV_TRACKS_FILE);
    if !bev_file.is_file() {
        bail!(
            "prediction directory {}: no {BEV_TRACKS_FILE} in it",
            dir.display()
        );
    }
    let bev = read_bev_tracks(&bev_file)?;
    let mot_dir = dir.join(MOT_DIR);
    let cameras = if mot_dir.is_dir() {
        dataset
            .cameras
            .iter()
            .map(|camera| {
                let file = mot_dir.join(format!("{}.txt", camera.name));
                if !file.is_file() {
                    bail!("{}: missing; every camera needs its file", file.display());
                }
                Ok(read_motchallenge(&file)?)
            })
            .collect::<Result<Vec<_>>>()?
    } else {
        project_tracks(dataset, &bev)?
    };
    Ok(Predictions { bev, cameras })
}

/// Scores predictions on the split of `truth` in `mode`'s semantics: BEV tracking and
/// detection at each protocol threshold, then every camera.
pub fn score_dataset(
    truth: &BevTruth,
    predictions: &Predictions,
    mode: Mode,
) -> Result<DatasetScores> {
    let (dataset, split) = (truth.dataset(), truth.split());
    let bev = BEV_THRESHOLDS
        .iter()
        .map(|&t| Ok((t, truth.score_in(&predictions.bev, t, mode)?)))
        .collect::<Result<Vec<_>>>()?;
    let bev_sequence = truth.sequence(&predictions.bev)?;
    let bev_detection = BEV_THRESHOLDS
        .iter()
        .map(|&t| (t, mod_counts(&bev_sequence, t)))
        .collect();
    let cameras = dataset
        .cameras
        .iter()
        .zip(&predictions.cameras)
        .enumerate()
        .map(|(k, (camera, rows))| {
            Ok((
                camera.name.clone(),
                score_camera(dataset, split, k, rows, mode)?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    if cameras.is_empty() {
        bail!("dataset {} has no cameras", dataset.root.display());
    }
    let cameras_combined =
        Scores::combine(&cameras.iter().map(|(_, s)| s.clone()).collect::<Vec<_>>());
    Ok(DatasetScores {
        bev,
        bev_detection,
        cameras,
        cameras_combined,
    })
}

/// BEV tracks against every person's 3D target (x, y) on each frame of the split, empty frames
/// included, in py-motmetrics' semantics with a Euclidean threshold in metres. This is the
/// score training validation and `mcmot track` report (IDF1, MOTA at 1 m). To score many
/// track sets on one split, build its [`BevTruth`] once.
pub fn score_bev(
    dataset: &Dataset,
    split: Split,
    tracks: &[BevTrackRow],
    threshold: f64,
) -> Result<Scores> {
    BevTruth::new(dataset, split).score(tracks, threshold)
}

/// Every person's target point on each frame of a split. Fitting a cylinder to each person's
/// boxes is most of what scoring costs, so tuning and validation, which score many track sets
/// on one split, fit them once.
pub struct BevTruth<'a> {
    dataset: &'a Dataset,
    split: Split,
    /// (frame number, the people's target points), in the split's order.
    frames: Vec<(i64, Vec<Detection<Point>>)>,
}

impl<'a> BevTruth<'a> {
    pub fn new(dataset: &'a Dataset, split: Split) -> Self {
        let frames = dataset
            .split(split)
            .iter()
            .map(|annotation| {
                let targets = dataset
                    .targets(annotation)
                    .into_iter()
                    .map(|(id, c)| Detection {
                        id,
                        geometry: Point { x: c.x, y: c.y },
                    })
                    .collect();
                (i64::from(annotation.frame), targets)
            })
            .collect();
        Self {
            dataset,
            split,
            frames,
        }
    }

    pub fn dataset(&self) -> &'a Dataset {
        self.dataset
    }

    pub fn split(&self) -> Split {
        self.split
    }

    /// [`score_bev`] of `tracks`.
    pub fn score(&self, tracks: &[BevTrackRow], threshold: f64) -> Result<Scores> {
        self.score_in(tracks, threshold, Mode::Motmetrics)
    }

    /// [`Self::score`] in `mode`'s semantics.
    pub fn score_in(&self, tracks: &[BevTrackRow], threshold: f64, mode: Mode) -> Result<Scores> {
        Ok(evaluate(
            &self.sequence(tracks)?,
            &Euclidean { threshold },
            mode,
        )?)
    }

    /// The ground-plane sequence [`Self::score`] scores: one frame per annotation of the
    /// split, in order, with every person's target point and the tracks' points.
    pub fn sequence(&self, tracks: &[BevTrackRow]) -> Result<Sequence<Point>> {
        check_frames(
            self.dataset,
            tracks.iter().map(|t| t.frame),
            "tracks_bev.csv",
        )?;
        let mut predicted = points_by_frame(tracks);
        let frames = self
            .frames
            .iter()
            .map(|(number, targets)| Frame {
                number: *number,
                gt: targets.clone(),
                pred: predicted.remove(number).unwrap_or_default(),
            })
            .collect();
        Ok(Sequence { frames })
    }
}

/// One camera's predicted boxes against its annotated boxes on each frame of the split, in
/// `mode`'s semantics at IoU 0.5. `rows` are numbered by [`mot_frame_number`].
pub fn score_camera(
    dataset: &Dataset,
    split: Split,
    camera: usize,
    rows: &[MotRow],
    mode: Mode,
) -> Result<Scores> {
    Ok(evaluate(
        &camera_sequence(dataset, split, camera, rows)?,
        &Iou {
            min_iou: CAMERA_MIN_IOU,
        },
        mode,
    )?)
}

/// The sequence [`score_camera`] scores: one frame per frame of the split, numbered by
/// [`mot_frame_number`], with the camera's annotated boxes (ids are person ids) and `rows`.
pub fn camera_sequence(
    dataset: &Dataset,
    split: Split,
    camera: usize,
    rows: &[MotRow],
) -> Result<Sequence<XywhBox>> {
    let range = split.range(dataset.frames.len());
    let valid = 1..=dataset.frames.len() as i64;
    if let Some(row) = rows.iter().find(|r| !valid.contains(&r.frame)) {
        bail!(
            "camera {}: MOTChallenge frame {} is outside 1..={} (the dataset's {} frames)",
            dataset.cameras[camera].name,
            row.frame,
            valid.end(),
            dataset.frames.len()
        );
    }
    let mut predicted: BTreeMap<i64, Vec<Detection<XywhBox>>> = BTreeMap::new();
    for row in rows {
        predicted.entry(row.frame).or_default().push(Detection {
            id: row.id,
            geometry: row.bbox,
        });
    }
    let frames = range
        .map(|index| {
            let annotation = &dataset.frames[index];
            Frame {
                number: mot_frame_number(index),
                gt: annotation
                    .persons
                    .iter()
                    .filter_map(|p| {
                        let bbox = p.views.get(camera)?.as_ref()?;
                        Some(Detection {
                            id: p.person_id,
                            geometry: xywh(bbox),
                        })
                    })
                    .collect(),
                pred: predicted
                    .remove(&mot_frame_number(index))
                    .unwrap_or_default(),
            }
        })
        .collect();
    Ok(Sequence { frames })
}

/// The MOTChallenge form of a corner box.
pub fn xywh(bbox: &BBox) -> XywhBox {
    XywhBox {
        x: bbox.x1,
        y: bbox.y1,
        w: bbox.x2 - bbox.x1,
        h: bbox.y2 - bbox.y1,
    }
}

fn frame_indices(dataset: &Dataset) -> HashMap<i64, usize> {
    dataset
        .frames
        .iter()
        .enumerate()
        .map(|(index, f)| (i64::from(f.frame), index))
        .collect()
}

/// A frame number the dataset lacks is a numbering mistake (e.g. 1-based), not a frame to skip.
fn check_frames(dataset: &Dataset, frames: impl Iterator<Item = i64>, file: &str) -> Result<()> {
    let known = frame_indices(dataset);
    for frame in frames {
        if !known.contains_key(&frame) {
            bail!(
                "{file}: frame {frame} is not a frame of the dataset {} (its frames are numbered as \
                 in annotations_positions/)",
                dataset.root.display()
            );
        }
    }
    Ok(())
}
