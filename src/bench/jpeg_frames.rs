//! The bench's rendered frames as a camera sends them: JPEG, not the renderer's PNG, so that
//! the decode and HTTP timings pay what a real client's frames cost.
use crate::dataset::wildtrack::read_rgb_image;
use crate::dataset::Dataset;
use anyhow::{Context, Result};
use image::codecs::jpeg::JpegEncoder;

/// A camera's usual quality.
const QUALITY: u8 = 90;

/// `dataset` with every image re-encoded as a JPEG beside it, the PNG removed; reopened.
pub fn as_jpegs(dataset: Dataset) -> Result<Dataset> {
    for frame in &dataset.frames {
        for camera in 0..dataset.cameras.len() {
            let png = dataset.image_path(frame.frame, camera)?;
            let image = read_rgb_image(&png)?;
            let jpeg = png.with_extension("jpg");
            let file = std::fs::File::create(&jpeg)
                .with_context(|| format!("cannot create {}", jpeg.display()))?;
            JpegEncoder::new_with_quality(std::io::BufWriter::new(file), QUALITY)
                .encode_image(&image)
                .with_context(|| format!("cannot encode {}", jpeg.display()))?;
            std::fs::remove_file(&png)
                .with_context(|| format!("cannot remove {}", png.display()))?;
        }
    }
    Dataset::open(&dataset.root, None)
}
