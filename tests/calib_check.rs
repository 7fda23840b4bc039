//! `mcmot calib-check`: the reprojection error of annotated feet on a true and on a shifted
//! calibration, its sheet, its warning for a camera that sees none of the area, the
//! `--scene` + `--image` form, and errors that name the bad field.
mod common;

use mcmot::dataset::SceneConfig;
use mcmot::geometry::calibration::{read_extrinsics, write_extrinsics, ExtrinsicStyle, Extrinsics};
use mcmot::viz::calibration_sheet::REPROJECTION_COLOUR;
use nalgebra::{Rotation3, Vector3};
use serde_json::Value;
use std::path::{Path, PathBuf};

const CAMERAS: [&str; 3] = ["C1", "C4", "C5"];

/// A small synth dataset: 3 cameras at synth's default 480 x 270, 10 people, 4 frames.
fn synth_dataset(out: &Path) {
    let rendered = common::mcmot(&[
        "synth",
        "--frames",
        "4",
        "--seed",
        "11",
        "--people",
        "10",
        "--cameras",
        &CAMERAS.join(","),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(rendered.status.success(), "synth: {rendered:?}");
}

/// `calib-check --json` on `args`; its report, stderr and sheet.
fn calib_check(args: &[&str], sheet: &Path) -> (Value, String) {
    let mut all = vec!["calib-check", "--json", "--out", sheet.to_str().unwrap()];
    all.extend_from_slice(args);
    let output = common::mcmot(&all);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "calib-check {args:?}: {stderr}");
    (serde_json::from_slice(&output.stdout).unwrap(), stderr)
}

fn copy_dir(from: &Path, to: &Path) {
    for (name, bytes) in common::files_under(from) {
        let target = to.join(name);
        std::fs::create_dir_all(target.parent().unwrap()).unwrap();
        std::fs::write(target, bytes).unwrap();
    }
}

/// The extrinsic file of every camera of `scene` in dataset `root`, with its units.
fn extrinsic_files(root: &Path, scene: &SceneConfig) -> Vec<(String, PathBuf)> {
    scene
        .cameras
        .iter()
        .map(|camera| {
            let file = root
                .join("calibrations")
                .join(&scene.extrinsic_dir)
                .join(format!("extr_{}.xml", camera.file));
            (camera.id.clone(), file)
        })
        .collect()
}

/// Rewrites every camera's extrinsics in `root` so that its calibration puts the world
/// `shift` metres off: the ground point X is projected where X + shift really is.
fn shift_world(root: &Path, scene: &SceneConfig, shift: Vector3<f64>) {
    for (_, file) in extrinsic_files(root, scene) {
        let extrinsics = read_extrinsics(&file).unwrap();
        let rotation = Rotation3::new(extrinsics.rvec);
        // R (X + d) + t = R X + (t + R d), with t in the file's units.
        let tvec = extrinsics.tvec + rotation * shift / scene.metres_per_unit;
        let shifted = Extrinsics { tvec, ..extrinsics };
        write_extrinsics(&file, &shifted, ExtrinsicStyle::BareText).unwrap();
    }
}

/// Turns camera `id` half a turn about its own x axis: it stays where it is and looks the
/// other way, up and away from the area.
fn turn_away(root: &Path, scene: &SceneConfig, id: &str) {
    let (_, file) = extrinsic_files(root, scene)
        .into_iter()
        .find(|(camera, _)| camera == id)
        .unwrap();
    let extrinsics = read_extrinsics(&file).unwrap();
    let flip = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let turned = Extrinsics {
        rvec: (flip * Rotation3::new(extrinsics.rvec)).scaled_axis(),
        tvec: flip * extrinsics.tvec,
    };
    write_extrinsics(&file, &turned, ExtrinsicStyle::BareText).unwrap();
}

fn error_px(report: &Value, camera: &str) -> f64 {
    report["cameras"][camera]["reprojection_px"]
        .as_f64()
        .unwrap_or_else(|| panic!("no reprojection_px for {camera}: {report}"))
}

/// Pixels of the sheet's tiles in the colour of the reprojection lines. The tiles (two rows
/// of 640 x 360, 4 px apart) lie above the legend, which has a key in that colour too.
fn reprojection_pixels(sheet: &Path) -> usize {
    let sheet = image::open(sheet).unwrap().to_rgb8();
    let tiles_height = 4 + 2 * (360 + 4);
    sheet
        .enumerate_pixels()
        .filter(|(_, y, p)| *y < tiles_height && **p == REPROJECTION_COLOUR)
        .count()
}

#[test]
fn a_one_metre_shift_multiplies_the_reprojection_error() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("true");
    synth_dataset(&data);
    let scene = SceneConfig::read(&data.join("scene.toml")).unwrap();
    let true_sheet = dir.path().join("true.png");
    let (truth, _) = calib_check(&["--data", data.to_str().unwrap()], &true_sheet);
    for (name, shift) in [("x", Vector3::x()), ("y", Vector3::y())] {
        let shifted = dir.path().join(format!("shifted-{name}"));
        copy_dir(&data, &shifted);
        shift_world(&shifted, &scene, shift);
        let sheet = dir.path().join(format!("shifted-{name}.png"));
        let (report, _) = calib_check(&["--data", shifted.to_str().unwrap()], &sheet);
        for camera in CAMERAS {
            let (true_px, shifted_px) = (error_px(&truth, camera), error_px(&report, camera));
            assert!(
                shifted_px >= 3.0 * true_px && shifted_px >= true_px + 5.0,
                "{camera}, world 1 m off along {name}: {shifted_px:.2} px vs {true_px:.2} px"
            );
        }
        let (true_px, shifted_px) = (
            truth["reprojection_px"].as_f64().unwrap(),
            report["reprojection_px"].as_f64().unwrap(),
        );
        assert!(shifted_px >= 3.0 * true_px && shifted_px >= true_px + 5.0);
        // The sheet shows it: the lines from the feet to their reprojections are longer.
        let (true_lines, shifted_lines) = (
            reprojection_pixels(&true_sheet),
            reprojection_pixels(&sheet),
        );
        assert!(
            shifted_lines > 2 * true_lines,
            "along {name}: {shifted_lines} vs {true_lines} px"
        );
    }
}

