//! Which frames a perturbed copy keeps (`--frame-stride`) and which frames an absent camera
//! misses (`--absent-camera`, `--absent-every`): files left out, as a client that posts at a
//! lower rate or a camera that drops frames would leave them.
use super::{sorted_files, ImageJob, PerturbConfig};
use crate::dataset::Dataset;
use anyhow::{Context, Result};
use std::collections::HashSet;
use std::path::Path;

/// Which frames a perturbed copy keeps (`frame_stride`) and which an absent camera misses
/// (`absent_every`), by frame number.
pub struct FrameSelection {
    kept: HashSet<u32>,
    absent: HashSet<u32>,
}

impl FrameSelection {
    pub fn new(dataset: &Dataset, config: &PerturbConfig) -> Self {
        let kept: Vec<u32> = dataset
            .frames
            .iter()
            .map(|f| f.frame)
            .step_by(config.frame_stride)
            .collect();
        let every = config.absent_every;
        let absent = kept
            .iter()
            .skip(every - 1)
            .step_by(every)
            .copied()
            .collect();
        Self {
            kept: kept.into_iter().collect(),
            absent,
        }
    }

    /// Whether the file at `path` is in the copy (a name that is no frame number is).
    fn keeps(&self, path: &Path) -> bool {
        frame_number(path).is_none_or(|frame| self.kept.contains(&frame))
    }

    /// Whether `job`'s image is written: its frame is kept, and its camera is not absent there.
    pub fn writes(&self, job: &ImageJob, ids: &[String], config: &PerturbConfig) -> bool {
        let absent = config.absent_cameras.contains(&ids[job.camera])
            && frame_number(&job.path).is_some_and(|f| self.absent.contains(&f));
        self.keeps(&job.path) && !absent
    }
}

/// The frame number a file is named by, when its name is one.
fn frame_number(path: &Path) -> Option<u32> {
    path.file_stem()?.to_str()?.parse().ok()
}

/// Copies the annotation files of the frames `frames` keeps.
pub fn copy_kept_annotations(from: &Path, to: &Path, frames: &FrameSelection) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for path in sorted_files(from)? {
        if frames.keeps(&path) {
            let name = path.file_name().context("a file without a name")?;
            std::fs::copy(&path, to.join(name))
                .with_context(|| format!("cannot copy {}", path.display()))?;
        }
    }
    Ok(())
}
