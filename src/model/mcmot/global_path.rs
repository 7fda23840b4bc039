//! The `global` architecture (the thesis's DETR): one transformer encoder over every camera's
//! tokens, and a decoder whose track and object queries attend to all of them.
use super::{Mcmot, ModelOutput};
use crate::model::config::ModelConfig;
use crate::model::heads::{inverse_sigmoid, LayerOutput};
use crate::model::position::{CameraEmbedding, GroundEncoding, PointEncoding};
use crate::model::queries::{LearnedQueries, TrackQueries};
use crate::model::scene::SceneCache;
use crate::model::transformer::Transformer;
use tch::{nn, Kind, Tensor};

/// How a query with a ground reference gets its positional part in `global`.
#[derive(Debug)]
enum ReferenceEncoding {
    /// The `ground` encoding of the vertical line at the point, in the tokens' own space.
    Ground,
    /// `query_pos_head`, when the `ground` encoding is off.
    Sine(PointEncoding),
}

#[derive(Debug)]
pub(super) struct GlobalModules {
    input_proj: nn::Conv2D,
    transformer: Transformer,
    camera_embed: Option<CameraEmbedding>,
    pub(super) ground_embed: Option<GroundEncoding>,
    queries: LearnedQueries,
    reference: ReferenceEncoding,
}

impl GlobalModules {
    /// The modules under `root`, created in the order that seeded inits rely on.
    pub(super) fn new(root: &nn::Path, config: &ModelConfig, backbone_channels: i64) -> Self {
        let d = config.d_model;
        let pos = &config.positional;
        let ground_embed = pos
            .ground
            .then(|| GroundEncoding::new(root / "ground_embed", &pos.ground_heights, d));
        let reference = if pos.ground {
            ReferenceEncoding::Ground
        } else {
            ReferenceEncoding::Sine(PointEncoding::new(root / "query_pos_head", d))
        };
        Self {
            input_proj: nn::conv2d(
                root / "input_proj",
                backbone_channels,
                d,
                1,
                Default::default(),
            ),
            transformer: Transformer::new(&(root / "transformer"), config),
            camera_embed: pos
                .camera
                .then(|| CameraEmbedding::new(root / "camera_embed", pos.max_cameras, d)),
            ground_embed,
            queries: LearnedQueries::new(root, config.queries.mode, config.queries.count, d)
                .expect("validated global configs use learned or anchor queries"),
            reference,
        }
    }
}

impl Mcmot {
    pub(super) fn forward_global(
        &self,
        global: &GlobalModules,
        features: &Tensor,
        cache: &SceneCache,
        tracks: &TrackQueries,
        train: bool,
    ) -> ModelOutput {
        let d = self.config.d_model;
        let x = features.apply(&global.input_proj);
        let v = x.size()[0];
        // Per camera: [d, h, w] → [h·w, d]; then cameras one after another. Channels never mix.
        let src = x.flatten(2, 3).transpose(1, 2);
        let tokens = src.size()[1];
        let mut pos = Tensor::zeros([v, tokens, d], (Kind::Float, x.device()));
        if let Some(sine) = &cache.sine2d {
            pos += sine.unsqueeze(0);
        }
        if let Some(camera_embed) = &global.camera_embed {
            pos += camera_embed.forward(&cache.camera_slots).unsqueeze(1);
        }
        if let (Some(ground_embed), Some(rays)) = (&global.ground_embed, &cache.ground) {
            pos += ground_embed.forward(rays);
        }
        let src = src.reshape([1, v * tokens, d]);
        let pos = pos.reshape([1, v * tokens, d]);
        let memory = global.transformer.encode(&src, &pos, train);

        let encode_reference = |points: &Tensor| match (&global.reference, &global.ground_embed) {
            (ReferenceEncoding::Sine(head), _) => head.forward(points),
            (ReferenceEncoding::Ground, Some(ground)) => ground.vertical_lines(points),
            (ReferenceEncoding::Ground, None) => {
                unreachable!("ground references need the ground encoding")
            }
        };
        let track_xy = tracks.cylinders.narrow(1, 0, 2);
        let track_pos = encode_reference(&track_xy);
        let track_reference = inverse_sigmoid(&tracks.cylinders);
        let n = self.config.queries.count;
        let options = (Kind::Float, x.device());
        let (object_pos, object_reference) = match &global.queries {
            LearnedQueries::Embeddings(embed) => {
                (embed.shallow_clone(), Tensor::zeros([n, 4], options))
            }
            LearnedQueries::Anchors(logits) => (
                encode_reference(&logits.sigmoid()),
                Tensor::cat(&[logits.shallow_clone(), Tensor::zeros([n, 2], options)], 1),
            ),
        };
        let tgt = Tensor::cat(
            &[
                tracks.embeddings.shallow_clone(),
                Tensor::zeros([n, d], options),
            ],
            0,
        );
        let query_pos = Tensor::cat(&[track_pos, object_pos], 0);
        let reference = Tensor::cat(&[track_reference, object_reference], 0);
        let hs = global.transformer.decode(
            &tgt.unsqueeze(0),
            &memory,
            &pos,
            &query_pos.unsqueeze(0),
            train,
        );
        let layers: Vec<LayerOutput> = hs
            .iter()
            .map(|h| self.heads.forward(&h.squeeze_dim(0), &reference).0)
            .collect();
        ModelOutput {
            layers,
            embeddings: hs
                .last()
                .expect("at least one decoder layer")
                .squeeze_dim(0),
            num_track_queries: tracks.len(),
            dense: None,
            proposals: None,
            association: None,
        }
    }
}
