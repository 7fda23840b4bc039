//! The separable CNN, the light CNN's student (docs/design.md §8): the same output shapes as
//! the teacher at any input size, folded inference equal to its batch norms in eval mode, and
//! at most a quarter of the teacher's multiply-adds at the served 480×270.
use mcmot::model::backbone::feature_size;
use mcmot::model::config::{BackboneKind, ModelConfig};
use mcmot::model::mcmot::Mcmot;
use tch::{Device, Kind, Tensor};

mod common;

fn model(kind: BackboneKind, image_size: [u32; 2]) -> Mcmot {
    let path = common::repo().join("configs/model/small-480.toml");
    let mut config = ModelConfig::from_file(&path).unwrap();
    config.backbone.kind = kind;
    config.image_size = image_size;
    config.validate().unwrap();
    Mcmot::new(config, Device::Cpu).unwrap()
}

#[test]
fn the_student_has_the_teachers_output_shapes() {
    tch::manual_seed(0);
    for [width, height] in [[480u32, 270u32], [70, 45], [33, 17]] {
        let images = Tensor::rand(
            [3, 3, height as i64, width as i64],
            (Kind::Float, Device::Cpu),
        );
        let [h, w] = feature_size(height as i64, width as i64, 8);
        for kind in [BackboneKind::Light, BackboneKind::Separable] {
            let features =
                tch::no_grad(|| model(kind, [width, height]).backbone_features(&images, false));
            assert_eq!(
                features.size(),
                [3, 64, h, w],
                "{kind:?} at {width}x{height}"
            );
        }
    }
}

#[test]
fn folded_inference_equals_the_batch_norms_in_eval_mode() {
    tch::manual_seed(1);
    let mut student = model(BackboneKind::Separable, [96, 54]);
    let images = Tensor::rand([2, 3, 54, 96], (Kind::Float, Device::Cpu));
    // Batch-norm statistics other than the init's, so that folding them changes something.
    for _ in 0..3 {
        let _ = student.backbone_features(&images, true);
    }
    let unfolded = tch::no_grad(|| student.backbone_features(&images, false));
    student.prepare_for_inference(Kind::Float);
    let folded = tch::no_grad(|| student.backbone_features(&images, false));
    let difference = (&folded - &unfolded).abs().max().double_value(&[]);
    let scale = unfolded.abs().max().double_value(&[]);
    assert!(
        difference <= 1e-4 * scale.max(1.0),
        "{difference} of {scale}"
    );
}

#[test]
fn the_student_costs_at_most_a_quarter_of_the_teacher() {
    let teacher = model(BackboneKind::Light, [480, 270])
        .backbone_multiply_adds()
        .unwrap();
    let student = model(BackboneKind::Separable, [480, 270])
        .backbone_multiply_adds()
        .unwrap();
    // The light CNN by hand: 3×3 convs at strides 2, 2, 2 and 16, 1×1 neck projections.
    let (s2, s4, s8, s16) = (240 * 135, 120 * 68, 60 * 34, 30 * 17);
    let by_hand = s2 * 9 * (3 * 32 + 32 * 32)
        + s4 * 9 * (32 * 64 + 64 * 64)
        + s8 * 9 * (64 * 128 + 128 * 128)
        + s16 * 9 * 128 * 128
        + s8 * 128 * 64
        + s16 * 128 * 64;
    assert_eq!(teacher, by_hand);
    assert!(
        4 * student <= teacher,
        "student {student}, teacher {teacher}"
    );
}
