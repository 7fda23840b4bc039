//! A person's look, read off a rendered view: a lone person's look is their shirt and
//! trousers, and a person hidden behind a confident detection takes no colour from it.
mod common;

use mcmot::appearance::{looks, Frames, Look};
use mcmot::dataset::SceneConfig;
use mcmot::geometry::{Camera, Cylinder};
use mcmot::preprocess::to_model_input;
use mcmot::synth::{backdrop, render_view, Appearance, BodyShape, Pattern, Person, SynthConfig};
use nalgebra::Point2;

const WIDTH: u32 = 480;
const HEIGHT: u32 = 270;

fn camera() -> Camera {
    common::wildtrack_cameras()[0].scaled_to(WIDTH, HEIGHT)
}

fn person(id: i64, (x, y): (f64, f64), height: f64, radius: f64, shirt: [f32; 3]) -> Person {
    Person {
        id,
        cylinder: Cylinder {
            x,
            y,
            height,
            radius,
        },
        appearance: Appearance {
            trousers: [0.16, 0.20, 0.35],
            shirt,
            skin: [0.88, 0.67, 0.52],
            hair: [0.22, 0.14, 0.08],
            pattern: Pattern::Plain,
            shape: BodyShape::STANDARD,
        },
    }
}

/// The ground point `share` of the way from the camera to where pixel (u, v) meets the ground.
fn along_ray(camera: &Camera, u: f64, v: f64, share: f64) -> (f64, f64) {
    let ground = camera.back_project_to_ground(&Point2::new(u, v)).unwrap();
    let c = camera.center();
    (
        c.x + share * (ground.x - c.x),
        c.y + share * (ground.y - c.y),
    )
}

/// The looks of `people` (detected with `scores`) in one rendered view of them.
fn looks_in_view(people: &[Person], scores: &[f64]) -> Vec<Option<Look>> {
    let scene = SceneConfig::read(&common::scene_config("wildtrack")).unwrap();
    let camera = camera();
    let background = backdrop(&SynthConfig::default(), 0).render(&camera, &scene.area);
    let render = render_view(&camera, &background, people);
    let frames =
        Frames::from_tensor(&to_model_input(&[render.image], WIDTH, HEIGHT).unwrap()).unwrap();
    let cylinders: Vec<Cylinder> = people.iter().map(|p| p.cylinder).collect();
    looks(&cylinders, scores, &frames, &[camera]).unwrap()
}

fn assert_colour(seen: [f32; 3], painted: [f32; 3]) {
    // Bytes, and the renderer's shading: the samples sit near the middle of the body.
    for (s, p) in seen.iter().zip(painted) {
        assert!((s - p).abs() < 0.05, "seen {seen:?}, painted {painted:?}");
    }
}

#[test]
fn a_lone_persons_look_is_their_shirt_and_trousers() {
    let shirt = [0.80, 0.20, 0.25];
    let lone = person(1, along_ray(&camera(), 240.0, 220.0, 1.0), 1.8, 0.3, shirt);
    let look = looks_in_view(&[lone], &[0.9])[0].expect("the camera shows the person");
    assert_colour(look.torso, shirt);
    assert_colour(look.legs, lone.appearance.trousers);
}

#[test]
fn a_person_behind_a_confident_detection_takes_no_colour_from_it() {
    let camera = camera();
    let far = person(
        1,
        along_ray(&camera, 240.0, 220.0, 1.0),
        1.6,
        0.2,
        [0.1, 0.7, 0.2],
    );
    let near = person(
        2,
        along_ray(&camera, 240.0, 220.0, 0.75),
        1.9,
        0.35,
        [0.8, 0.2, 0.2],
    );
    let confident = looks_in_view(&[far, near], &[0.9, 0.9]);
    assert_eq!(
        confident[0], None,
        "every sample of the far person is behind the near one"
    );
    assert_colour(confident[1].unwrap().torso, near.appearance.shirt);
    // A weak peak in front is not trusted to be a person: the far person's samples are read,
    // and show mostly the near person's shirt.
    let weak = looks_in_view(&[far, near], &[0.9, 0.2])[0].unwrap();
    let shirt = |s: [f32; 3]| Look { torso: s, ..weak };
    assert!(
        weak.distance(&shirt(near.appearance.shirt)) < weak.distance(&shirt(far.appearance.shirt)),
        "{weak:?}"
    );
}

#[test]
fn look_distance_and_following() {
    let mut a = Look {
        torso: [1.0, 0.0, 0.0],
        legs: [0.0; 3],
    };
    let b = Look {
        torso: [0.0, 0.0, 0.0],
        legs: [0.0, 1.0, 0.0],
    };
    assert_eq!(a.distance(&a), 0.0);
    assert!((a.distance(&b) - 2f64.sqrt()).abs() < 1e-9);
    a.follow(&b);
    // The track's look keeps 0.8 of its past.
    assert!((a.torso[0] - 0.8).abs() < 1e-6 && (a.legs[1] - 0.2).abs() < 1e-6);
}
