//! Random camera rigs (`mcmot synth --random-rig`): 3 to 8 cameras at random positions,
//! heights, orientations and focal lengths around a ground area of random size, so that one
//! training set can hold many layouts and a held-out rig is one no model has seen.
use crate::dataset::{Area, Grid, SceneCamera, SceneConfig};
use crate::geometry::Camera;
use anyhow::{bail, Context, Result};
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ops::RangeInclusive;

/// Separates the rig's random stream from the crowd's and the backdrop's.
const RIG_STREAM: u64 = 0x7269_675f_7269_6773;
/// The positionID grid's cell, as WILDTRACK's (metres).
const GRID_CELL: f64 = 0.025;
/// A camera must see at least this share of the area's ground, or it is drawn again.
pub const MIN_AREA_IN_VIEW: f64 = 0.1;
/// Draws per camera before giving up on a rig that cannot see its area.
const MAX_DRAWS: usize = 100;

/// What a random rig may be: each range is sampled uniformly.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSpec {
    pub cameras: RangeInclusive<usize>,
    /// Area width (x) and depth (y), metres.
    pub width_m: RangeInclusive<f64>,
    pub depth_m: RangeInclusive<f64>,
    /// How far outside the area's edge a camera stands, metres.
    pub standoff_m: RangeInclusive<f64>,
    /// Camera height above the ground, metres.
    pub height_m: RangeInclusive<f64>,
    /// Horizontal field of view, degrees (sets the focal length).
    pub fov_degrees: RangeInclusive<f64>,
    /// Roll about the optical axis, degrees either way.
    pub max_roll_degrees: f64,
}

impl Default for RigSpec {
    fn default() -> Self {
        Self {
            cameras: 3..=8,
            width_m: 10.0..=30.0,
            depth_m: 8.0..=20.0,
            standoff_m: 0.5..=5.0,
            height_m: 2.0..=8.0,
            fov_degrees: 50.0..=90.0,
            max_roll_degrees: 3.0,
        }
    }
}

impl RigSpec {
    /// A rig of exactly `cameras` cameras (a flag's value), else the default range.
    pub fn with_cameras(mut self, cameras: Option<usize>) -> Self {
        if let Some(n) = cameras {
            self.cameras = n..=n;
        }
        self
    }

    /// A rig around an area of exactly `width` x `depth` metres, else the default ranges.
    pub fn with_area(mut self, area: Option<(f64, f64)>) -> Self {
        if let Some((width, depth)) = area {
            self.width_m = width..=width;
            self.depth_m = depth..=depth;
        }
        self
    }

    pub fn validate(&self) -> Result<()> {
        if *self.cameras.start() < 1 || *self.cameras.end() > 16 || self.cameras.is_empty() {
            bail!(
                "field `--rig-cameras`: {}..={} is not a camera count between 1 and 16",
                self.cameras.start(),
                self.cameras.end()
            );
        }
        for (field, range, min, max) in [
            ("--rig-area", &self.width_m, 1.0, 200.0),
            ("--rig-area", &self.depth_m, 1.0, 200.0),
            ("standoff_m", &self.standoff_m, 0.0, 100.0),
            ("height_m", &self.height_m, 0.5, 100.0),
            ("fov_degrees", &self.fov_degrees, 10.0, 150.0),
        ] {
            let ok = range.start().is_finite()
                && range.end().is_finite()
                && min <= *range.start()
                && range.start() <= range.end()
                && *range.end() <= max;
            if !ok {
                bail!(
                    "field `{field}`: {}..={} is not within [{min}, {max}]",
                    range.start(),
                    range.end()
                );
            }
        }
        if !(0.0..=45.0).contains(&self.max_roll_degrees) {
            bail!("field `max_roll_degrees`: must be in [0, 45]");
        }
        Ok(())
    }
}

/// A generated rig: its scene (metres, at the rendered image size) and its cameras.
#[derive(Debug, Clone)]
pub struct RandomRig {
    pub scene: SceneConfig,
    pub cameras: Vec<Camera>,
}

