//! The knobs of one synthetic render: length, seed, resolution, crowd size, timing.
use super::domain::DomainRandomization;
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
    /// silhouette survives occlusion (docs/design.md §6).
    pub min_visible_silhouette: f64,
    /// A new site look (ground, walls, props) every this many frames; one look when `None`.
    /// A model trained on one look learns that look: many make it learn people.
    pub backdrop_every: Option<usize>,
    /// Per-camera colour response, lighting, patterned clothing, body shapes; none by default.
    pub domain: DomainRandomization,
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
            backdrop_every: None,
            domain: DomainRandomization::default(),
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
        if self.backdrop_every == Some(0) {
            bail!("field `backdrop_every`: must be at least 1 frame");
        }
        if !(0.0..=1.0).contains(&self.min_visible_silhouette) {
            bail!("field `min_visible_silhouette`: must be in [0, 1]");
        }
        Ok(())
    }

    /// Which site look the `index`-th rendered frame has.
    pub fn backdrop_index(&self, index: usize) -> usize {
        self.backdrop_every.map_or(0, |every| index / every)
    }

    /// The dataset frame number of the `index`-th rendered frame.
    pub fn frame_number(&self, index: usize) -> u32 {
        index as u32 * self.frame_step
    }
}
