//! Positional encodings (docs/design.md §7), each switchable and summed: DETR's `sine2d`, a learned
//! `camera` embedding, and the `ground` encoding of each token's viewing ray.
use super::mlp::Mlp;
use crate::geometry::{Area, Camera};
use nalgebra::Point2;
use tch::{nn, nn::Module, Device, Kind, Tensor};

const TEMPERATURE: f64 = 10000.0;
const TWO_PI: f64 = 2.0 * std::f64::consts::PI;
/// Sine features per coordinate and height in the `ground` encoding.
const GROUND_FEATURES: i64 = 32;
/// Ground hits farther than this (in area widths) outside the area count as misses.
const GROUND_MARGIN: f64 = 0.5;

/// DETR's sine features of already-scaled values: [...] → [..., features], sin/cos interleaved.
pub fn sine_encode(values: &Tensor, features: i64) -> Tensor {
    let dim_t: Vec<f32> = (0..features)
        .map(|i| TEMPERATURE.powf((2 * (i / 2)) as f64 / features as f64) as f32)
        .collect();
    let dim_t = Tensor::from_slice(&dim_t).to_device(values.device());
    let scaled = values.unsqueeze(-1) / dim_t;
    let mut shape = scaled.size();
    let last = shape.pop().expect("at least one dim");
    let sin = scaled.slice(-1, 0, last, 2).sin();
    let cos = scaled.slice(-1, 1, last, 2).cos();
    shape.push(last);
    Tensor::stack(&[sin, cos], -1).view(shape.as_slice())
}

/// DETR's `PositionEmbeddingSine(d/2, normalize=True)` for an unpadded h × w map: [d, h, w].
pub fn sine2d(height: i64, width: i64, d_model: i64, device: Device) -> Tensor {
    let eps = 1e-6;
    let options = (Kind::Float, device);
    let y = (Tensor::arange_start(1, height + 1, options) / (height as f64 + eps) * TWO_PI)
        .view([height, 1])
        .expand([height, width], false);
    let x = (Tensor::arange_start(1, width + 1, options) / (width as f64 + eps) * TWO_PI)
        .view([1, width])
        .expand([height, width], false);
    let features = d_model / 2;
    Tensor::cat(&[sine_encode(&y, features), sine_encode(&x, features)], -1).permute([2, 0, 1])
}

/// The sine encoding of normalized ground points [N, 2] in [0,1]²: [N, d] (x first, then y).
pub fn sine_points(points: &Tensor, d_model: i64) -> Tensor {
    let scaled = points * TWO_PI;
    Tensor::cat(
        &[
            sine_encode(&scaled.select(1, 0), d_model / 2),
            sine_encode(&scaled.select(1, 1), d_model / 2),
        ],
        -1,
    )
}

/// The learned per-camera vector the thesis meant to have, registered so it trains and saves.
#[derive(Debug)]
pub struct CameraEmbedding {
    weight: Tensor,
}

impl CameraEmbedding {
    pub fn new(vs: nn::Path, max_cameras: i64, d_model: i64) -> Self {
        Self {
            weight: vs.randn_standard("weight", &[max_cameras, d_model]),
        }
    }

    /// slots [V] (int64) → [V, d].
    pub fn forward(&self, slots: &Tensor) -> Tensor {
        self.weight.index_select(0, slots)
    }
}

/// Per-token ground features of a session, computed once from the calibration.
#[derive(Debug)]
pub struct GroundRays {
    /// [V, h·w, heights · 2 · GROUND_FEATURES] sine features of the normalized hits.
    pub features: Tensor,
    /// [V, h·w, 1], true where the ray meets every height inside the area's margin.
    pub valid: Tensor,
}

impl GroundRays {
    /// The rays of the cameras at `index` ([V'] int64), in that order.
    pub fn select_cameras(&self, index: &Tensor) -> Self {
        Self {
            features: self.features.index_select(0, index),
            valid: self.valid.index_select(0, index),
        }
    }
}

