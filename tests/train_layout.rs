//! Training lays the model out channels-last (oneDNN's fastest convolutions); the layout changes
//! the order of float operations only: one training step's loss and every gradient equal those of
//! the default layout to float precision.
mod model_support;

use mcmot::geometry::Area;
use mcmot::model::{Mcmot, SceneGeometry, TrackQueries};
use mcmot::train::criterion::{layer_loss, LossWeights};
use mcmot::train::matcher::MatcherWeights;
use mcmot::train::track_queries::assign_targets;
use model_support::*;
use std::collections::BTreeMap;
use tch::{Device, Kind, Tensor};

/// The loss of one training forward on fixed images and targets, and every variable's gradient.
fn loss_and_gradients(channels_last: bool) -> (f64, BTreeMap<String, Tensor>) {
    tch::manual_seed(5);
    let mut model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    if channels_last {
        model.use_channels_last();
    }
    let scene =
        SceneGeometry::new(corner_cameras(192, 128), Area::new(-4.0, 4.0, -4.0, 4.0)).unwrap();
    let cache = model.prepare(&scene).expect("cache builds");
    tch::manual_seed(6);
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let no_tracks = TrackQueries::empty(model.config().d_model, Device::Cpu);
    let output = model.forward(&images, &cache, &no_tracks, true).unwrap();
    let targets = vec![(7, [0.3, 0.4, 0.5, 0.5]), (9, [0.6, 0.6, 0.5, 0.5])];
    let rows: Vec<f32> = targets.iter().flat_map(|t| t.1.map(|v| v as f32)).collect();
    let rows = Tensor::from_slice(&rows).view([2, 4]);
    let mut loss = Tensor::zeros([], (Kind::Float, Device::Cpu));
    for layer in &output.layers {
        let assignment = assign_targets(layer, &[], &targets, &MatcherWeights::default()).unwrap();
        let (ce, l1) = layer_loss(layer, &assignment, 0, &rows, &LossWeights::default(), 2.0);
        loss = loss + ce + l1;
    }
    if let Some(dense) = &output.dense {
        loss += dense.heatmap.sigmoid().mean(Kind::Float);
    }
    loss.backward();
    let gradients = model
        .var_store()
        .variables()
        .into_iter()
        .filter(|(_, v)| v.requires_grad())
        .map(|(name, v)| (name, v.grad().contiguous()))
        .collect();
    (loss.double_value(&[]), gradients)
}

#[test]
fn a_channels_last_training_step_computes_the_same_loss_and_gradients() {
    let (loss, gradients) = loss_and_gradients(false);
    let (loss_cl, gradients_cl) = loss_and_gradients(true);
    assert!(
        (loss - loss_cl).abs() <= 1e-5 * loss.abs(),
        "loss {loss} against {loss_cl} channels-last"
    );
    assert_eq!(
        gradients.keys().collect::<Vec<_>>(),
        gradients_cl.keys().collect::<Vec<_>>()
    );
    let mut reached = 0;
    for (name, gradient) in &gradients {
        let other = &gradients_cl[name];
        assert_eq!(gradient.defined(), other.defined(), "{name}");
        if !gradient.defined() {
            continue;
        }
        let scale = gradient.abs().max().double_value(&[]);
        let diff = max_abs_diff(gradient, other);
        assert!(
            diff <= 1e-4 * scale + 1e-7,
            "{name}: {diff} at scale {scale}"
        );
        reached += usize::from(scale > 0.0);
    }
    assert!(
        reached > gradients.len() / 2,
        "{reached} of {} variables got a gradient",
        gradients.len()
    );
    assert!(gradients.keys().any(|name| name.starts_with("backbone.")));
}
