//! A dataset split and a prediction as TrackEval's MOTChallenge folders, so that TrackEval's
//! own `MotChallenge2DBox` scores exactly what `mcmot eval --mode trackeval` scores per camera:
//! each camera is one sequence of 2D boxes, its frames the split's, numbered from 1.
//!
//! ```text
//! DIR/gt/<benchmark>-<split>/<camera>/seqinfo.ini
//! DIR/gt/<benchmark>-<split>/<camera>/gt/gt.txt
//! DIR/gt/seqmaps/<benchmark>-<split>.txt
//! DIR/trackers/<benchmark>-<split>/<tracker>/data/<camera>.txt
//! ```
//!
//! These are TrackEval's default places under `GT_FOLDER = DIR/gt` and `TRACKERS_FOLDER =
//! DIR/trackers`. Run it with `DO_PREPROC = False`: its MOTChallenge preprocessing drops
//! distractor classes and zero-marked boxes, which the dataset has none of, and would also
//! drop predictions matched to them, which mcmot does not do.
use super::dataset_eval::{camera_sequence, mot_frame_number, Predictions};
use super::motchallenge::MotRow;
use super::{Detection, Frame, XywhBox};
use crate::dataset::{Dataset, Split};
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The names the folders take.
#[derive(Debug, Clone)]
pub struct ExportNames {
    /// TrackEval's `BENCHMARK`.
    pub benchmark: String,
    /// TrackEval's `SPLIT_TO_EVAL`.
    pub split: String,
    /// The tracker's folder name (TrackEval's `TRACKERS_TO_EVAL`).
    pub tracker: String,
}

impl ExportNames {
    /// `<benchmark>-<split>`, TrackEval's name for the ground-truth set.
    pub fn gt_set(&self) -> String {
        format!("{}-{}", self.benchmark, self.split)
    }

    fn check(&self) -> Result<()> {
        for (field, value) in [
            ("benchmark", &self.benchmark),
            ("split", &self.split),
            ("tracker", &self.tracker),
        ] {
            let plain = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
            if value.is_empty() || !value.chars().all(plain) || value.starts_with('.') {
                bail!(
                    "--{field} {value:?}: a folder name needs letters, digits, `_` or `.` \
                     (no `-`, which TrackEval uses between benchmark and split)"
                );
            }
        }
        Ok(())
    }
}

/// What an export wrote.
#[derive(Debug, Clone)]
pub struct Export {
    pub gt_folder: PathBuf,
    pub trackers_folder: PathBuf,
    pub seqmap_file: PathBuf,
    /// The sequences, one per camera, in scene order.
    pub sequences: Vec<String>,
    /// Frames per sequence (`seqLength`).
    pub frames: usize,
}

/// Writes `predictions` on `split` of `dataset` into `out` in TrackEval's MOTChallenge layout.
/// `out` must be new or empty, so that no sequence of an earlier export lingers in it.
pub fn export_trackeval(
    dataset: &Dataset,
    split: Split,
    predictions: &Predictions,
    out: &Path,
    names: &ExportNames,
) -> Result<Export> {
    names.check()?;
    if out.exists() {
        let mut entries =
            std::fs::read_dir(out).with_context(|| format!("--out {}", out.display()))?;
        if entries.next().is_some() {
            bail!(
                "--out {}: not empty; give a new folder so that no old sequence mixes in",
                out.display()
            );
        }
    }
    let range = split.range(dataset.frames.len());
    let frames = range.len();
    if frames == 0 {
        bail!(
            "dataset {}: the {split:?} split has no frames",
            dataset.root.display()
        );
    }
    let gt_folder = out.join("gt");
    let trackers_folder = out.join("trackers");
    let gt_set = names.gt_set();
    let tracker_data = trackers_folder
        .join(&gt_set)
        .join(&names.tracker)
        .join("data");
    create_dir(&tracker_data)?;
    let mut sequences = Vec::new();
    for (k, camera) in dataset.cameras.iter().enumerate() {
        let sequence = camera_sequence(dataset, split, k, &predictions.cameras[k])?;
        let sequence_dir = gt_folder.join(&gt_set).join(&camera.name);
        create_dir(&sequence_dir.join("gt"))?;
        write(
            &sequence_dir.join("seqinfo.ini"),
            &seqinfo(&camera.name, frames, camera.width, camera.height),
        )?;
        // TrackEval's frames are 1..=seqLength: the split's frames renumbered from 1.
        write(
            &sequence_dir.join("gt").join("gt.txt"),
            &gt_rows(sequence.frames.iter().zip(1..)),
        )?;
        let first = mot_frame_number(range.start);
        write(
            &tracker_data.join(format!("{}.txt", camera.name)),
            &tracker_rows(&predictions.cameras[k], first, first + frames as i64),
        )?;
        sequences.push(camera.name.clone());
    }
    let seqmap_file = gt_folder.join("seqmaps").join(format!("{gt_set}.txt"));
    create_dir(seqmap_file.parent().expect("a seqmap file has a folder"))?;
    write(&seqmap_file, &format!("name\n{}\n", sequences.join("\n")))?;
    Ok(Export {
        gt_folder,
        trackers_folder,
        seqmap_file,
        sequences,
        frames,
    })
}

fn seqinfo(name: &str, frames: usize, width: u32, height: u32) -> String {
    format!(
        "[Sequence]\nname={name}\nimDir=img1\nseqLength={frames}\nimWidth={width}\n\
         imHeight={height}\nimExt=.jpg\n"
    )
}

/// Ground-truth rows `frame,id,x,y,w,h,1,1,1` (kept, pedestrian, fully visible), in the
/// order `mcmot eval` scores them: assignment ties break by it.
fn gt_rows<'a>(frames: impl Iterator<Item = (&'a Frame<XywhBox>, i64)>) -> String {
    let mut text = String::new();
    for (frame, number) in frames {
        for Detection { id, geometry: b } in &frame.gt {
            line(&mut text, number, *id, b, "1,1,1");
        }
    }
    text
}

/// The prediction rows on MOTChallenge frames `first..end`, renumbered from 1, in frame order
/// and file order within a frame (the order `mcmot eval` scores them in), as
/// `frame,id,x,y,w,h,conf,-1,-1,-1`: the unused columns keep TrackEval from reading a class.
fn tracker_rows(rows: &[MotRow], first: i64, end: i64) -> String {
    let mut in_split: Vec<&MotRow> = rows
        .iter()
        .filter(|r| (first..end).contains(&r.frame))
        .collect();
    in_split.sort_by_key(|r| r.frame);
    let mut text = String::new();
    for row in in_split {
        let tail = format!("{},-1,-1,-1", row.confidence);
        line(&mut text, row.frame - first + 1, row.id, &row.bbox, &tail);
    }
    text
}

fn line(text: &mut String, frame: i64, id: i64, b: &XywhBox, tail: &str) {
    writeln!(text, "{frame},{id},{},{},{},{},{tail}", b.x, b.y, b.w, b.h)
        .expect("writing to a String cannot fail");
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}
