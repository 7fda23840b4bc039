//! The model configuration (docs/design.md §7): one TOML file in `configs/model/`, also stored as JSON
//! in every checkpoint's metadata so a checkpoint rebuilds its own model.
use super::appearance_head::AppearanceConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    #[error("model config field `{field}`: {message}")]
    Invalid {
        field: &'static str,
        message: String,
    },
}

fn invalid(field: &'static str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        field,
        message: message.into(),
    }
}

/// How queries see the cameras: the thesis's global attention or lifting onto the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Architecture {
    Global,
    Bev,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackboneKind {
    Resnet18,
    Resnet34,
    Resnet50,
    /// The measured 7-layer conv-BN-ReLU CNN for CPU training (docs/design.md §8).
    Light,
    /// The light CNN's depthwise-separable student, about a seventh of its cost (§8).
    Separable,
}

/// Which backbone stage feeds the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FeatureLevel {
    /// Stride 32 (ResNet `layer4`).
    C5,
    /// Stride 16 (ResNet `layer3`).
    C4,
    /// Stride 8 plus the stride-16 map upsampled and added, each projected (`bev`).
    C3,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackboneConfig {
    pub kind: BackboneKind,
    pub output: FeatureLevel,
    /// Batch-norm with fixed statistics and affine terms, as DETR's `FrozenBatchNorm2d`.
    #[serde(default)]
    pub frozen_batch_norm: bool,
    /// Channels of the projected stride-8/16 maps (`c3` only).
    #[serde(default = "default_neck_channels")]
    pub neck_channels: i64,
    /// ResNet base width (torchvision: 64); narrower ResNets keep the names, for tests.
    #[serde(default = "default_resnet_width")]
    pub resnet_width: i64,
}

fn default_resnet_width() -> i64 {
    64
}

