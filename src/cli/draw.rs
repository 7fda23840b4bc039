//! `mcmot draw`: one contact sheet of every camera at one frame, with the annotated boxes
//! and the projected cylinders of the 3D targets, labelled by person id.
use crate::dataset::Dataset;
use crate::viz::{contact_sheet, cylinder_outline, id_colour, LabeledBox, Tile};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

/// Shown where a frame has no image (e.g. MultiviewX's annotations without frames).
const MISSING_IMAGE_GREY: image::Rgb<u8> = image::Rgb([128, 128, 128]);

#[derive(clap::Args, Debug)]
pub struct DrawArgs {
    /// Dataset root in the WILDTRACK layout.
    pub dataset: PathBuf,
    /// Frame number as in the file names (e.g. 0, 5, … for WILDTRACK).
    #[arg(long)]
    pub frame: u32,
    /// PNG file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Scene config; defaults to the dataset's own scene.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Width of each camera's tile, pixels.
    #[arg(long, default_value_t = 640)]
    pub tile_width: u32,
}

pub fn run(args: DrawArgs) -> Result<()> {
    if !(16..=4096).contains(&args.tile_width) {
        bail!(
            "field `--tile-width`: {} is not between 16 and 4096",
            args.tile_width
        );
    }
    let dataset = Dataset::open(&args.dataset, args.scene.as_deref())?;
    let Some(frame) = dataset.frames.iter().find(|f| f.frame == args.frame) else {
        let range = match (dataset.frames.first(), dataset.frames.last()) {
            (Some(first), Some(last)) => format!("it has frames {} to {}", first.frame, last.frame),
            _ => "it has no annotated frames".to_string(),
        };
        bail!(
            "field `--frame`: no annotation for frame {} in {}; {range}",
            args.frame,
            args.dataset.display()
        );
    };
    let targets = dataset.targets(frame);
    let mut tiles = Vec::with_capacity(dataset.cameras.len());
    for (index, camera) in dataset.cameras.iter().enumerate() {
        let image = match dataset.load_image(frame.frame, index) {
            Ok(image) => image,
            Err(err) => {
                tracing::info!(camera = %camera.name, frame = frame.frame, "no frame image ({err:#}); drawing on a grey canvas");
                image::RgbImage::from_pixel(camera.width, camera.height, MISSING_IMAGE_GREY)
            }
        };
        let boxes = frame
            .persons
            .iter()
            .filter_map(|person| {
                let bbox = (*person.views.get(index)?)?;
                let colour = id_colour(person.person_id);
                Some(LabeledBox {
                    bbox,
                    label: person.person_id.to_string(),
                    colour,
                })
            })
            .collect();
        let polylines = targets
            .iter()
            .filter_map(|(id, cylinder)| cylinder_outline(cylinder, camera, id_colour(*id)))
            .flatten()
            .collect();
        tiles.push(Tile {
            title: camera.name.clone(),
            image,
            boxes,
            polylines,
        });
    }
    let sheet = contact_sheet(&tiles, args.tile_width);
    sheet
        .save(&args.out)
        .with_context(|| format!("field `--out`: cannot write {}", args.out.display()))?;
    tracing::info!(frame = frame.frame, cameras = tiles.len(), out = %args.out.display(), "contact sheet written");
    Ok(())
}
