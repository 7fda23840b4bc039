//! The `bev` architecture: camera features lifted onto a ground grid, a BEV encoder and a
//! dense heatmap head whose peaks become object queries, which decoder layers refine from the
//! BEV memory sampled at each query's reference point.
use super::{Mcmot, ModelOutput, Modules, StepInput};
use crate::model::association_maps::AssociationMaps;
use crate::model::bev_decoder::{sample_memory, BevDecoderLayer};
use crate::model::bev_encoder::BevEncoder;
use crate::model::colour_lift::lift_colours;
use crate::model::config::ModelConfig;
use crate::model::dense_head::DenseMaps;
use crate::model::dense_head::{top_k_proposals, DenseHead};
use crate::model::embedding_head::EmbeddingHead;
use crate::model::heads::inverse_sigmoid;
use crate::model::motion_head::MotionHead;
use crate::model::position::PointEncoding;
use crate::model::queries::TrackQueries;
use crate::model::scene::SceneCache;
use anyhow::{bail, Context};
use tch::{nn, Kind, Tensor};

#[derive(Debug)]
pub(super) struct BevModules {
    pub(super) encoder: BevEncoder,
    head: DenseHead,
    decoder: Vec<BevDecoderLayer>,
    query_pos_head: PointEncoding,
    association: Option<AssociationHeads>,
}

/// The motion and re-identification heads (`bev.association`).
#[derive(Debug)]
struct AssociationHeads {
    motion: MotionHead,
    embedding: EmbeddingHead,
}

impl BevModules {
    /// The modules under `root`, created in the order that seeded inits rely on.
    pub(super) fn new(root: &nn::Path, config: &ModelConfig, backbone_channels: i64) -> Self {
        let d = config.d_model;
        let bev = config.bev();
        let lifted = bev.heights.len() as i64 * bev.view_pooling.channels(backbone_channels);
        let decoder = (0..config.decoder_layers)
            .map(|i| {
                BevDecoderLayer::new(&(root / "transformer" / "decoder" / "layers" / i), config)
            })
            .collect();
        Self {
            encoder: BevEncoder::new(&(root / "bev"), lifted, d, &bev.encoder_dilations),
            head: DenseHead::new(&(root / "bev" / "head"), d, bev.heatmap_prior),
            decoder,
            query_pos_head: PointEncoding::new(root / "query_pos_head", d),
            association: bev.association.as_ref().map(|a| AssociationHeads {
                motion: MotionHead::new(
                    &(root / "bev" / "motion"),
                    d,
                    a.motion_channels,
                    a.max_gap,
                ),
                embedding: EmbeddingHead::new(
                    &(root / "bev" / "embedding"),
                    d,
                    a.embedding_dim,
                    3 * a.colour_heights.len() as i64,
                ),
            }),
        }
    }
}

impl Mcmot {
    fn bev_modules(&self) -> anyhow::Result<&BevModules> {
        match &self.modules {
            Modules::Bev(bev) => Ok(bev),
            Modules::Global(_) => bail!(
                "{} is a `global` model: it lifts nothing onto the ground",
                self.config.name
            ),
        }
    }

    /// One step's images [V, 3, H, W] (the cache's cameras) → the lifted features
    /// [1, Z·P, rows, columns] in fp32: the frozen part of the model, which the feature
    /// cache stores (src/train/feature_cache.rs).
    pub fn lift(&self, images: &Tensor, cache: &SceneCache) -> anyhow::Result<Tensor> {
        self.bev_modules()?;
        let grid = cache
            .bev
            .as_ref()
            .context("scene cache was prepared by a `global` model")?;
        let features =
            self.backbone_features(&images.to_kind(Kind::Float).to_device(self.device()), false);
        Ok(grid
            .lift(&features, self.config.bev().view_pooling)
            .to_kind(Kind::Float))
    }

    /// Lifted features → the BEV memory [1, d, rows, columns] (in the compute kind) and the
    /// dense maps (fp32).
    pub fn encode_lifted(
        &self,
        lifted: &Tensor,
        train: bool,
    ) -> anyhow::Result<(Tensor, DenseMaps)> {
        let bev = self.bev_modules()?;
        let memory = bev
            .encoder
            .forward_t(&lifted.to_kind(self.compute_kind), train);
        let dense = bev.head.forward(&memory).to_kind(Kind::Float);
        Ok((memory, dense))
    }

