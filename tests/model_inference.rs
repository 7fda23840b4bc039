//! The inference layout (`prepare_for_inference`) and the batched forward compute what the
//! trained model computes: folded batch norms exactly, bf16 closely, batches per session.
mod model_support;

use mcmot::model::{Mcmot, ModelOutput, SceneCache, SceneGeometry, StepInput, TrackQueries};
use model_support::*;
use tch::{Device, Kind, Tensor};

/// A tiny `bev` model whose batch norms are far from identity, so a wrong fold shows.
fn model_with_real_statistics(seed: i64) -> Mcmot {
    tch::manual_seed(seed);
    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    tch::no_grad(|| {
        // Sorted: the var store's map order differs between two models of one seed.
        let mut variables: Vec<_> = model.var_store().variables().into_iter().collect();
        variables.sort_by(|a, b| a.0.cmp(&b.0));
        for (name, mut t) in variables {
            let fill = if name.ends_with("running_mean") || name.ends_with("bn.bias") {
                Tensor::randn(t.size(), (Kind::Float, Device::Cpu)) * 0.3
            } else if name.ends_with("running_var") || name.ends_with("bn.weight") {
                Tensor::rand(t.size(), (Kind::Float, Device::Cpu)) + 0.5
            } else {
                continue;
            };
            t.copy_(&fill);
        }
    });
    model
}

/// Another model with the same weights (torch's seed is shared by the test threads, so a
/// second seeded init need not agree).
fn copy_of(model: &Mcmot) -> Mcmot {
    let mut copy = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    copy.var_store_mut()
        .copy(model.var_store())
        .expect("same names and shapes");
    copy
}

fn scene([xmin, xmax, ymin, ymax]: [f64; 4], cameras: usize) -> SceneGeometry {
    SceneGeometry::new(
        corner_cameras(192, 128)[..cameras].to_vec(),
        mcmot::geometry::Area::new(xmin, xmax, ymin, ymax),
    )
    .expect("valid scene")
}

fn forward(model: &Mcmot, images: &Tensor, cache: &SceneCache) -> ModelOutput {
    let tracks = TrackQueries::empty(model.config().d_model, Device::Cpu);
    tch::no_grad(|| model.forward(images, cache, &tracks, false)).expect("forward runs")
}

fn assert_same(a: &ModelOutput, b: &ModelOutput, tolerance: f64, what: &str) {
    let (da, db) = (a.dense.as_ref().unwrap(), b.dense.as_ref().unwrap());
    let heat = max_abs_diff(&da.heatmap, &db.heatmap);
    let scale = da.heatmap.abs().max().double_value(&[]);
    assert!(
        heat < tolerance,
        "{what}: heatmap differs by {heat} (max |logit| {scale})"
    );
    for (la, lb) in a.layers.iter().zip(&b.layers) {
        let logits = max_abs_diff(&la.logits, &lb.logits);
        assert!(logits < tolerance, "{what}: logits differ by {logits}");
        let cylinders = max_abs_diff(&la.cylinders, &lb.cylinders);
        assert!(
            cylinders < tolerance,
            "{what}: cylinders differ by {cylinders}"
        );
    }
}

#[test]
fn folded_batch_norms_compute_the_trained_outputs() {
    let trained = model_with_real_statistics(1);
    let mut folded = copy_of(&trained);
    folded.prepare_for_inference(Kind::Float);
    assert_eq!(folded.compute_kind(), Kind::Float);
    assert_eq!(folded.parameter_shapes(), trained.parameter_shapes());
    let cache = trained.prepare(&scene([-4.0, 4.0, -4.0, 4.0], 4)).unwrap();
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    assert_same(
        &forward(&trained, &images, &cache),
        &forward(&folded, &images, &cache),
        1e-4,
        "fp32 folded",
    );
}

