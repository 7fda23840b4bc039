//! The per-query heads (docs/design.md §7), with DETR's names: `class_embed` (person, no-object) and
//! `bbox_embed`, an MLP d → d → d → 4 whose output refines the query's reference in logit space.
use super::mlp::Mlp;
use tch::{nn, nn::Module, Tensor};

/// Index of the person class in the logits; index 1 is DETR's no-object.
pub const PERSON_CLASS: i64 = 0;

/// Deformable DETR's clamped logit, so references at 0 or 1 stay finite.
pub fn inverse_sigmoid(x: &Tensor) -> Tensor {
    let eps = 1e-5;
    let x = x.clamp(0.0, 1.0);
    let complement: Tensor = 1.0 - &x;
    (x.clamp_min(eps) / complement.clamp_min(eps)).log()
}

/// One decoder layer's predictions for [track queries; object queries].
#[derive(Debug)]
pub struct LayerOutput {
    /// [Q, 2] class logits (person, no-object).
    pub logits: Tensor,
    /// [Q, 4] normalized cylinders (x, y, h, r) in [0, 1].
    pub cylinders: Tensor,
}

impl LayerOutput {
    /// [Q] probability of a person: softmax over both logits (never a sigmoid of each).
    pub fn person_scores(&self) -> Tensor {
        self.logits
            .softmax(-1, self.logits.kind())
            .select(1, PERSON_CLASS)
    }
}

#[derive(Debug)]
pub struct Heads {
    class_embed: nn::Linear,
    bbox_embed: Mlp,
}

impl Heads {
    /// `zero_refinement` starts the cylinder head at the reference itself (for `bev`, whose
    /// references are already good proposals).
    pub fn new(vs: &nn::Path, d_model: i64, zero_refinement: bool) -> Self {
        let bbox_embed = Mlp::new(vs / "bbox_embed", &[d_model, d_model, d_model, 4]);
        if zero_refinement {
            let last = bbox_embed.last_layer();
            tch::no_grad(|| {
                let _ = last.ws.shallow_clone().zero_();
                if let Some(bias) = &last.bs {
                    let _ = bias.shallow_clone().zero_();
                }
            });
        }
        Self {
            class_embed: nn::linear(vs / "class_embed", d_model, 2, Default::default()),
            bbox_embed,
        }
    }

    /// hs [Q, d], reference logits [Q, 4] (zero for queries without a reference) →
    /// the predictions and the refined cylinder logits.
    pub fn forward(&self, hs: &Tensor, reference_logits: &Tensor) -> (LayerOutput, Tensor) {
        let cylinder_logits = self.bbox_embed.forward(hs) + reference_logits;
        let output = LayerOutput {
            logits: hs.apply(&self.class_embed),
            cylinders: cylinder_logits.sigmoid(),
        };
        (output, cylinder_logits)
    }
}
