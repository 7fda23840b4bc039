//! `synth` output read back with the dataset reader: every box is the clipped projection of
//! its person's cylinder, occlusion removes boxes, and a seed fixes the output.
mod common;

use mcmot::dataset::{Dataset, SceneConfig};
use mcmot::geometry::Camera;
use mcmot::synth::{annotated_box, backdrop, generate, render_view, SynthConfig, SynthFrame};
use std::path::Path;

/// The two WILDTRACK cameras that see the most people.
const CAMERAS: [&str; 2] = ["C1", "C6"];

fn tiny_scene() -> SceneConfig {
    let mut scene = SceneConfig::read(&common::scene_config("wildtrack")).unwrap();
    scene.cameras.retain(|c| CAMERAS.contains(&c.id.as_str()));
    scene
}

fn tiny_config(seed: u64) -> SynthConfig {
    SynthConfig {
        frames: 10,
        seed,
        width: 240,
        height: 135,
        ..SynthConfig::default()
    }
}

fn render(out: &Path, config: &SynthConfig) -> (Vec<Camera>, Vec<SynthFrame>) {
    let scene = tiny_scene();
    let cameras: Vec<Camera> = scene
        .load_cameras(&scene.calibration_root().unwrap())
        .unwrap()
        .iter()
        .map(|c| c.scaled_to(config.width, config.height))
        .collect();
    let frames = generate(&scene, &cameras, out, config, 2, &|| ()).unwrap();
    (cameras, frames)
}

#[test]
fn every_box_is_the_clipped_projection_of_its_cylinder() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_config(7);
    let (_, truth) = render(dir.path(), &config);
    let dataset = Dataset::open(dir.path(), None).unwrap();

    assert_eq!(dataset.cameras.len(), 2);
    assert!(dataset
        .cameras
        .iter()
        .all(|c| (c.width, c.height) == (240, 135)));
    let numbers: Vec<u32> = dataset.frames.iter().map(|f| f.frame).collect();
    assert_eq!(numbers, (0..10).map(|i| 5 * i).collect::<Vec<_>>());
    let mut boxes = 0;
    for (frame, true_frame) in dataset.frames.iter().zip(&truth) {
        for camera in 0..2 {
            let image = dataset.load_image(frame.frame, camera).unwrap();
            assert_eq!(image.dimensions(), (240, 135));
        }
        let in_area: Vec<i64> = true_frame
            .people
            .iter()
            .filter(|p| {
                let (x, y) = (p.cylinder.x, p.cylinder.y);
                dataset.scene.area.contains(x, y)
                    && dataset.scene.grid.to_position_id(x, y).is_some()
            })
            .map(|p| p.id)
            .collect();
        // Annotated: the people in the area whom at least one camera sees.
        for person in &frame.persons {
            assert!(
                in_area.contains(&person.person_id),
                "frame {}: person {} is annotated outside the area",
                frame.frame,
                person.person_id
            );
            assert!(
                person.views.iter().any(Option::is_some),
                "frame {}: person {} is annotated but seen nowhere",
                frame.frame,
                person.person_id
            );
        }
        for person in &frame.persons {
            let cylinder = true_frame
                .people
                .iter()
                .find(|p| p.id == person.person_id)
                .unwrap()
                .cylinder;
            let (x, y) = dataset.scene.grid.to_world(person.position_id).unwrap();
            assert!(
                (x - cylinder.x).abs() <= 0.0125 + 1e-9 && (y - cylinder.y).abs() <= 0.0125 + 1e-9
            );
            for (camera, view) in dataset.cameras.iter().zip(&person.views) {
                let Some(bbox) = view else { continue };
                let expected = cylinder
                    .visible_box(camera)
                    .expect("annotated boxes are visible");
                for (got, want) in bbox.as_array().iter().zip(expected.as_array()) {
                    assert!(
                        (got - want).abs() <= 0.5 + 1e-6,
                        "person {}: box {bbox:?} vs {expected:?}",
                        person.person_id
                    );
                }
                boxes += 1;
            }
        }
    }
    assert!(boxes > 100, "only {boxes} boxes in 10 frames");
}

