//! Calibration XML: the real WILDTRACK and MultiviewX files, round trips, and bad files.
mod common;
use mcmot::dataset::SceneConfig;
use mcmot::geometry::calibration::*;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

#[test]
fn all_seven_wildtrack_cameras_load_in_metres() {
    let cameras = common::wildtrack_cameras();
    assert_eq!(cameras.len(), 7);
    let names: Vec<_> = cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["C1", "C2", "C3", "C4", "C5", "C6", "C7"]);
    for cam in &cameras {
        let c = cam.center();
        // Cameras stand a few metres above the ground near the 12 m x 36 m square, not 100x off.
        assert!(c.z > 1.0 && c.z < 20.0, "{}: centre {c}", cam.name);
        assert!(
            c.x.abs() < 60.0 && c.y.abs() < 60.0,
            "{}: centre {c}",
            cam.name
        );
        assert_eq!((cam.width, cam.height), (1920, 1080));
        assert_eq!(cam.distortion, [0.0; 5]);
    }
    // The bare-text rvec of CVLab1, verbatim.
    assert!((cameras[0].rvec.x - 1.759099006652832).abs() < 1e-15);
    assert!((cameras[0].tvec.z - 9.867235107421875).abs() < 1e-12);
}

#[test]
fn all_six_multiviewx_cameras_load() {
    let scene = SceneConfig::read(&common::scene_config("multiviewx")).unwrap();
    let cameras = scene
        .load_cameras(&common::real_data().join("multiviewx/calibrations"))
        .unwrap();
    assert_eq!(cameras.len(), 6);
    for cam in &cameras {
        assert!(cam.center().z > 1.0, "{}", cam.name);
    }
}

#[test]
fn write_then_read_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let intr = Intrinsics {
        k: Matrix3::new(
            1743.4478759765625,
            0.0,
            934.52,
            0.0,
            1735.1,
            444.3,
            0.0,
            0.0,
            1.0,
        ),
        distortion: [-0.1, 0.01, 1e-4, -2e-4, 0.003],
    };
    let extr = Extrinsics {
        rvec: Vector3::new(1.7590990066, 0.467, -0.3316),
        tvec: Vector3::new(-5.25, 0.45, 9.86),
    };
    write_intrinsics(&dir.path().join("i.xml"), &intr).unwrap();
    assert_eq!(read_intrinsics(&dir.path().join("i.xml")).unwrap(), intr);
    for style in [ExtrinsicStyle::BareText, ExtrinsicStyle::Matrix] {
        write_extrinsics(&dir.path().join("e.xml"), &extr, style).unwrap();
        assert_eq!(read_extrinsics(&dir.path().join("e.xml")).unwrap(), extr);
    }
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn opencv_tokens_and_line_breaks_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "i.xml", "<?xml version=\"1.0\"?>\n<opencv_storage>\n<camera_matrix type_id=\"opencv-matrix\">\n<rows>3</rows><cols>3</cols><dt>d</dt>\n<data>\n  1000. 0. 5.0e+02\n 0. 1000.\n 3.e2 0. 0. 1.</data></camera_matrix>\n<distortion_coefficients type_id=\"opencv-matrix\"><rows>1</rows><cols>4</cols><dt>d</dt><data>0. 0. 0. 0.</data></distortion_coefficients>\n</opencv_storage>\n");
    let intr = read_intrinsics(&file).unwrap();
    assert_eq!(intr.k[(0, 2)], 500.0);
    assert_eq!(intr.k[(1, 2)], 300.0);
    assert_eq!(intr.distortion, [0.0; 5]);
}

#[test]
fn bad_files_name_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("missing.xml", None, "(file)"),
        (
            "malformed.xml",
            Some("<opencv_storage><rvec>1 2 3</rvec"),
            "(xml)",
        ),
        (
            "nan.xml",
            Some("<opencv_storage><rvec>1 nan 3</rvec><tvec>1 2 3</tvec></opencv_storage>"),
            "rvec",
        ),
        (
            "short.xml",
            Some("<opencv_storage><rvec>1 2 3</rvec><tvec>1 2</tvec></opencv_storage>"),
            "tvec",
        ),
        (
            "word.xml",
            Some("<opencv_storage><rvec>1 x 3</rvec><tvec>1 2 3</tvec></opencv_storage>"),
            "rvec",
        ),
        (
            "notvec.xml",
            Some("<opencv_storage><rvec>1 2 3</rvec></opencv_storage>"),
            "tvec",
        ),
    ];
    for (name, text, field) in cases {
        let path = match text {
            Some(text) => write(dir.path(), name, text),
            None => dir.path().join(name),
        };
        let err = read_extrinsics(&path).unwrap_err();
        assert_eq!(err.field, field, "{name}: {err}");
        let message = err.to_string();
        assert!(
            message.contains(name) && message.contains(field),
            "{message}"
        );
    }
    let inf = write(dir.path(), "inf.xml", "<opencv_storage><camera_matrix><data>1 0 0 0 inf 0 0 0 1</data></camera_matrix><distortion_coefficients><data>0 0 0 0 0</data></distortion_coefficients></opencv_storage>");
    assert_eq!(read_intrinsics(&inf).unwrap_err().field, "camera_matrix");
}
