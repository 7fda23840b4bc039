//! The set criterion's class term: an object query's no-object target weighs `eos_coef`, a
//! track query's `track_no_object`, checked against PyTorch's own class-weighted cross-entropy.
use mcmot::model::heads::LayerOutput;
use mcmot::train::criterion::{layer_loss, LossWeights};
use tch::{Kind, Reduction, Tensor};

/// Six queries, the first two track queries: track 0 has a target, track 1 is a false positive;
/// object query 2 has a target, 3–5 are empty.
fn layer() -> (LayerOutput, Vec<Option<usize>>, Tensor) {
    let logits = Tensor::from_slice(&[
        2.0f32, -1.0, 0.3, 0.2, -0.5, 1.5, 1.0, 0.0, -2.0, 0.5, 0.1, 0.4,
    ])
    .view([6, 2]);
    let cylinders = Tensor::full([6, 4], 0.5, (Kind::Float, tch::Device::Cpu));
    let assignment = vec![Some(0), None, Some(1), None, None, None];
    let targets = Tensor::full([2, 4], 0.5, (Kind::Float, tch::Device::Cpu));
    (LayerOutput { logits, cylinders }, assignment, targets)
}

fn class_weighted_reference(logits: &Tensor, classes: &[i64], eos_coef: f32) -> f64 {
    logits
        .cross_entropy_loss::<Tensor>(
            &Tensor::from_slice(classes),
            Some(Tensor::from_slice(&[1.0f32, eos_coef])),
            Reduction::Mean,
            -100,
            0.0,
        )
        .double_value(&[])
}

#[test]
fn with_equal_weights_it_is_pytorchs_class_weighted_cross_entropy() {
    let (layer, assignment, targets) = layer();
    let weights = LossWeights {
        track_no_object: 0.1,
        ..LossWeights::default()
    };
    let (ce, _) = layer_loss(&layer, &assignment, 2, &targets, &weights, 2.0);
    let reference = class_weighted_reference(&layer.logits, &[0, 1, 0, 1, 1, 1], 0.1);
    assert!((ce.double_value(&[]) - reference).abs() < 1e-6);
}

#[test]
fn a_false_positive_track_query_weighs_track_no_object() {
    let (layer, assignment, targets) = layer();
    let weights = LossWeights {
        track_no_object: 1.0,
        ..LossWeights::default()
    };
    let (ce, _) = layer_loss(&layer, &assignment, 2, &targets, &weights, 2.0);
    // PyTorch's per-query losses, weighted by hand: 1 for the two persons and track query 1,
    // 0.1 for the three empty object queries.
    let per_query: Vec<f64> = Vec::try_from(
        layer
            .logits
            .cross_entropy_loss::<Tensor>(
                &Tensor::from_slice(&[0i64, 1, 0, 1, 1, 1]),
                None,
                Reduction::None,
                -100,
                0.0,
            )
            .to_kind(Kind::Double),
    )
    .unwrap();
    let w = [1.0, 1.0, 1.0, 0.1, 0.1, 0.1];
    let expected: f64 =
        per_query.iter().zip(w).map(|(l, w)| l * w).sum::<f64>() / w.iter().sum::<f64>();
    assert!((ce.double_value(&[]) - expected).abs() < 1e-6);
    // The same row as an object query would weigh 0.1: the loss differs.
    let (as_object, _) = layer_loss(&layer, &assignment, 0, &targets, &weights, 2.0);
    assert!((as_object.double_value(&[]) - ce.double_value(&[])).abs() > 1e-3);
}
