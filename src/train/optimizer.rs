//! AdamW over named parameter groups (docs/design.md §8). Hand-written rather than tch's
//! optimizer because resuming must restore the moment estimates, which tch does not expose.
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tch::{Kind, Tensor};

/// Parameter groups, each with its own learning rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Group {
    Backbone,
    Encoder,
    Decoder,
    Heads,
    Embeddings,
}

impl Group {
    pub const ALL: [Group; 5] = [
        Group::Backbone,
        Group::Encoder,
        Group::Decoder,
        Group::Heads,
        Group::Embeddings,
    ];

    /// The group of a parameter, by its DETR-style name.
    pub fn of(name: &str) -> Group {
        let starts = |prefixes: &[&str]| prefixes.iter().any(|p| name.starts_with(p));
        if starts(&["backbone."]) {
            Group::Backbone
        } else if starts(&[
            "transformer.encoder.",
            "bev.encoder.",
            "bev.input_proj.",
            "input_proj.",
        ]) {
            Group::Encoder
        } else if starts(&["transformer.decoder.", "query_pos_head."]) {
            Group::Decoder
        } else if starts(&["class_embed.", "bbox_embed.", "bev.head."]) {
            Group::Heads
        } else {
            Group::Embeddings
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Group::Backbone => "backbone",
            Group::Encoder => "encoder",
            Group::Decoder => "decoder",
            Group::Heads => "heads",
            Group::Embeddings => "embeddings",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerConfig {
    pub lr: f64,
    pub lr_backbone: f64,
    pub lr_encoder: f64,
    pub lr_decoder: f64,
    pub lr_heads: f64,
    pub lr_embeddings: f64,
    pub weight_decay: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Max global gradient norm (0 = no clipping).
    pub clip_norm: f64,
    /// Multiply every learning rate by `lr_drop_factor` from this step on (0 = never).
    pub lr_drop_step: u64,
    pub lr_drop_factor: f64,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            lr_backbone: 1e-3,
            lr_encoder: 1e-3,
            lr_decoder: 1e-3,
            lr_heads: 1e-3,
            lr_embeddings: 1e-3,
            weight_decay: 1e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            clip_norm: 10.0,
            lr_drop_step: 0,
            lr_drop_factor: 0.1,
        }
    }
}

impl OptimizerConfig {
    pub fn group_lr(&self, group: Group, step: u64) -> f64 {
        let base = match group {
            Group::Backbone => self.lr_backbone,
            Group::Encoder => self.lr_encoder,
            Group::Decoder => self.lr_decoder,
            Group::Heads => self.lr_heads,
            Group::Embeddings => self.lr_embeddings,
        };
        if self.lr_drop_step > 0 && step >= self.lr_drop_step {
            base * self.lr_drop_factor
        } else {
            base
        }
    }
}

struct Slot {
    group: Group,
    param: Tensor,
    m: Tensor,
    v: Tensor,
}

pub struct AdamW {
    config: OptimizerConfig,
    slots: BTreeMap<String, Slot>,
    /// Optimizer steps taken (Adam's bias correction needs it).
    pub steps: u64,
}

impl AdamW {
    /// Every trainable variable by name; buffers (batch-norm statistics) are not parameters.
    pub fn new(config: OptimizerConfig, parameters: Vec<(String, Tensor)>) -> Self {
        let slots = parameters
            .into_iter()
            .filter(|(_, p)| p.requires_grad())
            .map(|(name, param)| {
                let slot = Slot {
                    group: Group::of(&name),
                    m: param.zeros_like(),
                    v: param.zeros_like(),
                    param,
                };
                (name, slot)
            })
            .collect();
        Self {
            config,
            slots,
            steps: 0,
        }
    }

    pub fn zero_grad(&mut self) {
        for slot in self.slots.values_mut() {
            let mut grad = slot.param.grad();
            if grad.defined() {
                let _ = grad.zero_();
            }
        }
    }

    /// The global gradient norm before clipping.
    pub fn step(&mut self) -> f64 {
        let c = self.config;
        let grads: Vec<Tensor> = self.slots.values().map(|s| s.param.grad()).collect();
        let norm_sq: f64 = grads
            .iter()
            .filter(|g| g.defined())
            .map(|g| g.pow_tensor_scalar(2).sum(Kind::Double).double_value(&[]))
            .sum();
        let norm = norm_sq.sqrt();
        let clip = if c.clip_norm > 0.0 && norm > c.clip_norm {
            c.clip_norm / (norm + 1e-6)
        } else {
            1.0
        };
        self.steps += 1;
        let t = self.steps as i32;
        let (bias1, bias2) = (1.0 - c.beta1.powi(t), 1.0 - c.beta2.powi(t));
        tch::no_grad(|| {
            for (slot, grad) in self.slots.values_mut().zip(grads) {
                if !grad.defined() {
                    continue;
                }
                let lr = c.group_lr(slot.group, self.steps - 1);
                let grad = grad * clip;
                let _ = slot.param.g_mul_scalar_(1.0 - lr * c.weight_decay);
                let _ = slot
                    .m
                    .g_mul_scalar_(c.beta1)
                    .g_add_(&(&grad * (1.0 - c.beta1)));
                let _ = slot
                    .v
                    .g_mul_scalar_(c.beta2)
                    .g_add_(&(grad.pow_tensor_scalar(2) * (1.0 - c.beta2)));
                let denom = (&slot.v / bias2).sqrt() + c.eps;
                let update = (&slot.m / bias1) / denom * lr;
                let _ = slot.param.g_sub_(&update);
            }
        });
        norm
    }

    /// Learning rate of every group at the next step, for the log.
    pub fn learning_rates(&self) -> BTreeMap<&'static str, f64> {
        Group::ALL
            .iter()
            .map(|g| (g.name(), self.config.group_lr(*g, self.steps)))
            .collect()
    }

    /// Moment estimates by name (`m.<param>`, `v.<param>`), for the resume state.
    pub fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        self.slots
            .iter()
            .flat_map(|(name, s)| {
                [
                    (format!("m.{name}"), s.m.shallow_clone()),
                    (format!("v.{name}"), s.v.shallow_clone()),
                ]
            })
            .collect()
    }

    pub fn load_state(&mut self, tensors: &BTreeMap<String, Tensor>, steps: u64) -> Result<()> {
        for (name, slot) in &mut self.slots {
            for (prefix, target) in [("m", &mut slot.m), ("v", &mut slot.v)] {
                let key = format!("{prefix}.{name}");
                let Some(saved) = tensors.get(&key) else {
                    bail!("optimizer state: `{key}` is missing")
                };
                if saved.size() != target.size() {
                    bail!(
                        "optimizer state: `{key}` has shape {:?}, the model needs {:?}",
                        saved.size(),
                        target.size()
                    );
                }
                tch::no_grad(|| target.copy_(saved));
            }
        }
        self.steps = steps;
        Ok(())
    }
}
