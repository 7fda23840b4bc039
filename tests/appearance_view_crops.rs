//! The learned appearance's crops (`appearance::view_crops`): each sample lies where
//! `Camera::project` puts its point of the body, hidden samples are blanked only behind a
//! nearer confident detection, and a camera that shows too little gives no crop.
mod common;
use mcmot::appearance::view_crops::{CROP_COLUMNS, CROP_ROWS};
use mcmot::appearance::{view_crops, Frames};
use mcmot::geometry::{Camera, Cylinder};
use nalgebra::Point3;
use tch::{Kind, Tensor};

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;

fn cameras() -> Vec<Camera> {
    common::wildtrack_cameras()
        .iter()
        .map(|c| c.scaled_to(WIDTH, HEIGHT))
        .collect()
}

/// Images whose red channel is x / width and green y / height at every point (pixel centres
/// at +0.5): bilinear sampling of a linear ramp is exact, so a sample's colour says where it
/// was taken. Blue is 1.
fn ramps(cameras: usize) -> Frames {
    let (w, h) = (i64::from(WIDTH), i64::from(HEIGHT));
    let x = (Tensor::arange(w, (Kind::Float, tch::Device::Cpu)) + 0.5) / w as f64;
    let y = (Tensor::arange(h, (Kind::Float, tch::Device::Cpu)) + 0.5) / h as f64;
    let red = x.view([1, w]).expand([h, w], false);
    let green = y.view([h, 1]).expand([h, w], false);
    let blue = Tensor::ones([h, w], (Kind::Float, tch::Device::Cpu));
    let image = Tensor::stack(&[red, green, blue], 0);
    Frames::from_tensor(&image.unsqueeze(0).expand([cameras as i64, 3, h, w], false)).unwrap()
}

fn person(x: f64, y: f64) -> Cylinder {
    Cylinder {
        x,
        y,
        height: 1.8,
        radius: 0.3,
    }
}

/// A ground point every camera is likely to show: the middle of the WILDTRACK area.
fn centre() -> (f64, f64) {
    (3.6, 9.0)
}

#[test]
fn every_sample_lies_where_the_camera_projects_its_point_of_the_body() {
    let cameras = cameras();
    let frames = ramps(cameras.len());
    let (x, y) = centre();
    let body = person(x, y);
    let crops = view_crops(&[body], &[1.0], 0.0, &frames, &cameras).unwrap();
    assert!(crops.len() >= 3, "{} cameras show the centre", crops.len());
    let values = crops.to_tensor();
    let mut checked = 0;
    for (k, &camera) in crops.camera.iter().enumerate() {
        let cam = &cameras[camera];
        let centre = cam.center();
        let range = (x - centre.x).hypot(y - centre.y);
        let across = ((centre.y - y) / range, (x - centre.x) / range);
        for row in 0..CROP_ROWS {
            for column in 0..CROP_COLUMNS {
                let at = |channel: i64| {
                    values.double_value(&[k as i64, channel, row as i64, column as i64])
                };
                if at(3) == 0.0 {
                    continue;
                }
                // The crop's own layout: rows from 1.05 of the height down, columns across
                // ±1.2 radii.
                let height = 1.05 * 1.8 * (1.0 - (row as f64 + 0.5) / CROP_ROWS as f64);
                let side = 1.2 * 0.3 * (2.0 * (column as f64 + 0.5) / CROP_COLUMNS as f64 - 1.0);
                let point = Point3::new(x + side * across.0, y + side * across.1, height);
                let pixel = cam.project(&point).unwrap();
                // Within the border's half pixel the ramp is clamped; skip those samples.
                let w = f64::from(WIDTH);
                let h = f64::from(HEIGHT);
                if pixel.x < 0.5 || pixel.y < 0.5 || pixel.x > w - 0.5 || pixel.y > h - 0.5 {
                    continue;
                }
                assert!(
                    (at(0) * w - pixel.x).abs() < 1e-3,
                    "{}: x {} vs {}",
                    cam.name,
                    at(0) * w,
                    pixel.x
                );
                assert!(
                    (at(1) * h - pixel.y).abs() < 1e-3,
                    "{}: y {} vs {}",
                    cam.name,
                    at(1) * h,
                    pixel.y
                );
                assert!((at(2) - 1.0).abs() < 1e-6);
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "{checked} samples checked");
}

#[test]
fn a_confident_detection_in_front_blanks_what_it_hides() {
    let cameras = cameras();
    let frames = ramps(cameras.len());
    let (x, y) = centre();
    let behind = person(x, y);
    let camera = view_crops(&[behind], &[1.0], 0.0, &frames, &cameras)
        .unwrap()
        .camera[0];
    // One metre towards that camera: in front of the person, further than the same-person
    // radius.
    let c = cameras[camera].center();
    let range = (x - c.x).hypot(y - c.y);
    let front = person(x + (c.x - x) / range, y + (c.y - y) / range);
    let shown = |scores: [f64; 2]| {
        let crops = view_crops(&[behind, front], &scores, 0.0, &frames, &cameras).unwrap();
        let k = crops
            .detection
            .iter()
            .zip(&crops.camera)
            .position(|(&d, &cam)| d == 0 && cam == camera);
        k.map(|k| crops.shown[k])
    };
    let alone = view_crops(&[behind], &[1.0], 0.0, &frames, &cameras)
        .unwrap()
        .shown[0];
    // A weak peak hides nothing.
    assert_eq!(shown([1.0, 0.3]), Some(alone));
    match shown([1.0, 0.9]) {
        None => {}
        Some(share) => assert!(share < alone, "hidden {share} vs alone {alone}"),
    }
}

#[test]
fn a_person_outside_every_image_has_no_crop_and_bad_input_is_named() {
    let cameras = cameras();
    let frames = ramps(cameras.len());
    let far = person(500.0, -500.0);
    assert!(view_crops(&[far], &[1.0], 0.0, &frames, &cameras)
        .unwrap()
        .is_empty());
    let error = view_crops(&[far], &[], 0.0, &frames, &cameras).unwrap_err();
    assert!(error.to_string().contains("scores"), "{error}");
    let error = view_crops(&[far], &[1.0], 0.0, &frames, &cameras[..2]).unwrap_err();
    assert!(error.to_string().contains("cameras"), "{error}");
}

#[test]
fn only_detections_above_the_floor_get_crops_and_the_others_still_hide() {
    let cameras = cameras();
    let frames = ramps(cameras.len());
    let (x, y) = centre();
    let behind = person(x, y);
    let front = person(x + 3.0, y);
    let all = view_crops(&[behind, front], &[1.0, 0.9], 0.0, &frames, &cameras).unwrap();
    let floored = view_crops(&[behind, front], &[1.0, 0.9], 0.95, &frames, &cameras).unwrap();
    assert!(all.detection.contains(&1));
    assert!(!floored.detection.contains(&1), "0.9 is under the floor");
    let of_first = |crops: &mcmot::appearance::ViewCrops| -> Vec<(usize, f32)> {
        crops
            .detection
            .iter()
            .zip(&crops.camera)
            .zip(&crops.shown)
            .filter(|((&d, _), _)| d == 0)
            .map(|((_, &c), &s)| (c, s))
            .collect()
    };
    assert_eq!(
        of_first(&all),
        of_first(&floored),
        "the floored one hides as before"
    );
}