/// The rig for `seed`, its cameras at `width` x `height`. The same seed gives the same rig.
pub fn random_rig(spec: &RigSpec, seed: u64, width: u32, height: u32) -> Result<RandomRig> {
    spec.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ RIG_STREAM);
    let (area_width, area_depth) = (
        rng.random_range(spec.width_m.clone()),
        rng.random_range(spec.depth_m.clone()),
    );
    // Off the origin, so that nothing learns where the world's zero is.
    let (xmin, ymin) = (
        rng.random_range(-10.0..=10.0),
        rng.random_range(-10.0..=10.0),
    );
    let area = Area {
        xmin,
        xmax: xmin + area_width,
        ymin,
        ymax: ymin + area_depth,
    };
    let count = rng.random_range(spec.cameras.clone());
    // Evenly spread bearings around the area, each jittered, so the cameras see it from all
    // sides the way real installations do, in a different order every rig.
    let phase = rng.random_range(0.0..std::f64::consts::TAU);
    let sector = std::f64::consts::TAU / count as f64;
    let mut cameras = Vec::with_capacity(count);
    for index in 0..count {
        let id = format!("C{}", index + 1);
        let camera = (0..MAX_DRAWS)
            .map(|_| {
                let bearing = phase + sector * (index as f64 + rng.random_range(-0.35..=0.35));
                draw_camera(&mut rng, spec, &id, &area, bearing, width, height)
            })
            .find(|camera| area_in_view(camera, &area) >= MIN_AREA_IN_VIEW)
            .with_context(|| {
                format!("camera {id}: no draw of {MAX_DRAWS} sees the area; widen the rig spec")
            })?;
        cameras.push(camera);
    }
    let scene = SceneConfig {
        name: format!("random-rig-{seed}"),
        calibrations: None,
        intrinsic_dir: "intrinsic_zero".into(),
        extrinsic_dir: "extrinsic".into(),
        metres_per_unit: 1.0,
        image_width: width,
        image_height: height,
        cameras: (1..=count)
            .map(|i| SceneCamera {
                id: format!("C{i}"),
                file: format!("C{i}"),
            })
            .collect(),
        grid: Grid {
            width: (area_width / GRID_CELL).ceil() as u32,
            height: (area_depth / GRID_CELL).ceil() as u32,
            cell: GRID_CELL,
            origin: [area.xmin, area.ymin],
        },
        area,
        left_handed_world: false,
        source: None,
    };
    Ok(RandomRig { scene, cameras })
}

/// One camera on the bearing `bearing` (radians, around the area's centre), outside the area,
/// looking at a random point of its middle.
fn draw_camera(
    rng: &mut ChaCha8Rng,
    spec: &RigSpec,
    id: &str,
    area: &Area,
    bearing: f64,
    width: u32,
    height: u32,
) -> Camera {
    let centre = Vector3::new(
        (area.xmin + area.xmax) / 2.0,
        (area.ymin + area.ymax) / 2.0,
        0.0,
    );
    let direction = Vector3::new(bearing.cos(), bearing.sin(), 0.0);
    // Where the bearing leaves the area's rectangle, then the standoff beyond it.
    let to_edge = (area.width() / 2.0 / direction.x.abs().max(1e-9))
        .min(area.depth() / 2.0 / direction.y.abs().max(1e-9));
    let standoff = rng.random_range(spec.standoff_m.clone());
    let mut eye = centre + direction * (to_edge + standoff);
    eye.z = rng.random_range(spec.height_m.clone());
    let target = Vector3::new(
        centre.x + area.width() * rng.random_range(-0.3..=0.3),
        centre.y + area.depth() * rng.random_range(-0.3..=0.3),
        rng.random_range(0.0..=1.0),
    );
    let forward = (target - eye).normalize();
    let right = forward.cross(&Vector3::z()).normalize();
    let down = forward.cross(&right);
    let roll = rng
        .random_range(-spec.max_roll_degrees..=spec.max_roll_degrees)
        .to_radians();
    let look = Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]);
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), roll).matrix() * look;
    let fov = rng.random_range(spec.fov_degrees.clone()).to_radians();
    let focal = width as f64 / 2.0 / (fov / 2.0).tan();
    let (cx, cy) = (
        width as f64 * rng.random_range(0.48..=0.52),
        height as f64 * rng.random_range(0.48..=0.52),
    );
    let k = Matrix3::new(focal, 0.0, cx, 0.0, focal, cy, 0.0, 0.0, 1.0);
    let rvec = Rotation3::from_matrix_unchecked(rotation).scaled_axis();
    Camera::new(id, k, [0.0; 5], rvec, -(rotation * eye), width, height)
        .expect("a look-at camera of finite numbers is valid")
}

/// The share of a 0.5 m lattice over the area's ground that projects into the image.
pub fn area_in_view(camera: &Camera, area: &Area) -> f64 {
    let steps = |extent: f64| ((extent / 0.5).ceil() as usize).max(1);
    let (nx, ny) = (steps(area.width()), steps(area.depth()));
    let mut seen = 0;
    for i in 0..nx {
        for j in 0..ny {
            let point = Point3::new(
                area.xmin + (i as f64 + 0.5) * area.width() / nx as f64,
                area.ymin + (j as f64 + 0.5) * area.depth() / ny as f64,
                0.0,
            );
            let inside = camera.project(&point).is_some_and(|p| {
                (0.0..camera.width as f64).contains(&p.x)
                    && (0.0..camera.height as f64).contains(&p.y)
            });
            seen += usize::from(inside);
        }
    }
    seen as f64 / (nx * ny) as f64
}
