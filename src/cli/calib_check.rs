//! `mcmot calib-check`: whether a calibration fits its cameras (docs/real-cameras.md). One
//! contact sheet draws the ground grid every metre, the tracked area's outline and the world
//! axes projected into every camera, and each annotated foot against its reprojection; the
//! reprojection error is reported per camera in pixels.
use crate::dataset::reprojection::{foot_points, FootPoint, ReprojectionError};
use crate::dataset::{Dataset, FrameAnnotation, SceneConfig};
use crate::geometry::area_coverage::area_fraction_seen;
use crate::geometry::Camera;
use crate::viz::calibration_sheet::{calibration_sheet, CameraCheck};
use anyhow::{bail, Context, Result};
use image::RgbImage;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where `--scene NAME` looks for `NAME.toml`.
const SCENES_DIR: &str = "configs/scenes";
/// Shown where a dataset has no image for the frame drawn.
const MISSING_IMAGE_GREY: image::Rgb<u8> = image::Rgb([128, 128, 128]);

#[derive(clap::Args, Debug)]
pub struct CalibCheckArgs {
    /// Dataset root in the WILDTRACK layout: its calibration, images and annotations.
    #[arg(long, required_unless_present = "scene")]
    pub data: Option<PathBuf>,
    /// Scene config file, or the name of one in configs/scenes/ (e.g. `wildtrack`). With
    /// --data it replaces the dataset's own scene.toml; without, its calibration is checked
    /// on one --image per camera.
    #[arg(long)]
    pub scene: Option<String>,
    /// Without --data: one image per camera, `ID=PATH` (repeat for every camera).
    #[arg(long = "image", value_name = "ID=PATH", conflicts_with = "data")]
    pub images: Vec<String>,
    /// Annotated frames the error is measured on, spread evenly over the sequence; the sheet
    /// shows the first.
    #[arg(long, default_value_t = 10)]
    pub frames: usize,
    /// PNG file to write the contact sheet to.
    #[arg(long, default_value = "calib-check.png")]
    pub out: PathBuf,
    /// Width of each camera's tile, pixels.
    #[arg(long, default_value_t = 640)]
    pub tile_width: u32,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One camera's result.
#[derive(Debug, Serialize)]
pub struct CameraReport {
    /// Mean pixel distance between annotated feet and their reprojections; `null` where no
    /// annotated foot was measured.
    pub reprojection_px: Option<f64>,
    pub reprojection_median_px: Option<f64>,
    /// Annotated feet measured (boxes in view whose bottom the image border did not cut).
    pub feet: usize,
    /// Annotated feet whose ground position the calibration puts behind the camera.
    pub feet_behind_camera: usize,
    /// Share of the tracked area's ground that projects into the image.
    pub area_seen: f64,
}

#[derive(Debug, Serialize)]
pub struct CalibCheckReport {
    pub scene: String,
    /// Whether there were annotations to measure the error on.
    pub annotated: bool,
    /// The frames measured; the sheet shows the first.
    pub frames: Vec<u32>,
    /// Over every camera's feet.
    pub reprojection_px: Option<f64>,
    pub cameras: BTreeMap<String, CameraReport>,
    pub warnings: Vec<String>,
    pub sheet: PathBuf,
}

/// What is checked: the cameras, one image each, and the annotated frames to measure.
struct Inputs {
    scene: SceneConfig,
    cameras: Vec<Camera>,
    images: Vec<RgbImage>,
    frames: Vec<FrameAnnotation>,
}

pub fn run(args: CalibCheckArgs) -> Result<()> {
    if !(16..=4096).contains(&args.tile_width) {
        bail!(
            "field `--tile-width`: {} is not between 16 and 4096",
            args.tile_width
        );
    }
    if args.frames == 0 {
        bail!("field `--frames`: measure at least 1 frame");
    }
    let scene = args.scene.as_deref().map(scene_file);
    let inputs = match (&args.data, &scene) {
        (Some(data), _) => dataset_inputs(data, scene.as_deref(), args.frames)?,
        (None, Some(scene)) => image_inputs(scene, &args.images)?,
        (None, None) => {
            bail!("field `--data`: give a dataset, or --scene and one --image per camera")
        }
    };
    let report = check(&inputs, &args)?;
    for warning in &report.warnings {
        tracing::warn!("{warning}");
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

/// A scene config file, or `configs/scenes/NAME.toml` for a bare name.
fn scene_file(text: &str) -> PathBuf {
    let path = Path::new(text);
    let bare_name = path.extension().is_none() && path.components().count() == 1;
    if bare_name && !path.exists() {
        Path::new(SCENES_DIR).join(format!("{text}.toml"))
    } else {
        path.to_path_buf()
    }
}

fn dataset_inputs(data: &Path, scene: Option<&Path>, frames: usize) -> Result<Inputs> {
    let dataset = Dataset::open(data, scene)?;
    let frames = spread(&dataset.frames, frames);
    let shown = frames.first().map_or(0, |f| f.frame);
    let images = dataset
        .cameras
        .iter()
        .enumerate()
        .map(|(index, camera)| match dataset.image_path(shown, index) {
            Ok(path) => load_image(camera, &path, "--data"),
            Err(err) => {
                tracing::info!(camera = %camera.name, frame = shown, "no frame image ({err:#}); drawing on a grey canvas");
                Ok(RgbImage::from_pixel(camera.width, camera.height, MISSING_IMAGE_GREY))
            }
        })
        .collect::<Result<_>>()?;
    Ok(Inputs {
        scene: dataset.scene,
        cameras: dataset.cameras,
        images,
        frames,
    })
}

/// `n` of the frames, evenly spread from the first to the last.
fn spread(frames: &[FrameAnnotation], n: usize) -> Vec<FrameAnnotation> {
    if frames.len() <= n {
        return frames.to_vec();
    }
    if n == 1 {
        return frames[..1].to_vec();
    }
    (0..n)
        .map(|i| frames[i * (frames.len() - 1) / (n - 1)].clone())
        .collect()
}

fn image_inputs(scene_file: &Path, images: &[String]) -> Result<Inputs> {
    let scene = SceneConfig::read(scene_file)?;
    let cameras = scene.load_cameras(&scene.calibration_root()?)?;
    let mut paths: BTreeMap<&str, &Path> = BTreeMap::new();
    for entry in images {
        let Some((id, path)) = entry.split_once('=') else {
            bail!("field `--image`: `{entry}` is not ID=PATH (e.g. C1=frames/c1.png)");
        };
        if !cameras.iter().any(|c| c.name == id) {
            bail!(
                "field `--image`: no camera `{id}` in scene `{}` (it has {})",
                scene.name,
                scene.camera_ids().join(", ")
            );
        }
        if paths.insert(id, Path::new(path)).is_some() {
            bail!("field `--image`: camera `{id}` is given twice");
        }
    }
    let missing: Vec<&str> = cameras
        .iter()
        .map(|c| c.name.as_str())
        .filter(|id| !paths.contains_key(id))
        .collect();
    if !missing.is_empty() {
        bail!(
            "field `--image`: no image for camera {}; give one per camera of scene `{}` \
             (--image ID=PATH)",
            missing.join(", "),
            scene.name
        );
    }
    let images = cameras
        .iter()
        .map(|camera| load_image(camera, paths[camera.name.as_str()], "--image"))
        .collect::<Result<_>>()?;
    Ok(Inputs {
        scene,
        cameras,
        images,
        frames: Vec::new(),
    })
}

/// The image, which must have the size the camera is calibrated for.
fn load_image(camera: &Camera, path: &Path, field: &str) -> Result<RgbImage> {
    let image = image::open(path)
        .with_context(|| format!("field `{field}`: cannot decode {}", path.display()))?
        .to_rgb8();
    if image.dimensions() != (camera.width, camera.height) {
        bail!(
            "field `{field}`: camera {}'s image {} is {}x{}, its calibration is for {}x{}",
            camera.name,
            path.display(),
            image.width(),
            image.height(),
            camera.width,
            camera.height
        );
    }
    Ok(image)
}

fn check(inputs: &Inputs, args: &CalibCheckArgs) -> Result<CalibCheckReport> {
    let (grid, area) = (&inputs.scene.grid, &inputs.scene.area);
    let annotated = !inputs.frames.is_empty();
    let mut all_feet = Vec::new();
    let mut cameras = BTreeMap::new();
    let mut warnings = Vec::new();
    let mut checks = Vec::with_capacity(inputs.cameras.len());
    for (index, (camera, image)) in inputs.cameras.iter().zip(&inputs.images).enumerate() {
        let feet: Vec<FootPoint> = inputs
            .frames
            .iter()
            .flat_map(|frame| foot_points(frame, grid, camera, index))
            .collect();
        let error = ReprojectionError::of(&feet);
        let area_seen = area_fraction_seen(camera, area);
        warnings.extend(camera_warnings(camera, area_seen, &error));
        checks.push(CameraCheck {
            camera,
            image: image.clone(),
            title: tile_title(camera, annotated, area_seen, &error),
            // The sheet's image is of the first frame: only its feet are drawn.
            feet: inputs
                .frames
                .first()
                .map(|frame| foot_points(frame, grid, camera, index))
                .unwrap_or_default(),
        });
        cameras.insert(
            camera.name.clone(),
            CameraReport {
                reprojection_px: error.mean_px,
                reprojection_median_px: error.median_px,
                feet: error.feet,
                feet_behind_camera: error.behind_camera,
                area_seen,
            },
        );
        all_feet.extend(feet);
    }
    let overall = ReprojectionError::of(&all_feet);
    let caption = sheet_caption(inputs, &overall);
    calibration_sheet(&checks, area, args.tile_width, &caption)
        .save(&args.out)
        .with_context(|| format!("field `--out`: cannot write {}", args.out.display()))?;
    Ok(CalibCheckReport {
        scene: inputs.scene.name.clone(),
        annotated,
        frames: inputs.frames.iter().map(|f| f.frame).collect(),
        reprojection_px: overall.mean_px,
        cameras,
        warnings,
        sheet: args.out.clone(),
    })
}

fn camera_warnings(camera: &Camera, area_seen: f64, error: &ReprojectionError) -> Vec<String> {
    let mut warnings = Vec::new();
    if area_seen == 0.0 {
        warnings.push(format!(
            "camera {} sees none of the tracked area: it is aimed away from it, or its \
             calibration is for another world frame or other units",
            camera.name
        ));
    }
    if error.behind_camera > 0 {
        warnings.push(format!(
            "camera {}: {} annotated feet lie behind the camera by its calibration",
            camera.name, error.behind_camera
        ));
    }
    warnings
}

/// The camera id and its mean error, short enough for a tile's title (16 px a character).
fn tile_title(
    camera: &Camera,
    annotated: bool,
    area_seen: f64,
    error: &ReprojectionError,
) -> String {
    let id = &camera.name;
    if area_seen == 0.0 {
        return format!("{id}  SEES NONE OF THE AREA");
    }
    match error.mean_px {
        Some(mean) => format!("{id}  {mean:.1} px ({} feet)", error.feet),
        None if annotated => format!("{id}  no annotated feet"),
        None => format!("{id}  no annotations"),
    }
}

fn sheet_caption(inputs: &Inputs, overall: &ReprojectionError) -> String {
    let scene = &inputs.scene.name;
    match (inputs.frames.first(), overall.mean_px) {
        (Some(first), Some(mean)) => format!(
            "scene {scene}, frame {}: reprojection error {mean:.1} px mean over {} feet of {} frames",
            first.frame,
            overall.feet,
            inputs.frames.len()
        ),
        (Some(first), None) => {
            format!("scene {scene}, frame {}: no annotated foot to measure", first.frame)
        }
        (None, _) => format!("scene {scene}: no annotations, so no reprojection error"),
    }
}

fn print_table(report: &CalibCheckReport) {
    let px = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
    println!(
        "{:<8} {:>9} {:>6} {:>8} {:>10}",
        "camera", "area seen", "feet", "mean px", "median px"
    );
    for (id, camera) in &report.cameras {
        println!(
            "{id:<8} {:>8.0}% {:>6} {:>8} {:>10}",
            camera.area_seen * 100.0,
            camera.feet,
            px(camera.reprojection_px),
            px(camera.reprojection_median_px)
        );
    }
    if report.annotated {
        println!(
            "reprojection error over all cameras: {} px mean, on {} frames",
            px(report.reprojection_px),
            report.frames.len()
        );
    } else {
        println!(
            "no annotations: no reprojection error is measured; the sheet shows the ground \
             grid, the tracked area and the world axes only"
        );
    }
    println!("sheet: {}", report.sheet.display());
}
