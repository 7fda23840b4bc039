//! The feature cache (docs/training.md, "Training on cached features"): the frozen part of the
//! model (backbone and lift onto the ground) run once over a dataset's frames, for several
//! renders of each, and kept on disk in f16. Training the parts downstream of the lift reads
//! it instead of running the backbone: a step costs a fraction of a whole-model step.
//!
//! Render 0 is the frames as the dataset has them; every later render draws one geometric
//! augmentation for the whole sequence (cameras left out, calibration noise: what a rig
//! keeps from one step to the next) and photometric augmentation per frame and camera, all
//! from its recorded seed. A cache file is keyed by the backbone's weights, the lift's
//! config, the dataset and the render; a file whose key differs from what the run expects is
//! refused, naming what differs.
use super::augment::AugmentConfig;
use super::sample_view::draw_view;
use crate::dataset::{Dataset, Split};
use crate::model::bev::BevSamplingGrid;
use crate::model::colour_lift::{colour_grid, lift_colours};
use crate::model::config::{BackboneConfig, ViewPooling};
use crate::model::mcmot::Mcmot;
use crate::model::scene::{SceneCache, SceneGeometry};
use crate::preprocess::{camera_indices, scene_geometry, to_model_input};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tch::{Kind, Tensor};

/// Metadata key of a cache file's JSON key.
const KEY: &str = "mcmot_feature_cache";

