//! Rendering one view: a lone person is fully visible inside its box, a person straight
//! behind a bigger one is hidden, and the annotation rule follows the surviving silhouette.
mod common;

use mcmot::dataset::SceneConfig;
use mcmot::geometry::{Camera, Cylinder};
use mcmot::synth::raster::{convex_hull, fill_convex};
use mcmot::synth::{
    annotated_box, backdrop, render_view, Appearance, Person, SynthConfig, Visibility,
};
use nalgebra::Point2;
use rand::SeedableRng;

fn camera() -> Camera {
    common::wildtrack_cameras()[0].scaled_to(240, 135)
}

fn person(id: i64, x: f64, y: f64, height: f64, radius: f64) -> Person {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(id as u64);
    Person {
        id,
        cylinder: Cylinder {
            x,
            y,
            height,
            radius,
        },
        appearance: Appearance::sample(&mut rng),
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

#[test]
fn a_convex_fill_covers_the_pixels_whose_centres_are_inside() {
    let square = [(2.0, 1.0), (6.0, 1.0), (6.0, 4.0), (2.0, 4.0), (4.0, 2.0)]
        .map(|(x, y)| Point2::new(x, y));
    let hull = convex_hull(&square);
    assert_eq!(hull.len(), 4, "the inner point is not on the hull");
    let mut pixels = Vec::new();
    fill_convex(&hull, 5, 10, |col, row, _| pixels.push((col, row)));
    // Columns 2..=4 (clipped at the image's width 5), rows 1..=3.
    let expected: Vec<(u32, u32)> = (1..4)
        .flat_map(|row| (2..5).map(move |col| (col, row)))
        .collect();
    assert_eq!(pixels, expected);
}

#[test]
fn a_lone_person_is_fully_visible_within_its_box() {
    let scene = SceneConfig::read(&common::scene_config("wildtrack")).unwrap();
    let camera = camera();
    let background = backdrop(&SynthConfig::default(), 0).render(&camera, &scene.area);
    let (x, y) = along_ray(&camera, 120.0, 110.0, 1.0);
    let lone = person(1, x, y, 1.8, 0.3);
    let render = render_view(&camera, &background, &[lone]);
    let visibility = render.visibility[0];
    assert_eq!(visibility.visible, visibility.silhouette);
    let bbox = lone.cylinder.visible_box(&camera).unwrap();
    assert!(
        visibility.silhouette as f64 > 0.3 * bbox.area()
            && visibility.silhouette as f64 <= bbox.area()
    );
    assert_eq!(
        annotated_box(&camera, &lone.cylinder, &visibility, 0.1),
        Some(bbox)
    );
    // The person changed the picture inside its box and nowhere far outside it.
    let changed = |col: u32, row: u32| {
        render.image.get_pixel(col, row) != background.image.get_pixel(col, row)
    };
    let centre = (
        ((bbox.x1 + bbox.x2) / 2.0) as u32,
        ((bbox.y1 + bbox.y2) / 2.0) as u32,
    );
    assert!(changed(centre.0, centre.1));
    assert!(!changed(5, 5));
}

#[test]
fn a_person_behind_a_bigger_one_is_hidden_and_loses_its_box() {
    let scene = SceneConfig::read(&common::scene_config("wildtrack")).unwrap();
    let camera = camera();
    let background = backdrop(&SynthConfig::default(), 0).render(&camera, &scene.area);
    let (fx, fy) = along_ray(&camera, 120.0, 110.0, 1.0);
    let (nx, ny) = along_ray(&camera, 120.0, 110.0, 0.75);
    let far = person(1, fx, fy, 1.6, 0.2);
    let near = person(2, nx, ny, 1.9, 0.35);
    // Order given does not matter: people are painted far to near.
    let render = render_view(&camera, &background, &[near, far]);
    let (near_seen, far_seen) = (render.visibility[0], render.visibility[1]);
    assert_eq!(near_seen.fraction(), 1.0);
    assert!(
        far_seen.silhouette > 0 && far_seen.fraction() < 0.1,
        "{far_seen:?}"
    );
    assert!(far.cylinder.visible_box(&camera).is_some());
    assert_eq!(annotated_box(&camera, &far.cylinder, &far_seen, 0.1), None);
    assert!(annotated_box(&camera, &near.cylinder, &near_seen, 0.1).is_some());
}

#[test]
fn the_annotation_rule_needs_the_share_of_visible_silhouette() {
    let camera = camera();
    let (x, y) = along_ray(&camera, 120.0, 110.0, 1.0);
    let cylinder = Cylinder {
        x,
        y,
        height: 1.7,
        radius: 0.3,
    };
    let seen = |visible| Visibility {
        silhouette: 100,
        visible,
    };
    assert_eq!(annotated_box(&camera, &cylinder, &seen(9), 0.1), None);
    assert_eq!(
        annotated_box(&camera, &cylinder, &seen(10), 0.1),
        cylinder.visible_box(&camera)
    );
    assert_eq!(
        annotated_box(&camera, &cylinder, &Visibility::default(), 0.0),
        None,
        "nothing seen, no box"
    );
}