#[test]
fn bf16_stays_close_to_fp32_and_answers_in_fp32() {
    let trained = model_with_real_statistics(2);
    let mut bf16 = copy_of(&trained);
    bf16.prepare_for_inference(Kind::BFloat16);
    assert_eq!(bf16.compute_kind(), Kind::BFloat16);
    let cache = trained.prepare(&scene([-4.0, 4.0, -4.0, 4.0], 4)).unwrap();
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let (a, b) = (
        forward(&trained, &images, &cache),
        forward(&bf16, &images, &cache),
    );
    let dense = b.dense.as_ref().unwrap();
    assert_eq!(dense.heatmap.kind(), Kind::Float, "scores leave in fp32");
    assert_eq!(b.last().cylinders.kind(), Kind::Float);
    // bf16 keeps 8 bits of mantissa: the dense maps' probabilities and cylinder parts move
    // by hundredths at most. (The decoder's rows are not compared: near-equal peaks of a
    // random model may swap ranks, and then different queries sit in a row.)
    let (da, db) = (a.dense.as_ref().unwrap(), dense);
    for (name, x, y) in [
        ("heatmap", &da.heatmap, &db.heatmap),
        ("height", &da.height, &db.height),
        ("radius", &da.radius, &db.radius),
    ] {
        let diff = max_abs_diff(&x.sigmoid(), &y.sigmoid());
        assert!(diff < 0.02, "bf16: {name} probabilities differ by {diff}");
    }
    let offset = max_abs_diff(&da.offset, &db.offset);
    assert!(offset < 0.15, "bf16: offsets differ by {offset} cells");
}

#[test]
fn a_batch_of_sessions_equals_each_session_alone() {
    let mut model = model_with_real_statistics(3);
    model.prepare_for_inference(Kind::Float);
    let d = model.config().d_model;
    // Two sessions with different areas and camera counts; one with track queries.
    let caches = [
        model.prepare(&scene([-4.0, 4.0, -4.0, 4.0], 4)).unwrap(),
        model.prepare(&scene([-3.0, 5.0, -2.0, 3.0], 3)).unwrap(),
    ];
    let images = [
        Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu)),
        Tensor::rand([3, 3, 64, 96], (Kind::Float, Device::Cpu)),
    ];
    let tracks = [
        TrackQueries::empty(d, Device::Cpu),
        TrackQueries {
            embeddings: Tensor::randn([2, d], (Kind::Float, Device::Cpu)),
            cylinders: Tensor::from_slice(&[0.3f32, 0.4, 0.5, 0.5, 0.6, 0.7, 0.5, 0.5])
                .view([2, 4]),
        },
    ];
    let steps: Vec<StepInput> = (0..2)
        .map(|i| StepInput {
            images: &images[i],
            cache: &caches[i],
            tracks: &tracks[i],
            decode: true,
            previous: None,
            gap: 1.0,
            associate: true,
        })
        .collect();
    let batched = tch::no_grad(|| model.forward_batch(&steps, false)).unwrap();
    assert_eq!(batched.len(), 2);
    for i in 0..2 {
        let alone =
            tch::no_grad(|| model.forward(&images[i], &caches[i], &tracks[i], false)).unwrap();
        assert_eq!(batched[i].num_track_queries, alone.num_track_queries);
        assert_same(&batched[i], &alone, 1e-4, &format!("session {i}"));
    }
}

#[test]
fn without_the_decoder_the_dense_maps_and_proposals_are_unchanged() {
    let model = model_with_real_statistics(4);
    let cache = model.prepare(&scene([-4.0, 4.0, -4.0, 4.0], 4)).unwrap();
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let tracks = TrackQueries::empty(model.config().d_model, Device::Cpu);
    let step = StepInput {
        images: &images,
        cache: &cache,
        tracks: &tracks,
        decode: false,
        previous: None,
        gap: 1.0,
        associate: true,
    };
    let dense_only = tch::no_grad(|| model.forward_batch(&[step], false))
        .unwrap()
        .pop()
        .unwrap();
    let full = forward(&model, &images, &cache);
    assert!(dense_only.layers.is_empty(), "no decoder layer ran");
    let (a, b) = (dense_only.proposals.unwrap(), full.proposals.unwrap());
    assert_eq!(max_abs_diff(&a.cylinders, &b.cylinders), 0.0);
    assert_eq!(max_abs_diff(&a.scores, &b.scores), 0.0);
}
