//! The feature cache (`mcmot cache-features`): what it stores is what the model's lift gives,
//! each augmented render is drawn from its recorded seed, and a cache whose backbone or
//! dataset differs from the run's is refused, naming what differs.
use mcmot::dataset::{Dataset, Split};
use mcmot::model::{Mcmot, ModelConfig};
use mcmot::preprocess::{camera_indices, scene_geometry, to_model_input};
use mcmot::train::augment::AugmentConfig;
use mcmot::train::feature_cache::{read_render, render_path, write_cache, CacheRecipe};
use tch::{Device, Kind};

mod common;

fn tiny_model(seed: i64) -> Mcmot {
    tch::manual_seed(seed);
    let config = ModelConfig::from_file(&common::repo().join("configs/model/tiny-bev.toml"))
        .expect("the tiny config loads");
    Mcmot::new(config, Device::Cpu).unwrap()
}

fn cast() -> AugmentConfig {
    AugmentConfig {
        channel_gain: [0.7, 1.3],
        ..AugmentConfig::default()
    }
}

/// `renders` renders, the later ones cast, from seed 7; colours lifted at `colour_heights`.
fn recipe<'a>(
    renders: u64,
    augment: &'a AugmentConfig,
    colour_heights: &'a [f64],
) -> CacheRecipe<'a> {
    CacheRecipe {
        renders,
        augment,
        seed: 7,
        colour_heights,
    }
}

#[test]
fn a_cache_round_trips_the_lift_and_its_renders_repeat_by_seed() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    common::render_tiny_scene(&data, 4, 5);
    let dataset = Dataset::open(&data, None).unwrap();
    let model = tiny_model(1);
    let cache = dir.path().join("cache");
    let augment = cast();
    let written = write_cache(&model, &dataset, &cache, &recipe(2, &augment, &[]), false).unwrap();
    assert_eq!(
        written,
        vec![render_path(&cache, 0), render_path(&cache, 1)]
    );

    let clean = read_render(&render_path(&cache, 0), &model, &dataset).unwrap();
    assert_eq!(clean.key.render.index, 0);
    assert_eq!(clean.key.render.augment, AugmentConfig::default());
    let cameras = camera_indices(&dataset, None).unwrap();
    let scene = model
        .prepare(&scene_geometry(&dataset, &cameras).unwrap())
        .unwrap();
    let [w, h] = model.config().image_size;
    for frame in dataset.split(Split::All) {
        let images: Vec<_> = cameras
            .iter()
            .map(|&c| dataset.load_image(frame.frame, c).unwrap())
            .collect();
        let expected = tch::no_grad(|| {
            model
                .lift(&to_model_input(&images, w, h).unwrap(), &scene)
                .unwrap()
        });
        let (cached, colours) = clean.frame(frame.frame).expect("every frame is cached");
        assert!(colours.is_none(), "no colour heights, no colours");
        assert_eq!(cached.size(), expected.size());
        // f16 keeps about three decimal digits.
        let error = (&cached - &expected).abs().max().double_value(&[]);
        let scale = expected.abs().max().double_value(&[]).max(1.0);
        assert!(
            error <= 2e-3 * scale,
            "frame {}: error {error}",
            frame.frame
        );
    }

    let cast_render = read_render(&render_path(&cache, 1), &model, &dataset).unwrap();
    assert_eq!(cast_render.key.render.seed, 8);
    assert_eq!(cast_render.key.render.augment, cast());
    let first = dataset.split(Split::All)[0].frame;
    let differs = (cast_render.frame(first).unwrap().0 - clean.frame(first).unwrap().0)
        .abs()
        .max()
        .double_value(&[]);
    assert!(differs > 1e-3, "a cast render differs from the clean one");

    // The same seed draws the same render again.
    let again = dir.path().join("again");
    write_cache(&model, &dataset, &again, &recipe(2, &augment, &[]), false).unwrap();
    let repeated = read_render(&render_path(&again, 1), &model, &dataset).unwrap();
    assert!(repeated
        .lifted
        .to_kind(Kind::Float)
        .equal(&cast_render.lifted.to_kind(Kind::Float)));
}

#[test]
fn a_stale_cache_is_refused_naming_what_differs() {
    let dir = tempfile::tempdir().unwrap();
    let (data, other) = (dir.path().join("data"), dir.path().join("other"));
    common::render_tiny_scene(&data, 2, 5);
    common::render_tiny_scene(&other, 2, 6);
    let dataset = Dataset::open(&data, None).unwrap();
    let model = tiny_model(1);
    let cache = dir.path().join("cache");
    let augment = cast();
    write_cache(&model, &dataset, &cache, &recipe(1, &augment, &[]), false).unwrap();
    let path = render_path(&cache, 0);

    let retrained = tiny_model(2);
    let error = read_render(&path, &retrained, &dataset)
        .err()
        .expect("another backbone's cache is refused")
        .to_string();
    assert!(
        error.contains("stale") && error.contains("backbone's weights differ"),
        "{error}"
    );

    let elsewhere = Dataset::open(&other, None).unwrap();
    let error = read_render(&path, &model, &elsewhere)
        .err()
        .expect("another dataset's cache is refused")
        .to_string();
    assert!(
        error.contains("dataset") && error.contains("differs"),
        "{error}"
    );
    assert!(!error.contains("backbone"), "{error}");

    // Colours lifted at heights the model does not lift at: the lift's config differs.
    let coloured = dir.path().join("coloured");
    write_cache(
        &model,
        &dataset,
        &coloured,
        &recipe(1, &augment, &[0.5, 1.0]),
        false,
    )
    .unwrap();
    let error = read_render(&render_path(&coloured, 0), &model, &dataset)
        .err()
        .expect("a cache with other colour heights is refused")
        .to_string();
    assert!(
        error.contains("lift's config differs") && error.contains("colour_heights"),
        "{error}"
    );

    std::fs::write(&path, b"not a cache").unwrap();
    let error = read_render(&path, &model, &dataset)
        .err()
        .unwrap()
        .to_string();
    assert!(error.contains("not a safetensors file"), "{error}");
}
