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
    let (clean, cast) = (dir.join("clean"), dir.join("cast"));
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let rendered = common::mcmot(&[
        "synth",
        "--out",
        &s(&clean),
        "--frames",
        "1",
        "--seed",
        "20910",
        "--people",
        "14",
    ]);
    assert!(rendered.status.success(), "synth: {rendered:?}");
    let perturbed = common::mcmot(&[
        "perturb",
        "--data",
        &s(&clean),
        "--out",
        &s(&cast),
        "--seed",
        "20911",
        "--channel-gain",
        "0.7,1.3",
    ]);
    assert!(perturbed.status.success(), "perturb: {perturbed:?}");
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
    let mut closest_is_self = 0;
    let (mut same, mut others, mut pairs) = (0.0, 0.0, 0);
    for (id, mine) in &a {
        let nearest = b
            .iter()
            .min_by(|x, y| mine.distance(&x.1).total_cmp(&mine.distance(&y.1)))
            .unwrap();
        closest_is_self += usize::from(nearest.0 == *id);
        for (other, theirs) in &b {
            if other == id {
                same += mine.distance(theirs);
            } else {
                others += mine.distance(theirs);
                pairs += 1;
            }
        }
    }
    let (same, others) = (same / a.len() as f64, others / f64::from(pairs));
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