    /// A memory's motion features, which the next step's motion head compares with; `None`
    /// for a model without association heads.
    pub fn motion_features(&self, memory: &Tensor) -> Option<Tensor> {
        let heads = self.bev_modules().ok()?.association.as_ref()?;
        Some(heads.motion.features(memory))
    }

    /// A memory's re-identification embeddings [E, rows, columns]; `None` for a model
    /// without association heads.
    pub fn embed(&self, memory: &Tensor, colours: Option<&Tensor>) -> Option<Tensor> {
        let heads = self.bev_modules().ok()?.association.as_ref()?;
        Some(
            heads
                .embedding
                .forward(memory, colours)
                .to_kind(Kind::Float),
        )
    }

    /// One step's images [V, 3, H, W] → the colours the embedding head reads
    /// [1, 3·Z, rows, columns]; `None` when the model lifts none.
    pub fn lift_colours(&self, images: &Tensor, cache: &SceneCache) -> Option<Tensor> {
        let grid = cache.colours.as_ref()?;
        Some(lift_colours(&images.to_device(self.device()), grid))
    }

    /// The association heads on a memory (and its lifted colours), with the motion
    /// features of a step `gap` steps before (this step's own when `None`); `None` for a
    /// model without them.
    pub fn associate(
        &self,
        memory: &Tensor,
        colours: Option<&Tensor>,
        previous: Option<&Tensor>,
        gap: f64,
    ) -> Option<AssociationMaps> {
        let heads = self.bev_modules().ok()?.association.as_ref()?;
        let features = heads.motion.features(memory);
        let previous =
            previous.map_or_else(|| features.shallow_clone(), |p| p.to_kind(features.kind()));
        let motion = heads
            .motion
            .forward(&features, &previous, gap)
            .to_kind(Kind::Float);
        Some(AssociationMaps {
            motion,
            embedding: heads
                .embedding
                .forward(memory, colours)
                .to_kind(Kind::Float),
            motion_features: features.to_kind(Kind::Float),
        })
    }

    pub(super) fn forward_bev(
        &self,
        bev: &BevModules,
        features: &Tensor,
        images: &Tensor,
        step: &StepInput<'_>,
        tracks: &TrackQueries,
        train: bool,
    ) -> anyhow::Result<ModelOutput> {
        let grid = step
            .cache
            .bev
            .as_ref()
            .context("scene cache was prepared by a `global` model")?;
        // The lift averages cameras in fp32 (its sampling coordinates must stay exact); the
        // encoder and dense head convolve in the compute kind.
        let lifted = grid.lift(features, self.config.bev().view_pooling);
        let (memory, dense) = self.encode_lifted(&lifted, train)?;
        let association = step.associate.then(|| {
            let colours = self.lift_colours(images, step.cache);
            self.associate(&memory, colours.as_ref(), step.previous, step.gap)
        });
        let association = association.flatten();
        let proposals = top_k_proposals(&dense, &grid.bev, self.config.queries.count);
        if !step.decode {
            return Ok(ModelOutput {
                layers: Vec::new(),
                embeddings: Tensor::zeros([0, self.config.d_model], (Kind::Float, memory.device())),
                num_track_queries: 0,
                dense: Some(dense),
                proposals: Some(proposals),
                association,
            });
        }
        let memory = memory.to_kind(Kind::Float);
        let proposal_content =
            sample_memory(&memory, &grid.bev, &proposals.cylinders.narrow(1, 0, 2));
        let mut tgt = Tensor::cat(&[tracks.embeddings.shallow_clone(), proposal_content], 0);
        let mut reference = Tensor::cat(
            &[
                inverse_sigmoid(&tracks.cylinders),
                inverse_sigmoid(&proposals.cylinders),
            ],
            0,
        );
        let mut layers = Vec::with_capacity(bev.decoder.len());
        for layer in &bev.decoder {
            let points = reference.narrow(1, 0, 2).sigmoid();
            let sampled = sample_memory(&memory, &grid.bev, &points);
            tgt = layer.forward_t(&tgt, &sampled, &bev.query_pos_head.forward(&points), train);
            let (output, refined) = self.heads.forward(&tgt, &reference);
            layers.push(output);
            // Each layer refines the last one's cylinder; gradients stay within a layer.
            reference = refined.detach();
        }
        Ok(ModelOutput {
            layers,
            embeddings: tgt,
            num_track_queries: tracks.len(),
            dense: Some(dense),
            proposals: Some(proposals),
            association,
        })
    }
}
