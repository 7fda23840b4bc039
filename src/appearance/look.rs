//! A person's look: the mean colour of their torso and of their legs, read off every camera
//! that sees them unhidden. SORT on the heatmap compares looks when it associates, so two
//! people who cross or walk close keep their own ids (DeepSORT's appearance cue, with colours
//! where DeepSORT has a learned embedding: the model's own embeddings do not tell people
//! apart, docs/experiments.md).
use super::camera_view::{CameraView, Facing};
use super::frames::Frames;
use crate::geometry::{Camera, Cylinder};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// Sample heights as fractions of the person's height: the torso lies between the hips
/// (about 0.47) and the shoulders (about 0.83), the legs below the hips.
const TORSO_HEIGHTS: [f64; 3] = [0.55, 0.65, 0.75];
const LEG_HEIGHTS: [f64; 3] = [0.12, 0.24, 0.36];
/// Sideways offsets of the samples as fractions of the radius, across the line of sight:
/// inside the silhouette, away from its shaded edges.
const ACROSS: [f64; 3] = [-0.35, 0.0, 0.35];
/// A track's look follows its detections' with this weight on the past (an exponential mean).
const MOMENTUM: f32 = 0.8;

/// Mean RGB in [0, 1] of the torso and of the legs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Look {
    pub torso: [f32; 3],
    pub legs: [f32; 3],
}

impl Look {
    /// Euclidean distance over the six channels: 0 for the same colours, at most √6.
    pub fn distance(&self, other: &Look) -> f64 {
        self.torso
            .iter()
            .chain(&self.legs)
            .zip(other.torso.iter().chain(&other.legs))
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// This look moved towards `seen`, the look of the detection a track just took.
    pub fn follow(&mut self, seen: &Look) {
        for (mine, new) in self
            .torso
            .iter_mut()
            .chain(self.legs.iter_mut())
            .zip(seen.torso.iter().chain(&seen.legs))
        {
            *mine = MOMENTUM * *mine + (1.0 - MOMENTUM) * new;
        }
    }
}

/// The look of every detection (`cylinders[i]` with score `scores[i]`) in `frames`, seen by
/// `cameras` (calibrated at the frames' size, in the frames' order). A sample hidden behind a
/// nearer confident detection is skipped; `None` when no camera shows the torso, or none the
/// legs.
pub fn looks(
    cylinders: &[Cylinder],
    scores: &[f64],
    frames: &Frames,
    cameras: &[Camera],
) -> Result<Vec<Option<Look>>> {
    if scores.len() != cylinders.len() {
        bail!(
            "looks: {} scores for {} detections",
            scores.len(),
            cylinders.len()
        );
    }
    if cameras.len() != frames.cameras() {
        bail!(
            "looks: {} cameras for {} camera images",
            cameras.len(),
            frames.cameras()
        );
    }
    let views = CameraView::all(cameras, cylinders, scores);
    Ok(cylinders
        .iter()
        .map(|cylinder| {
            if !cylinder.is_finite() {
                return None;
            }
            let mut torso = ColourMean::default();
            let mut legs = ColourMean::default();
            for (index, view) in views.iter().enumerate() {
                if let Some(facing) = view.facing(cylinder) {
                    sample(&facing, frames, index, [&mut torso, &mut legs]);
                }
            }
            Some(Look {
                torso: torso.mean()?,
                legs: legs.mean()?,
            })
        })
        .collect())
}

/// Adds to `torso` and `legs` the pixels of the body at their sample heights that the camera
/// shows: in the image, not behind an occluder.
fn sample(
    facing: &Facing<'_>,
    frames: &Frames,
    camera_index: usize,
    [torso, legs]: [&mut ColourMean; 2],
) {
    for (heights, mean) in [(&TORSO_HEIGHTS, torso), (&LEG_HEIGHTS, legs)] {
        for &height in heights {
            for &across in &ACROSS {
                let Some(pixel) = facing.project(across, height) else {
                    continue;
                };
                if facing.hidden(&pixel) {
                    continue;
                }
                if let Some(colour) = frames.nearest(camera_index, pixel.x, pixel.y) {
                    mean.add(colour);
                }
            }
        }
    }
}

#[derive(Default)]
struct ColourMean {
    sum: [f64; 3],
    count: u32,
}

impl ColourMean {
    fn add(&mut self, colour: [f32; 3]) {
        for (s, c) in self.sum.iter_mut().zip(colour) {
            *s += c as f64;
        }
        self.count += 1;
    }

    fn mean(&self) -> Option<[f32; 3]> {
        (self.count > 0).then(|| self.sum.map(|s| (s / self.count as f64) as f32))
    }
}
