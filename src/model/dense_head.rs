//! The dense BEV head (docs/design.md §7, `bev` step 3) and the top-K proposals read from it.
//! Dense supervision of these maps is what makes training converge on a CPU.
use super::bev::BevGrid;
use super::init::prior_logit;
use tch::{nn, Kind, Tensor};

/// Per-cell predictions over the BEV grid.
#[derive(Debug)]
pub struct DenseMaps {
    /// [rows, columns] person-heatmap logits (sigmoid → probability of a foot in the cell).
    pub heatmap: Tensor,
    /// [2, rows, columns] foot offset (dx, dy) from the cell centre, in cells.
    pub offset: Tensor,
    /// [rows, columns] logits of the normalized height.
    pub height: Tensor,
    /// [rows, columns] logits of the normalized radius.
    pub radius: Tensor,
}

impl DenseMaps {
    /// The same maps in `kind` (fp32 for decoding, whatever the head computed in).
    pub fn to_kind(&self, kind: Kind) -> Self {
        Self {
            heatmap: self.heatmap.to_kind(kind),
            offset: self.offset.to_kind(kind),
            height: self.height.to_kind(kind),
            radius: self.radius.to_kind(kind),
        }
    }
}

/// Top-K heatmap peaks: the references and scores of the object queries.
#[derive(Debug)]
pub struct Proposals {
    /// [K, 4] normalized (x, y, h, r) in (0, 1).
    pub cylinders: Tensor,
    /// [K] heatmap probability at the peak.
    pub scores: Tensor,
}

#[derive(Debug)]
pub struct DenseHead {
    shared: nn::Conv2D,
    heatmap: nn::Conv2D,
    offset: nn::Conv2D,
    height: nn::Conv2D,
    radius: nn::Conv2D,
}

/// Normalized coordinates stay this far inside (0, 1) so their logits are finite.
const EDGE: f64 = 1e-4;

impl DenseHead {
    /// `vs` is `bev.head`.
    pub fn new(vs: &nn::Path, d_model: i64, heatmap_prior: f64) -> Self {
        let out =
            |name: &str, channels| nn::conv2d(vs / name, d_model, channels, 1, Default::default());
        let heatmap = out("heatmap", 1);
        tch::no_grad(|| {
            let _ = heatmap
                .bs
                .as_ref()
                .expect("convs have a bias by default")
                .shallow_clone()
                .fill_(prior_logit(heatmap_prior));
        });
        Self {
            shared: nn::conv2d(
                vs / "shared",
                d_model,
                d_model,
                3,
                nn::ConvConfig {
                    padding: 1,
                    ..Default::default()
                },
            ),
            heatmap,
            offset: out("offset", 2),
            height: out("height", 1),
            radius: out("radius", 1),
        }
    }

    /// memory [1, d, rows, columns] → the dense maps.
    pub fn forward(&self, memory: &Tensor) -> DenseMaps {
        let x = memory.apply(&self.shared).relu();
        DenseMaps {
            heatmap: x.apply(&self.heatmap).squeeze_dim(0).squeeze_dim(0),
            offset: x.apply(&self.offset).squeeze_dim(0),
            height: x.apply(&self.height).squeeze_dim(0).squeeze_dim(0),
            radius: x.apply(&self.radius).squeeze_dim(0).squeeze_dim(0),
        }
    }
}

/// The K strongest 3×3 local maxima of the heatmap (CenterNet's max-pool NMS), decoded to
/// normalized cylinders; detached, since proposals are positions, not a differentiable path.
pub fn top_k_proposals(maps: &DenseMaps, bev: &BevGrid, k: i64) -> Proposals {
    let heat = maps.heatmap.detach().sigmoid();
    let peaks = heat
        .unsqueeze(0)
        .max_pool2d([3, 3], [1, 1], [1, 1], [1, 1], false)
        .squeeze_dim(0);
    let kept = &heat * heat.eq_tensor(&peaks).to_kind(heat.kind());
    let (scores, indices) = kept.flatten(0, 1).topk(k, 0, true, true);
    let columns = bev.columns;
    let row = indices.divide_scalar_mode(columns, "floor");
    let column = indices.remainder(columns);
    let gather = |map: &Tensor| map.detach().flatten(-2, -1).index_select(-1, &indices);
    let offset = gather(&maps.offset);
    let cell = bev.cell_size;
    let x = (column.to_kind(Kind::Float) + 0.5 + offset.get(0)) * cell;
    let y = (row.to_kind(Kind::Float) + 0.5 + offset.get(1)) * cell;
    let x_n = (x / bev.area.width()).clamp(EDGE, 1.0 - EDGE);
    let y_n = (y / bev.area.depth()).clamp(EDGE, 1.0 - EDGE);
    let h_n = gather(&maps.height).sigmoid().clamp(EDGE, 1.0 - EDGE);
    let r_n = gather(&maps.radius).sigmoid().clamp(EDGE, 1.0 - EDGE);
    Proposals {
        cylinders: Tensor::stack(&[x_n, y_n, h_n, r_n], 1),
        scores,
    }
}
