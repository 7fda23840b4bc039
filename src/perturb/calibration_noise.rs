//! A calibration that is slightly wrong: each camera's pose is turned by a small random rotation
//! and moved by a small random translation, scaled so that the points of the ground area it sees
//! (at the feet and at head height) project on average the requested number of pixels away
//! from where the true calibration puts them. The images stay as they are.
use super::seed::{stream, Stream};
use super::CameraDraw;
use crate::dataset::wildtrack::CALIBRATION_DIR;
use crate::dataset::{Area, Dataset};
use crate::geometry::calibration::{write_extrinsics, ExtrinsicStyle, Extrinsics};
use crate::geometry::Camera;
use anyhow::{bail, Context, Result};
use nalgebra::{Point2, Point3, Rotation3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;
use std::path::Path;

/// Sample points per side of the area, at each height.
const GRID: usize = 30;
/// The heights sampled: feet and head.
const HEIGHTS: [f64; 2] = [0.0, 1.7];
/// Depth of the fallback points of a camera that sees none of the area, metres.
const FALLBACK_DEPTH: f64 = 10.0;
/// The scale search stops within this share of the requested shift.
const TOLERANCE: f64 = 0.02;

/// The jitter of one camera, as written to `perturbation.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Jitter {
    /// Axis-angle rotation applied before the camera's own (world-to-camera), radians.
    pub rotation: [f64; 3],
    /// Added to the world-to-camera translation, metres.
    pub translation: [f64; 3],
    /// Mean distance between the true and the jittered projections of the sample points.
    pub mean_shift_px: f64,
}

/// The camera with its pose jittered so that projections move by about `pixels` on average,
/// and the jitter drawn.
pub fn jitter_camera(
    camera: &Camera,
    area: &Area,
    pixels: f64,
    rng: &mut impl Rng,
) -> Result<(Camera, Jitter)> {
    if !(pixels.is_finite() && pixels >= 0.0) {
        bail!("field `--calibration-noise`: must be a number of pixels >= 0, got {pixels}");
    }
    let axis = random_unit(rng);
    let direction = random_unit(rng);
    let points = sample_points(camera, area);
    let mut depths: Vec<f64> = points.iter().map(|p| camera.to_camera_frame(p).z).collect();
    depths.sort_by(f64::total_cmp);
    let depth = depths[depths.len() / 2];
    // A rotation by s radians and a sideways move of s × depth each shift a point by ~s·f.
    let moved = |scale: f64| {
        let rotation = axis * scale;
        let translation = direction * (scale * depth);
        let rvec = (Rotation3::new(rotation) * Rotation3::new(camera.rvec)).scaled_axis();
        let jittered = with_pose(camera, rvec, camera.tvec + translation)?;
        let shift = shift_over(camera, &jittered, &points);
        Ok::<_, anyhow::Error>((jittered, rotation, translation, shift))
    };
    if pixels == 0.0 {
        let (jittered, _, _, _) = moved(0.0)?;
        let jitter = Jitter {
            rotation: [0.0; 3],
            translation: [0.0; 3],
            mean_shift_px: 0.0,
        };
        return Ok((jittered, jitter));
    }
    let mut scale = pixels / camera.k[(0, 0)].abs().max(camera.k[(1, 1)].abs());
    let mut best = moved(scale)?;
    for _ in 0..12 {
        if (best.3 - pixels).abs() <= TOLERANCE * pixels || best.3 <= 0.0 {
            break;
        }
        // The shift is close to linear in the scale for small jitters.
        scale *= pixels / best.3;
        best = moved(scale)?;
    }
    let (jittered, rotation, translation, shift) = best;
    let jitter = Jitter {
        rotation: rotation.into(),
        translation: translation.into(),
        mean_shift_px: shift,
    };
    Ok((jittered, jitter))
}

/// Mean pixel distance between the projections of the area's sample points that `original`
/// sees and their projections by `moved`; `None` if it sees none of them.
pub fn mean_shift(original: &Camera, moved: &Camera, area: &Area) -> Option<f64> {
    let points = visible_area_points(original, area);
    (!points.is_empty()).then(|| shift_over(original, moved, &points))
}

