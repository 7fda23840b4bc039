//! The bounds of one session, however it arrives: created from a request's cameras and area,
//! or restored from a snapshot (a checksum is no signature). Each caller words its refusal.
use super::config::ServeConfig;
use crate::dataset::Area;

#[derive(Debug, Clone, Copy)]
pub struct SessionLimits {
    pub max_cameras: usize,
    pub max_image_pixels: u64,
    pub max_area_m: f64,
}

impl SessionLimits {
    pub fn of(config: &ServeConfig) -> Self {
        Self {
            max_cameras: config.max_cameras,
            max_image_pixels: config.max_image_pixels,
            max_area_m: config.max_area_m,
        }
    }

    pub fn too_many_cameras(&self, cameras: usize) -> bool {
        cameras > self.max_cameras
    }

    /// A `width`x`height` camera image's pixels, when they are more than one may have.
    pub fn excess_pixels(&self, width: u32, height: u32) -> Option<u64> {
        let pixels = u64::from(width) * u64::from(height);
        (pixels > self.max_image_pixels).then_some(pixels)
    }

    /// The area's longer side in metres, when it is longer than a session's may be (or is
    /// not finite).
    pub fn excess_side(&self, area: &Area) -> Option<f64> {
        let side = area.width().max(area.depth());
        (!(side.is_finite() && side <= self.max_area_m)).then_some(side)
    }
}
