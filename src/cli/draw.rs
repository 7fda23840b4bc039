//! `mcmot draw`: one contact sheet of every camera at one frame, with the annotated boxes
//! and the projected cylinders of the 3D targets, labelled by person id; or, with
//! `--tracks`, a tracker's cylinders projected the way the service projects them, labelled by
//! track id.
use crate::dataset::{Dataset, FrameAnnotation};
use crate::eval::bev_tracks::read_bev_tracks;
use crate::eval::dataset_eval::BEV_TRACKS_FILE;
use crate::geometry::{Camera, Cylinder};
use crate::viz::{contact_sheet, cylinder_outline, id_colour, LabeledBox, Polyline, Tile};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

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
    /// Draw a tracker's output instead of the annotations: a directory with the
    /// `tracks_bev.csv` that `mcmot track` / `mcmot replay` write.
    #[arg(long)]
    pub tracks: Option<PathBuf>,
}

/// What one tile shows: an id and its cylinder, plus the annotated box when there is one.
struct Overlay {
    boxes: Vec<LabeledBox>,
    polylines: Vec<Polyline>,
}

/// The annotated boxes of a camera and the outlines of the frame's 3D targets.
fn annotation_overlay(
    dataset: &Dataset,
    frame: &FrameAnnotation,
    targets: &[(i64, Cylinder)],
    index: usize,
) -> Overlay {
    let camera = &dataset.cameras[index];
    let boxes = frame
        .persons
        .iter()
        .filter_map(|person| {
            let bbox = (*person.views.get(index)?)?;
            Some(LabeledBox {
                bbox,
                label: person.person_id.to_string(),
                colour: id_colour(person.person_id),
            })
        })
        .collect();
    let polylines = targets
        .iter()
        .filter_map(|(id, cylinder)| cylinder_outline(cylinder, camera, id_colour(*id)))
        .flatten()
        .collect();
    Overlay { boxes, polylines }
}

/// Tracked cylinders with the box the service reports for this camera (the clipped
/// projection, where the visibility rule holds), labelled `T<id>`.
fn track_overlay(tracks: &[(i64, Cylinder)], camera: &Camera) -> Overlay {
    let visible: Vec<_> = tracks
        .iter()
        .filter_map(|(id, cylinder)| Some((*id, cylinder, cylinder.visible_box(camera)?)))
        .collect();
    Overlay {
        boxes: visible
            .iter()
            .map(|(id, _, bbox)| LabeledBox {
                bbox: *bbox,
                label: format!("T{id}"),
                colour: id_colour(*id),
            })
            .collect(),
        polylines: visible
            .iter()
            .filter_map(|(id, cylinder, _)| cylinder_outline(cylinder, camera, id_colour(*id)))
            .flatten()
            .collect(),
    }
}

/// The tracks of `frame` in `dir/tracks_bev.csv`.
fn frame_tracks(dir: &Path, frame: u32) -> Result<Vec<(i64, Cylinder)>> {
    let path = dir.join(BEV_TRACKS_FILE);
    let rows =
        read_bev_tracks(&path).with_context(|| format!("field `--tracks`: {}", path.display()))?;
    Ok(rows
        .into_iter()
        .filter(|row| row.frame == i64::from(frame))
        .map(|row| (row.id, row.cylinder))
        .collect())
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
    let tracks = match &args.tracks {
        Some(dir) => Some(frame_tracks(dir, frame.frame)?),
        None => None,
    };
    let mut tiles = Vec::with_capacity(dataset.cameras.len());
    for (index, camera) in dataset.cameras.iter().enumerate() {
        let image = match dataset.load_image(frame.frame, index) {
            Ok(image) => image,
            Err(err) => {
                tracing::info!(camera = %camera.name, frame = frame.frame, "no frame image ({err:#}); drawing on a grey canvas");
                image::RgbImage::from_pixel(camera.width, camera.height, MISSING_IMAGE_GREY)
            }
        };
        let Overlay { boxes, polylines } = match &tracks {
            Some(tracks) => track_overlay(tracks, camera),
            None => annotation_overlay(&dataset, frame, &targets, index),
        };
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
