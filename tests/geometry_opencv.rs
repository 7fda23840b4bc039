//! Camera projection and undistortion against cv2.projectPoints / cv2.undistortPoints
//! (fixtures from scripts/geometry_fixtures.py).
use mcmot::geometry::Camera;
use nalgebra::{Matrix3, Point2, Point3, Vector3};
use serde::Deserialize;

/// What scripts/geometry_fixtures.py writes: so many cameras, so many points each. Every test
/// counts what it checked, so an empty or cut fixture fails instead of passing vacuously.
const CAMERAS: usize = 40;
const POINTS_PER_CAMERA: usize = 50;
/// The cameras the scaling test takes.
const SCALED_CAMERAS: usize = 5;

#[derive(Deserialize)]
struct Fixture {
    cameras: Vec<FixtureCamera>,
}

#[derive(Deserialize)]
struct FixtureCamera {
    width: u32,
    height: u32,
    k: [[f64; 3]; 3],
    distortion: [f64; 5],
    rvec: [f64; 3],
    tvec: [f64; 3],
    center: [f64; 3],
    world: Vec<[f64; 3]>,
    pixels: Vec<[f64; 2]>,
    undistorted: Vec<[f64; 2]>,
}

fn load() -> Vec<(Camera, FixtureCamera)> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/geometry/opencv_projections.json"
    );
    let fixture: Fixture = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    fixture
        .cameras
        .into_iter()
        .enumerate()
        .map(|(i, f)| {
            let k = Matrix3::from_fn(|r, c| f.k[r][c]);
            let cam = Camera::new(
                format!("random{i}"),
                k,
                f.distortion,
                Vector3::from(f.rvec),
                Vector3::from(f.tvec),
                f.width,
                f.height,
            )
            .unwrap();
            (cam, f)
        })
        .collect()
}

#[test]
fn projection_matches_opencv() {
    let mut checked = 0;
    for (cam, f) in load() {
        for (world, expected) in f.world.iter().zip(&f.pixels) {
            let p = cam
                .project(&Point3::from(*world))
                .expect("fixture points are in front");
            for (got, want) in [(p.x, expected[0]), (p.y, expected[1])] {
                let tolerance = (1e-6 * want.abs()).max(1e-3);
                assert!(
                    (got - want).abs() <= tolerance,
                    "{}: got {got}, OpenCV {want}",
                    cam.name
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, CAMERAS * POINTS_PER_CAMERA);
}

#[test]
fn undistortion_matches_opencv() {
    let mut checked = 0;
    for (cam, f) in load() {
        for (pixel, expected) in f.pixels.iter().zip(&f.undistorted) {
            let (x, y) = cam.undistort(&Point2::new(pixel[0], pixel[1]));
            assert!(
                (x - expected[0]).abs() < 1e-6 && (y - expected[1]).abs() < 1e-6,
                "{}: ({x}, {y}) vs {expected:?}",
                cam.name
            );
            checked += 1;
        }
    }
    assert_eq!(checked, CAMERAS * POINTS_PER_CAMERA);
}

#[test]
fn camera_center_matches_minus_rt_t() {
    let mut checked = 0;
    for (cam, f) in load() {
        let c = cam.center();
        for (got, want) in [(c.x, f.center[0]), (c.y, f.center[1]), (c.z, f.center[2])] {
            assert!((got - want).abs() < 1e-9);
        }
        checked += 1;
    }
    assert_eq!(checked, CAMERAS);
}

#[test]
fn rays_pass_through_their_world_points() {
    let mut checked = 0;
    for (cam, f) in load() {
        for (world, pixel) in f.world.iter().zip(&f.pixels) {
            let (origin, dir) = cam.ray(&Point2::new(pixel[0], pixel[1]));
            let to_point = Point3::from(*world) - origin;
            let off_ray = (to_point - dir * to_point.dot(&dir)).norm();
            assert!(off_ray < 1e-5 * to_point.norm(), "{}: {off_ray}", cam.name);
            checked += 1;
        }
    }
    assert_eq!(checked, CAMERAS * POINTS_PER_CAMERA);
}

#[test]
fn non_finite_and_singular_cameras_are_rejected() {
    let k = Matrix3::new(1000.0, 0.0, 320.0, 0.0, 1000.0, 240.0, 0.0, 0.0, 1.0);
    let ok = |k, d, r: Vector3<f64>, t| Camera::new("c", k, d, r, t, 640, 480);
    let zero = Vector3::zeros();
    assert!(ok(k, [0.0; 5], zero, zero).is_ok());
    let err = ok(k, [f64::NAN, 0.0, 0.0, 0.0, 0.0], zero, zero).unwrap_err();
    assert!(err.to_string().contains("distortion"), "{err}");
    let err = ok(k, [0.0; 5], zero, Vector3::new(0.0, f64::INFINITY, 0.0)).unwrap_err();
    assert!(err.to_string().contains("tvec"), "{err}");
    let mut singular = k;
    singular[(0, 0)] = 0.0;
    let err = ok(singular, [0.0; 5], zero, zero).unwrap_err();
    assert!(err.to_string().contains("`K`"), "{err}");
    assert!(Camera::new("c", k, [0.0; 5], zero, zero, 0, 480).is_err());
}

#[test]
fn scaling_the_image_scales_the_projection() {
    let mut checked = 0;
    for (cam, f) in load().into_iter().take(SCALED_CAMERAS) {
        let half = cam.scaled_to(cam.width / 2, cam.height / 2);
        let (sx, sy) = (
            (cam.width / 2) as f64 / cam.width as f64,
            (cam.height / 2) as f64 / cam.height as f64,
        );
        for world in &f.world {
            let p = cam.project(&Point3::from(*world)).unwrap();
            let q = half.project(&Point3::from(*world)).unwrap();
            assert!((q.x - p.x * sx).abs() < 1e-6 && (q.y - p.y * sy).abs() < 1e-6);
            checked += 1;
        }
    }
    assert_eq!(checked, SCALED_CAMERAS * POINTS_PER_CAMERA);
}
