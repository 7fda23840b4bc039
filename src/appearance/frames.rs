//! One timestep's camera images as plain floats on the CPU, for sampling pixels at points
//! that the calibration projects.
use anyhow::{bail, Result};
use tch::{Device, Kind, Tensor};

/// One timestep's camera images as plain floats, for sampling pixels.
pub struct Frames {
    /// [V, 3, H, W] RGB in [0, 1], row-major.
    pixels: Vec<f32>,
    cameras: usize,
    height: usize,
    width: usize,
}

impl Frames {
    /// From the model's input tensor [V, 3, H, W] (RGB in [0, 1]), on any device.
    pub fn from_tensor(images: &Tensor) -> Result<Self> {
        let size = images.size();
        let &[cameras, 3, height, width] = size.as_slice() else {
            bail!("images: expected [cameras, 3, height, width], got {size:?}");
        };
        let flat = images
            .to_device(Device::Cpu)
            .to_kind(Kind::Float)
            .contiguous()
            .flatten(0, -1);
        Ok(Self {
            pixels: Vec::try_from(flat)?,
            cameras: cameras as usize,
            height: height as usize,
            width: width as usize,
        })
    }

    fn pixel(&self, camera: usize, row: usize, col: usize) -> [f32; 3] {
        let plane = self.height * self.width;
        let at = camera * 3 * plane + row * self.width + col;
        [
            self.pixels[at],
            self.pixels[at + plane],
            self.pixels[at + 2 * plane],
        ]
    }

    /// The colour of the pixel that contains image point (x, y); `None` outside the image.
    pub fn nearest(&self, camera: usize, x: f64, y: f64) -> Option<[f32; 3]> {
        let (col, row) = (x.floor(), y.floor());
        let inside =
            col >= 0.0 && row >= 0.0 && (col as usize) < self.width && (row as usize) < self.height;
        inside.then(|| self.pixel(camera, row as usize, col as usize))
    }

    /// The colour at image point (x, y), interpolated between the four nearest pixel centres
    /// (clamped at the border); `None` outside the image.
    pub fn bilinear(&self, camera: usize, x: f64, y: f64) -> Option<[f32; 3]> {
        if !(x >= 0.0 && y >= 0.0 && x < self.width as f64 && y < self.height as f64) {
            return None;
        }
        let (fx, fy) = ((x - 0.5).max(0.0), (y - 0.5).max(0.0));
        let (c0, r0) = (fx.floor() as usize, fy.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(self.width - 1), (r0 + 1).min(self.height - 1));
        let (wx, wy) = ((fx - c0 as f64) as f32, (fy - r0 as f64) as f32);
        let [a, b, c, d] =
            [(r0, c0), (r0, c1), (r1, c0), (r1, c1)].map(|(r, c)| self.pixel(camera, r, c));
        Some(std::array::from_fn(|k| {
            (1.0 - wy) * ((1.0 - wx) * a[k] + wx * b[k]) + wy * ((1.0 - wx) * c[k] + wx * d[k])
        }))
    }

    pub fn cameras(&self) -> usize {
        self.cameras
    }
}