#[test]
fn the_json_reports_every_camera_and_the_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth_dataset(&data);
    let sheet = dir.path().join("sheet.png");
    let (report, _) = calib_check(
        &[
            "--data",
            data.to_str().unwrap(),
            "--frames",
            "2",
            "--tile-width",
            "200",
        ],
        &sheet,
    );
    assert_eq!(report["annotated"], true);
    assert_eq!(
        report["frames"],
        serde_json::json!([0, 15]),
        "first and last"
    );
    assert_eq!(report["warnings"], serde_json::json!([]));
    assert_eq!(report["sheet"], sheet.to_str().unwrap());
    let cameras = report["cameras"].as_object().unwrap();
    assert_eq!(cameras.keys().collect::<Vec<_>>(), CAMERAS);
    for (id, camera) in cameras {
        assert!(camera["feet"].as_u64().unwrap() > 0, "{id}: {camera}");
        assert_eq!(camera["feet_behind_camera"], 0);
        let mean = camera["reprojection_px"].as_f64().unwrap();
        let median = camera["reprojection_median_px"].as_f64().unwrap();
        assert!(mean.is_finite() && median.is_finite() && mean >= 0.0);
        let seen = camera["area_seen"].as_f64().unwrap();
        assert!(seen > 0.0 && seen <= 1.0, "{id}: {seen}");
    }
    // Two columns of 200 px tiles with 4 px gaps, and the legend below the tiles.
    let drawn = image::open(&sheet).unwrap().to_rgb8();
    assert_eq!(drawn.width(), 4 + 2 * (200 + 4));
    assert!(drawn.height() > 4 + 2 * (113 + 4));
}

#[test]
fn warns_about_a_camera_that_sees_none_of_the_area() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth_dataset(&data);
    let scene = SceneConfig::read(&data.join("scene.toml")).unwrap();
    turn_away(&data, &scene, "C4");
    let sheet = dir.path().join("sheet.png");
    let (report, stderr) = calib_check(&["--data", data.to_str().unwrap()], &sheet);
    assert_eq!(report["cameras"]["C4"]["area_seen"], 0.0);
    assert!(
        report["cameras"]["C4"]["feet_behind_camera"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert!(report["cameras"]["C1"]["area_seen"].as_f64().unwrap() > 0.0);
    let warnings = report["warnings"].as_array().unwrap();
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("camera C4 sees none of the tracked area")),
        "{warnings:?}"
    );
    assert!(warnings.iter().all(|w| w.as_str().unwrap().contains("C4")));
    assert!(
        stderr.contains("camera C4 sees none of the tracked area"),
        "{stderr}"
    );
}