fn default_neck_channels() -> i64 {
    64
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QueryMode {
    /// DETR's `query_embed`: learned positional parts, zero content.
    Learned,
    /// Learned ground reference points (x, y) in [0,1]² (`global`).
    Anchors,
    /// The top-K peaks of the BEV heatmap (`bev`).
    Proposals,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QueryConfig {
    pub mode: QueryMode,
    /// Object queries per step (K for proposals).
    pub count: i64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionalConfig {
    #[serde(default)]
    pub sine2d: bool,
    #[serde(default)]
    pub camera: bool,
    #[serde(default)]
    pub ground: bool,
    /// Heights (m) at which each token's ray is intersected for the `ground` encoding.
    #[serde(default = "default_ground_heights")]
    pub ground_heights: Vec<f64>,
    /// Rows of the camera embedding: the most cameras a scene may have.
    #[serde(default = "default_max_cameras")]
    pub max_cameras: i64,
}

fn default_ground_heights() -> Vec<f64> {
    vec![0.0, 0.9, 1.8]
}

fn default_max_cameras() -> i64 {
    8
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BevConfig {
    /// Ground grid cell size in metres.
    pub cell_size: f64,
    /// Heights (m) of the lifted sample points in every cell.
    pub heights: Vec<f64>,
    /// Dilations of the 3×3 conv-BN-ReLU layers of the BEV encoder.
    pub encoder_dilations: Vec<i64>,
    /// Initial heatmap probability; the heatmap bias starts at its logit (0.1 → −2.19).
    pub heatmap_prior: f64,
    /// How each lifted point combines the cameras that see it.
    #[serde(default)]
    pub view_pooling: ViewPooling,
    /// The learned association heads (motion and identity) on the BEV memory; none when
    /// absent, as in checkpoints made before them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub association: Option<AssociationConfig>,
}

/// The association heads (docs/design.md §7, `bev` step 5): a motion head that predicts each
/// person's offset to where they were a few steps before (TrackTacular), from this step's and
/// the previous step's motion features, and a re-identification embedding (EarlyBird).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssociationConfig {
    /// Channels of the motion features a session keeps from one step to the next.
    pub motion_channels: i64,
    /// Dimension of the re-identification embedding.
    pub embedding_dim: i64,
    /// The longest gap (timesteps) between the two steps the motion head was trained on.
    pub max_gap: i64,
    /// Heights (m) at which the input images' colours (4×4-pooled) are lifted for the
    /// embedding head beside the BEV memory: the detector's features are trained to ignore
    /// the colour of clothes, which tells people apart (none: the memory alone).
    #[serde(default)]
    pub colour_heights: Vec<f64>,
}

/// How the BEV lifting combines the cameras with a valid sample of a point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViewPooling {
    /// Their mean: a cell seen by one camera looks like one seen by seven that agree.
    #[default]
    Mean,
    /// Their mean, their max and their number: the max keeps a person whom only one of the
    /// cameras sees unoccluded, the number says how much the mean can be trusted.
    MeanMax,
}

impl ViewPooling {
    /// Lifted channels per height from `channels` feature channels.
    pub fn channels(self, channels: i64) -> i64 {
        match self {
            Self::Mean => channels,
            Self::MeanMax => 2 * channels + 1,
        }
    }
}

/// Min-max bounds of the normalized height and radius (docs/design.md §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderBounds {
    pub height: [f64; 2],
    pub radius: [f64; 2],
}

impl Default for CylinderBounds {
    fn default() -> Self {
        Self {
            height: [1.2, 2.2],
            radius: [0.1, 0.6],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    pub name: String,
    pub architecture: Architecture,
    /// Input image size [width, height]; cameras are scaled to it.
    pub image_size: [u32; 2],
    pub backbone: BackboneConfig,
    pub d_model: i64,
    pub heads: i64,
    /// Transformer encoder layers (`global` only).
    #[serde(default)]
    pub encoder_layers: i64,
    pub decoder_layers: i64,
    pub ffn_dim: i64,
    pub dropout: f64,
    pub queries: QueryConfig,
    pub positional: PositionalConfig,
    #[serde(default)]
    pub bev: Option<BevConfig>,
    #[serde(default)]
    pub cylinder_bounds: CylinderBounds,
    /// The learned appearance head (`appearance_head.rs`); none in older checkpoints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub appearance: Option<AppearanceConfig>,
}

impl ModelConfig {
    pub fn from_toml_str(text: &str) -> anyhow::Result<Self> {
        let config: ModelConfig = toml::from_str(text)?;
        config.validate()?;
        Ok(config)
    }

    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("reading model config {}: {e}", path.display()))?;
        Self::from_toml_str(&text)
            .map_err(|e| anyhow::anyhow!("model config {}: {e:#}", path.display()))
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a model config always serializes")
    }

    pub fn from_json(text: &str) -> anyhow::Result<Self> {
        let config: ModelConfig = serde_json::from_str(text)?;
        config.validate()?;
        Ok(config)
    }

    /// The BEV section, which `validate` guarantees for `bev`.
    pub fn bev(&self) -> &BevConfig {
        self.bev
            .as_ref()
            .expect("validated bev configs have a [bev] section")
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.d_model <= 0 {
            return Err(invalid(
                "d_model",
                format!("must be positive, got {}", self.d_model),
            ));
        }
        if self.heads <= 0 || self.d_model % self.heads != 0 {
            return Err(invalid(
                "heads",
                format!(
                    "d_model {} must be divisible by heads {}",
                    self.d_model, self.heads
                ),
            ));
        }
        if self.d_model % 4 != 0 {
            return Err(invalid(
                "d_model",
                format!(
                    "must be divisible by 4 for the sine encodings, got {}",
                    self.d_model
                ),
            ));
        }
        if self.queries.count <= 0 {
            return Err(invalid(
                "queries.count",
                format!("must be at least 1, got {}", self.queries.count),
            ));
        }
        if self.decoder_layers <= 0 {
            return Err(invalid(
                "decoder_layers",
                format!("must be at least 1, got {}", self.decoder_layers),
            ));
        }
        if self.ffn_dim <= 0 {
            return Err(invalid(
                "ffn_dim",
                format!("must be positive, got {}", self.ffn_dim),
            ));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(invalid(
                "dropout",
                format!("must be in [0, 1), got {}", self.dropout),
            ));
        }
        if self.image_size.contains(&0) {
            return Err(invalid("image_size", "width and height must be positive"));
        }
        if self.positional.max_cameras <= 0 {
            return Err(invalid("positional.max_cameras", "must be at least 1"));
        }
        if self.positional.ground && self.positional.ground_heights.is_empty() {
            return Err(invalid(
                "positional.ground_heights",
                "needs at least one height",
            ));
        }
        if self.backbone.resnet_width <= 0 {
            return Err(invalid("backbone.resnet_width", "must be positive"));
        }
        if self.backbone.neck_channels <= 0 {
            return Err(invalid("backbone.neck_channels", "must be positive"));
        }
        for (field, [lo, hi]) in [
            ("cylinder_bounds.height", self.cylinder_bounds.height),
            ("cylinder_bounds.radius", self.cylinder_bounds.radius),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(invalid(field, format!("needs min < max, got [{lo}, {hi}]")));
            }
        }
        match self.architecture {
            Architecture::Global => self.validate_global(),
            Architecture::Bev => self.validate_bev(),
        }
    }

    fn validate_global(&self) -> Result<(), ConfigError> {
        if self.encoder_layers < 0 {
            return Err(invalid("encoder_layers", "must not be negative"));
        }
        if self.queries.mode == QueryMode::Proposals {
            return Err(invalid(
                "queries.mode",
                "`proposals` needs the `bev` architecture; use `learned` or `anchors`",
            ));
        }
        if self.backbone.output == FeatureLevel::C3 {
            return Err(invalid(
                "backbone.output",
                "`global` uses `c5` or `c4`; `c3` is for `bev`",
            ));
        }
        if matches!(
            self.backbone.kind,
            BackboneKind::Light | BackboneKind::Separable
        ) {
            return Err(invalid(
                "backbone.kind",
                "`light` and `separable` have only stride-8/16 outputs, for `bev`",
            ));
        }
        Ok(())
    }

    fn validate_bev(&self) -> Result<(), ConfigError> {
        let Some(bev) = &self.bev else {
            return Err(invalid(
                "bev",
                "the `bev` architecture needs a [bev] section",
            ));
        };
        if self.encoder_layers != 0 {
            return Err(invalid(
                "encoder_layers",
                "`bev` encodes with dilated convs (`bev.encoder_dilations`); set 0 or omit it",
            ));
        }
        let pos = &self.positional;
        if pos.sine2d || pos.camera || pos.ground {
            return Err(invalid(
                "positional",
                "`sine2d`, `camera` and `ground` encode tokens of `global`; `bev` lifts by calibration",
            ));
        }
        if self.queries.mode != QueryMode::Proposals {
            return Err(invalid(
                "queries.mode",
                "`bev` takes its queries from `proposals`",
            ));
        }
        if self.backbone.output != FeatureLevel::C3 {
            return Err(invalid(
                "backbone.output",
                "`bev` lifts stride-8 features: use `c3`",
            ));
        }
        if !(bev.cell_size.is_finite() && bev.cell_size > 0.0) {
            return Err(invalid(
                "bev.cell_size",
                format!("must be positive, got {}", bev.cell_size),
            ));
        }
        if bev.heights.is_empty() || !bev.heights.iter().all(|h| h.is_finite()) {
            return Err(invalid("bev.heights", "needs at least one finite height"));
        }
        if bev.encoder_dilations.iter().any(|&d| d <= 0) {
            return Err(invalid(
                "bev.encoder_dilations",
                "dilations must be positive",
            ));
        }
        if !(bev.heatmap_prior > 0.0 && bev.heatmap_prior < 1.0) {
            return Err(invalid("bev.heatmap_prior", "must be in (0, 1)"));
        }
        if let Some(association) = &bev.association {
            for (field, value) in [
                (
                    "bev.association.motion_channels",
                    association.motion_channels,
                ),
                ("bev.association.embedding_dim", association.embedding_dim),
                ("bev.association.max_gap", association.max_gap),
            ] {
                if value <= 0 {
                    return Err(invalid(field, format!("must be positive, got {value}")));
                }
            }
            if !association.colour_heights.iter().all(|h| h.is_finite()) {
                return Err(invalid(
                    "bev.association.colour_heights",
                    "heights must be finite",
                ));
            }
        }
        Ok(())
    }
}
