//! Distinct, stable colours for ids: the same id always gets the same colour.
use image::Rgb;

/// Golden-ratio hue steps keep consecutive ids far apart on the colour wheel.
const GOLDEN_RATIO_CONJUGATE: f64 = 0.618_033_988_749_895;

pub fn id_colour(id: i64) -> Rgb<u8> {
    let hue = (id as f64 * GOLDEN_RATIO_CONJUGATE).rem_euclid(1.0);
    // Bright and saturated so it stands out on grey ground and dark clothes alike.
    let (s, v) = (0.85, 1.0);
    let sector = (hue * 6.0).floor();
    let f = hue * 6.0 - sector;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match sector as i32 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    Rgb([r, g, b].map(|c| (c * 255.0).round() as u8))
}
