//! The real MultiviewX annotation files and the dataset reader's semantics.
mod common;
use mcmot::dataset::{Dataset, Split};
use nalgebra::Point3;

fn multiviewx() -> Dataset {
    Dataset::open(
        &common::real_data().join("multiviewx"),
        Some(&common::scene_config("multiviewx")),
    )
    .unwrap()
}

#[test]
fn multiviewx_annotations_load() {
    let ds = multiviewx();
    assert_eq!(ds.cameras.len(), 6);
    assert_eq!(ds.frames.len(), 10);
    assert_eq!(
        ds.frames.iter().map(|f| f.frame).collect::<Vec<_>>(),
        (1..=10).collect::<Vec<_>>()
    );
    assert!(ds.frames.iter().all(|f| f.persons.len() > 10));
    assert_eq!(ds.split(Split::Train).len(), 9);
    assert_eq!(ds.split(Split::Test).len(), 1);
}

#[test]
fn multiviewx_foot_points_reproject_onto_box_bottoms() {
    let ds = multiviewx();
    let mut errors = Vec::new();
    for frame in &ds.frames {
        for person in &frame.persons {
            let (x, y) = ds.scene.grid.to_world(person.position_id).unwrap();
            for (cam, view) in ds.cameras.iter().zip(&person.views) {
                let (Some(bbox), Some(p)) = (view, cam.project(&Point3::new(x, y, 0.0))) else {
                    continue;
                };
                let bottom = ((bbox.x1 + bbox.x2) / 2.0, bbox.y2);
                errors.push(((p.x - bottom.0).powi(2) + (p.y - bottom.1).powi(2)).sqrt());
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    assert!(errors.len() > 500, "only {} views", errors.len());
    assert!(median < 10.0, "median reprojection error {median} px");
}

#[test]
fn multiview_targets_are_finite_and_near_the_position_id() {
    let ds = multiviewx();
    let mut near = 0;
    let mut total = 0;
    for frame in &ds.frames {
        let targets = ds.targets(frame);
        assert_eq!(
            targets.len(),
            frame.persons.len(),
            "every person has a target or a positionID"
        );
        for ((id, target), person) in targets.iter().zip(&frame.persons) {
            assert_eq!(*id, person.person_id);
            assert!(target.is_finite());
            let (x, y) = ds.scene.grid.to_world(person.position_id).unwrap();
            total += 1;
            near += usize::from(((target.x - x).powi(2) + (target.y - y).powi(2)).sqrt() < 0.5);
        }
    }
    assert!(
        near * 10 >= total * 9,
        "{near} of {total} targets within 0.5 m of the positionID"
    );
}

#[test]
fn the_wildtrack_calibration_folder_opens_as_a_dataset_without_frames() {
    let ds = Dataset::open(
        &common::real_data().join("wildtrack"),
        Some(&common::scene_config("wildtrack")),
    )
    .unwrap();
    assert_eq!(ds.cameras.len(), 7);
    assert!(ds.frames.is_empty());
}

#[test]
fn split_is_ninety_ten() {
    assert_eq!(Split::Train.range(400), 0..360);
    assert_eq!(Split::Test.range(400), 360..400);
    assert_eq!(Split::All.range(400), 0..400);
}

#[test]
fn grid_round_trips_position_ids() {
    let ds = multiviewx();
    let grid = ds.scene.grid;
    for id in [0, 1, 999, 1000, 243441, 639_999] {
        let (x, y) = grid.to_world(id).unwrap();
        assert_eq!(grid.to_position_id(x, y), Some(id));
    }
    assert_eq!(grid.to_world(640_000), None);
    assert_eq!(grid.to_world(-1), None);
    assert_eq!(grid.to_world(243441), Some((441.0 * 0.025, 243.0 * 0.025)));
}
