//! The bundled model's appearance head on a sequence none of its training used: each person's
//! crops embed closer to themselves in a colour-cast copy of the frame (other gains in every
//! camera) than to anyone else.
use mcmot::appearance::{view_crops, Frames};
use mcmot::dataset::{Dataset, Split};
use mcmot::model::checkpoint::load;
use mcmot::model::Mcmot;
use mcmot::preprocess::{camera_indices, scene_geometry, to_model_input};
use mcmot::track::Embedding;
use tch::Device;

mod common;

/// Each person's (id, embedding) at their true cylinder in the dataset's first frame.
fn embedded(model: &Mcmot, dataset: &Dataset) -> Vec<(i64, Embedding)> {
    let cameras = camera_indices(dataset, None).unwrap();
    let cache = model
        .prepare(&scene_geometry(dataset, &cameras).unwrap())
        .unwrap();
    let frame = &dataset.split(Split::All)[0];
    let images: Vec<_> = cameras
        .iter()
        .map(|&c| dataset.load_image(frame.frame, c).unwrap())
        .collect();
    let [w, h] = model.config().image_size;
    let frames = Frames::from_tensor(&to_model_input(&images, w, h).unwrap()).unwrap();
    let (ids, cylinders): (Vec<i64>, Vec<_>) = dataset.targets(frame).into_iter().unzip();
    let crops = view_crops(
        &cylinders,
        &vec![1.0; ids.len()],
        0.0,
        &frames,
        &cache.cameras,
    )
    .unwrap();
    let head = model
        .appearance()
        .expect("the bundled model has an appearance head");
    let embeddings = tch::no_grad(|| head.embed(&crops, ids.len(), Device::Cpu));
    ids.into_iter()
        .zip(embeddings)
        .filter_map(|(id, e)| Some((id, Embedding(e?))))
        .collect()
}

fn render(dir: &std::path::Path) -> (Dataset, Dataset) {
    let (clean, cast) = common::render_clean_and_cast(dir, 1, 20910, 14);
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
    let a = embedded(&model, &clean);
    let b = embedded(&model, &cast);
    assert!(
        a.len() >= 10,
        "most of the 14 people are in view: {}",
        a.len()
    );
    let (closest_is_self, same, others) = common::separation(
        &a.iter().map(|(id, e)| (*id, e)).collect::<Vec<_>>(),
        &b.iter().map(|(id, e)| (*id, e)).collect::<Vec<_>>(),
    );
    assert!(
        same * 3.0 < others,
        "one person across casts {same:.3}, two people {others:.3}"
    );
    assert!(
        closest_is_self * 10 >= a.len() * 9,
        "{closest_is_self} of {} people embed closest to themselves",
        a.len()
    );
}
