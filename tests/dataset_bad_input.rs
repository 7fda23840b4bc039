//! Bad dataset input: every error names the file and the field, never a panic.
mod common;
use mcmot::dataset::Dataset;
use std::path::Path;

/// A copy of the MultiviewX calibration with one annotation file of the given text.
fn dataset_with_annotation(text: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(
        &common::real_data().join("multiviewx/calibrations"),
        &dir.path().join("calibrations"),
    );
    std::fs::create_dir_all(dir.path().join("annotations_positions")).unwrap();
    std::fs::write(dir.path().join("annotations_positions/00000.json"), text).unwrap();
    dir
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &to.join(entry.file_name()));
        } else {
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    }
}

fn open_error(dir: &Path) -> String {
    format!(
        "{:#}",
        Dataset::open(dir, Some(&common::scene_config("multiviewx"))).unwrap_err()
    )
}

#[test]
fn wrong_json_shapes_name_the_file_and_field() {
    let view = r#"{"viewNum": 0, "xmin": 1, "ymin": 2, "xmax": 30, "ymax": 40}"#;
    let cases = [
        (r#"{"personID": 1}"#.to_string(), "invalid type"),
        (r#"[{"positionID": 5, "views": []}]"#.to_string(), "personID"),
        (r#"[{"personID": "a", "positionID": 5, "views": []}]"#.to_string(), "invalid type"),
        (format!(r#"[{{"personID": 1, "positionID": 5, "views": [{view}]}}, {{"personID": 1, "positionID": 6, "views": []}}]"#), "personID"),
        (r#"[{"personID": 1, "positionID": 5, "views": [{"viewNum": 9, "xmin": 1, "ymin": 2, "xmax": 3, "ymax": 4}]}]"#.to_string(), "viewNum"),
        (r#"[{"personID": 1, "positionID": 5, "views": [{"viewNum": 0, "xmin": 1, "ymin": 2, "xmax": 3}]}]"#.to_string(), "ymax"),
        ("[{".to_string(), "EOF"),
    ];
    for (text, needle) in cases {
        let dir = dataset_with_annotation(&text);
        let message = open_error(dir.path());
        assert!(
            message.contains("00000.json") && message.contains(needle),
            "{text}: {message}"
        );
    }
}

#[test]
fn minus_one_views_are_invisible_and_boxes_are_clamped() {
    let dir = dataset_with_annotation(
        r#"[{"personID": 3, "positionID": 243441, "views": [
            {"viewNum": 0, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1},
            {"viewNum": 1, "xmin": -40, "ymin": 900, "xmax": 50, "ymax": 1300}]}]"#,
    );
    let ds = Dataset::open(dir.path(), Some(&common::scene_config("multiviewx"))).unwrap();
    let person = &ds.frames[0].persons[0];
    assert_eq!(person.views[0], None);
    let b = person.views[1].unwrap();
    assert_eq!((b.x1, b.y1, b.x2, b.y2), (0.0, 900.0, 50.0, 1080.0));
    assert!(person.views[2..].iter().all(Option::is_none));
    // Only a border-cut view: still a finite target.
    assert!(ds.targets(&ds.frames[0])[0].1.is_finite());
}

#[test]
fn missing_calibration_and_scene_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let message = format!("{:#}", Dataset::open(dir.path(), None).unwrap_err());
    assert!(
        message.contains("scene.toml") && message.contains("--scene"),
        "{message}"
    );
    let message = open_error(dir.path());
    assert!(message.contains("intr_Camera1.xml"), "{message}");
    let message = format!(
        "{:#}",
        Dataset::open(&dir.path().join("nope"), None).unwrap_err()
    );
    assert!(message.contains("not a directory"), "{message}");
}

#[test]
fn a_bad_scene_config_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::scene_config("multiviewx")).unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        text.replace("metres_per_unit = 1.0", "metres_per_unit = -1.0"),
    )
    .unwrap();
    let message = format!("{:#}", mcmot::dataset::SceneConfig::read(&bad).unwrap_err());
    assert!(message.contains("metres_per_unit"), "{message}");
    std::fs::write(&bad, text.replace("xmax = 25.0", "xmax = -25.0")).unwrap();
    let message = format!("{:#}", mcmot::dataset::SceneConfig::read(&bad).unwrap_err());
    assert!(message.contains("area"), "{message}");
}
