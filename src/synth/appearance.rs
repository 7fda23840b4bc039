//! What a synthetic person looks like: clothing and skin colours, the pattern of the shirt,
//! the body's proportions, and the bands (legs, torso, face, hair) it is drawn as inside its
//! cylinder.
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
/// The head is never wider than a real head.
const MAX_HEAD_RADIUS: f64 = 0.12;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    pub trousers: Colour,
    pub shirt: Colour,
    pub skin: Colour,
    pub hair: Colour,
    /// What is printed or woven on the shirt.
    pub pattern: Pattern,
    pub shape: BodyShape,
}

/// A shirt's pattern, in a second colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pattern {
    Plain,
    /// Horizontal stripes: `count` of the second colour.
    Stripes {
        colour: Colour,
        count: u32,
    },
    /// Vertical stripes across the silhouette.
    Pinstripes {
        colour: Colour,
        count: u32,
    },
    /// A checkerboard of `count` rows.
    Checks {
        colour: Colour,
        count: u32,
    },
    /// A patch on the chest.
    Logo {
        colour: Colour,
    },
}

/// Proportions of a body inside its cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyShape {
    /// Band boundaries as fractions of the person's height.
    pub hip: f64,
    pub shoulder: f64,
    pub brow: f64,
    /// Legs together, as a fraction of the cylinder's radius.
    pub leg_width: f64,
    /// The torso, as a fraction of the cylinder's radius.
    pub torso_width: f64,
    pub head_width: f64,
}

impl BodyShape {
    /// Everyone's shape without `--randomize body-shapes`.
    pub const STANDARD: Self = Self {
        hip: 0.47,
        shoulder: 0.83,
        brow: 0.95,
        leg_width: 0.85,
        torso_width: 1.0,
        head_width: 0.5,
    };

    /// A body a little shorter- or longer-legged, slimmer or broader than the standard.
    pub fn sample(rng: &mut impl Rng) -> Self {
        Self {
            hip: rng.random_range(0.43..=0.52),
            shoulder: rng.random_range(0.80..=0.86),
            brow: rng.random_range(0.93..=0.96),
            leg_width: rng.random_range(0.65..=0.95),
            torso_width: rng.random_range(0.8..=1.0),
            head_width: rng.random_range(0.4..=0.6),
        }
    }
}

/// How a band is filled across its silhouette.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fill {
    Solid,
    /// `columns` vertical strips across the silhouette; odd ones (after `phase`) in `colour`.
    Columns {
        colour: Colour,
        columns: u32,
        phase: u32,
    },
    /// The middle third across the silhouette in `colour`.
    Patch {
        colour: Colour,
    },
}

/// A horizontal slice of a person, drawn as a coloured upright cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    pub z_bottom: f64,
    pub z_top: f64,
    pub radius: f64,
    pub colour: Colour,
    pub fill: Fill,
}

impl Band {
    /// The colour at `across` (0 at the silhouette's left edge, 1 at its right).
    pub fn colour_at(&self, across: f32) -> Colour {
        match self.fill {
            Fill::Solid => self.colour,
            Fill::Columns {
                colour,
                columns,
                phase,
            } => {
                let column = (across.clamp(0.0, 0.999) * columns as f32) as u32;
                if (column + phase) % 2 == 1 {
                    colour
                } else {
                    self.colour
                }
            }
            Fill::Patch { colour } => {
                if (1.0 / 3.0..=2.0 / 3.0).contains(&across) {
                    colour
                } else {
                    self.colour
                }
            }
        }
    }
}

impl Pattern {
    /// Plain a quarter of the time, else one of the patterns in a contrasting colour.
    pub fn sample(rng: &mut impl Rng) -> Self {
        let colour = hsv_to_rgb(
            rng.random::<f32>(),
            0.2 + 0.7 * rng.random::<f32>(),
            0.15 + 0.8 * rng.random::<f32>(),
        );
        let count = rng.random_range(2..=5);
        match rng.random_range(0..5) {
            0 => Self::Plain,
            1 => Self::Stripes { colour, count },
            2 => Self::Pinstripes { colour, count },
            3 => Self::Checks { colour, count },
            _ => Self::Logo { colour },
        }
    }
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
            pattern: Pattern::Plain,
            shape: BodyShape::STANDARD,
        }
    }

    /// The bands of a person standing in `cylinder`, bottom to top; all lie inside it.
    pub fn bands(&self, cylinder: &Cylinder) -> Vec<Band> {
        let h = cylinder.height;
        let shape = &self.shape;
        let head = (shape.head_width * cylinder.radius).min(MAX_HEAD_RADIUS);
        let torso = shape.torso_width * cylinder.radius;
        let band = |from: f64, to: f64, radius: f64, colour: Colour, fill: Fill| Band {
            z_bottom: from * h,
            z_top: to * h,
            radius,
            colour,
            fill,
        };
        let mut bands = vec![band(
            0.0,
            shape.hip,
            shape.leg_width * cylinder.radius,
            self.trousers,
            Fill::Solid,
        )];
        let (hip, shoulder) = (shape.hip, shape.shoulder);
        let rows = |count: u32| {
            let step = (shoulder - hip) / (2 * count) as f64;
            (0..2 * count)
                .map(move |row| (row, hip + row as f64 * step, hip + (row + 1) as f64 * step))
        };
        match self.pattern {
            Pattern::Plain => bands.push(band(hip, shoulder, torso, self.shirt, Fill::Solid)),
            Pattern::Stripes { colour, count } => bands.extend(rows(count).map(|(row, a, b)| {
                let stripe = if row % 2 == 1 { colour } else { self.shirt };
                band(a, b, torso, stripe, Fill::Solid)
            })),
            Pattern::Pinstripes { colour, count } => {
                let fill = Fill::Columns {
                    colour,
                    columns: 2 * count + 1,
                    phase: 0,
                };
                bands.push(band(hip, shoulder, torso, self.shirt, fill));
            }
            Pattern::Checks { colour, count } => bands.extend(rows(count).map(|(row, a, b)| {
                let fill = Fill::Columns {
                    colour,
                    columns: 2 * count + 1,
                    phase: row % 2,
                };
                band(a, b, torso, self.shirt, fill)
            })),
            Pattern::Logo { colour } => {
                let (low, high) = (hip + 0.5 * (shoulder - hip), hip + 0.8 * (shoulder - hip));
                bands.push(band(hip, low, torso, self.shirt, Fill::Solid));
                bands.push(band(low, high, torso, self.shirt, Fill::Patch { colour }));
                bands.push(band(high, shoulder, torso, self.shirt, Fill::Solid));
            }
        }
        bands.push(band(shoulder, shape.brow, head, self.skin, Fill::Solid));
        bands.push(band(shape.brow, 1.0, head, self.hair, Fill::Solid));
        bands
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
