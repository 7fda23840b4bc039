//! The bundled model's association heads on a sequence none of its training used: each
//! person embeds closer to themselves in a colour-cast copy of the frame than to anyone else,
//! and the motion head says where each person was a step before.
use mcmot::dataset::{Dataset, Split};
use mcmot::model::checkpoint::load;
use mcmot::model::Mcmot;
use mcmot::preprocess::{camera_indices, scene_geometry, to_model_input};
use mcmot::track::Embedding;
use tch::{Device, Tensor};

mod common;

/// The model's association values at each person's true position in `frame`, with the
/// previous frame's motion features when given: (id, true (x, y), previous (x, y),
/// embedding).
type PersonValues = Vec<(i64, [f64; 2], [f64; 2], Embedding)>;

fn at_people(
    model: &Mcmot,
    dataset: &Dataset,
    index: usize,
    previous: Option<&Tensor>,
) -> (PersonValues, Tensor) {
    let cameras = camera_indices(dataset, None).unwrap();
    let scene = scene_geometry(dataset, &cameras).unwrap();
    let cache = model.prepare(&scene).unwrap();
    let codec = model.codec(&scene);
    let frame = &dataset.split(Split::All)[index];
    let images: Vec<_> = cameras
        .iter()
        .map(|&c| dataset.load_image(frame.frame, c).unwrap())
        .collect();
    let [w, h] = model.config().image_size;
    let input = to_model_input(&images, w, h).unwrap();
    let (memory, _) = tch::no_grad(|| {
        let lifted = model.lift(&input, &cache).unwrap();
        model.encode_lifted(&lifted, false).unwrap()
    });
    let colours = model.lift_colours(&input, &cache);
    let maps = tch::no_grad(|| model.associate(&memory, colours.as_ref(), previous, 1.0))
        .expect("the bundled model has association heads");
    let people = dataset.targets(frame);
    let points: Vec<f32> = people
        .iter()
        .flat_map(|(_, c)| {
            let n = codec.encode(c);
            [n[0] as f32, n[1] as f32]
        })
        .collect();
    let points = Tensor::from_slice(&points).view([people.len() as i64, 2]);
    let grid = cache.bev.as_ref().unwrap().bev;
    let area = scene.area;
    let values = people
        .iter()
        .zip(maps.at(&grid, &points))
        .map(|((id, c), at)| {
            let previous = [
                area.xmin + at.previous[0] * area.width(),
                area.ymin + at.previous[1] * area.depth(),
            ];
            (*id, [c.x, c.y], previous, Embedding(at.embedding))
        })
        .collect();
    (values, maps.motion_features)
}

fn render(dir: &std::path::Path) -> (Dataset, Dataset) {
    let (clean, cast) = common::render_clean_and_cast(dir, 2, 20810, 12);
    (
        Dataset::open(&clean, None).unwrap(),
        Dataset::open(&cast, None).unwrap(),
    )
}

#[test]
fn each_person_embeds_closest_to_themselves_under_another_colour_cast() {
    let dir = tempfile::tempdir().unwrap();
    let (clean, cast) = render(dir.path());
    let model = load(
        &common::repo().join("models/default.safetensors"),
        Device::Cpu,
    )
    .unwrap();
    let (a, _) = at_people(&model, &clean, 0, None);
    let (b, _) = at_people(&model, &cast, 0, None);
    assert!(
        a.len() >= 8,
        "most of the 12 people are in the area: {}",
        a.len()
    );
    let (closest_is_self, same, others) = common::separation(
        &a.iter().map(|(id, _, _, e)| (*id, e)).collect::<Vec<_>>(),
        &b.iter().map(|(id, _, _, e)| (*id, e)).collect::<Vec<_>>(),
    );
    assert!(
        same < others,
        "one person across casts {same:.3}, two people {others:.3}"
    );
    assert!(
        closest_is_self * 10 >= a.len() * 8,
        "{closest_is_self} of {} people embed closest to themselves",
        a.len()
    );
}

#[test]
fn the_motion_head_says_where_each_person_was_a_step_before() {
    let dir = tempfile::tempdir().unwrap();
    let (clean, _) = render(dir.path());
    let model = load(
        &common::repo().join("models/default.safetensors"),
        Device::Cpu,
    )
    .unwrap();
    let (before, features) = at_people(&model, &clean, 0, None);
    let (now, _) = at_people(&model, &clean, 1, Some(&features));
    let (mut error, mut standing_still, mut n) = (0.0, 0.0, 0);
    for (id, position, previous, _) in &now {
        let Some((_, then, _, _)) = before.iter().find(|p| p.0 == *id) else {
            continue;
        };
        error += (previous[0] - then[0]).hypot(previous[1] - then[1]);
        standing_still += (position[0] - then[0]).hypot(position[1] - then[1]);
        n += 1;
    }
    assert!(n >= 8, "{n} people in both steps");
    let (error, moved) = (error / f64::from(n), standing_still / f64::from(n));
    assert!(
        error < 0.5 * moved,
        "the predicted previous positions are off by {error:.2} m; people moved {moved:.2} m"
    );
}
