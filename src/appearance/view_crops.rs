//! The learned appearance's input: each detection as each camera shows it, resampled onto a
//! small grid on its cylinder (rows from head to foot, columns across the line of sight), with
//! a channel that says which samples the camera shows. Through the calibration, a crop covers
//! the same part of the body at any distance and from any camera; a sample outside the image
//! or behind a nearer confident detection is blanked, as the looks skip it.
use super::camera_view::CameraView;
use super::frames::Frames;
use crate::geometry::{Camera, Cylinder};
use anyhow::{bail, Result};
use tch::Tensor;

/// Grid rows (head to foot) and columns (left to right across the line of sight).
pub const CROP_ROWS: usize = 16;
pub const CROP_COLUMNS: usize = 8;
/// RGB in [0, 1], then 1 where the sample is shown and 0 where not.
pub const CROP_CHANNELS: usize = 4;
/// The columns span this many radii each side of the body's axis: the silhouette and a
/// little of what surrounds it, since a detection's cylinder is not exact.
const ACROSS_SPAN: f64 = 1.2;
/// The rows span the body's height and this share above it.
const ABOVE_HEAD: f64 = 0.05;
/// A camera that shows less than this share of a body's samples gives it no crop.
const MIN_SHOWN: f64 = 0.25;

/// Every crop of one timestep's detections.
#[derive(Debug, Default)]
pub struct ViewCrops {
    /// [crops, CROP_CHANNELS, CROP_ROWS, CROP_COLUMNS], flattened.
    pub values: Vec<f32>,
    /// The detection each crop shows.
    pub detection: Vec<usize>,
    /// The camera each crop comes from.
    pub camera: Vec<usize>,
    /// The share of each crop's samples that its camera shows.
    pub shown: Vec<f32>,
}

impl ViewCrops {
    pub fn len(&self) -> usize {
        self.detection.len()
    }

    pub fn is_empty(&self) -> bool {
        self.detection.is_empty()
    }

    /// [crops, CROP_CHANNELS, CROP_ROWS, CROP_COLUMNS] on the CPU.
    pub fn to_tensor(&self) -> Tensor {
        Tensor::from_slice(&self.values).view([
            self.len() as i64,
            CROP_CHANNELS as i64,
            CROP_ROWS as i64,
            CROP_COLUMNS as i64,
        ])
    }
}

/// The crops of every detection (`cylinders[i]`, with score `scores[i]`) scored above
/// `min_score` in every camera of `frames` (`cameras` calibrated at the frames' size, in
/// their order) that shows enough of it. Only confident detections hide others (as for the
/// looks), whatever `min_score` is.
pub fn view_crops(
    cylinders: &[Cylinder],
    scores: &[f64],
    min_score: f64,
    frames: &Frames,
    cameras: &[Camera],
) -> Result<ViewCrops> {
    if scores.len() != cylinders.len() {
        bail!(
            "view crops: {} scores for {} detections",
            scores.len(),
            cylinders.len()
        );
    }
    if cameras.len() != frames.cameras() {
        bail!(
            "view crops: {} cameras for {} camera images",
            cameras.len(),
            frames.cameras()
        );
    }
    let views = CameraView::all(cameras, cylinders, scores);
    let plane = CROP_ROWS * CROP_COLUMNS;
    let mut crops = ViewCrops::default();
    let mut crop = vec![0f32; CROP_CHANNELS * plane];
    for (detection, cylinder) in cylinders.iter().enumerate() {
        if !cylinder.is_finite() || scores[detection] <= min_score {
            continue;
        }
        for (camera, view) in views.iter().enumerate() {
            let Some(facing) = view.facing(cylinder) else {
                continue;
            };
            crop.fill(0.0);
            let mut shown = 0;
            for row in 0..CROP_ROWS {
                let height = (1.0 + ABOVE_HEAD) * (1.0 - (row as f64 + 0.5) / CROP_ROWS as f64);
                for column in 0..CROP_COLUMNS {
                    let across =
                        ACROSS_SPAN * (2.0 * (column as f64 + 0.5) / CROP_COLUMNS as f64 - 1.0);
                    let Some(pixel) = facing.project(across, height) else {
                        continue;
                    };
                    if facing.hidden(&pixel) {
                        continue;
                    }
                    let Some(colour) = frames.bilinear(camera, pixel.x, pixel.y) else {
                        continue;
                    };
                    let at = row * CROP_COLUMNS + column;
                    for (channel, value) in colour.into_iter().enumerate() {
                        crop[channel * plane + at] = value;
                    }
                    crop[3 * plane + at] = 1.0;
                    shown += 1;
                }
            }
            let share = shown as f64 / plane as f64;
            if share >= MIN_SHOWN {
                crops.values.extend_from_slice(&crop);
                crops.detection.push(detection);
                crops.camera.push(camera);
                crops.shown.push(share as f32);
            }
        }
    }
    Ok(crops)
}
