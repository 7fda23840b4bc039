//! The set criterion (docs/design.md §8): per decoder layer, cross-entropy with an object
//! query's no-object target weighted by `eos_coef` (a track query's by `track_no_object`) and L1
//! on matched normalized cylinders, normalized by the number of objects; for `bev` also the
//! CenterNet focal loss on the heatmap and L1 on its offset, height and radius maps at the foot
//! cells.
use crate::model::bev::BevGrid;
use crate::model::dense_head::DenseMaps;
use crate::model::heads::{LayerOutput, PERSON_CLASS};
use serde::{Deserialize, Serialize};
use tch::{Kind, Reduction, Tensor};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LossWeights {
    pub ce: f64,
    pub l1: f64,
    /// Weight of an object query's no-object target (DETR's 0.1: most queries are empty).
    pub eos_coef: f64,
    /// Weight of a track query's no-object target: a false-positive track query, or one
    /// whose person left. Trackformer trains these at full weight, so that a track ends.
    pub track_no_object: f64,
    pub heatmap: f64,
    pub offset: f64,
    pub size: f64,
    /// Gaussian spread of the heatmap targets, in cells.
    pub heatmap_sigma: f64,
}

impl Default for LossWeights {
    fn default() -> Self {
        Self {
            ce: 1.0,
            l1: 5.0,
            eos_coef: 0.1,
            track_no_object: 0.1,
            heatmap: 1.0,
            offset: 1.0,
            size: 1.0,
            heatmap_sigma: 1.0,
        }
    }
}

/// Which target each query of one layer has: `Some(target row)` or no-object.
pub type QueryTargets = Vec<Option<usize>>;

/// The loss terms of one step, as tensors (summed over layers) for backward and logging.
pub struct LossTerms {
    pub ce: Tensor,
    pub l1: Tensor,
    pub heatmap: Tensor,
    pub offset: Tensor,
    pub size: Tensor,
}

impl LossTerms {
    /// Term by term sum, for a clip's frames.
    pub fn plus(&self, other: &LossTerms) -> LossTerms {
        LossTerms {
            ce: &self.ce + &other.ce,
            l1: &self.l1 + &other.l1,
            heatmap: &self.heatmap + &other.heatmap,
            offset: &self.offset + &other.offset,
            size: &self.size + &other.size,
        }
    }

    pub fn scaled(&self, factor: f64) -> LossTerms {
        LossTerms {
            ce: &self.ce * factor,
            l1: &self.l1 * factor,
            heatmap: &self.heatmap * factor,
            offset: &self.offset * factor,
            size: &self.size * factor,
        }
    }

    pub fn total(&self, w: &LossWeights) -> Tensor {
        &self.ce * w.ce
            + &self.l1 * w.l1
            + &self.heatmap * w.heatmap
            + &self.offset * w.offset
            + &self.size * w.size
    }

