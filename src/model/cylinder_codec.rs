//! Normalized cylinders (the model's output, in [0,1]⁴) ↔ metres (docs/design.md §4): x and y are
//! min-max scaled by the scene's ground area, h and r by the configured bounds.
use super::config::CylinderBounds;
use crate::geometry::{Area, Cylinder};
use tch::{Kind, Tensor};

#[derive(Debug, Clone, PartialEq)]
pub struct CylinderCodec {
    pub area: Area,
    pub bounds: CylinderBounds,
}

impl CylinderCodec {
    pub fn new(area: Area, bounds: CylinderBounds) -> Self {
        Self { area, bounds }
    }

    /// (min, span) per component x, y, h, r.
    fn ranges(&self) -> [(f64, f64); 4] {
        let Area {
            xmin,
            xmax,
            ymin,
            ymax,
        } = self.area;
        let [hmin, hmax] = self.bounds.height;
        let [rmin, rmax] = self.bounds.radius;
        [
            (xmin, xmax - xmin),
            (ymin, ymax - ymin),
            (hmin, hmax - hmin),
            (rmin, rmax - rmin),
        ]
    }

    pub fn decode(&self, normalized: [f64; 4]) -> Cylinder {
        let r = self.ranges();
        let v: Vec<f64> = (0..4).map(|i| r[i].0 + normalized[i] * r[i].1).collect();
        Cylinder {
            x: v[0],
            y: v[1],
            height: v[2],
            radius: v[3],
        }
    }

    /// The training target of a cylinder; values outside the bounds fall outside [0, 1].
    pub fn encode(&self, cylinder: &Cylinder) -> [f64; 4] {
        let r = self.ranges();
        let v = [cylinder.x, cylinder.y, cylinder.height, cylinder.radius];
        std::array::from_fn(|i| (v[i] - r[i].0) / r[i].1)
    }

    fn range_tensors(&self, like: &Tensor) -> (Tensor, Tensor) {
        let r = self.ranges();
        let mins: Vec<f32> = r.iter().map(|&(m, _)| m as f32).collect();
        let spans: Vec<f32> = r.iter().map(|&(_, s)| s as f32).collect();
        let to = |v: &[f32]| {
            Tensor::from_slice(v)
                .to_kind(like.kind())
                .to_device(like.device())
        };
        (to(&mins), to(&spans))
    }

    /// [N, 4] normalized → [N, 4] metres.
    pub fn decode_tensor(&self, normalized: &Tensor) -> Tensor {
        let (mins, spans) = self.range_tensors(normalized);
        normalized * spans + mins
    }

    /// [N, 4] metres → [N, 4] normalized.
    pub fn encode_tensor(&self, metres: &Tensor) -> Tensor {
        let (mins, spans) = self.range_tensors(metres);
        (metres - mins) / spans
    }

    /// Decodes every row of a [N, 4] tensor of normalized cylinders.
    pub fn decode_rows(&self, normalized: &Tensor) -> Vec<Cylinder> {
        let rows: Vec<Vec<f64>> =
            Vec::try_from(normalized.to_kind(Kind::Double).to_device(tch::Device::Cpu))
                .expect("a [N, 4] tensor converts to rows");
        rows.into_iter()
            .map(|r| self.decode([r[0], r[1], r[2], r[3]]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_inverts_encode_in_metres_and_tensors() {
        let codec = CylinderCodec::new(Area::new(-3.0, 9.0, -9.0, 27.0), CylinderBounds::default());
        let cylinder = Cylinder {
            x: 1.5,
            y: 20.0,
            height: 1.75,
            radius: 0.3,
        };
        let n = codec.encode(&cylinder);
        assert!(
            (n[0] - 0.375).abs() < 1e-12
                && (n[2] - 0.55).abs() < 1e-12
                && (n[3] - 0.4).abs() < 1e-12
        );
        let back = codec.decode(n);
        assert!((back.x - 1.5).abs() < 1e-9 && (back.y - 20.0).abs() < 1e-9);
        let t =
            Tensor::from_slice(&[n[0] as f32, n[1] as f32, n[2] as f32, n[3] as f32]).view([1, 4]);
        let metres = codec.decode_tensor(&t);
        assert!((metres.double_value(&[0, 2]) - 1.75).abs() < 1e-6);
        assert!(codec.encode_tensor(&metres).allclose(&t, 1e-6, 1e-6, false));
        assert_eq!(codec.decode_rows(&t).len(), 1);
    }
}