/// The `ground` encoding: where each token's ray crosses the heights, sine-encoded and mixed
/// to d by an MLP; rays that miss get a learned `no_ground` vector.
#[derive(Debug)]
pub struct GroundEncoding {
    mlp: Mlp,
    no_ground: Tensor,
    heights: Vec<f64>,
}

impl GroundEncoding {
    pub fn new(vs: nn::Path, heights: &[f64], d_model: i64) -> Self {
        let input = heights.len() as i64 * 2 * GROUND_FEATURES;
        Self {
            mlp: Mlp::new(&vs / "mlp", &[input, d_model, d_model]),
            no_ground: vs.randn("no_ground", &[d_model], 0.0, 1.0),
            heights: heights.to_vec(),
        }
    }

    /// Casts the ray through every token's pixel centre (token (i, j) of a stride-s map sits at
    /// pixel (s·j, s·i)) for each camera.
    pub fn rays(
        &self,
        cameras: &[Camera],
        area: Area,
        feature_hw: [i64; 2],
        stride: i64,
        device: Device,
    ) -> GroundRays {
        let [h, w] = feature_hw;
        let per_token = self.heights.len() * 2;
        let mut hits = Vec::with_capacity(cameras.len() * (h * w) as usize * per_token);
        let mut valid = Vec::with_capacity(cameras.len() * (h * w) as usize);
        for camera in cameras {
            for i in 0..h {
                for j in 0..w {
                    let pixel = Point2::new((stride * j) as f64, (stride * i) as f64);
                    let points: Vec<Option<(f64, f64)>> = self
                        .heights
                        .iter()
                        .map(|&z| {
                            camera.back_project_to_plane(&pixel, z).and_then(|p| {
                                let x = (p.x - area.xmin) / area.width();
                                let y = (p.y - area.ymin) / area.depth();
                                let inside =
                                    |v: f64| (-GROUND_MARGIN..=1.0 + GROUND_MARGIN).contains(&v);
                                (inside(x) && inside(y)).then_some((x, y))
                            })
                        })
                        .collect();
                    let ok = points.iter().all(Option::is_some);
                    valid.push(ok);
                    for point in points {
                        let (x, y) = if ok {
                            point.expect("all hit")
                        } else {
                            (0.0, 0.0)
                        };
                        hits.push(x as f32);
                        hits.push(y as f32);
                    }
                }
            }
        }
        let v = cameras.len() as i64;
        let hits = Tensor::from_slice(&hits)
            .view([v, h * w, per_token as i64])
            .to_device(device);
        GroundRays {
            features: sine_encode(&(hits * TWO_PI), GROUND_FEATURES).flatten(2, 3),
            valid: Tensor::from_slice(&valid)
                .view([v, h * w, 1])
                .to_device(device),
        }
    }

    /// [V, h·w, d] encodings of a session's tokens.
    pub fn forward(&self, rays: &GroundRays) -> Tensor {
        self.mlp
            .forward(&rays.features)
            .where_self(&rays.valid, &self.no_ground)
    }

    /// The encoding of the vertical line through normalized ground points [N, 2]: the ray of a
    /// token looking at a person standing there passes near exactly these points.
    pub fn vertical_lines(&self, points: &Tensor) -> Tensor {
        let repeated = points
            .repeat([1, self.heights.len() as i64])
            .view([-1, self.heights.len() as i64 * 2]);
        self.mlp
            .forward(&sine_encode(&(repeated * TWO_PI), GROUND_FEATURES).flatten(1, 2))
    }
}

/// Positional part of a query with a ground reference (track queries, anchors, proposals):
/// the sine encoding of its (x, y) mixed by an MLP, as DAB-DETR's `ref_point_head`.
#[derive(Debug)]
pub struct PointEncoding {
    mlp: Mlp,
    d_model: i64,
}

impl PointEncoding {
    pub fn new(vs: nn::Path, d_model: i64) -> Self {
        Self {
            mlp: Mlp::new(vs, &[d_model, d_model, d_model]),
            d_model,
        }
    }

    /// points [N, 2] in [0,1]² → [N, d].
    pub fn forward(&self, points: &Tensor) -> Tensor {
        self.mlp.forward(&sine_points(points, self.d_model))
    }
}
