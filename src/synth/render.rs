//! One camera's view of the crowd: shadows on the backdrop, then people painted far to near
//! into the image and an id buffer, so that what survives in the id buffer is what is seen.
use super::appearance::{Band, Colour};
use super::background::{to_byte, Background};
use super::domain::Light;
use super::person::Person;
use crate::geometry::{BBox, Camera, Cylinder};
use nalgebra::{Point2, Point3};
use std::f64::consts::TAU;

/// Points per rim circle of a band; the hull of 2×16 points is within a pixel of the truth.
const BAND_RIM_SAMPLES: usize = 16;
/// Shadows: a dark disc of this many radii, this dark at its centre.
const SHADOW_RADII: f64 = 1.6;
const SHADOW_STRENGTH: f32 = 0.45;
/// A fully sided light pushes the shadow this many body heights away from it, this dark.
const SHADOW_REACH_PER_HEIGHT: f64 = 0.35;
const SIDED_SHADOW_STRENGTH: f32 = 0.7;
/// Sided shading: brightness of a surface turned away from the light, and of one facing it.
const SIDED_DARK: f32 = 0.35;
const SIDED_BRIGHT: f32 = 1.1;
/// Cylinder shading: brightness at the silhouette edges relative to the middle.
const EDGE_BRIGHTNESS: f32 = 0.6;
/// Marks a pixel of the id buffer that shows no person.
const NOBODY: u32 = u32::MAX;

/// How much of one person a view shows.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Visibility {
    /// Pixels inside the image that the person covers, occluded or not.
    pub silhouette: u32,
    /// Of those, the pixels no nearer person hides.
    pub visible: u32,
}

impl Visibility {
    pub fn fraction(&self) -> f64 {
        if self.silhouette == 0 {
            0.0
        } else {
            self.visible as f64 / self.silhouette as f64
        }
    }
}

pub struct ViewRender {
    pub image: image::RgbImage,
    /// One entry per person, in the order they were given.
    pub visibility: Vec<Visibility>,
}

/// Renders `people` as seen by `camera` over its `background`.
pub fn render_view(camera: &Camera, background: &Background, people: &[Person]) -> ViewRender {
    let mut image = background.image.clone();
    let (width, height) = image.dimensions();
    let light = background.light;
    for person in people {
        draw_shadow(&mut image, camera, background, &person.cylinder, &light);
    }
    let mut ids = vec![NOBODY; (width * height) as usize];
    let mut visibility = vec![Visibility::default(); people.len()];
    for index in far_to_near(camera, people) {
        let person = &people[index];
        let me = index as u32;
        let facing = LightFacing::new(camera, &person.cylinder, &light);
        for band in person.appearance.bands(&person.cylinder) {
            let Some(outline) = band_outline(camera, &person.cylinder, &band) else {
                continue;
            };
            super::raster::fill_convex(&outline, width, height, |col, row, across| {
                let slot = &mut ids[(row * width + col) as usize];
                // Bands of one person overlap at their rims; count each pixel once.
                if *slot != me {
                    *slot = me;
                    visibility[index].silhouette += 1;
                }
                image.put_pixel(col, row, facing.shade(band.colour_at(across), across));
            });
        }
    }
    for &id in &ids {
        if id != NOBODY {
            visibility[id as usize].visible += 1;
        }
    }
    ViewRender { image, visibility }
}

/// The annotation rule: the clipped box when the box is visible (in front, ≥25% inside the
/// image) and at least `min_visible` of the person's silhouette survives occlusion.
pub fn annotated_box(
    camera: &Camera,
    cylinder: &Cylinder,
    visibility: &Visibility,
    min_visible: f64,
) -> Option<BBox> {
    let bbox = cylinder.visible_box(camera)?;
    (visibility.visible > 0 && visibility.fraction() >= min_visible).then_some(bbox)
}

/// Person indices, farthest from the camera first (ties by index, for determinism).
fn far_to_near(camera: &Camera, people: &[Person]) -> Vec<usize> {
    let c = camera.center();
    let distance = |w: &Person| (w.cylinder.x - c.x).hypot(w.cylinder.y - c.y);
    let mut order: Vec<usize> = (0..people.len()).collect();
    order.sort_by(|&a, &b| {
        distance(&people[b])
            .total_cmp(&distance(&people[a]))
            .then(a.cmp(&b))
    });
    order
}

