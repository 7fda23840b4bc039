//! What a synthetic person looks like: clothing and skin colours, and the body bands
//! (legs, torso, face, hair) it is drawn as inside its cylinder.
use crate::geometry::Cylinder;
use rand::Rng;

pub type Colour = [f32; 3];

const TROUSERS: [Colour; 8] = [
    [0.12, 0.12, 0.15],
    [0.16, 0.20, 0.35],
    [0.25, 0.25, 0.27],
    [0.35, 0.28, 0.20],
    [0.60, 0.55, 0.43],
    [0.08, 0.08, 0.08],
    [0.28, 0.35, 0.50],
    [0.45, 0.15, 0.15],
];
const SKIN: [Colour; 5] = [
    [0.96, 0.80, 0.69],
    [0.88, 0.67, 0.52],
    [0.76, 0.55, 0.40],
    [0.55, 0.37, 0.25],
    [0.36, 0.24, 0.16],
];
const HAIR: [Colour; 5] = [
    [0.07, 0.05, 0.04],
    [0.22, 0.14, 0.08],
    [0.45, 0.30, 0.15],
    [0.75, 0.62, 0.40],
    [0.55, 0.55, 0.55],
];
/// Band boundaries as fractions of the person's height.
const HIP: f64 = 0.47;
const SHOULDER: f64 = 0.83;
const BROW: f64 = 0.95;
/// Legs together are a little narrower than the shoulders.
const LEG_WIDTH: f64 = 0.85;
/// The head is far narrower than the body cylinder, but never wider than a real head.
const HEAD_WIDTH: f64 = 0.5;
const MAX_HEAD_RADIUS: f64 = 0.12;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    pub trousers: Colour,
    pub shirt: Colour,
    pub skin: Colour,
    pub hair: Colour,
}

/// A horizontal slice of a person, drawn as a coloured upright cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    pub z_bottom: f64,
    pub z_top: f64,
    pub radius: f64,
    pub colour: Colour,
}

impl Appearance {
    pub fn sample(rng: &mut impl Rng) -> Self {
        let trousers = pick(rng, &TROUSERS);
        let skin = pick(rng, &SKIN);
        let hair = pick(rng, &HAIR);
        let shirt = hsv_to_rgb(
            rng.random::<f32>(),
            0.15 + 0.7 * rng.random::<f32>(),
            0.3 + 0.65 * rng.random::<f32>(),
        );
        Self {
            trousers,
            shirt,
            skin,
            hair,
        }
    }

    /// The bands of a person standing in `cylinder`, bottom to top; all lie inside it.
    pub fn bands(&self, cylinder: &Cylinder) -> [Band; 4] {
        let h = cylinder.height;
        let head = (HEAD_WIDTH * cylinder.radius).min(MAX_HEAD_RADIUS);
        let band = |from: f64, to: f64, radius: f64, colour: Colour| Band {
            z_bottom: from * h,
            z_top: to * h,
            radius,
            colour,
        };
        [
            band(0.0, HIP, LEG_WIDTH * cylinder.radius, self.trousers),
            band(HIP, SHOULDER, cylinder.radius, self.shirt),
            band(SHOULDER, BROW, head, self.skin),
            band(BROW, 1.0, head, self.hair),
        ]
    }
}

/// A palette entry, a little brighter or darker so no two people look exactly alike.
fn pick(rng: &mut impl Rng, palette: &[Colour]) -> Colour {
    let base = palette[rng.random_range(0..palette.len())];
    let jitter = 0.85 + 0.3 * rng.random::<f32>();
    base.map(|c| (c * jitter).min(1.0))
}

fn hsv_to_rgb(hue: f32, saturation: f32, value: f32) -> Colour {
    let sector = (hue * 6.0).floor();
    let f = hue * 6.0 - sector;
    let (p, q, t) = (
        value * (1.0 - saturation),
        value * (1.0 - f * saturation),
        value * (1.0 - (1.0 - f) * saturation),
    );
    match sector as i32 % 6 {
        0 => [value, t, p],
        1 => [q, value, p],
        2 => [p, value, t],
        3 => [p, q, value],
        4 => [t, p, value],
        _ => [value, p, q],
    }
}
