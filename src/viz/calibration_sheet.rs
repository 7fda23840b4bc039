//! The picture of `mcmot calib-check`: over every camera's image, its calibration's view of
//! the world (the ground grid every metre, the tracked area's outline, the world axes) and
//! each annotated foot joined to its reprojection. A wrong calibration shows as a grid off
//! the ground's own lines and as long lines from the feet.
use super::contact_sheet::{contact_sheet, Tile};
use super::overlay::{LabeledBox, Polyline};
use super::text::{draw_label, label_height, text_width};
use crate::dataset::reprojection::FootPoint;
use crate::geometry::{Area, BBox, Camera};
use image::{Rgb, RgbImage};
use nalgebra::{Point2, Point3};

pub const GRID_COLOUR: Rgb<u8> = Rgb([190, 190, 190]);
pub const AREA_COLOUR: Rgb<u8> = Rgb([255, 215, 0]);
pub const X_AXIS_COLOUR: Rgb<u8> = Rgb([255, 40, 40]);
pub const Y_AXIS_COLOUR: Rgb<u8> = Rgb([40, 220, 40]);
pub const Z_AXIS_COLOUR: Rgb<u8> = Rgb([60, 120, 255]);
pub const ANNOTATED_FOOT_COLOUR: Rgb<u8> = Rgb([0, 255, 255]);
/// The reprojected foot and its line to the annotated one: their length is the error.
pub const REPROJECTION_COLOUR: Rgb<u8> = Rgb([255, 0, 255]);

/// Ground lines every this many metres.
const GRID_STEP_M: f64 = 1.0;
const AXIS_LENGTH_M: f64 = 1.0;
/// World lines are projected at points this far apart (metres), so lens distortion bends
/// them as it bends the ground's own lines.
const SAMPLE_STEP_M: f64 = 0.1;
/// Foot markers' size on the sheet, pixels.
const MARKER_PX: f64 = 7.0;
const LEGEND_BACKGROUND: Rgb<u8> = Rgb([0, 0, 0]);
const LEGEND_GAP: u32 = 6;

/// One camera's part of the sheet: its image (at the calibration's size), a title, and the
/// feet of the frame shown (none without annotations).
#[derive(Debug, Clone)]
pub struct CameraCheck<'a> {
    pub camera: &'a Camera,
    pub image: RgbImage,
    pub title: String,
    pub feet: Vec<FootPoint>,
}

/// Every camera's tile at `tile_width` pixels wide, above a legend and `caption`.
pub fn calibration_sheet(
    checks: &[CameraCheck],
    area: &Area,
    tile_width: u32,
    caption: &str,
) -> RgbImage {
    let tiles: Vec<Tile> = checks
        .iter()
        .map(|check| tile(check, area, tile_width))
        .collect();
    with_legend(contact_sheet(&tiles, tile_width), caption)
}

fn tile(check: &CameraCheck, area: &Area, tile_width: u32) -> Tile {
    let camera = check.camera;
    // Image pixels per sheet pixel: markers and thick lines keep their size on the sheet.
    let pixel = f64::from(check.image.width().max(1)) / f64::from(tile_width);
    let mut polylines = ground_grid(camera, area);
    polylines.extend(thick(area_outline(camera, area), pixel));
    let origin = Point3::origin();
    let axes = [
        (Point3::new(AXIS_LENGTH_M, 0.0, 0.0), X_AXIS_COLOUR, "x"),
        (Point3::new(0.0, AXIS_LENGTH_M, 0.0), Y_AXIS_COLOUR, "y"),
        (Point3::new(0.0, 0.0, AXIS_LENGTH_M), Z_AXIS_COLOUR, "z"),
    ];
    let mut boxes = Vec::new();
    for (tip, colour, name) in axes {
        polylines.extend(thick(world_line(camera, origin, tip, colour), pixel));
        if let Some(at) = camera.project(&tip).filter(|p| in_image(camera, p)) {
            boxes.push(LabeledBox {
                bbox: marker(at, 0.0),
                label: name.to_string(),
                colour,
            });
        }
    }
    for foot in &check.feet {
        boxes.push(LabeledBox {
            bbox: marker(foot.annotated, MARKER_PX * pixel),
            label: String::new(),
            colour: ANNOTATED_FOOT_COLOUR,
        });
        if let Some(at) = foot.reprojected {
            polylines.extend(reprojection_marks(foot.annotated, at, MARKER_PX * pixel));
        }
    }
    Tile {
        title: check.title.clone(),
        image: check.image.clone(),
        boxes,
        polylines,
    }
}

/// Lines x = const and y = const every metre across the area.
fn ground_grid(camera: &Camera, area: &Area) -> Vec<Polyline> {
    let steps = |from: f64, to: f64| {
        let first = (from / GRID_STEP_M).ceil() as i64;
        let last = (to / GRID_STEP_M).floor() as i64;
        (first..=last).map(|k| k as f64 * GRID_STEP_M)
    };
    let along_y = steps(area.xmin, area.xmax).flat_map(|x| {
        world_line(
            camera,
            Point3::new(x, area.ymin, 0.0),
            Point3::new(x, area.ymax, 0.0),
            GRID_COLOUR,
        )
    });
    let along_x = steps(area.ymin, area.ymax).flat_map(|y| {
        world_line(
            camera,
            Point3::new(area.xmin, y, 0.0),
            Point3::new(area.xmax, y, 0.0),
            GRID_COLOUR,
        )
    });
    along_y.chain(along_x).collect()
}