fn shift_over(original: &Camera, moved: &Camera, points: &[Point3<f64>]) -> f64 {
    let mut total = 0.0;
    let mut count = 0usize;
    for p in points {
        if let (Some(a), Some(b)) = (original.project(p), moved.project(p)) {
            total += (a - b).norm();
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        total / count as f64
    }
}

/// The area's sample points that project into the camera's image, or, for a camera that sees
/// none, points in front of it along a grid of its pixels.
fn sample_points(camera: &Camera, area: &Area) -> Vec<Point3<f64>> {
    let points = visible_area_points(camera, area);
    if !points.is_empty() {
        return points;
    }
    let (w, h) = (camera.width as f64, camera.height as f64);
    (0..GRID * GRID)
        .map(|i| {
            let u = ((i % GRID) as f64 + 0.5) / GRID as f64 * w;
            let v = ((i / GRID) as f64 + 0.5) / GRID as f64 * h;
            let (origin, dir) = camera.ray(&Point2::new(u, v));
            origin + dir * FALLBACK_DEPTH
        })
        .collect()
}

fn visible_area_points(camera: &Camera, area: &Area) -> Vec<Point3<f64>> {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let mut points = Vec::new();
    for &z in &HEIGHTS {
        for i in 0..GRID {
            for j in 0..GRID {
                let x = area.xmin + (i as f64 + 0.5) / GRID as f64 * area.width();
                let y = area.ymin + (j as f64 + 0.5) / GRID as f64 * area.depth();
                let p = Point3::new(x, y, z);
                if let Some(q) = camera.project(&p) {
                    if (0.0..w).contains(&q.x) && (0.0..h).contains(&q.y) {
                        points.push(p);
                    }
                }
            }
        }
    }
    points
}

/// The same camera (intrinsics, size, handedness) at another pose.
fn with_pose(camera: &Camera, rvec: Vector3<f64>, tvec: Vector3<f64>) -> Result<Camera> {
    let moved = Camera::new(
        camera.name.clone(),
        camera.k,
        camera.distortion,
        rvec,
        tvec,
        camera.width,
        camera.height,
    )?;
    Ok(if camera.left_handed_world {
        moved.in_left_handed_world()
    } else {
        moved
    })
}

fn random_unit(rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let norm: f64 = v.norm();
        if norm > 1e-9 {
            return v / norm;
        }
    }
}

/// Jitters every camera's pose (`calibration_noise`), writes the extrinsics in the units and
/// layout the input used, and checks that they load back as the jittered cameras.
pub fn write_jittered_calibration(
    dataset: &Dataset,
    out: &Path,
    pixels: f64,
    seed: u64,
    draws: &mut [CameraDraw],
) -> Result<()> {
    let scene = &dataset.scene;
    let extrinsic_dir = |root: &Path| root.join(CALIBRATION_DIR).join(&scene.extrinsic_dir);
    let mut jittered = Vec::new();
    for (index, (camera, entry)) in dataset.cameras.iter().zip(&scene.cameras).enumerate() {
        let mut rng = stream(seed, index, Stream::Calibration, 0);
        let (moved, jitter) = jitter_camera(camera, &scene.area, pixels, &mut rng)?;
        let name = format!("extr_{}.xml", entry.file);
        let source = extrinsic_dir(&dataset.root).join(&name);
        let text = std::fs::read_to_string(&source)
            .with_context(|| format!("cannot read {}", source.display()))?;
        let style = if text.contains("opencv-matrix") {
            ExtrinsicStyle::Matrix
        } else {
            ExtrinsicStyle::BareText
        };
        let extrinsics = Extrinsics {
            rvec: moved.rvec,
            tvec: moved.tvec / scene.metres_per_unit,
        };
        write_extrinsics(&extrinsic_dir(out).join(&name), &extrinsics, style)?;
        draws[index].calibration = Some(jitter);
        jittered.push(moved);
    }
    let loaded = scene.load_cameras(&out.join(CALIBRATION_DIR))?;
    for (want, got) in jittered.iter().zip(&loaded) {
        let shift = mean_shift(want, got, &scene.area).unwrap_or(0.0);
        if shift > 1e-6 {
            bail!(
                "camera {}: the written calibration reads back {shift} px off",
                want.name
            );
        }
    }
    Ok(())
}
