//! What the association heads give for one step (docs/design.md §7, `bev` step 5), and their
//! values at given ground points: a detection's motion and embedding.
use super::bev::BevGrid;
use super::bev_decoder::sample_memory;
use tch::{Kind, Tensor};

#[derive(Debug)]
pub struct AssociationMaps {
    /// [2, rows, columns]: (dx, dy) in cells to where the cell's person was `gap` steps before.
    pub motion: Tensor,
    /// [E, rows, columns] re-identification embeddings, not normalized.
    pub embedding: Tensor,
    /// [1, m, rows, columns]: this step's motion features, the next step's `previous`.
    pub motion_features: Tensor,
}

/// One ground point's association values.
#[derive(Debug, Clone, PartialEq)]
pub struct PointAssociation {
    /// Where the person at the point was `gap` steps before, normalized like the point.
    pub previous: [f64; 2],
    /// Unit-length embedding.
    pub embedding: Vec<f32>,
}

impl AssociationMaps {
    /// The maps' values at normalized points [N, 2], bilinearly: the offset in cells turned
    /// into a previous position, the embedding normalized.
    pub fn at(&self, grid: &BevGrid, points: &Tensor) -> Vec<PointAssociation> {
        let n = points.size()[0];
        if n == 0 {
            return Vec::new();
        }
        let points = points.to_kind(Kind::Float);
        let motion = sample_memory(&self.motion.unsqueeze(0), grid, &points);
        let scale = Tensor::from_slice(&[
            (grid.cell_size / grid.area.width()) as f32,
            (grid.cell_size / grid.area.depth()) as f32,
        ])
        .to_device(points.device());
        let previous = (&points + motion * scale).to_kind(Kind::Double);
        let embedding = normalize(&sample_memory(&self.embedding.unsqueeze(0), grid, &points));
        let previous: Vec<f64> = Vec::try_from(previous.flatten(0, -1)).expect("flat doubles");
        let embedding: Vec<f32> =
            Vec::try_from(embedding.contiguous().flatten(0, -1)).expect("flat floats");
        let dim = embedding.len() / n as usize;
        previous
            .chunks(2)
            .zip(embedding.chunks(dim))
            .map(|(p, e)| PointAssociation {
                previous: [p[0], p[1]],
                embedding: e.to_vec(),
            })
            .collect()
    }
}

/// Rows of [N, E] scaled to unit length.
pub fn normalize(embeddings: &Tensor) -> Tensor {
    let norm = embeddings
        .to_kind(Kind::Float)
        .norm_scalaropt_dim(2.0, [-1], true)
        .clamp_min(1e-6);
    embeddings.to_kind(Kind::Float) / norm
}
