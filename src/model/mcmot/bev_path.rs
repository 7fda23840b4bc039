//! The `bev` architecture: camera features lifted onto a ground grid, a BEV encoder and a
//! dense heatmap head whose peaks become object queries, which decoder layers refine from the
//! BEV memory sampled at each query's reference point.
use super::{Mcmot, ModelOutput};
use crate::model::bev_decoder::{sample_memory, BevDecoderLayer};
use crate::model::bev_encoder::BevEncoder;
use crate::model::config::ModelConfig;
use crate::model::dense_head::{top_k_proposals, DenseHead};
use crate::model::heads::inverse_sigmoid;
use crate::model::position::PointEncoding;
use crate::model::queries::TrackQueries;
use crate::model::scene::SceneCache;
use anyhow::Context;
use tch::{nn, Kind, Tensor};

#[derive(Debug)]
pub(super) struct BevModules {
    pub(super) encoder: BevEncoder,
    head: DenseHead,
    decoder: Vec<BevDecoderLayer>,
    query_pos_head: PointEncoding,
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
        }
    }
}

impl Mcmot {
    pub(super) fn forward_bev(
        &self,
        bev: &BevModules,
        features: &Tensor,
        cache: &SceneCache,
        tracks: &TrackQueries,
        decode: bool,
        train: bool,
    ) -> anyhow::Result<ModelOutput> {
        let grid = cache
            .bev
            .as_ref()
            .context("scene cache was prepared by a `global` model")?;
        // The lift averages cameras in fp32 (its sampling coordinates must stay exact); the
        // encoder and dense head convolve in the compute kind.
        let lifted = grid.lift(features, self.config.bev().view_pooling);
        let memory = bev
            .encoder
            .forward_t(&lifted.to_kind(self.compute_kind), train);
        let dense = bev.head.forward(&memory).to_kind(Kind::Float);
        let proposals = top_k_proposals(&dense, &grid.bev, self.config.queries.count);
        if !decode {
            return Ok(ModelOutput {
                layers: Vec::new(),
                embeddings: Tensor::zeros([0, self.config.d_model], (Kind::Float, memory.device())),
                num_track_queries: 0,
                dense: Some(dense),
                proposals: Some(proposals),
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
        })
    }
}
