//! Clip training (MOTR): with `clip_gradient` the track queries a frame hands to the next keep
//! their graph, so the later frame's loss reaches the clip's first frame; without it
//! (Trackformer's pair) the first frame gets no gradient.
mod model_support;

use mcmot::geometry::Area;
use mcmot::model::{Mcmot, SceneGeometry, TrackQueries};
use mcmot::train::config::TrackQueryConfig;
use mcmot::train::criterion::{layer_loss, LossWeights};
use mcmot::train::matcher::MatcherWeights;
use mcmot::train::track_queries::{assign_targets, sample_track_queries};
use model_support::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

/// The first frame's images and the gradient the second frame's loss gives them (None: no
/// gradient reached them).
fn first_frame_gradient(clip_gradient: bool) -> Option<f64> {
    tch::manual_seed(3);
    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    let scene =
        SceneGeometry::new(corner_cameras(192, 128), Area::new(-4.0, 4.0, -4.0, 4.0)).unwrap();
    let cache = model.prepare(&scene).expect("cache builds");
    let first = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu)).set_requires_grad(true);
    let second = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let targets = vec![(7, [0.3, 0.4, 0.5, 0.5]), (9, [0.6, 0.6, 0.5, 0.5])];
    let no_tracks = TrackQueries::empty(model.config().d_model, Device::Cpu);
    let out1 = model.forward(&first, &cache, &no_tracks, true).unwrap();
    // Every matched query becomes a track query, no false positives: both people go on.
    let tq = TrackQueryConfig {
        false_negative: 0.0,
        false_positive: 0.0,
        clip_gradient,
        ..TrackQueryConfig::default()
    };
    let matcher = MatcherWeights::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let sampled = sample_track_queries(&out1, &targets, &matcher, &tq, &mut rng).unwrap();
    let mut ids = sampled.ids.clone();
    ids.sort();
    assert_eq!(ids, [Some(7), Some(9)]);
    let out2 = model
        .forward(&second, &cache, &sampled.queries, true)
        .unwrap();
    let layer = out2.last();
    let assignment = assign_targets(layer, &sampled.ids, &targets, &matcher).unwrap();
    for (query, id) in sampled.ids.iter().enumerate() {
        let row = targets.iter().position(|t| Some(t.0) == *id);
        assert_eq!(assignment[query], row, "each track query keeps its person");
    }
    let rows: Vec<f32> = targets.iter().flat_map(|t| t.1.map(|v| v as f32)).collect();
    let (ce, l1) = layer_loss(
        layer,
        &assignment,
        2,
        &Tensor::from_slice(&rows).view([2, 4]),
        &LossWeights::default(),
        2.0,
    );
    (ce + l1).backward();
    let grad = first.grad();
    grad.defined()
        .then(|| grad.abs().sum(Kind::Double).double_value(&[]))
}

#[test]
fn through_time_the_second_frames_loss_reaches_the_first_frame() {
    let gradient = first_frame_gradient(true).expect("the first frame gets a gradient");
    assert!(gradient > 0.0, "gradient {gradient}");
}

#[test]
fn without_it_the_first_frame_gets_no_gradient() {
    assert_eq!(first_frame_gradient(false), None);
}
