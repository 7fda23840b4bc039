//! The geometric half of training augmentation: which of the run's cameras one sample sees,
//! and the slightly wrong calibrations the model is given for them, as any real rig's
//! calibration is (`[augment]`'s `calibration_noise_px`, `leave_out_probability`,
//! `max_left_out`). The images and the targets stay the renderer's; the targets keep only the
//! people some kept camera sees.
use super::augment::AugmentConfig;
use crate::dataset::Area;
use crate::geometry::Camera;
use crate::perturb::calibration_noise::jitter_camera;
use anyhow::Result;
use rand::seq::index::sample;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One sample's cameras.
#[derive(Debug, Clone)]
pub struct SampleView {
    /// Positions in the run's camera list of the cameras kept, in order.
    pub positions: Vec<usize>,
    /// Their calibrations as the model is given them.
    pub cameras: Vec<Camera>,
}

/// Draws a view of `cameras` (the run's, at the dataset's image size) over `area`.
pub fn draw_view(
    config: &AugmentConfig,
    cameras: &[Camera],
    area: &Area,
    rng: &mut ChaCha8Rng,
) -> Result<SampleView> {
    let mut positions: Vec<usize> = (0..cameras.len()).collect();
    if cameras.len() > 1 && rng.random::<f64>() < config.leave_out_probability {
        let most = config.max_left_out.min(cameras.len() - 1);
        let left_out = rng.random_range(1..=most);
        let mut kept = sample(rng, cameras.len(), cameras.len() - left_out).into_vec();
        kept.sort_unstable();
        positions = kept;
    }
    let [lo, hi] = config.calibration_noise_px;
    let cameras = positions
        .iter()
        .map(|&p| {
            if hi <= 0.0 {
                return Ok(cameras[p].clone());
            }
            let pixels = if lo == hi {
                lo
            } else {
                rng.random_range(lo..=hi)
            };
            Ok(jitter_camera(&cameras[p], area, pixels, rng)?.0)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(SampleView { positions, cameras })
}
