//! DCT-scaled JPEG decoding (src/preprocess/scaled_decode.rs): a full-HD frame for a 480×270
//! input decodes at 1/4 and, resized, equals a full decode plus the same resize within a mean
//! absolute difference of 2 grey levels.
use image::codecs::jpeg::JpegEncoder;
use image::{GrayImage, ImageFormat, Rgb, RgbImage};
use mcmot::preprocess::scaled_decode::decode_jpeg_at_least;
use mcmot::preprocess::{decode_for_model, resize_for_model};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A camera-like frame: a lit floor (a smooth gradient), people-sized blocks of clothing
/// colours with soft edges, and sensor noise.
fn scene(width: u32, height: u32) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let people: Vec<(f64, f64, [f64; 3])> = (0..12)
        .map(|_| {
            let colour = [0, 1, 2].map(|_| rng.random_range(20.0..235.0));
            (
                rng.random_range(0.05..0.95),
                rng.random_range(0.3..0.8),
                colour,
            )
        })
        .collect();
    RgbImage::from_fn(width, height, |x, y| {
        let (u, v) = (
            f64::from(x) / f64::from(width),
            f64::from(y) / f64::from(height),
        );
        let mut pixel = [90.0 + 80.0 * v, 100.0 + 60.0 * u, 110.0 + 40.0 * (u * v)];
        for &(px, py, colour) in &people {
            // A 0.04 × 0.3 figure with a 2 px soft rim at full HD.
            let dx = ((u - px).abs() - 0.02) * f64::from(width);
            let dy = ((v - py).abs() - 0.15) * f64::from(height);
            let inside = (1.0 - dx.max(dy) / 2.0).clamp(0.0, 1.0);
            for c in 0..3 {
                pixel[c] = pixel[c] * (1.0 - inside) + colour[c] * inside;
            }
        }
        Rgb(pixel.map(|p| (p + rng.random_range(-4.0..4.0)).clamp(0.0, 255.0) as u8))
    })
}

fn jpeg(image: &RgbImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    JpegEncoder::new_with_quality(&mut bytes, 90)
        .encode_image(image)
        .unwrap();
    bytes
}

fn mean_abs_difference(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let total: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| u64::from(x.abs_diff(y)))
        .sum();
    total as f64 / a.as_raw().len() as f64
}

#[test]
fn a_full_hd_jpeg_decoded_at_a_quarter_equals_a_full_decode_and_resize() {
    let bytes = jpeg(&scene(1920, 1080));
    let quarter = decode_jpeg_at_least(&bytes, 480, 270).expect("1/4 covers 480x270");
    assert_eq!(quarter.dimensions(), (480, 270), "decoded at 1/4");
    let scaled = decode_for_model(&bytes, ImageFormat::Jpeg, 480, 270).unwrap();
    let full = image::load_from_memory_with_format(&bytes, ImageFormat::Jpeg)
        .unwrap()
        .into_rgb8();
    let reference = resize_for_model(&full, 480, 270).unwrap();
    let mad = mean_abs_difference(&scaled, &reference);
    assert!(mad <= 2.0, "mean absolute difference {mad:.2} grey levels");

    // Between powers of two: 3/8 (720x405) is the smallest that covers 640x360.
    let half = decode_for_model(&bytes, ImageFormat::Jpeg, 640, 360).unwrap();
    assert_eq!(half.dimensions(), (640, 360));
    let mad = mean_abs_difference(&half, &resize_for_model(&full, 640, 360).unwrap());
    assert!(mad <= 2.0, "at 640x360: {mad:.2}");
}

#[test]
fn a_jpeg_that_only_full_size_covers_is_left_to_the_full_decoder() {
    let bytes = jpeg(&scene(480, 270));
    assert!(decode_jpeg_at_least(&bytes, 480, 270).is_none());
    let image = decode_for_model(&bytes, ImageFormat::Jpeg, 480, 270).unwrap();
    let full = image::load_from_memory_with_format(&bytes, ImageFormat::Jpeg)
        .unwrap()
        .into_rgb8();
    assert_eq!(image, full, "the image crate's own decode, unresized");
}

#[test]
fn a_grey_jpeg_decodes_to_equal_channels() {
    let grey = GrayImage::from_fn(1920, 1080, |x, y| image::Luma([((x + y) / 12 % 256) as u8]));
    let mut bytes = Vec::new();
    JpegEncoder::new_with_quality(&mut bytes, 90)
        .encode_image(&grey)
        .unwrap();
    let image = decode_jpeg_at_least(&bytes, 480, 270).expect("1/4 covers 480x270");
    assert_eq!(image.dimensions(), (480, 270));
    assert!(image.pixels().all(|p| p[0] == p[1] && p[1] == p[2]));
}

#[test]
fn a_broken_jpeg_is_an_error_not_a_panic() {
    let mut bytes = jpeg(&scene(1920, 1080));
    bytes.truncate(600);
    assert!(decode_for_model(&bytes, ImageFormat::Jpeg, 480, 270).is_err());
    assert!(decode_for_model(b"\xFF\xD8 not a jpeg", ImageFormat::Jpeg, 480, 270).is_err());
}
