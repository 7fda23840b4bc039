//! A person's look: the mean colour of their torso and of their legs, read off every camera
//! that sees them unhidden. SORT on the heatmap compares looks when it associates, so two
//! people who cross or walk close keep their own ids (DeepSORT's appearance cue, with colours
//! where DeepSORT has a learned embedding: the model's own embeddings do not tell people
//! apart, docs/experiments.md).
use crate::geometry::{BBox, Camera, Cylinder};
use anyhow::{bail, Result};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

/// Sample heights as fractions of the person's height: the torso lies between the hips
/// (about 0.47) and the shoulders (about 0.83), the legs below the hips.
const TORSO_HEIGHTS: [f64; 3] = [0.55, 0.65, 0.75];
const LEG_HEIGHTS: [f64; 3] = [0.12, 0.24, 0.36];
/// Sideways offsets of the samples as fractions of the radius, across the line of sight:
/// inside the silhouette, away from its shaded edges.
const ACROSS: [f64; 3] = [-0.35, 0.0, 0.35];
/// Peaks above this score may hide the people behind them; weaker ones are mostly not people.
const OCCLUDER_SCORE: f64 = 0.5;
/// A stronger peak this close (metres) is the same person twice, not someone in front.
const SAME_PERSON: f64 = 0.5;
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

/// One timestep's camera images as plain floats, for sampling pixels.
pub struct Frames {
    /// [V, 3, H, W] RGB in [0, 1], row-major.
    pixels: Vec<f32>,
    cameras: usize,
    height: usize,
    width: usize,
}

impl Frames {
    /// From the model's input tensor [V, 3, H, W] (RGB in [0, 1]), on any device.
    pub fn from_tensor(images: &Tensor) -> Result<Self> {
        let size = images.size();
        let &[cameras, 3, height, width] = size.as_slice() else {
            bail!("images: expected [cameras, 3, height, width], got {size:?}");
        };
        let flat = images
            .to_device(Device::Cpu)
            .to_kind(Kind::Float)
            .contiguous()
            .flatten(0, -1);
        Ok(Self {
            pixels: Vec::try_from(flat)?,
            cameras: cameras as usize,
            height: height as usize,
            width: width as usize,
        })
    }

    fn pixel(&self, camera: usize, row: usize, col: usize) -> [f32; 3] {
        let plane = self.height * self.width;
        let at = camera * 3 * plane + row * self.width + col;
        [
            self.pixels[at],
            self.pixels[at + plane],
            self.pixels[at + 2 * plane],
        ]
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
    if cameras.len() != frames.cameras {
        bail!(
            "looks: {} cameras for {} camera images",
            cameras.len(),
            frames.cameras
        );
    }
    let occluders: Vec<usize> = (0..cylinders.len())
        .filter(|&i| scores[i] > OCCLUDER_SCORE && cylinders[i].is_finite())
        .collect();
    let views: Vec<CameraView> = cameras
        .iter()
        .map(|camera| CameraView::new(camera, &occluders, cylinders))
        .collect();
    Ok(cylinders
        .iter()
        .map(|cylinder| {
            if !cylinder.is_finite() {
                return None;
            }
            let mut torso = ColourMean::default();
            let mut legs = ColourMean::default();
            for (index, view) in views.iter().enumerate() {
                view.sample(cylinder, frames, index, [&mut torso, &mut legs]);
            }
            Some(Look {
                torso: torso.mean()?,
                legs: legs.mean()?,
            })
        })
        .collect())
}

/// One camera and the confident detections that may hide others in it.
struct CameraView<'a> {
    camera: &'a Camera,
    /// (ground position, distance from the camera, box) of each possible occluder.
    occluders: Vec<(&'a Cylinder, f64, BBox)>,
}

impl<'a> CameraView<'a> {
    fn new(camera: &'a Camera, occluders: &[usize], cylinders: &'a [Cylinder]) -> Self {
        let occluders = occluders
            .iter()
            .filter_map(|&i| {
                let cylinder = &cylinders[i];
                let bbox = cylinder.project(camera)?;
                Some((cylinder, distance_from(camera, cylinder), bbox))
            })
            .collect();
        Self { camera, occluders }
    }

    /// Adds to `torso` and `legs` the pixels of `cylinder`'s body at their sample heights that
    /// this camera shows: in the image, in front of the camera, not behind an occluder.
    fn sample(
        &self,
        cylinder: &Cylinder,
        frames: &Frames,
        camera_index: usize,
        [torso, legs]: [&mut ColourMean; 2],
    ) {
        let centre = self.camera.center();
        let range = distance_from(self.camera, cylinder);
        if range <= cylinder.radius {
            return;
        }
        // Unit vector across the line of sight, on the ground.
        let (ax, ay) = (
            (centre.y - cylinder.y) / range,
            (cylinder.x - centre.x) / range,
        );
        let in_front: Vec<&BBox> = self
            .occluders
            .iter()
            .filter(|(other, distance, _)| {
                *distance < range && other.ground_distance(cylinder) >= SAME_PERSON
            })
            .map(|(_, _, bbox)| bbox)
            .collect();
        for (heights, mean) in [(&TORSO_HEIGHTS, torso), (&LEG_HEIGHTS, legs)] {
            for &height in heights {
                for &across in &ACROSS {
                    let offset = across * cylinder.radius;
                    let point = Point3::new(
                        cylinder.x + offset * ax,
                        cylinder.y + offset * ay,
                        height * cylinder.height,
                    );
                    let Some(pixel) = self.camera.project(&point) else {
                        continue;
                    };
                    let (col, row) = (pixel.x.floor(), pixel.y.floor());
                    let inside = col >= 0.0
                        && row >= 0.0
                        && (col as usize) < frames.width
                        && (row as usize) < frames.height;
                    let hidden = in_front.iter().any(|b| {
                        pixel.x >= b.x1 && pixel.x <= b.x2 && pixel.y >= b.y1 && pixel.y <= b.y2
                    });
                    if inside && !hidden {
                        mean.add(frames.pixel(camera_index, row as usize, col as usize));
                    }
                }
            }
        }
    }
}

fn distance_from(camera: &Camera, cylinder: &Cylinder) -> f64 {
    let centre = camera.center();
    (cylinder.x - centre.x).hypot(cylinder.y - centre.y)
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
