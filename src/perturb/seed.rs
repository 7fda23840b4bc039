//! Where every random draw of `mcmot perturb` comes from: one independent ChaCha stream per
//! (seed, camera index, what is drawn, frame), so that a run is reproducible, each camera has
//! its own draws, and turning one perturbation on does not change the draws of another.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream draws; each has its own stream, so the draws of one do not depend on the
/// others being enabled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The three RGB gains of a camera (its colour cast).
    ChannelGain = 1,
    /// One gain for all channels of a camera.
    Brightness = 2,
    /// A camera's gamma.
    Gamma = 3,
    /// Sensor noise: one stream per camera and frame.
    Noise = 4,
    /// The jitter of a camera's calibration.
    Calibration = 5,
}

/// The stream of `what` for camera `camera` (its index in scene order) at `frame` (0 for the
/// per-camera draws that hold for every frame).
pub fn stream(seed: u64, camera: usize, what: Stream, frame: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    for (chunk, word) in key
        .chunks_exact_mut(8)
        .zip([seed, camera as u64, what as u64, frame])
    {
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}
