//! Small text labels in the 8×8 bitmap font of the IBM PC (ASCII only; others print as `?`).
use image::{Rgb, RgbImage};

const GLYPH: u32 = 8;
/// Label padding around the text, pixels.
const PADDING: u32 = 1;

/// Width in pixels of `text` at `scale` (1 = 8 px per character).
pub fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * GLYPH * scale
}

/// Draws `text` with its top-left corner at (x, y), clipped to the image.
pub fn draw_text(image: &mut RgbImage, x: i64, y: i64, text: &str, colour: Rgb<u8>, scale: u32) {
    for (i, ch) in text.chars().enumerate() {
        let code = if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        let left = x + (i as u32 * GLYPH * scale) as i64;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..GLYPH {
                // Bit 0 is the leftmost pixel of a row.
                if bits & (1 << col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = left + (col * scale + dx) as i64;
                        let py = y + (row as u32 * scale + dy) as i64;
                        if (0..image.width() as i64).contains(&px)
                            && (0..image.height() as i64).contains(&py)
                        {
                            image.put_pixel(px as u32, py as u32, colour);
                        }
                    }
                }
            }
        }
    }
}

/// Text on a filled box of `background`, in black or white, whichever reads better on it.
pub fn draw_label(
    image: &mut RgbImage,
    x: i64,
    y: i64,
    text: &str,
    background: Rgb<u8>,
    scale: u32,
) {
    let (w, h) = (
        text_width(text, scale) + 2 * PADDING,
        GLYPH * scale + 2 * PADDING,
    );
    for py in y.max(0)..(y + h as i64).min(image.height() as i64) {
        for px in x.max(0)..(x + w as i64).min(image.width() as i64) {
            image.put_pixel(px as u32, py as u32, background);
        }
    }
    let [r, g, b] = background.0.map(|c| c as f32);
    let luminance = 0.299 * r + 0.587 * g + 0.114 * b;
    let ink = if luminance > 140.0 {
        Rgb([0, 0, 0])
    } else {
        Rgb([255, 255, 255])
    };
    draw_text(
        image,
        x + PADDING as i64,
        y + PADDING as i64,
        text,
        ink,
        scale,
    );
}

/// The height of a label drawn by `draw_label` at `scale`.
pub fn label_height(scale: u32) -> u32 {
    GLYPH * scale + 2 * PADDING
}
