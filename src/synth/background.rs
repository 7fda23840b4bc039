//! The static backdrop of a camera, rendered once and reused for every frame: paved ground
//! inside a courtyard of facades, sky above. Each pixel is ray-cast (supersampled against
//! aliasing of the far paving); the ground point under each pixel is kept for shadows.
use super::appearance::Colour;
use super::domain::Light;
use crate::dataset::Area;
use crate::geometry::Camera;
use nalgebra::{Point2, Point3, Vector3};
use rand::Rng;

/// Rays per pixel along each axis.
const SUPERSAMPLING: u32 = 3;
/// The courtyard reaches this far past the walking area and past every camera, metres.
const COURTYARD_MARGIN: f64 = 12.0;
const CAMERA_MARGIN: f64 = 3.0;
const WALL_HEIGHT: f64 = 14.0;
/// Facade grid: a window of WINDOW size in every cell of WINDOW_CELL, metres.
const WINDOW_CELL: (f64, f64) = (3.0, 3.5);
const WINDOW: (f64, f64) = (1.4, 1.8);
/// Size of the large, smooth brightness variation of the ground, metres.
const GROUND_NOISE_SCALE: f64 = 4.0;
const GROUT_WIDTH: f64 = 0.04;

/// The look of one synthetic site, drawn from the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Backdrop {
    paving: Colour,
    grout: Colour,
    /// Side of a square paving tile, metres.
    tile: f64,
    /// One colour per wall: x = min, x = max, y = min, y = max.
    facades: [Colour; 4],
    window: Colour,
    sky_horizon: Colour,
    sky_zenith: Colour,
    /// The light people are shaded by and cast their shadows from.
    pub light: Light,
}

/// A camera's backdrop image and the ground point seen at each pixel centre.
pub struct Background {
    pub image: image::RgbImage,
    pub light: Light,
    ground: Vec<Option<[f32; 2]>>,
}

enum Surface {
    Ground { x: f64, y: f64 },
    Wall { wall: usize, along: f64, z: f64 },
    Sky { elevation: f64 },
}

impl Backdrop {
    pub fn sample(rng: &mut impl Rng) -> Self {
        let grey = 0.45 + 0.25 * rng.random::<f32>();
        let tint = [
            rng.random::<f32>(),
            rng.random::<f32>(),
            rng.random::<f32>(),
        ];
        let paving = [0, 1, 2].map(|c| (grey * (0.9 + 0.2 * tint[c])).min(1.0));
        let facades = [(); 4].map(|_| {
            let base = 0.4 + 0.4 * rng.random::<f32>();
            [
                base * (0.9 + 0.2 * rng.random::<f32>()),
                base * 0.95,
                base * (0.8 + 0.2 * rng.random::<f32>()),
            ]
        });
        Self {
            paving,
            grout: paving.map(|c| c * 0.7),
            tile: [0.5, 0.8, 1.0, 1.2][rng.random_range(0..4)],
            facades,
            window: [0.15, 0.18, 0.24],
            sky_horizon: [0.80, 0.85, 0.90],
            sky_zenith: [0.40, 0.58, 0.85],
            light: Light::FRONTAL,
        }
    }

    /// Renders what `camera` sees of this site without people.
    pub fn render(&self, camera: &Camera, area: &Area) -> Background {
        let bounds = courtyard(camera, area);
        let (width, height) = (camera.width, camera.height);
        let mut image = image::RgbImage::new(width, height);
        let mut ground = Vec::with_capacity((width * height) as usize);
        let n = SUPERSAMPLING as f64;
        for row in 0..height {
            for col in 0..width {
                let mut sum = [0.0f32; 3];
                for sy in 0..SUPERSAMPLING {
                    for sx in 0..SUPERSAMPLING {
                        let pixel = Point2::new(
                            col as f64 + (sx as f64 + 0.5) / n,
                            row as f64 + (sy as f64 + 0.5) / n,
                        );
                        let colour = self.colour(&cast(camera, &pixel, &bounds));
                        (0..3).for_each(|c| sum[c] += colour[c]);
                    }
                }
                let samples = (SUPERSAMPLING * SUPERSAMPLING) as f32;
                image.put_pixel(col, row, image::Rgb(sum.map(|s| to_byte(s / samples))));
                let centre = Point2::new(col as f64 + 0.5, row as f64 + 0.5);
                ground.push(match cast(camera, &centre, &bounds) {
                    Surface::Ground { x, y } => Some([x as f32, y as f32]),
                    _ => None,
                });
            }
        }
        Background {
            image,
            light: self.light,
            ground,
        }
    }

