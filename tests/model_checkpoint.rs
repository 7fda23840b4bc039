//! Checkpoints save and restore every learned tensor (camera embeddings and batch-norm
//! statistics included) and name what does not fit.
mod model_support;

use mcmot::model::checkpoint::{load, load_partial, read_config, save, write_tensors};
use mcmot::model::{Mcmot, ModelOutput, SceneGeometry, TrackQueries};
use model_support::*;
use std::collections::{BTreeMap, HashMap};
use tch::{Device, Kind, Tensor};

fn run(model: &Mcmot, scene: &SceneGeometry, images: &Tensor) -> ModelOutput {
    let cache = model.prepare(scene).expect("cache builds");
    let tracks = TrackQueries {
        embeddings: Tensor::ones([1, model.config().d_model], (Kind::Float, Device::Cpu)),
        cylinders: Tensor::from_slice(&[0.4f32, 0.5, 0.5, 0.5]).view([1, 4]),
    };
    tch::no_grad(|| model.forward(images, &cache, &tracks, false)).expect("forward runs")
}

fn assert_bit_identical(a: &ModelOutput, b: &ModelOutput) {
    for (x, y) in a.layers.iter().zip(&b.layers) {
        assert!(x.logits.equal(&y.logits), "logits differ after reload");
        assert!(
            x.cylinders.equal(&y.cylinders),
            "cylinders differ after reload"
        );
    }
    assert!(
        a.embeddings.equal(&b.embeddings),
        "embeddings differ after reload"
    );
}

fn scene_of(fixture: &str) -> SceneGeometry {
    let json = scene_json(fixture);
    SceneGeometry::new(cameras(&json), area(&json)).expect("valid scene")
}

#[test]
fn save_then_load_gives_bit_identical_outputs() {
    for (name, scene) in [
        ("tiny-global", scene_of("global_scene.json")),
        ("tiny-bev", scene_of("bev_scene.json")),
    ] {
        tch::manual_seed(3);
        let model = Mcmot::new(config(name), Device::Cpu).expect("model builds");
        // One training-mode step moves the batch-norm statistics away from their init.
        let v = scene.cameras.len() as i64;
        let images = Tensor::rand([v, 3, 64, 96], (Kind::Float, Device::Cpu));
        let cache = model.prepare(&scene).expect("cache builds");
        tch::no_grad(|| {
            model.forward(&images, &cache, &TrackQueries::empty(32, Device::Cpu), true)
        })
        .expect("train step");

        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("model.safetensors");
        save(&model, &path).expect("saves");
        assert_eq!(
            read_config(&path).expect("config in metadata"),
            *model.config()
        );
        let restored = load(&path, Device::Cpu).expect("loads strictly");
        assert_bit_identical(
            &run(&model, &scene, &images),
            &run(&restored, &scene, &images),
        );
        let saved = restored.var_store().variables();
        for (tensor_name, tensor) in model.var_store().variables() {
            assert!(
                tensor.equal(&saved[&tensor_name]),
                "{name}: `{tensor_name}` not restored"
            );
        }
    }
}

#[test]
fn camera_embeddings_and_statistics_are_saved() {
    tch::manual_seed(4);
    let model = Mcmot::new(config("tiny-global"), Device::Cpu).expect("model builds");
    let names: Vec<String> = model
        .parameter_shapes()
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    for expected in [
        "camera_embed.weight",
        "ground_embed.no_ground",
        "backbone.0.body.bn1.running_mean",
        "backbone.0.body.bn1.running_var",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "`{expected}` is not saved"
        );
    }
    let trainable: Vec<_> = model.var_store().trainable_variables();
    let camera = &model.var_store().variables()["camera_embed.weight"];
    assert!(camera.requires_grad(), "camera embedding trains");
    assert!(trainable.iter().any(|t| t.data_ptr() == camera.data_ptr()));
}

#[test]
fn partial_load_names_missing_unexpected_and_mismatched() {
    tch::manual_seed(5);
    let model = Mcmot::new(config("tiny-global"), Device::Cpu).expect("model builds");
    let mut tensors: BTreeMap<String, Tensor> = model.var_store().variables().into_iter().collect();
    tensors.remove("camera_embed.weight");
    tensors.insert(
        "class_embed.weight".into(),
        Tensor::zeros([92, 32], (Kind::Float, Device::Cpu)),
    );
    tensors.insert(
        "not_a_part.weight".into(),
        Tensor::zeros([3], (Kind::Float, Device::Cpu)),
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("partial.safetensors");
    write_tensors(&path, &tensors, HashMap::new()).expect("writes");
    let report = load_partial(&model, &path).expect("reads");
    assert_eq!(report.missing, vec!["camera_embed.weight".to_string()]);
    assert_eq!(report.unexpected, vec!["not_a_part.weight".to_string()]);
    assert_eq!(report.mismatched.len(), 1);
    assert_eq!(report.mismatched[0].name, "class_embed.weight");
    assert_eq!(report.mismatched[0].found, vec![92, 32]);
    assert_eq!(report.mismatched[0].expected, vec![2, 32]);
    let message = format!("{report}");
    assert!(
        message.contains("camera_embed.weight") && message.contains("class_embed.weight"),
        "{message}"
    );
    let strict = load(&path, Device::Cpu).expect_err("no config metadata");
    assert!(format!("{strict:#}").contains("mcmot_config"), "{strict:#}");
}
