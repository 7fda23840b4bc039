//! Domain randomization (`mcmot synth --randomize ...`): what real sites and cameras differ in
//! and one rendered site does not — each camera's colour response and exposure, the light's
//! direction and strength, patterned clothing, body proportions. Each draws from its own
//! random stream, so a dataset without it is the same, byte for byte, as before it existed.
use super::appearance::{Appearance, BodyShape, Pattern};
use crate::perturb::photometric::Photometric;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const RESPONSE_STREAM: u64 = 0x7265_7370_6f6e_7365;
const LIGHT_STREAM: u64 = 0x6c69_6768_745f_6469;
const STYLE_STREAM: u64 = 0x7374_796c_655f_6964;
/// Spreads consecutive indices over the seed space.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// One randomization `--randomize` can switch on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Randomization {
    /// Every camera its own white balance (channel gains 0.8–1.2), exposure (0.75–1.25) and
    /// tone curve (gamma 0.8–1.25), for the whole sequence.
    CameraResponse,
    /// Every site look its own light: direction, and strength from flat to strongly sided,
    /// with the shadows cast away from it.
    Lighting,
    /// Shirts with stripes, pinstripes, checks or a chest logo in a second colour.
    Textures,
    /// Body proportions: leg length, leg, torso and head widths.
    BodyShapes,
    /// All of the above.
    All,
}

/// Which randomizations a render applies; none by default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DomainRandomization {
    pub camera_response: bool,
    pub lighting: bool,
    pub textures: bool,
    pub body_shapes: bool,
}

impl DomainRandomization {
    pub fn from_list(list: &[Randomization]) -> Self {
        let on = |r| list.contains(&r) || list.contains(&Randomization::All);
        Self {
            camera_response: on(Randomization::CameraResponse),
            lighting: on(Randomization::Lighting),
            textures: on(Randomization::Textures),
            body_shapes: on(Randomization::BodyShapes),
        }
    }

    /// Camera `camera`'s response for the sequence of `seed` (the identity when off).
    pub fn camera_response(&self, seed: u64, camera: usize) -> Photometric {
        if !self.camera_response {
            return Photometric::default();
        }
        let mut rng = stream(seed, RESPONSE_STREAM, camera as u64);
        let exposure = rng.random_range(0.75..=1.25f32);
        Photometric {
            gains: [(); 3].map(|_| exposure * rng.random_range(0.8..=1.2f32)),
            gamma: Some(rng.random_range(0.8..=1.25)),
            ..Photometric::default()
        }
    }

    /// The light of site look `look` (frontal, as without randomization, when off).
    pub fn light(&self, seed: u64, look: usize) -> Light {
        if !self.lighting {
            return Light::FRONTAL;
        }
        let mut rng = stream(seed, LIGHT_STREAM, look as u64);
        Light {
            azimuth: rng.random_range(0.0..std::f64::consts::TAU),
            strength: rng.random_range(0.3..=0.9),
        }
    }

    /// Person `id`'s appearance with the pattern and shape of its own stream.
    pub fn style(&self, seed: u64, id: i64, appearance: Appearance) -> Appearance {
        let mut rng = stream(seed, STYLE_STREAM, id as u64);
        Appearance {
            pattern: if self.textures {
                Pattern::sample(&mut rng)
            } else {
                appearance.pattern
            },
            shape: if self.body_shapes {
                BodyShape::sample(&mut rng)
            } else {
                appearance.shape
            },
            ..appearance
        }
    }

    pub fn restyles_people(&self) -> bool {
        self.textures || self.body_shapes
    }
}

fn stream(seed: u64, stream: u64, index: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ stream.wrapping_add(index.wrapping_mul(GOLDEN)))
}

/// A directional light over the site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Where the light comes from, world bearing in radians (0: from +x).
    pub azimuth: f64,
    /// 0: the flat frontal shading of an unrandomized render; 1: fully sided.
    pub strength: f32,
}

impl Light {
    pub const FRONTAL: Self = Self {
        azimuth: 0.0,
        strength: 0.0,
    };

    /// The horizontal unit vector pointing towards the light.
    pub fn direction(&self) -> [f64; 2] {
        [self.azimuth.cos(), self.azimuth.sin()]
    }
}
