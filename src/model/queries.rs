//! Decoder queries (docs/design.md §7): track queries from the previous step come first, then the
//! N object queries of the configured mode.
use super::config::QueryMode;
use tch::{nn, Device, Kind, Tensor};

/// Last step's kept tracks, fed back as queries.
#[derive(Debug)]
pub struct TrackQueries {
    /// [T, d] decoder output embeddings of the tracks.
    pub embeddings: Tensor,
    /// [T, 4] their last normalized cylinders: the reference each track refines.
    pub cylinders: Tensor,
}

impl TrackQueries {
    pub fn empty(d_model: i64, device: Device) -> Self {
        Self {
            embeddings: Tensor::zeros([0, d_model], (Kind::Float, device)),
            cylinders: Tensor::zeros([0, 4], (Kind::Float, device)),
        }
    }

    pub fn len(&self) -> i64 {
        self.embeddings.size()[0]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The learned object queries of the `global` architecture.
#[derive(Debug)]
pub enum LearnedQueries {
    /// DETR's `query_embed.weight` [N, d]: the queries' positional parts.
    Embeddings(Tensor),
    /// `refpoint_embed.weight` [N, 2]: logits of ground reference points (DAB-DETR).
    Anchors(Tensor),
}

impl LearnedQueries {
    /// `None` for `proposals`, which come from the BEV heatmap at every step.
    pub fn new(vs: &nn::Path, mode: QueryMode, count: i64, d_model: i64) -> Option<Self> {
        match mode {
            QueryMode::Learned => Some(Self::Embeddings(
                (vs / "query_embed").randn_standard("weight", &[count, d_model]),
            )),
            // Logits in [-2, 2] spread the anchors over the area's central 76%.
            QueryMode::Anchors => Some(Self::Anchors((vs / "refpoint_embed").uniform(
                "weight",
                &[count, 2],
                -2.0,
                2.0,
            ))),
            QueryMode::Proposals => None,
        }
    }
}