/// The projected outline of a band; `None` if any of it is behind the camera.
fn band_outline(camera: &Camera, cylinder: &Cylinder, band: &Band) -> Option<Vec<Point2<f64>>> {
    let mut points = Vec::with_capacity(2 * BAND_RIM_SAMPLES);
    for i in 0..BAND_RIM_SAMPLES {
        let angle = TAU * i as f64 / BAND_RIM_SAMPLES as f64;
        let (x, y) = (
            cylinder.x + band.radius * angle.cos(),
            cylinder.y + band.radius * angle.sin(),
        );
        for z in [band.z_bottom, band.z_top] {
            points.push(camera.project(&Point3::new(x, y, z))?);
        }
    }
    Some(super::raster::convex_hull(&points))
}

/// Darkens the ground around a person's feet, pushed away from a sided light.
fn draw_shadow(
    image: &mut image::RgbImage,
    camera: &Camera,
    background: &Background,
    cylinder: &Cylinder,
    light: &Light,
) {
    let reach = SHADOW_RADII * cylinder.radius;
    let push = SHADOW_REACH_PER_HEIGHT * cylinder.height * light.strength as f64;
    let [lx, ly] = light.direction();
    let disc = Cylinder {
        height: 0.0,
        radius: reach,
        x: cylinder.x - lx * push,
        y: cylinder.y - ly * push,
    };
    let strength = SHADOW_STRENGTH + (SIDED_SHADOW_STRENGTH - SHADOW_STRENGTH) * light.strength;
    let Some(bbox) = disc.project(camera) else {
        return;
    };
    let bbox = bbox.clipped(image.width(), image.height());
    for row in bbox.y1.floor() as u32..bbox.y2.ceil() as u32 {
        for col in bbox.x1.floor() as u32..bbox.x2.ceil() as u32 {
            let Some([x, y]) = background.ground_at(col, row) else {
                continue;
            };
            let d = ((x as f64 - disc.x).hypot(y as f64 - disc.y) / reach) as f32;
            if d < 1.0 {
                let darken = 1.0 - strength * (1.0 - d * d);
                let pixel = image.get_pixel_mut(col, row);
                pixel.0 = pixel.0.map(|c| (c as f32 * darken).round() as u8);
            }
        }
    }
}

/// Where the light falls on one person as one camera sees them.
struct LightFacing {
    strength: f32,
    /// The light's direction in the person's view frame: towards the camera, and to its right.
    towards_camera: f64,
    rightwards: f64,
}

impl LightFacing {
    fn new(camera: &Camera, cylinder: &Cylinder, light: &Light) -> Self {
        let eye = camera.center();
        let (dx, dy) = (eye.x - cylinder.x, eye.y - cylinder.y);
        let norm = dx.hypot(dy).max(1e-9);
        // Unit vectors from the person back to the camera, and to the camera's right.
        let (back, right) = ([dx / norm, dy / norm], [-dy / norm, dx / norm]);
        let [lx, ly] = light.direction();
        Self {
            strength: light.strength,
            towards_camera: back[0] * lx + back[1] * ly,
            rightwards: right[0] * lx + right[1] * ly,
        }
    }

    /// A band's colour at `across` its silhouette: lit from the front (brightest in the
    /// middle, darker at the edges), blended with the sided light by its strength.
    fn shade(&self, colour: Colour, across: f32) -> image::Rgb<u8> {
        let across = across.clamp(0.0, 1.0);
        let bulge = (std::f32::consts::PI * across).sin().sqrt();
        let mut light = EDGE_BRIGHTNESS + (1.0 - EDGE_BRIGHTNESS) * bulge;
        if self.strength > 0.0 {
            // The surface normal turns from the viewer's left (across 0) to right (across 1).
            let angle = std::f64::consts::PI * (across as f64 - 0.5);
            let lit = (angle.cos() * self.towards_camera + angle.sin() * self.rightwards).max(0.0);
            let sided = SIDED_DARK + (SIDED_BRIGHT - SIDED_DARK) * lit as f32;
            light = (1.0 - self.strength) * light + self.strength * sided;
        }
        image::Rgb(colour.map(|c| to_byte(c * light)))
    }
}
