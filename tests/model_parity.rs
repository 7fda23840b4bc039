//! The model against PyTorch's own modules (scripts/model_parity.py writes the fixtures).
mod model_support;

use mcmot::model::bev::{BevGrid, BevSamplingGrid};
use mcmot::model::bev_decoder::{sample_memory, BevDecoderLayer};
use mcmot::model::checkpoint::load_into;
use mcmot::model::transformer::Transformer;
use mcmot::model::{Mcmot, SceneGeometry, TrackQueries, ViewPooling};
use model_support::*;
use tch::{nn, Device};

const TOLERANCE: f64 = 1e-4;

fn global_transformer() -> (nn::VarStore, Transformer) {
    let vs = nn::VarStore::new(Device::Cpu);
    let transformer = Transformer::new(&(vs.root() / "transformer"), &config("tiny-global"));
    let report = load_into(&vs, &tensors("global_weights.safetensors"));
    assert!(
        report.missing.is_empty() && report.mismatched.is_empty(),
        "{report}"
    );
    (vs, transformer)
}

#[test]
fn global_encoder_matches_pytorch() {
    let (_vs, transformer) = global_transformer();
    let io = tensors("global_io.safetensors");
    let memory = tch::no_grad(|| transformer.encode(&io["src"], &io["pos"], false));
    let diff = max_abs_diff(&memory, &io["memory"]);
    assert!(diff < TOLERANCE, "encoder differs by {diff}");
}

#[test]
fn global_decoder_matches_pytorch() {
    let (_vs, transformer) = global_transformer();
    let io = tensors("global_io.safetensors");
    let hs = tch::no_grad(|| {
        transformer.decode(
            &io["tgt"],
            &io["memory"],
            &io["pos"],
            &io["query_pos"],
            false,
        )
    });
    assert_eq!(hs.len(), 2);
    for (layer, h) in hs.iter().enumerate() {
        let diff = max_abs_diff(&h.squeeze_dim(0), &io["hs"].get(layer as i64));
        assert!(diff < TOLERANCE, "decoder layer {layer} differs by {diff}");
    }
}

#[test]
fn global_forward_matches_pytorch() {
    let model = Mcmot::new(config("tiny-global"), Device::Cpu).expect("model builds");
    let report = load_into(model.var_store(), &tensors("global_weights.safetensors"));
    assert!(
        report.is_exact(),
        "weights must match names and shapes exactly: {report}"
    );
    let scene_json = scene_json("global_scene.json");
    let scene = SceneGeometry::new(cameras(&scene_json), area(&scene_json)).expect("valid scene");
    let cache = model.prepare(&scene).expect("cache builds");
    let io = tensors("global_io.safetensors");
    let tracks = TrackQueries {
        embeddings: io["track_embeddings"].shallow_clone(),
        cylinders: io["track_cylinders"].shallow_clone(),
    };
    let output = tch::no_grad(|| model.forward(&io["images"], &cache, &tracks, false))
        .expect("forward runs");
    assert_eq!(output.layers.len(), 2);
    assert_eq!(output.num_track_queries, 2);
    for (layer, out) in output.layers.iter().enumerate() {
        let i = layer as i64;
        let logits = max_abs_diff(&out.logits, &io["logits"].get(i));
        let cylinders = max_abs_diff(&out.cylinders, &io["cylinders"].get(i));
        assert!(
            logits < TOLERANCE,
            "layer {layer} logits differ by {logits}"
        );
        assert!(
            cylinders < TOLERANCE,
            "layer {layer} cylinders differ by {cylinders}"
        );
    }
    let embeddings = max_abs_diff(&output.embeddings, &io["hs"].get(1));
    assert!(embeddings < TOLERANCE, "embeddings differ by {embeddings}");
}

fn bev_scene() -> (serde_json::Value, BevGrid) {
    let json = scene_json("bev_scene.json");
    let grid = BevGrid::new(area(&json), json["cell_size"].as_f64().expect("cell size"));
    (json, grid)
}

#[test]
fn bev_lifting_matches_opencv_and_grid_sample() {
    let (json, grid) = bev_scene();
    let heights: Vec<f64> = json["heights"]
        .as_array()
        .expect("heights")
        .iter()
        .map(|h| h.as_f64().expect("number"))
        .collect();
    let io = tensors("bev_io.safetensors");
    let features = &io["features"];
    let size = features.size();
    let sampling = BevSamplingGrid::new(
        &cameras(&json),
        grid,
        &heights,
        [size[2], size[3]],
        8,
        Device::Cpu,
    );
    let mask_diff = max_abs_diff(&sampling.mask, &io["mask"]);
    assert_eq!(mask_diff, 0.0, "masks differ");
    let masked = io["mask"].sum(tch::Kind::Float).double_value(&[]);
    let total = io["mask"].numel() as f64;
    assert!(
        masked > 0.2 * total && masked < 0.9 * total,
        "the fixture masks some samples, keeps others"
    );
    for (pooling, expected) in [
        (ViewPooling::Mean, "lifted"),
        (ViewPooling::MeanMax, "lifted_mean_max"),
    ] {
        let diff = max_abs_diff(&sampling.lift(features, pooling), &io[expected]);
        assert!(diff < TOLERANCE, "{pooling:?} lifted BEV differs by {diff}");
    }
}

#[test]
fn bev_decoder_layer_matches_pytorch() {
    let (_json, grid) = bev_scene();
    let vs = nn::VarStore::new(Device::Cpu);
    let layer = BevDecoderLayer::new(&vs.root(), &config("tiny-bev"));
    let report = load_into(&vs, &tensors("bev_layer_weights.safetensors"));
    assert!(report.is_exact(), "{report}");
    let io = tensors("bev_io.safetensors");
    let out = tch::no_grad(|| {
        let sampled = sample_memory(&io["memory"], &grid, &io["points"]);
        layer.forward_t(&io["tgt"], &sampled, &io["query_pos"], false)
    });
    let diff = max_abs_diff(&out, &io["layer_out"]);
    assert!(diff < TOLERANCE, "decoder layer differs by {diff}");
}