#[test]
fn real_multiviewx_feet_reproject_within_a_few_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let data = common::real_data().join("multiviewx");
    let (report, _) = calib_check(
        &[
            "--data",
            data.to_str().unwrap(),
            "--scene",
            "multiviewx",
            "--tile-width",
            "160",
        ],
        &dir.path().join("sheet.png"),
    );
    assert_eq!(report["frames"].as_array().unwrap().len(), 10);
    for (id, camera) in report["cameras"].as_object().unwrap() {
        let median = camera["reprojection_median_px"].as_f64().unwrap();
        assert!(median < 10.0, "{id}: median {median:.2} px");
    }
}

/// Grey PNGs of `width` x `height` for cameras `ids`, as `--image ID=PATH` arguments.
fn grey_images(dir: &Path, ids: &[&str], width: u32, height: u32) -> Vec<String> {
    ids.iter()
        .map(|id| {
            let path = dir.join(format!("{id}.png"));
            image::RgbImage::from_pixel(width, height, image::Rgb([90, 90, 90]))
                .save(&path)
                .unwrap();
            format!("{id}={}", path.display())
        })
        .collect()
}

#[test]
fn a_scene_and_one_image_per_camera_draw_without_error_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let ids = ["C1", "C2", "C3", "C4", "C5", "C6", "C7"];
    let images = grey_images(dir.path(), &ids, 1920, 1080);
    let mut args = vec!["--scene", "wildtrack", "--tile-width", "160"];
    for image in &images {
        args.extend(["--image", image]);
    }
    let sheet = dir.path().join("sheet.png");
    let (report, _) = calib_check(&args, &sheet);
    assert_eq!(report["annotated"], false);
    assert_eq!(report["reprojection_px"], Value::Null);
    for id in ids {
        assert_eq!(report["cameras"][id]["reprojection_px"], Value::Null);
        assert!(report["cameras"][id]["area_seen"].as_f64().unwrap() > 0.0);
    }
    assert!(sheet.is_file());
    // Without --json the table says why there are no numbers.
    let mut table_args = vec!["calib-check", "--out", sheet.to_str().unwrap()];
    table_args.extend_from_slice(&args);
    let output = common::mcmot(&table_args);
    assert!(output.status.success());
    assert!(String::from_utf8_lossy(&output.stdout).contains("no annotations"));
}

#[test]
fn bad_input_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let ids = ["C1", "C2", "C3", "C4", "C5", "C6"];
    let images = grey_images(dir.path(), &ids, 1920, 1080);
    let small_dir = dir.path().join("small");
    std::fs::create_dir(&small_dir).unwrap();
    let small = grey_images(&small_dir, &["C7"], 480, 270);
    let out = dir.path().join("sheet.png");
    let out = out.to_str().unwrap();
    let with_images = |extra: &[String]| {
        let mut args: Vec<String> = ["calib-check", "--scene", "wildtrack", "--out", out]
            .map(String::from)
            .to_vec();
        for image in images.iter().chain(extra) {
            args.extend(["--image".to_string(), image.clone()]);
        }
        args
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (with_images(&[]), "no image for camera C7"),
        (
            with_images(&small),
            "is 480x270, its calibration is for 1920x1080",
        ),
        (with_images(&["C9=x.png".into()]), "no camera `C9`"),
        (with_images(&["C7".into()]), "is not ID=PATH"),
        (
            with_images(&[images[0].clone()]),
            "camera `C1` is given twice",
        ),
        (
            [
                "calib-check",
                "--data",
                "tests/fixtures/real/multiviewx",
                "--frames",
                "0",
            ]
            .map(String::from)
            .to_vec(),
            "`--frames`",
        ),
        (
            [
                "calib-check",
                "--data",
                "tests/fixtures/real/multiviewx",
                "--tile-width",
                "1",
            ]
            .map(String::from)
            .to_vec(),
            "`--tile-width`",
        ),
        (vec!["calib-check".to_string()], "--data"),
    ];
    for (args, message) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let output = common::mcmot(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?} should fail");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}
