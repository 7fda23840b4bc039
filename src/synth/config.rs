//! The knobs of one synthetic render: length, seed, resolution, crowd size, timing.
use anyhow::{bail, Result};

/// Avoidance is quadratic in the crowd size; beyond this a render would crawl.
pub const MAX_PEOPLE: usize = 1000;
/// WILDTRACK numbers its frames 0, 5, 10, … (every fifth frame of a 10 fps video at 2 fps).
pub const WILDTRACK_FRAME_STEP: u32 = 5;

#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    /// Number of timesteps to render.
    pub frames: usize,
    pub seed: u64,
    /// Rendered image size; the written calibration is scaled to it.
    pub width: u32,
    pub height: u32,
    /// How many people the crowd keeps walking at once.
    pub people: usize,
    /// Seconds between two rendered frames.
    pub frame_interval: f64,
    /// Increment of the frame number between two rendered frames.
    pub frame_step: u32,
    /// A box is annotated in a view only if at least this share of the person's in-image
    /// silhouette survives occlusion (DESIGN.md §6).
    pub min_visible_silhouette: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            frames: 400,
            seed: 0,
            width: 480,
            height: 270,
            people: 20,
            frame_interval: 0.5,
            frame_step: WILDTRACK_FRAME_STEP,
            min_visible_silhouette: 0.1,
        }
    }
}

impl SynthConfig {
    pub fn validate(&self) -> Result<()> {
        if self.frames == 0 {
            bail!("field `frames`: must be at least 1");
        }
        if self.width < 16 || self.height < 16 || self.width > 8192 || self.height > 8192 {
            bail!(
                "fields `width`/`height`: {}x{} is not an image size between 16 and 8192",
                self.width,
                self.height
            );
        }
        if self.people > MAX_PEOPLE {
            bail!("field `people`: {} is more than {MAX_PEOPLE}", self.people);
        }
        if !(self.frame_interval.is_finite() && self.frame_interval > 0.0) {
            bail!("field `frame_interval`: must be a positive number of seconds");
        }
        if self.frame_step == 0 {
            bail!("field `frame_step`: must be at least 1");
        }
        if u32::try_from(self.frames)
            .ok()
            .and_then(|n| n.checked_mul(self.frame_step))
            .is_none()
        {
            bail!(
                "field `frames`: {} frames overflow the frame numbers",
                self.frames
            );
        }
        if !(0.0..=1.0).contains(&self.min_visible_silhouette) {
            bail!("field `min_visible_silhouette`: must be in [0, 1]");
        }
        Ok(())
    }

    /// The dataset frame number of the `index`-th rendered frame.
    pub fn frame_number(&self, index: usize) -> u32 {
        index as u32 * self.frame_step
    }
}
