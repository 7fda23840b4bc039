//! What is drawn over a camera image, in that image's pixel coordinates: labelled boxes and
//! polylines (e.g. a projected cylinder).
use super::text::{draw_label, label_height};
use crate::geometry::{BBox, Camera, Cylinder};
use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;
use nalgebra::Point3;
use std::f64::consts::TAU;

/// Points per rim when drawing a cylinder; smooth at contact-sheet sizes.
const OUTLINE_RIM_SAMPLES: usize = 24;

#[derive(Debug, Clone, PartialEq)]
pub struct LabeledBox {
    pub bbox: BBox,
    /// Drawn above the box's top-left corner; empty for none.
    pub label: String,
    pub colour: Rgb<u8>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pub points: Vec<[f64; 2]>,
    pub closed: bool,
    pub colour: Rgb<u8>,
}

impl LabeledBox {
    /// Draws the box, scaled by `scale` from image to canvas pixels, two pixels thick.
    pub fn draw(&self, canvas: &mut RgbImage, scale: f64, text_scale: u32) {
        let [x1, y1, x2, y2] = self.bbox.as_array().map(|v| (v * scale) as f32);
        for inset in [0.0, 1.0] {
            let (l, t, r, b) = (x1 + inset, y1 + inset, x2 - inset, y2 - inset);
            for (from, to) in [
                ((l, t), (r, t)),
                ((r, t), (r, b)),
                ((r, b), (l, b)),
                ((l, b), (l, t)),
            ] {
                draw_clipped(canvas, from, to, self.colour);
            }
        }
        if !self.label.is_empty() {
            let above = y1 as i64 - label_height(text_scale) as i64;
            // Inside the box when there is no room above it.
            let top = if above < 0 { y1 as i64 } else { above };
            draw_label(canvas, x1 as i64, top, &self.label, self.colour, text_scale);
        }
    }
}

impl Polyline {
    /// Draws the polyline, scaled by `scale` from image to canvas pixels.
    pub fn draw(&self, canvas: &mut RgbImage, scale: f64) {
        let points: Vec<(f32, f32)> = self
            .points
            .iter()
            .map(|[x, y]| ((x * scale) as f32, (y * scale) as f32))
            .collect();
        let closing = match (points.first(), points.last()) {
            (Some(&first), Some(&last)) if self.closed => Some((last, first)),
            _ => None,
        };
        for (from, to) in points.windows(2).map(|w| (w[0], w[1])).chain(closing) {
            draw_clipped(canvas, from, to, self.colour);
        }
    }
}

/// Draws the part of a segment inside the canvas (Liang-Barsky clipping): projected points
/// near the image plane can be millions of pixels away.
fn draw_clipped(canvas: &mut RgbImage, from: (f32, f32), to: (f32, f32), colour: Rgb<u8>) {
    let (x0, y0, dx, dy) = (
        from.0 as f64,
        from.1 as f64,
        (to.0 - from.0) as f64,
        (to.1 - from.1) as f64,
    );
    if ![x0, y0, dx, dy].iter().all(|v| v.is_finite()) {
        return;
    }
    let (xmax, ymax) = (canvas.width() as f64, canvas.height() as f64);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, x0 + 1.0),
        (dx, xmax - x0),
        (-dy, y0 + 1.0),
        (dy, ymax - y0),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    if t0 > t1 {
        return;
    }
    let at = |t: f64| ((x0 + t * dx) as f32, (y0 + t * dy) as f32);
    draw_line_segment_mut(canvas, at(t0), at(t1), colour);
}

/// A cylinder as seen by a camera: its two rims and the two vertical sides of its silhouette.
/// `None` if any of it is behind the camera.
pub fn cylinder_outline(
    cylinder: &Cylinder,
    camera: &Camera,
    colour: Rgb<u8>,
) -> Option<Vec<Polyline>> {
    let mut rims = [Vec::new(), Vec::new()];
    for i in 0..OUTLINE_RIM_SAMPLES {
        let angle = TAU * i as f64 / OUTLINE_RIM_SAMPLES as f64;
        let (x, y) = (
            cylinder.x + cylinder.radius * angle.cos(),
            cylinder.y + cylinder.radius * angle.sin(),
        );
        for (rim, z) in rims.iter_mut().zip([0.0, cylinder.height]) {
            let p = camera.project(&Point3::new(x, y, z))?;
            rim.push([p.x, p.y]);
        }
    }
    let [bottom, top] = rims;
    // The sides join the leftmost and rightmost bottom-rim points to the top rim above them.
    let by_x = |a: &&[f64; 2], b: &&[f64; 2]| a[0].total_cmp(&b[0]);
    let left = bottom.iter().enumerate().min_by(|a, b| by_x(&a.1, &b.1))?.0;
    let right = bottom.iter().enumerate().max_by(|a, b| by_x(&a.1, &b.1))?.0;
    let side = |i: usize| Polyline {
        points: vec![bottom[i], top[i]],
        closed: false,
        colour,
    };
    let sides = [side(left), side(right)];
    let rim = |points: Vec<[f64; 2]>| Polyline {
        points,
        closed: true,
        colour,
    };
    Some(
        sides
            .into_iter()
            .chain([rim(bottom.clone()), rim(top)])
            .collect(),
    )
}