    fn colour(&self, surface: &Surface) -> Colour {
        match *surface {
            Surface::Ground { x, y } => {
                let (u, v) = (x / self.tile, y / self.tile);
                let (fu, fv) = (u - u.floor(), v - v.floor());
                let edge = GROUT_WIDTH / self.tile;
                let in_grout = fu < edge || fv < edge;
                // Alternate tiles differ slightly, and the whole ground varies smoothly.
                let checker = if (u.floor() + v.floor()) as i64 % 2 == 0 {
                    1.0
                } else {
                    0.94
                };
                let shade = checker
                    * (0.85 + 0.3 * value_noise(x / GROUND_NOISE_SCALE, y / GROUND_NOISE_SCALE))
                        as f32;
                let base = if in_grout { self.grout } else { self.paving };
                base.map(|c| c * shade)
            }
            Surface::Wall { wall, along, z } => {
                let (fu, fz) = (
                    (along / WINDOW_CELL.0).rem_euclid(1.0) * WINDOW_CELL.0,
                    (z / WINDOW_CELL.1).rem_euclid(1.0) * WINDOW_CELL.1,
                );
                let margin_u = 0.5 * (WINDOW_CELL.0 - WINDOW.0);
                let margin_z = 0.5 * (WINDOW_CELL.1 - WINDOW.1);
                let is_window = z > WINDOW_CELL.1 * 0.5
                    && (margin_u..margin_u + WINDOW.0).contains(&fu)
                    && (margin_z..margin_z + WINDOW.1).contains(&fz);
                if is_window {
                    self.window
                } else {
                    // Facades darken towards the ground, as in ambient occlusion.
                    let shade = 0.8 + 0.2 * (z / WALL_HEIGHT) as f32;
                    self.facades[wall].map(|c| c * shade)
                }
            }
            Surface::Sky { elevation } => {
                let t = elevation.clamp(0.0, 1.0).sqrt() as f32;
                [0, 1, 2].map(|c| self.sky_horizon[c] * (1.0 - t) + self.sky_zenith[c] * t)
            }
        }
    }
}

impl Background {
    /// The ground point seen at the centre of pixel (col, row), if it shows ground.
    pub fn ground_at(&self, col: u32, row: u32) -> Option<[f32; 2]> {
        self.ground[(row * self.image.width() + col) as usize]
    }
}

/// The walled ground: the area with a margin, grown to contain every camera.
fn courtyard(camera: &Camera, area: &Area) -> Area {
    let c = camera.center();
    Area {
        xmin: (area.xmin - COURTYARD_MARGIN).min(c.x - CAMERA_MARGIN),
        xmax: (area.xmax + COURTYARD_MARGIN).max(c.x + CAMERA_MARGIN),
        ymin: (area.ymin - COURTYARD_MARGIN).min(c.y - CAMERA_MARGIN),
        ymax: (area.ymax + COURTYARD_MARGIN).max(c.y + CAMERA_MARGIN),
    }
}

/// What the ray through `pixel` hits first, from inside the courtyard.
fn cast(camera: &Camera, pixel: &Point2<f64>, bounds: &Area) -> Surface {
    let (origin, dir) = camera.ray(pixel);
    let exit = wall_exit(&origin, &dir, bounds);
    if dir.z < 0.0 {
        let s = -origin.z / dir.z;
        if exit.is_none_or(|(s_wall, _)| s < s_wall) {
            let p = origin + dir * s;
            return Surface::Ground { x: p.x, y: p.y };
        }
    }
    match exit {
        Some((s, wall)) => {
            let p: Point3<f64> = origin + dir * s;
            if p.z <= WALL_HEIGHT {
                let along = if wall < 2 { p.y } else { p.x };
                Surface::Wall {
                    wall,
                    along,
                    z: p.z,
                }
            } else {
                Surface::Sky { elevation: dir.z }
            }
        }
        None => Surface::Sky { elevation: dir.z },
    }
}

/// The distance along the ray to the wall it leaves the courtyard through, and which wall.
fn wall_exit(origin: &Point3<f64>, dir: &Vector3<f64>, bounds: &Area) -> Option<(f64, usize)> {
    let candidates = [
        (bounds.xmin - origin.x) / dir.x,
        (bounds.xmax - origin.x) / dir.x,
        (bounds.ymin - origin.y) / dir.y,
        (bounds.ymax - origin.y) / dir.y,
    ];
    candidates
        .into_iter()
        .enumerate()
        .filter(|(_, s)| s.is_finite() && *s > 0.0)
        .map(|(wall, s)| (s, wall))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Smooth noise in [0, 1] on a unit lattice, from a fixed integer hash.
fn value_noise(x: f64, y: f64) -> f64 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (smooth(fx), smooth(fy));
    let corner = |dx: i64, dy: i64| lattice_hash(x0 as i64 + dx, y0 as i64 + dy);
    let top = corner(0, 0) * (1.0 - sx) + corner(1, 0) * sx;
    let bottom = corner(0, 1) * (1.0 - sx) + corner(1, 1) * sx;
    top * (1.0 - sy) + bottom * sy
}

fn lattice_hash(x: i64, y: i64) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

pub fn to_byte(value: f32) -> u8 {
    (value.clamp(0.0, 1.0) * 255.0).round() as u8
}
