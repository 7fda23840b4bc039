//! Parameter names follow DETR's `state_dict` (docs/design.md §7), so DETR checkpoints load.
mod model_support;

use mcmot::model::checkpoint::{load_partial, write_tensors};
use mcmot::model::Mcmot;
use model_support::*;
use std::collections::{BTreeMap, HashMap};
use tch::{Device, Kind, Tensor};

/// DETR-R50's names and shapes, from scripts/model_parity.py's replica of DETR's module tree.
fn detr_shapes() -> BTreeMap<String, Vec<i64>> {
    let text = std::fs::read_to_string(fixture("detr_r50_state_dict_shapes.json"))
        .expect("fixture exists");
    serde_json::from_str(&text).expect("names → shapes")
}

/// The parts of our model that DETR has; everything else is ours alone.
fn detr_has(name: &str) -> bool {
    [
        "backbone.0.body.",
        "input_proj.",
        "transformer.",
        "query_embed.",
        "class_embed.",
        "bbox_embed.",
    ]
    .iter()
    .any(|prefix| name.starts_with(prefix))
}

#[test]
fn thesis_r50_uses_detr_names_for_every_part_detr_has() {
    let model = Mcmot::new(config("thesis-r50"), Device::Cpu).expect("model builds");
    let ours: BTreeMap<String, Vec<i64>> = model.parameter_shapes().into_iter().collect();
    let detr = detr_shapes();
    let ours_in_detr_parts: Vec<&String> = ours.keys().filter(|n| detr_has(n)).collect();
    let detr_names: Vec<&String> = detr.keys().collect();
    assert_eq!(
        ours_in_detr_parts, detr_names,
        "DETR's parts must carry exactly DETR's names"
    );
    for (name, shape) in &detr {
        if name.starts_with("class_embed.") {
            continue; // COCO's 92 classes against our (person, no-object)
        }
        assert_eq!(&ours[name], shape, "`{name}` has DETR's shape");
    }
    let extra: Vec<&String> = ours.keys().filter(|n| !detr_has(n)).collect();
    assert!(
        extra
            .iter()
            .all(|n| n.starts_with("camera_embed.") || n.starts_with("query_pos_head.")),
        "{extra:?}"
    );
    assert!(ours.contains_key("camera_embed.weight"));
}

#[test]
fn a_detr_checkpoint_loads_with_only_our_own_parts_missing() {
    tch::manual_seed(0);
    let model = Mcmot::new(config("thesis-r50"), Device::Cpu).expect("model builds");
    let detr: BTreeMap<String, Tensor> = detr_shapes()
        .into_iter()
        .map(|(name, shape)| {
            (
                name,
                Tensor::full(shape.as_slice(), 0.5, (Kind::Float, Device::Cpu)),
            )
        })
        .collect();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("detr-r50.safetensors");
    write_tensors(&path, &detr, HashMap::new()).expect("writes");
    let report = load_partial(&model, &path).expect("loads");
    assert!(report.unexpected.is_empty(), "{report}");
    assert!(
        report
            .missing
            .iter()
            .all(|n| n.starts_with("camera_embed.") || n.starts_with("query_pos_head.")),
        "only our own parts are missing: {report}"
    );
    assert!(report.missing.contains(&"camera_embed.weight".to_string()));
    let mismatched: Vec<&str> = report.mismatched.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        mismatched,
        vec!["class_embed.bias", "class_embed.weight"],
        "{report}"
    );
    let loaded = &model.var_store().variables()["transformer.decoder.norm.weight"];
    assert!(
        loaded.equal(&Tensor::full([256], 0.5, (Kind::Float, Device::Cpu))),
        "DETR's values are copied"
    );
}
