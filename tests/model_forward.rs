//! The forward pass's contract with training and tracking: shapes, ranges, references,
//! gradients into every learned part, and clear errors for wrong inputs.
mod model_support;

use mcmot::model::config::QueryMode;
use mcmot::model::{Mcmot, SceneGeometry, TrackQueries};
use model_support::*;
use tch::{Device, Kind, Tensor};

const AREA: mcmot::geometry::Area = mcmot::geometry::Area::new(-4.0, 4.0, -4.0, 4.0);

fn scene() -> SceneGeometry {
    SceneGeometry::new(corner_cameras(192, 128), AREA).expect("valid scene")
}

fn tracks() -> TrackQueries {
    TrackQueries {
        embeddings: Tensor::randn([3, 32], (Kind::Float, Device::Cpu)),
        cylinders: Tensor::from_slice(&[
            0.2f32, 0.3, 0.5, 0.5, 0.5, 0.5, 0.4, 0.6, 0.8, 0.7, 0.6, 0.4,
        ])
        .view([3, 4]),
    }
}

#[test]
fn outputs_cover_every_layer_and_every_query() {
    for name in ["tiny-global", "tiny-bev"] {
        tch::manual_seed(1);
        let model = Mcmot::new(config(name), Device::Cpu).expect("model builds");
        let cache = model.prepare(&scene()).expect("cache builds");
        let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
        let out = tch::no_grad(|| model.forward(&images, &cache, &tracks(), false))
            .expect("forward runs");
        let queries = 3 + model.config().queries.count;
        assert_eq!(
            out.layers.len() as i64,
            model.config().decoder_layers,
            "{name}"
        );
        for layer in &out.layers {
            assert_eq!(layer.logits.size(), [queries, 2], "{name}");
            assert_eq!(layer.cylinders.size(), [queries, 4], "{name}");
            let (lo, hi) = (
                layer.cylinders.min().double_value(&[]),
                layer.cylinders.max().double_value(&[]),
            );
            assert!(
                (0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi),
                "{name}: cylinders in [0, 1]"
            );
            let scores = layer.person_scores();
            let expected = layer.logits.softmax(-1, Kind::Float).select(1, 0);
            assert!(scores.allclose(&expected, 1e-6, 1e-6, false));
        }
        assert_eq!(out.embeddings.size(), [queries, 32], "{name}");
        assert_eq!(out.num_track_queries, 3);
        if name == "tiny-bev" {
            let dense = out.dense.as_ref().expect("bev has dense maps");
            let bev = cache.bev.as_ref().expect("bev cache").bev;
            assert_eq!(dense.heatmap.size(), [bev.rows, bev.columns]);
            assert_eq!(dense.offset.size(), [2, bev.rows, bev.columns]);
            // The heatmap starts at its prior of 0.1 on average.
            let mean = dense.heatmap.sigmoid().mean(Kind::Float).double_value(&[]);
            assert!((mean - 0.1).abs() < 0.05, "initial heatmap mean {mean}");
            // Untrained heads start at the references: the first layer reproduces them.
            let proposals = &out.proposals.as_ref().expect("proposals").cylinders;
            let first = out.layers[0]
                .cylinders
                .narrow(0, 3, model.config().queries.count);
            assert!(
                max_abs_diff(&first, proposals) < 1e-4,
                "zero-initialized refinement"
            );
            assert!(
                max_abs_diff(
                    &out.layers[0].cylinders.narrow(0, 0, 3),
                    &tracks().cylinders
                ) < 1e-4
            );
        }
    }
}

#[test]
fn training_reaches_camera_embeddings_and_anchors() {
    tch::manual_seed(2);
    let mut config = config("tiny-global");
    config.queries.mode = QueryMode::Anchors;
    let model = Mcmot::new(config, Device::Cpu).expect("model builds");
    let cache = model.prepare(&scene()).expect("cache builds");
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let out = model
        .forward(&images, &cache, &tracks(), true)
        .expect("forward runs");
    let loss = out
        .layers
        .iter()
        .map(|l| l.cylinders.sum(Kind::Float) + l.logits.select(1, 0).sum(Kind::Float))
        .fold(Tensor::from(0.0f32), |a, b| a + b);
    loss.backward();
    let variables = model.var_store().variables();
    for name in [
        "camera_embed.weight",
        "refpoint_embed.weight",
        "ground_embed.mlp.layers.0.weight",
        "backbone.0.body.conv1.weight",
    ] {
        let grad = variables[name].grad();
        assert!(
            grad.defined() && grad.abs().sum(Kind::Float).double_value(&[]) > 0.0,
            "`{name}` gets a gradient"
        );
    }
}

#[test]
fn wrong_inputs_are_rejected_by_name() {
    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    let cache = model.prepare(&scene()).expect("cache builds");
    let wrong_size = Tensor::rand([4, 3, 32, 96], (Kind::Float, Device::Cpu));
    let message = format!(
        "{:#}",
        model
            .forward(&wrong_size, &cache, &tracks(), false)
            .expect_err("wrong height")
    );
    assert!(message.contains("images"), "{message}");
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let bad_tracks = TrackQueries {
        embeddings: Tensor::zeros([2, 16], (Kind::Float, Device::Cpu)),
        cylinders: Tensor::zeros([2, 4], (Kind::Float, Device::Cpu)),
    };
    let message = format!(
        "{:#}",
        model
            .forward(&images, &cache, &bad_tracks, false)
            .expect_err("wrong width")
    );
    assert!(message.contains("track queries"), "{message}");
    let global = Mcmot::new(config("tiny-global"), Device::Cpu).expect("model builds");
    let message = format!(
        "{:#}",
        global
            .forward(&images, &cache, &tracks(), false)
            .expect_err("bev cache")
    );
    assert!(message.contains("scene cache"), "{message}");
}

#[test]
fn channels_last_layout_computes_the_same_outputs() {
    for name in ["tiny-global", "tiny-bev"] {
        tch::manual_seed(4);
        let mut model = Mcmot::new(config(name), Device::Cpu).expect("model builds");
        let cache = model.prepare(&scene()).expect("cache builds");
        let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
        let tracks = tracks();
        let run = |model: &Mcmot| {
            tch::no_grad(|| model.forward(&images, &cache, &tracks, false)).expect("forward runs")
        };
        let before = run(&model);
        let shapes = model.parameter_shapes();
        model.use_channels_last();
        let after = run(&model);
        assert_eq!(
            model.parameter_shapes(),
            shapes,
            "{name}: names and shapes kept"
        );
        for (a, b) in before.layers.iter().zip(&after.layers) {
            assert!(max_abs_diff(&a.logits, &b.logits) < 1e-4, "{name}: logits");
            assert!(
                max_abs_diff(&a.cylinders, &b.cylinders) < 1e-4,
                "{name}: cylinders"
            );
        }
        assert!(
            max_abs_diff(&before.embeddings, &after.embeddings) < 1e-4,
            "{name}"
        );
    }
}