#[test]
fn people_hidden_behind_others_lose_their_boxes() {
    let dir = tempfile::tempdir().unwrap();
    // A denser crowd than the default, so that deep occlusion happens within ten frames.
    let config = SynthConfig {
        people: 30,
        ..tiny_config(3)
    };
    let (cameras, truth) = render(dir.path(), &config);
    let dataset = Dataset::open(dir.path(), None).unwrap();
    let scene = tiny_scene();
    let backgrounds: Vec<_> = cameras
        .iter()
        .map(|c| backdrop(&config, 0).render(c, &scene.area))
        .collect();

    let mut hidden = 0;
    for (frame, true_frame) in dataset.frames.iter().zip(&truth) {
        for (index, (camera, background)) in cameras.iter().zip(&backgrounds).enumerate() {
            let render = render_view(camera, background, &true_frame.people);
            for person in &frame.persons {
                let slot = true_frame
                    .people
                    .iter()
                    .position(|p| p.id == person.person_id)
                    .unwrap();
                let cylinder = true_frame.people[slot].cylinder;
                let visibility = render.visibility[slot];
                // The rule the annotation followed, re-derived from the render.
                let expected = annotated_box(
                    camera,
                    &cylinder,
                    &visibility,
                    config.min_visible_silhouette,
                );
                assert_eq!(person.views[index].is_some(), expected.is_some());
                if cylinder.visible_box(camera).is_some() && person.views[index].is_none() {
                    assert!(visibility.silhouette > 0);
                    assert!(visibility.fraction() < 0.1, "{visibility:?}");
                    hidden += 1;
                }
            }
        }
    }
    assert!(hidden > 0, "no person in view was ever hidden");
}

#[test]
fn the_same_seed_gives_the_same_files() {
    let dirs = [(); 3].map(|_| tempfile::tempdir().unwrap());
    let config = |seed| SynthConfig {
        frames: 3,
        seed,
        width: 96,
        height: 54,
        ..SynthConfig::default()
    };
    render(dirs[0].path(), &config(11));
    render(dirs[1].path(), &config(11));
    render(dirs[2].path(), &config(12));
    let read = |dir: &tempfile::TempDir, file: &str| std::fs::read(dir.path().join(file)).unwrap();
    for frame in ["00000000", "00000005", "00000010"] {
        let annotation = format!("annotations_positions/{frame}.json");
        assert_eq!(read(&dirs[0], &annotation), read(&dirs[1], &annotation));
        assert_ne!(read(&dirs[0], &annotation), read(&dirs[2], &annotation));
        let image = format!("Image_subsets/C6/{frame}.png");
        assert_eq!(read(&dirs[0], &image), read(&dirs[1], &image));
    }
    assert_eq!(read(&dirs[0], "scene.toml"), read(&dirs[1], "scene.toml"));
}

#[test]
fn backdrop_every_changes_the_site_look_between_segments_only() {
    let (one, many) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let config = SynthConfig {
        frames: 4,
        ..tiny_config(3)
    };
    let (_, truth_one) = render(one.path(), &config);
    let (_, truth_many) = render(
        many.path(),
        &SynthConfig {
            backdrop_every: Some(2),
            ..config.clone()
        },
    );
    // The crowd is the same; only the look changes, and only from frame index 2 on.
    assert_eq!(
        format!("{truth_one:?}"),
        format!("{truth_many:?}"),
        "the walkers do not depend on the looks"
    );
    let (a, b) = (
        Dataset::open(one.path(), None).unwrap(),
        Dataset::open(many.path(), None).unwrap(),
    );
    for (index, frame) in a.frames.iter().enumerate() {
        for camera in 0..2 {
            let same = a.load_image(frame.frame, camera).unwrap()
                == b.load_image(frame.frame, camera).unwrap();
            assert_eq!(same, index < 2, "frame index {index}, camera {camera}");
        }
    }
    let zero = SynthConfig {
        backdrop_every: Some(0),
        ..config
    };
    let message = format!("{:#}", zero.validate().unwrap_err());
    assert!(message.contains("`backdrop_every`"), "{message}");
}