    pub fn values(&self) -> [(&'static str, f64); 5] {
        [
            ("ce", self.ce.double_value(&[])),
            ("l1", self.l1.double_value(&[])),
            ("heatmap", self.heatmap.double_value(&[])),
            ("offset", self.offset.double_value(&[])),
            ("size", self.size.double_value(&[])),
        ]
    }
}

/// CE + L1 of one layer, whose first `num_track_queries` rows are track queries. `targets`
/// [G, 4] normalized cylinders; `num_objects` ≥ 1. The CE is PyTorch's weighted mean: the sum of
/// each query's weighted loss over the sum of the weights.
pub fn layer_loss(
    layer: &LayerOutput,
    assignment: &QueryTargets,
    num_track_queries: usize,
    targets: &Tensor,
    weights: &LossWeights,
    num_objects: f64,
) -> (Tensor, Tensor) {
    let device = layer.logits.device();
    let (classes, query_weights): (Vec<i64>, Vec<f32>) = assignment
        .iter()
        .enumerate()
        .map(|(q, a)| match a {
            Some(_) => (PERSON_CLASS, 1.0),
            None if q < num_track_queries => (1 - PERSON_CLASS, weights.track_no_object as f32),
            None => (1 - PERSON_CLASS, weights.eos_coef as f32),
        })
        .unzip();
    let query_weights = Tensor::from_slice(&query_weights).to_device(device);
    let per_query = layer.logits.cross_entropy_loss::<Tensor>(
        &Tensor::from_slice(&classes).to_device(device),
        None,
        Reduction::None,
        -100,
        0.0,
    );
    let ce = (per_query * &query_weights).sum(Kind::Float) / query_weights.sum(Kind::Float);
    let (queries, rows): (Vec<i64>, Vec<i64>) = assignment
        .iter()
        .enumerate()
        .filter_map(|(q, a)| a.map(|g| (q as i64, g as i64)))
        .unzip();
    let l1 = if queries.is_empty() {
        layer.cylinders.sum(Kind::Float) * 0.0
    } else {
        let predicted = layer
            .cylinders
            .index_select(0, &Tensor::from_slice(&queries).to_device(device));
        let wanted = targets.index_select(0, &Tensor::from_slice(&rows).to_device(device));
        (predicted - wanted).abs().sum(Kind::Float) / num_objects
    };
    (ce, l1)
}

/// Dense targets on the BEV grid for people at normalized cylinders `targets` [G, 4].
pub struct DenseTargets {
    /// [rows, columns] Gaussian peaks, 1 at each foot cell.
    pub heatmap: Tensor,
    /// Flat cell index of each person's foot.
    pub cells: Tensor,
    /// [G, 2] foot offset from its cell centre, in cells.
    pub offsets: Tensor,
    /// [G] normalized height and radius.
    pub heights: Tensor,
    pub radii: Tensor,
}

pub fn dense_targets(grid: &BevGrid, targets: &[[f64; 4]], sigma: f64) -> DenseTargets {
    let (rows, columns) = (grid.rows as usize, grid.columns as usize);
    let mut heat = vec![0f32; rows * columns];
    let (mut cells, mut offsets, mut heights, mut radii) = (vec![], vec![], vec![], vec![]);
    let width = grid.area.width();
    let depth = grid.area.depth();
    for t in targets {
        let (fx, fy) = (t[0] * width / grid.cell_size, t[1] * depth / grid.cell_size);
        let column = (fx.floor() as i64).clamp(0, grid.columns - 1);
        let row = (fy.floor() as i64).clamp(0, grid.rows - 1);
        let radius = (3.0 * sigma).ceil() as i64;
        for r in (row - radius).max(0)..=(row + radius).min(grid.rows - 1) {
            for c in (column - radius).max(0)..=(column + radius).min(grid.columns - 1) {
                let d2 = ((r - row).pow(2) + (c - column).pow(2)) as f64;
                let g = (-d2 / (2.0 * sigma * sigma)).exp() as f32;
                let cell = &mut heat[r as usize * columns + c as usize];
                *cell = cell.max(g);
            }
        }
        cells.push(row * grid.columns + column);
        offsets.extend([
            (fx - column as f64 - 0.5) as f32,
            (fy - row as f64 - 0.5) as f32,
        ]);
        heights.push(t[2] as f32);
        radii.push(t[3] as f32);
    }
    let g = targets.len() as i64;
    DenseTargets {
        heatmap: Tensor::from_slice(&heat).view([grid.rows, grid.columns]),
        cells: Tensor::from_slice(&cells),
        offsets: Tensor::from_slice(&offsets).view([g, 2]),
        heights: Tensor::from_slice(&heights),
        radii: Tensor::from_slice(&radii),
    }
}

/// CenterNet's focal loss on the heatmap and L1 on the maps at the foot cells.
pub fn dense_loss(maps: &DenseMaps, targets: &DenseTargets) -> (Tensor, Tensor, Tensor) {
    let device = maps.heatmap.device();
    let gt = targets.heatmap.to_device(device);
    let p = maps.heatmap.sigmoid().clamp(1e-4, 1.0 - 1e-4);
    let positive = gt.eq(1.0).to_kind(Kind::Float);
    let num_positive = positive.sum(Kind::Float).clamp_min(1.0);
    let one_minus_p: Tensor = 1.0 - &p;
    let one_minus_gt: Tensor = 1.0 - &gt;
    let pos_loss = one_minus_p.pow_tensor_scalar(2) * p.log() * &positive;
    let negative: Tensor = 1.0 - &positive;
    let neg_loss =
        one_minus_gt.pow_tensor_scalar(4) * p.pow_tensor_scalar(2) * one_minus_p.log() * negative;
    let focal = -(pos_loss.sum(Kind::Float) + neg_loss.sum(Kind::Float)) / &num_positive;
    if targets.cells.size()[0] == 0 {
        let zero = maps.offset.sum(Kind::Float) * 0.0;
        return (focal, zero.shallow_clone(), zero);
    }
    let cells = targets.cells.to_device(device);
    let at_cells = |map: &Tensor| map.flatten(-2, -1).index_select(-1, &cells);
    let n = targets.cells.size()[0] as f64;
    let offset = (at_cells(&maps.offset).transpose(0, 1) - targets.offsets.to_device(device))
        .abs()
        .sum(Kind::Float)
        / n;
    let size = ((at_cells(&maps.height).sigmoid() - targets.heights.to_device(device))
        .abs()
        .sum(Kind::Float)
        + (at_cells(&maps.radius).sigmoid() - targets.radii.to_device(device))
            .abs()
            .sum(Kind::Float))
        / n;
    (focal, offset, size)
}
