//! Cylinder ↔ box: projection, the inverse, visibility and clipping (docs/design.md §5).
mod common;
use mcmot::geometry::{BBox, Camera, Cylinder};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};

fn random_cylinder(rng: &mut impl Rng) -> Cylinder {
    Cylinder {
        x: rng.random_range(-3.0..9.0),
        y: rng.random_range(-9.0..27.0),
        height: rng.random_range(1.5..2.0),
        radius: rng.random_range(0.15..0.4),
    }
}

fn fully_inside(b: &BBox, cam: &Camera) -> bool {
    b.x1 > 0.0 && b.y1 > 0.0 && b.x2 < cam.width as f64 && b.y2 < cam.height as f64
}

#[test]
fn cylinder_box_cylinder_box_round_trip_within_a_pixel() {
    let cameras = common::wildtrack_cameras();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut checked, mut worst) = (0, 0.0f64);
    while checked < 1200 {
        let cylinder = random_cylinder(&mut rng);
        for cam in &cameras {
            let Some(bbox) = cylinder.project(cam).filter(|b| fully_inside(b, cam)) else {
                continue;
            };
            let recovered =
                Cylinder::from_box(cam, &bbox).expect("an in-view box meets the ground");
            let again = recovered.project(cam).unwrap();
            let error = bbox
                .as_array()
                .iter()
                .zip(again.as_array())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst = worst.max(error);
            assert!(
                error < 1.0,
                "{}: {bbox:?} -> {recovered:?} -> {again:?}",
                cam.name
            );
            checked += 1;
        }
    }
    assert!(worst < 1.0, "worst box error {worst} px");
}

#[test]
fn the_inverse_recovers_the_cylinder_itself() {
    let cameras = common::wildtrack_cameras();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut checked = 0;
    while checked < 300 {
        let cylinder = random_cylinder(&mut rng);
        for cam in &cameras {
            let Some(bbox) = cylinder
                .project(cam)
                .filter(|b| fully_inside(b, cam) && b.height() > 60.0)
            else {
                continue;
            };
            let r = Cylinder::from_box(cam, &bbox).unwrap();
            let foot_error = ((r.x - cylinder.x).powi(2) + (r.y - cylinder.y).powi(2)).sqrt();
            assert!(
                foot_error < 0.05,
                "{}: foot off by {foot_error} m",
                cam.name
            );
            assert!((r.height - cylinder.height).abs() < 0.05);
            assert!((r.radius - cylinder.radius).abs() < 0.05);
            checked += 1;
        }
    }
}

/// A camera looking straight down from 10 m: the box must be symmetric around the foot,
/// which the thesis's two-point projection got wrong for such orientations.
#[test]
fn box_is_orientation_independent() {
    let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0);
    // Rotation of pi about x: camera z axis points down (-z world).
    let down = Camera::new(
        "down",
        k,
        [0.0; 5],
        Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 10.0),
        640,
        480,
    )
    .unwrap();
    let c = Cylinder {
        x: 0.0,
        y: 0.0,
        height: 1.8,
        radius: 0.3,
    };
    let b = c.project(&down).unwrap();
    assert!(
        ((b.x1 + b.x2) / 2.0 - 320.0).abs() < 1e-6 && ((b.y1 + b.y2) / 2.0 - 240.0).abs() < 1e-6
    );
    // Seen from above, the top rim (closer) is the larger circle: r·f/(10 − h).
    let expected_half_width = 0.3 * 500.0 / (10.0 - 1.8);
    assert!(
        (b.width() / 2.0 - expected_half_width).abs() < 0.05,
        "{b:?}"
    );
}

#[test]
fn visibility_rule_and_clipping() {
    let cameras = common::wildtrack_cameras();
    let cam = &cameras[0];
    let behind = cam.center() - cam.rotation().transpose() * Vector3::z() * 3.0;
    let behind = Cylinder {
        x: behind.x,
        y: behind.y,
        height: 1.8,
        radius: 0.3,
    };
    assert!(
        behind.project(cam).is_none(),
        "a cylinder behind the camera has no box"
    );
    assert!(behind.visible_box(cam).is_none());

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let (mut partial, mut hidden) = (0, 0);
    for _ in 0..5000 {
        let c = random_cylinder(&mut rng);
        let Some(full) = c.project(cam) else { continue };
        let clipped = full.clipped(cam.width, cam.height);
        let inside = clipped.area() / full.area();
        match c.visible_box(cam) {
            Some(v) => {
                assert!(inside >= 0.25);
                assert_eq!(v, clipped);
                assert!(
                    v.x1 >= 0.0
                        && v.y1 >= 0.0
                        && v.x2 <= cam.width as f64
                        && v.y2 <= cam.height as f64
                );
                partial += usize::from(inside < 1.0);
            }
            None => {
                assert!(inside < 0.25);
                hidden += 1;
            }
        }
    }
    assert!(
        partial > 0 && hidden > 0,
        "the sample must exercise both sides of the rule"
    );
}

#[test]
fn iou_of_boxes() {
    let a = BBox {
        x1: 0.0,
        y1: 0.0,
        x2: 2.0,
        y2: 2.0,
    };
    let b = BBox {
        x1: 1.0,
        y1: 0.0,
        x2: 3.0,
        y2: 2.0,
    };
    assert!((a.iou(&b) - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(
        a.iou(&BBox {
            x1: 5.0,
            y1: 5.0,
            x2: 6.0,
            y2: 6.0
        }),
        0.0
    );
}
