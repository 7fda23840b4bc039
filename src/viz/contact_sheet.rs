//! One picture of every camera: each tile is a camera image scaled to a common width, with
//! its overlays drawn at the tile's resolution (crisp lines, legible labels) and its title.
use super::overlay::{LabeledBox, Polyline};
use super::text::draw_label;
use image::imageops::{resize, FilterType};
use image::{Rgb, RgbImage};

const GAP: u32 = 4;
const SHEET_BACKGROUND: Rgb<u8> = Rgb([32, 32, 32]);
const TITLE_BACKGROUND: Rgb<u8> = Rgb([0, 0, 0]);
/// Titles at twice the label size.
const TITLE_SCALE: u32 = 2;
const LABEL_SCALE: u32 = 1;

/// One camera's picture and what to draw over it, in the image's own pixel coordinates.
#[derive(Debug, Clone)]
pub struct Tile {
    pub title: String,
    pub image: RgbImage,
    pub boxes: Vec<LabeledBox>,
    pub polylines: Vec<Polyline>,
}

/// Lays the tiles out row by row in a near-square grid, each scaled to `tile_width` pixels
/// wide (heights follow each image's aspect ratio; rows are as tall as their tallest tile).
pub fn contact_sheet(tiles: &[Tile], tile_width: u32) -> RgbImage {
    let columns = (tiles.len() as f64).sqrt().ceil().max(1.0) as usize;
    let rendered: Vec<RgbImage> = tiles
        .iter()
        .map(|tile| render_tile(tile, tile_width))
        .collect();
    let row_heights: Vec<u32> = rendered
        .chunks(columns)
        .map(|row| row.iter().map(|t| t.height()).max().unwrap_or(0))
        .collect();
    let width = GAP + columns as u32 * (tile_width + GAP);
    let height = GAP + row_heights.iter().map(|h| h + GAP).sum::<u32>();
    let mut sheet = RgbImage::from_pixel(width, height.max(GAP), SHEET_BACKGROUND);
    let mut top = GAP;
    for (row, row_height) in rendered.chunks(columns).zip(&row_heights) {
        for (column, tile) in row.iter().enumerate() {
            let left = GAP + column as u32 * (tile_width + GAP);
            image::imageops::replace(&mut sheet, tile, left as i64, top as i64);
        }
        top += row_height + GAP;
    }
    sheet
}

fn render_tile(tile: &Tile, tile_width: u32) -> RgbImage {
    let scale = tile_width as f64 / tile.image.width().max(1) as f64;
    let tile_height = ((tile.image.height() as f64 * scale).round() as u32).max(1);
    let mut canvas = resize(&tile.image, tile_width, tile_height, FilterType::Triangle);
    for polyline in &tile.polylines {
        polyline.draw(&mut canvas, scale);
    }
    for labeled in &tile.boxes {
        labeled.draw(&mut canvas, scale, LABEL_SCALE);
    }
    draw_label(
        &mut canvas,
        0,
        0,
        &tile.title,
        TITLE_BACKGROUND,
        TITLE_SCALE,
    );
    canvas
}