fn area_outline(camera: &Camera, area: &Area) -> Vec<Polyline> {
    let corners = [
        (area.xmin, area.ymin),
        (area.xmax, area.ymin),
        (area.xmax, area.ymax),
        (area.xmin, area.ymax),
    ]
    .map(|(x, y)| Point3::new(x, y, 0.0));
    (0..4)
        .flat_map(|i| world_line(camera, corners[i], corners[(i + 1) % 4], AREA_COLOUR))
        .collect()
}

/// The segment `from`–`to` as the camera sees it, in pieces where parts of it do not
/// project near the image (behind the camera, or so far out that distortion folds them).
fn world_line(
    camera: &Camera,
    from: Point3<f64>,
    to: Point3<f64>,
    colour: Rgb<u8>,
) -> Vec<Polyline> {
    let steps = ((to - from).norm() / SAMPLE_STEP_M).ceil().max(1.0) as usize;
    let mut pieces = Vec::new();
    let mut points: Vec<[f64; 2]> = Vec::new();
    for i in 0..=steps {
        let world = from + (to - from) * (i as f64 / steps as f64);
        match camera.project(&world).filter(|p| near_image(camera, p)) {
            Some(p) => points.push([p.x, p.y]),
            None => finish_piece(&mut pieces, &mut points, colour),
        }
    }
    finish_piece(&mut pieces, &mut points, colour);
    pieces
}

fn finish_piece(pieces: &mut Vec<Polyline>, points: &mut Vec<[f64; 2]>, colour: Rgb<u8>) {
    if points.len() >= 2 {
        pieces.push(Polyline {
            points: std::mem::take(points),
            closed: false,
            colour,
        });
    }
    points.clear();
}

/// Within one image size of the image on every side.
fn near_image(camera: &Camera, p: &Point2<f64>) -> bool {
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    (-w..2.0 * w).contains(&p.x) && (-h..2.0 * h).contains(&p.y)
}

fn in_image(camera: &Camera, p: &Point2<f64>) -> bool {
    (0.0..f64::from(camera.width)).contains(&p.x) && (0.0..f64::from(camera.height)).contains(&p.y)
}

/// Each line again one sheet pixel right and one down (`pixel` image pixels), two thick.
fn thick(lines: Vec<Polyline>, pixel: f64) -> Vec<Polyline> {
    let shifted = |line: &Polyline, dx: f64, dy: f64| Polyline {
        points: line.points.iter().map(|[x, y]| [x + dx, y + dy]).collect(),
        ..line.clone()
    };
    lines
        .iter()
        .flat_map(|line| [shifted(line, pixel, 0.0), shifted(line, 0.0, pixel)])
        .chain(lines.iter().cloned())
        .collect()
}

/// A square of side `size` around `at`.
fn marker(at: Point2<f64>, size: f64) -> BBox {
    BBox {
        x1: at.x - size / 2.0,
        y1: at.y - size / 2.0,
        x2: at.x + size / 2.0,
        y2: at.y + size / 2.0,
    }
}

/// A cross of `size` at the reprojected foot and the line from the annotated foot to it.
fn reprojection_marks(annotated: Point2<f64>, at: Point2<f64>, size: f64) -> Vec<Polyline> {
    let half = size / 2.0;
    let line = |points: Vec<[f64; 2]>| Polyline {
        points,
        closed: false,
        colour: REPROJECTION_COLOUR,
    };
    vec![
        line(vec![[at.x - half, at.y - half], [at.x + half, at.y + half]]),
        line(vec![[at.x - half, at.y + half], [at.x + half, at.y - half]]),
        line(vec![[annotated.x, annotated.y], [at.x, at.y]]),
    ]
}

/// The sheet with a row of colour keys and the caption below it.
fn with_legend(sheet: RgbImage, caption: &str) -> RgbImage {
    let keys = [
        ("ground grid every 1 m", GRID_COLOUR),
        ("tracked area", AREA_COLOUR),
        ("world x", X_AXIS_COLOUR),
        ("world y", Y_AXIS_COLOUR),
        ("world z", Z_AXIS_COLOUR),
        ("annotated foot", ANNOTATED_FOOT_COLOUR),
        ("reprojected foot", REPROJECTION_COLOUR),
    ];
    let key_gap = text_width(" ", 1);
    let keys_width: u32 = keys
        .iter()
        .map(|(text, _)| text_width(text, 1) + key_gap)
        .sum();
    let widest = keys_width.max(text_width(caption, 1)) + 2 * LEGEND_GAP;
    // Twice the size where the sheet is wide enough.
    let scale = if 2 * widest <= sheet.width() { 2 } else { 1 };
    let row = label_height(scale) + LEGEND_GAP;
    let height = sheet.height() + 2 * row + LEGEND_GAP;
    let mut out = RgbImage::from_pixel(sheet.width(), height, LEGEND_BACKGROUND);
    image::imageops::replace(&mut out, &sheet, 0, 0);
    let top = i64::from(sheet.height() + LEGEND_GAP);
    let mut left = i64::from(LEGEND_GAP);
    for (text, colour) in keys {
        draw_label(&mut out, left, top, text, colour, scale);
        left += i64::from(text_width(text, scale) + key_gap * scale);
    }
    draw_label(
        &mut out,
        i64::from(LEGEND_GAP),
        top + i64::from(row),
        caption,
        LEGEND_BACKGROUND,
        scale,
    );
    out
}