/// What a cache file's features depend on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CacheKey {
    /// SHA-256 of the backbone's tensors (names and fp32 bytes).
    pub backbone_sha256: String,
    /// The model config's parts the lift depends on.
    pub lift: LiftKey,
    /// SHA-256 of the dataset's calibrations and annotations.
    pub dataset_sha256: String,
    pub render: RenderKey,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiftKey {
    pub image_size: [u32; 2],
    pub backbone: BackboneConfig,
    pub heights: Vec<f64>,
    pub cell_size: f64,
    pub view_pooling: ViewPooling,
    /// Heights of the lifted colours (`colour_lift.rs`), none when the cache has none.
    pub colour_heights: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RenderKey {
    pub index: u64,
    pub seed: u64,
    /// The augmentation drawn from (none for render 0).
    pub augment: AugmentConfig,
    /// The dataset's cameras the render keeps, by index.
    pub cameras: Vec<usize>,
}

/// One render of a dataset's frames, read back.
pub struct CachedRender {
    pub key: CacheKey,
    /// [N, Z·P, rows, columns] f16.
    pub lifted: Tensor,
    /// [N, 3·Z', rows, columns] f16: the lifted colours, when the key has colour heights.
    pub colours: Option<Tensor>,
    /// Row of each frame in `lifted`.
    pub rows: HashMap<u32, i64>,
}

impl CachedRender {
    /// Frame `frame`'s lifted features [1, Z·P, rows, columns] and colours in fp32.
    pub fn frame(&self, frame: u32) -> Option<(Tensor, Option<Tensor>)> {
        let row = *self.rows.get(&frame)?;
        let at = |t: &Tensor| t.get(row).unsqueeze(0).to_kind(Kind::Float);
        Some((at(&self.lifted), self.colours.as_ref().map(at)))
    }
}

/// The key's fields that depend on the model, the colour heights and the dataset, not on the
/// render.
pub fn expected_key(
    model: &Mcmot,
    dataset: &Dataset,
    colour_heights: &[f64],
) -> Result<(String, LiftKey, String)> {
    let config = model.config();
    let bev = config
        .bev
        .as_ref()
        .context("feature caches are for `bev` models")?;
    Ok((
        backbone_sha256(model),
        LiftKey {
            image_size: config.image_size,
            backbone: config.backbone.clone(),
            heights: bev.heights.clone(),
            cell_size: bev.cell_size,
            view_pooling: bev.view_pooling,
            colour_heights: colour_heights.to_vec(),
        },
        dataset_sha256(dataset),
    ))
}

fn backbone_sha256(model: &Mcmot) -> String {
    let mut variables: Vec<_> = model
        .var_store()
        .variables()
        .into_iter()
        .filter(|(name, _)| name.starts_with("backbone."))
        .collect();
    variables.sort_by(|a, b| a.0.cmp(&b.0));
    let mut hasher = Sha256::new();
    for (name, tensor) in variables {
        let t = tensor.to_kind(Kind::Float).contiguous();
        let mut bytes = vec![0u8; t.numel() * 4];
        t.copy_data_u8(&mut bytes, t.numel());
        hasher.update(name.as_bytes());
        hasher.update(&bytes);
    }
    hex(&hasher.finalize())
}

fn dataset_sha256(dataset: &Dataset) -> String {
    let mut hasher = Sha256::new();
    hasher.update(format!("{:?}", dataset.cameras).as_bytes());
    hasher.update(format!("{:?}", dataset.frames).as_bytes());
    hex(&hasher.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The path of render `index` in cache directory `dir`.
pub fn render_path(dir: &Path, index: u64) -> PathBuf {
    dir.join(format!("render-{index}.safetensors"))
}

/// How `write_cache` renders.
pub struct CacheRecipe<'a> {
    pub renders: u64,
    /// Renders 1 and up.
    pub augment: &'a AugmentConfig,
    /// Render r draws from `seed + r`.
    pub seed: u64,
    /// Heights of the colours lifted beside the features (none: no colours).
    pub colour_heights: &'a [f64],
}

/// Writes `recipe.renders` renders of every frame of `dataset` into `dir` (render 0 as the
/// dataset has it, the rest augmented).
pub fn write_cache(
    model: &Mcmot,
    dataset: &Dataset,
    dir: &Path,
    recipe: &CacheRecipe<'_>,
    progress: bool,
) -> Result<Vec<PathBuf>> {
    let CacheRecipe {
        renders,
        augment,
        seed,
        colour_heights,
    } = *recipe;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (backbone_sha256, lift, dataset_sha256) = expected_key(model, dataset, colour_heights)?;
    let all = camera_indices(dataset, None)?;
    let frames = dataset.split(Split::All);
    let bar = if progress {
        ProgressBar::new(frames.len() as u64 * renders).with_style(
            ProgressStyle::with_template("caching {bar:40} {pos}/{len} frames {per_sec} eta {eta}")
                .expect("a valid template"),
        )
    } else {
        ProgressBar::hidden()
    };
    let mut written = Vec::new();
    for index in 0..renders {
        let render_seed = seed + index;
        let mut rng = ChaCha8Rng::seed_from_u64(render_seed);
        let augment = if index == 0 {
            AugmentConfig::default()
        } else {
            augment.clone()
        };
        let geometry = scene_geometry(dataset, &all)?;
        let view = draw_view(&augment, &geometry.cameras, &dataset.scene.area, &mut rng)?;
        let cameras: Vec<usize> = view.positions.iter().map(|&p| all[p]).collect();
        let scene = SceneGeometry::with_camera_slots(
            view.cameras,
            dataset.scene.area,
            cameras.iter().map(|&i| i as i64).collect(),
        )?;
        let cache = model.prepare(&scene)?;
        let bev = cache
            .bev
            .as_ref()
            .context("a `bev` model's scene has a grid")?;
        let colour_grid = (!colour_heights.is_empty()).then(|| {
            colour_grid(
                &cache.cameras,
                bev.bev,
                colour_heights,
                cache.image_hw,
                model.device(),
            )
        });
        let (lifted, colours) = lift_frames(
            model,
            dataset,
            &cameras,
            &cache,
            colour_grid.as_ref(),
            &augment,
            &mut rng,
            &bar,
        )?;
        let key = CacheKey {
            backbone_sha256: backbone_sha256.clone(),
            lift: lift.clone(),
            dataset_sha256: dataset_sha256.clone(),
            render: RenderKey {
                index,
                seed: render_seed,
                augment,
                cameras,
            },
        };
        let frame_numbers: Vec<i64> = frames.iter().map(|f| i64::from(f.frame)).collect();
        let path = render_path(dir, index);
        write_render(&path, &key, &lifted, colours.as_ref(), &frame_numbers)?;
        written.push(path);
    }
    bar.finish_and_clear();
    Ok(written)
}

/// A tensor's f16 bytes and shape, for a safetensors view.
fn half_bytes(tensor: &Tensor) -> (Vec<u8>, Vec<usize>) {
    let tensor = tensor.to_kind(Kind::Half).contiguous();
    let mut bytes = vec![0u8; tensor.numel() * 2];
    tensor.copy_data_u8(&mut bytes, tensor.numel());
    (bytes, tensor.size().iter().map(|&s| s as usize).collect())
}

/// Every frame of `dataset` through `augment` (drawing from `rng`) and the lift: the
/// features [N, Z·P, rows, columns] and, with a colour grid, the colours, in f16.
#[allow(clippy::too_many_arguments)]
fn lift_frames(
    model: &Mcmot,
    dataset: &Dataset,
    cameras: &[usize],
    cache: &SceneCache,
    colour_grid: Option<&BevSamplingGrid>,
    augment: &AugmentConfig,
    rng: &mut ChaCha8Rng,
    bar: &ProgressBar,
) -> Result<(Tensor, Option<Tensor>)> {
    let [width, height] = model.config().image_size;
    let frames = dataset.split(Split::All);
    let mut lifted = Vec::with_capacity(frames.len());
    let mut colours = Vec::with_capacity(frames.len());
    for frame in frames {
        let images = cameras
            .iter()
            .map(|&c| dataset.load_image(frame.frame, c))
            .collect::<Result<Vec<_>>>()?;
        let input = augment.apply(&to_model_input(&images, width, height)?, rng)?;
        let features = tch::no_grad(|| model.lift(&input, cache))?;
        lifted.push(features.to_kind(Kind::Half));
        if let Some(grid) = colour_grid {
            colours.push(lift_colours(&input, grid).to_kind(Kind::Half));
        }
        bar.inc(1);
    }
    let colours = (!colours.is_empty()).then(|| Tensor::cat(&colours, 0));
    Ok((Tensor::cat(&lifted, 0), colours))
}

fn write_render(
    path: &Path,
    key: &CacheKey,
    lifted: &Tensor,
    colours: Option<&Tensor>,
    frames: &[i64],
) -> Result<()> {
    let (lifted_bytes, lifted_shape) = half_bytes(lifted);
    let colours = colours.map(half_bytes);
    let frame_bytes: Vec<u8> = frames.iter().flat_map(|f| f.to_le_bytes()).collect();
    let mut views = vec![
        (
            "lifted",
            TensorView::new(Dtype::F16, lifted_shape, &lifted_bytes)?,
        ),
        (
            "frames",
            TensorView::new(Dtype::I64, vec![frames.len()], &frame_bytes)?,
        ),
    ];
    if let Some((bytes, shape)) = &colours {
        views.push((
            "colours",
            TensorView::new(Dtype::F16, shape.clone(), bytes)?,
        ));
    }
    let metadata = HashMap::from([(KEY.to_string(), serde_json::to_string(key)?)]);
    safetensors::serialize_to_file(views, &Some(metadata), path)
        .with_context(|| format!("writing feature cache {}", path.display()))
}

/// What makes a cache `key` stale for the expected backbone, lift and dataset digests.
fn stale_fields(
    key: &CacheKey,
    backbone: &str,
    lift: &LiftKey,
    data: &str,
    dataset: &Dataset,
) -> Vec<String> {
    let mut stale = Vec::new();
    if key.backbone_sha256 != backbone {
        stale.push(format!(
            "the backbone's weights differ (cache {}…, model {}…)",
            &key.backbone_sha256[..12.min(key.backbone_sha256.len())],
            &backbone[..12]
        ));
    }
    if key.lift != *lift {
        stale.push(format!(
            "the lift's config differs (cache {:?}, model {lift:?})",
            key.lift
        ));
    }
    if key.dataset_sha256 != data {
        stale.push(format!(
            "the dataset {} differs from the one cached (its calibrations or annotations)",
            dataset.root.display()
        ));
    }
    stale
}

/// Reads render file `path`, refusing it unless its key matches `model` (its colour heights
/// included) and `dataset`.
pub fn read_render(path: &Path, model: &Mcmot, dataset: &Dataset) -> Result<CachedRender> {
    let bytes =
        std::fs::read(path).with_context(|| format!("reading feature cache {}", path.display()))?;
    let (_, metadata) = SafeTensors::read_metadata(&bytes)
        .with_context(|| format!("{} is not a safetensors file", path.display()))?;
    let key_json = metadata
        .metadata()
        .as_ref()
        .and_then(|m| m.get(KEY))
        .with_context(|| {
            format!(
                "{}: not a feature cache (no `{KEY}` metadata)",
                path.display()
            )
        })?;
    let key: CacheKey = serde_json::from_str(key_json)
        .with_context(|| format!("{}: malformed cache key", path.display()))?;
    let colour_heights = model
        .config()
        .bev
        .as_ref()
        .and_then(|bev| bev.association.as_ref())
        .map_or(Vec::new(), |a| a.colour_heights.clone());
    let (backbone, lift, data) = expected_key(model, dataset, &colour_heights)?;
    let stale = stale_fields(&key, &backbone, &lift, &data, dataset);
    if !stale.is_empty() {
        bail!(
            "feature cache {} is stale: {}; run `mcmot cache-features` again",
            path.display(),
            stale.join("; ")
        );
    }
    let file = SafeTensors::deserialize(&bytes)
        .with_context(|| format!("{} is not a safetensors file", path.display()))?;
    let half = |view: TensorView<'_>| {
        let shape: Vec<i64> = view.shape().iter().map(|&s| s as i64).collect();
        Tensor::f_from_data_size(view.data(), &shape, Kind::Half)
    };
    let lifted = half(
        file.tensor("lifted")
            .with_context(|| format!("{}: no `lifted` tensor", path.display()))?,
    )?;
    let colours = file.tensor("colours").ok().map(half).transpose()?;
    let frames = file
        .tensor("frames")
        .with_context(|| format!("{}: no `frames` tensor", path.display()))?;
    let rows = frames
        .data()
        .chunks(8)
        .enumerate()
        .map(|(row, b)| {
            let frame = i64::from_le_bytes(b.try_into().expect("8 bytes"));
            (frame as u32, row as i64)
        })
        .collect();
    Ok(CachedRender {
        key,
        lifted,
        colours,
        rows,
    })
}
