//! The colours the embedding head sees (docs/design.md §7, `bev` step 5): each camera's input
//! image pooled over 4×4 pixels and lifted onto the ground grid like the features, at the
//! heights of legs, hips and torso, averaged over the cameras that see each point. The
//! detector's features are trained to ignore what colour people wear; who is who depends on
//! it.
use super::bev::{BevGrid, BevSamplingGrid};
use super::config::ViewPooling;
use crate::geometry::Camera;
use tch::{Device, Kind, Tensor};

/// Pixels per side of the pooled colour cells.
pub const COLOUR_STRIDE: i64 = 4;

/// Where each colour height of each cell lands in each camera's pooled image.
pub fn colour_grid(
    cameras: &[Camera],
    grid: BevGrid,
    heights: &[f64],
    image_hw: [i64; 2],
    device: Device,
) -> BevSamplingGrid {
    let pooled_hw = [image_hw[0] / COLOUR_STRIDE, image_hw[1] / COLOUR_STRIDE];
    BevSamplingGrid::new(cameras, grid, heights, pooled_hw, COLOUR_STRIDE, device)
}

/// images [V, 3, H, W] RGB in [0, 1] → [1, 3·Z, rows, columns], centred on grey.
pub fn lift_colours(images: &Tensor, grid: &BevSamplingGrid) -> Tensor {
    let pooled = images.to_kind(Kind::Float).contiguous().avg_pool2d(
        [COLOUR_STRIDE, COLOUR_STRIDE],
        [COLOUR_STRIDE, COLOUR_STRIDE],
        [0, 0],
        false,
        true,
        None::<i64>,
    );
    grid.lift(&(pooled - 0.5), ViewPooling::Mean)
}
