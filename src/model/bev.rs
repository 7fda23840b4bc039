//! Lifting camera features onto the ground (docs/design.md §7, `bev` step 1): every BEV cell's points
//! at several heights are projected into every camera and sampled bilinearly there. The sampling
//! grid depends only on the calibration, so it is built once per session and cached.
use super::config::ViewPooling;
use crate::geometry::{Area, Camera};
use nalgebra::Point3;
use tch::{Device, Kind, Tensor};

/// The ground grid over the scene area: `columns` along x, `rows` along y, square cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BevGrid {
    pub area: Area,
    pub cell_size: f64,
    pub columns: i64,
    pub rows: i64,
}

impl BevGrid {
    pub fn new(area: Area, cell_size: f64) -> Self {
        // The tolerance keeps an exact multiple (12 m / 0.25 m) from gaining a cell.
        let cells = |extent: f64| ((extent / cell_size) - 1e-9).ceil().max(1.0) as i64;
        Self {
            area,
            cell_size,
            columns: cells(area.width()),
            rows: cells(area.depth()),
        }
    }

    /// World (x, y) of a cell's centre.
    pub fn cell_center(&self, row: i64, column: i64) -> (f64, f64) {
        (
            self.area.xmin + (column as f64 + 0.5) * self.cell_size,
            self.area.ymin + (row as f64 + 0.5) * self.cell_size,
        )
    }

    /// `grid_sample` coordinates (align_corners = false) of normalized area points [N, 2]:
    /// the grid may extend past the area by less than one cell, so x_n ≠ the grid fraction.
    pub fn sample_coordinates(&self, points: &Tensor) -> Tensor {
        let width = self.area.width();
        let height = self.area.depth();
        let gx = points.select(1, 0) * (2.0 * width / (self.cell_size * self.columns as f64)) - 1.0;
        let gy = points.select(1, 1) * (2.0 * height / (self.cell_size * self.rows as f64)) - 1.0;
        Tensor::stack(&[gx, gy], -1)
    }
}

/// Where each (height, cell) lands in each camera's feature map, and whether it counts.
#[derive(Debug)]
pub struct BevSamplingGrid {
    /// [V, Z·rows, columns, 2] `grid_sample` coordinates, heights outermost.
    pub grid: Tensor,
    /// [V, 1, Z·rows, columns], 1 where the point is in front of the camera and in the image.
    pub mask: Tensor,
    pub heights: i64,
    pub bev: BevGrid,
}

impl BevSamplingGrid {
    /// Projects every cell centre at every height with each camera (at image resolution), then
    /// divides by the stride: feature (i, j) of a stride-s map sits at pixel (s·j, s·i).
    pub fn new(
        cameras: &[Camera],
        bev: BevGrid,
        heights: &[f64],
        feature_hw: [i64; 2],
        stride: i64,
        device: Device,
    ) -> Self {
        let [fh, fw] = feature_hw;
        let points = heights.len() * (bev.rows * bev.columns) as usize;
        let mut grid = Vec::with_capacity(cameras.len() * points * 2);
        let mut mask = Vec::with_capacity(cameras.len() * points);
        for camera in cameras {
            for &z in heights {
                for row in 0..bev.rows {
                    for column in 0..bev.columns {
                        let (x, y) = bev.cell_center(row, column);
                        let (gx, gy, ok) = match camera.project(&Point3::new(x, y, z)) {
                            Some(pixel) => {
                                let gx = (2.0 * pixel.x / stride as f64 + 1.0) / fw as f64 - 1.0;
                                let gy = (2.0 * pixel.y / stride as f64 + 1.0) / fh as f64 - 1.0;
                                let inside =
                                    (-1.0..=1.0).contains(&gx) && (-1.0..=1.0).contains(&gy);
                                (gx, gy, inside)
                            }
                            None => (0.0, 0.0, false),
                        };
                        // Masked samples point at the centre so no out-of-range value is read.
                        let (gx, gy) = if ok { (gx, gy) } else { (0.0, 0.0) };
                        grid.push(gx as f32);
                        grid.push(gy as f32);
                        mask.push(if ok { 1f32 } else { 0f32 });
                    }
                }
            }
        }
        let v = cameras.len() as i64;
        let z = heights.len() as i64;
        Self {
            grid: Tensor::from_slice(&grid)
                .view([v, z * bev.rows, bev.columns, 2])
                .to_device(device),
            mask: Tensor::from_slice(&mask)
                .view([v, 1, z * bev.rows, bev.columns])
                .to_device(device),
            heights: z,
            bev,
        }
    }

    /// The grid of the cameras at `index` ([V'] int64), in that order: a timestep that
    /// lacks some cameras lifts only the ones it has, and a cell none of them sees is zero.
    pub fn select_cameras(&self, index: &Tensor) -> Self {
        Self {
            grid: self.grid.index_select(0, index),
            mask: self.mask.index_select(0, index),
            heights: self.heights,
            bev: self.bev,
        }
    }

    /// [rows, columns]: 1 where a camera at `index` ([V'] int64) sees the cell at one of the
    /// heights at least, else 0.
    pub fn coverage(&self, index: &Tensor) -> Tensor {
        let (rows, columns) = (self.bev.rows, self.bev.columns);
        self.mask
            .index_select(0, index)
            .view([-1, self.heights, rows, columns])
            .amax([0, 1], false)
    }

    /// features [V, C, h, w] → [V, C, Z·rows, columns]: what the lift reads of each camera,
    /// bilinear at every cell centre and height (valid where `mask` is 1).
    pub fn sample(&self, features: &Tensor) -> Tensor {
        features.grid_sampler_2d(&self.grid.to_kind(features.kind()), 0, 0, false)
    }

    /// features [V, C, h, w] → [1, Z·P, rows, columns], P = `pooling.channels(C)`: per height,
    /// the cameras with a valid sample pooled (zero where none has one), heights concatenated
    /// along channels. `mean-max` stacks the mean, the max and the camera count per height.
    pub fn lift(&self, features: &Tensor, pooling: ViewPooling) -> Tensor {
        let kind = features.kind();
        let (rows, columns) = (self.bev.rows, self.bev.columns);
        let sampled = self.sample(features);
        let mask = self.mask.to_kind(kind);
        let total = (&sampled * &mask).sum_dim_intlist(0, false, Kind::Float);
        let count = mask.sum_dim_intlist(0, false, Kind::Float);
        let mean = total / count.clamp_min(1.0);
        let pooled = match pooling {
            ViewPooling::Mean => mean,
            ViewPooling::MeanMax => {
                let max = sampled
                    .masked_fill(&mask.eq(0.0), f64::NEG_INFINITY)
                    .amax(0, false)
                    .to_kind(Kind::Float);
                let seen = count.gt(0.0);
                let max = max.where_self(&seen, &max.zeros_like());
                Tensor::cat(&[mean, max, count], 0)
            }
        };
        let channels = pooled.size()[0];
        pooled
            .view([channels, self.heights, rows, columns])
            .transpose(0, 1)
            .reshape([1, self.heights * channels, rows, columns])
            .to_kind(kind)
    }
}
