//! Random camera rigs (`mcmot synth --random-rig`): every camera sees the area from outside
//! it, the rig is the seed's own, its calibration round-trips through the dataset loader, and
//! bad flags name themselves.
mod common;

use mcmot::dataset::Dataset;
use mcmot::synth::random_rig::{area_in_view, MIN_AREA_IN_VIEW};
use mcmot::synth::{random_rig, RigSpec};
use nalgebra::Point3;
use std::process::Command;

fn synth(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .arg("synth")
        .args(args)
        .current_dir(common::repo())
        .output()
        .unwrap()
}

#[test]
fn every_camera_sees_the_area_from_outside_it() {
    let spec = RigSpec::default();
    let mut counts = std::collections::BTreeSet::new();
    for seed in 0..40 {
        let rig = random_rig(&spec, seed, 480, 270).unwrap();
        let area = rig.scene.area;
        assert!(spec.cameras.contains(&rig.cameras.len()), "seed {seed}");
        assert_eq!(rig.cameras.len(), rig.scene.cameras.len());
        assert!(spec.width_m.contains(&area.width()) && spec.depth_m.contains(&area.depth()));
        counts.insert(rig.cameras.len());
        for camera in &rig.cameras {
            let eye = camera.center();
            assert!(
                !area.contains(eye.x, eye.y),
                "seed {seed} {}: inside",
                camera.name
            );
            assert!(
                spec.height_m.contains(&eye.z),
                "seed {seed} {}",
                camera.name
            );
            assert!(area_in_view(camera, &area) >= MIN_AREA_IN_VIEW);
            // Independently of the sampling lattice: the area's centre region is in front.
            let middle = Point3::new(
                (area.xmin + area.xmax) / 2.0,
                (area.ymin + area.ymax) / 2.0,
                0.0,
            );
            assert!(camera.to_camera_frame(&middle).z > 0.0, "seed {seed}");
        }
        // The positionID grid covers the area.
        let grid = rig.scene.grid;
        assert_eq!(grid.origin, [area.xmin, area.ymin]);
        assert!(grid.width as f64 * grid.cell >= area.width() - 1e-9);
        assert!(grid.height as f64 * grid.cell >= area.depth() - 1e-9);
    }
    assert!(counts.len() >= 4, "camera counts drawn: {counts:?}");
}

#[test]
fn a_seed_is_one_rig() {
    let spec = RigSpec::default();
    let a = random_rig(&spec, 5, 480, 270).unwrap();
    let b = random_rig(&spec, 5, 480, 270).unwrap();
    let c = random_rig(&spec, 6, 480, 270).unwrap();
    assert_eq!(a.cameras, b.cameras);
    assert_eq!(a.scene, b.scene);
    assert_ne!(a.cameras, c.cameras);
    let fixed = random_rig(
        &spec.with_cameras(Some(5)).with_area(Some((20.0, 14.0))),
        9,
        480,
        270,
    )
    .unwrap();
    assert_eq!(fixed.cameras.len(), 5);
    assert!((fixed.scene.area.width() - 20.0).abs() < 1e-9);
    assert!((fixed.scene.area.depth() - 14.0).abs() < 1e-9);
}

#[test]
fn the_rig_round_trips_through_the_dataset_loader() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rig");
    let output = synth(&[
        "--random-rig",
        "11",
        "--rig-cameras",
        "5",
        "--rig-area",
        "20x14",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--width",
        "160",
        "--height",
        "90",
        "--people",
        "6",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let spec = RigSpec::default()
        .with_cameras(Some(5))
        .with_area(Some((20.0, 14.0)));
    let rig = random_rig(&spec, 11, 160, 90).unwrap();
    let dataset = Dataset::open(&out, None).unwrap();
    assert_eq!(dataset.scene.area, rig.scene.area);
    assert_eq!(dataset.scene.grid, rig.scene.grid);
    assert_eq!(dataset.cameras.len(), 5);
    for (loaded, made) in dataset.cameras.iter().zip(&rig.cameras) {
        assert_eq!(loaded.name, made.name);
        assert_eq!((loaded.width, loaded.height), (160, 90));
        for (x, y) in [(0.0, 0.0), (3.0, -2.0), (10.0, 7.0)] {
            let point = Point3::new(rig.scene.area.xmin + x, rig.scene.area.ymin + y, 0.9);
            match (loaded.project(&point), made.project(&point)) {
                (Some(a), Some(b)) => assert!((a - b).norm() < 1e-6, "{}: {a} vs {b}", made.name),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{}", made.name),
            }
        }
    }
    // People are annotated in the rig's views.
    assert!(dataset.frames.iter().all(|f| !f.persons.is_empty()));
}

#[test]
fn bad_rig_flags_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    for (args, field) in [
        (vec!["--random-rig", "1", "--rig-area", "0x5"], "--rig-area"),
        (
            vec!["--random-rig", "1", "--rig-area", "twenty"],
            "--rig-area",
        ),
        (
            vec!["--random-rig", "1", "--rig-cameras", "0"],
            "--rig-cameras",
        ),
        (
            vec!["--random-rig", "1", "--rig-cameras", "40"],
            "--rig-cameras",
        ),
        (vec!["--rig-cameras", "4"], "--random-rig"),
    ] {
        let out = dir.path().join("never");
        let mut all = args.clone();
        all.extend(["--out", out.to_str().unwrap(), "--frames", "1"]);
        let output = synth(&all);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(field), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?} wrote output");
    }
}
