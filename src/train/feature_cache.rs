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
use crate::model::config::{BackboneConfig, ViewPooling};
use crate::model::mcmot::Mcmot;
use crate::model::scene::SceneGeometry;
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
    /// Row of each frame in `lifted`.
    pub rows: HashMap<u32, i64>,
}

impl CachedRender {
    /// Frame `frame`'s lifted features [1, Z·P, rows, columns] in fp32.
    pub fn frame(&self, frame: u32) -> Option<Tensor> {
        let row = *self.rows.get(&frame)?;
        Some(self.lifted.get(row).unsqueeze(0).to_kind(Kind::Float))
    }
}

/// The key's fields that depend on the model and the dataset, not on the render.
pub fn expected_key(model: &Mcmot, dataset: &Dataset) -> Result<(String, LiftKey, String)> {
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

/// Writes `renders` renders of every frame of `dataset` into `dir` (render 0 as the
/// dataset has it, the rest augmented by `augment` from `seed + index`).
pub fn write_cache(
    model: &Mcmot,
    dataset: &Dataset,
    dir: &Path,
    renders: u64,
    augment: &AugmentConfig,
    seed: u64,
    progress: bool,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (backbone_sha256, lift, dataset_sha256) = expected_key(model, dataset)?;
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
    let [width, height] = model.config().image_size;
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
        let mut lifted = Vec::with_capacity(frames.len());
        for frame in frames {
            let images = cameras
                .iter()
                .map(|&c| dataset.load_image(frame.frame, c))
                .collect::<Result<Vec<_>>>()?;
            let input = augment.apply(&to_model_input(&images, width, height)?, &mut rng)?;
            let features = tch::no_grad(|| model.lift(&input, &cache))?;
            lifted.push(features.to_kind(Kind::Half));
            bar.inc(1);
        }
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
        write_render(&path, &key, &Tensor::cat(&lifted, 0), &frame_numbers)?;
        written.push(path);
    }
    bar.finish_and_clear();
    Ok(written)
}

fn write_render(path: &Path, key: &CacheKey, lifted: &Tensor, frames: &[i64]) -> Result<()> {
    let lifted = lifted.to_kind(Kind::Half).contiguous();
    let mut lifted_bytes = vec![0u8; lifted.numel() * 2];
    lifted.copy_data_u8(&mut lifted_bytes, lifted.numel());
    let frame_bytes: Vec<u8> = frames.iter().flat_map(|f| f.to_le_bytes()).collect();
    let shape: Vec<usize> = lifted.size().iter().map(|&s| s as usize).collect();
    let views = vec![
        ("lifted", TensorView::new(Dtype::F16, shape, &lifted_bytes)?),
        (
            "frames",
            TensorView::new(Dtype::I64, vec![frames.len()], &frame_bytes)?,
        ),
    ];
    let metadata = HashMap::from([(KEY.to_string(), serde_json::to_string(key)?)]);
    safetensors::serialize_to_file(views, &Some(metadata), path)
        .with_context(|| format!("writing feature cache {}", path.display()))
}

/// Reads render file `path`, refusing it unless its key matches `model` and `dataset`.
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
    let (backbone, lift, data) = expected_key(model, dataset)?;
    let mut stale = Vec::new();
    if key.backbone_sha256 != backbone {
        stale.push(format!(
            "the backbone's weights differ (cache {}…, model {}…)",
            &key.backbone_sha256[..12],
            &backbone[..12]
        ));
    }
    if key.lift != lift {
        stale.push(format!(
            "the lift's config differs (cache {:?}, model {:?})",
            key.lift, lift
        ));
    }
    if key.dataset_sha256 != data {
        stale.push(format!(
            "the dataset {} differs from the one cached (its calibrations or annotations)",
            dataset.root.display()
        ));
    }
    if !stale.is_empty() {
        bail!(
            "feature cache {} is stale: {}; run `mcmot cache-features` again",
            path.display(),
            stale.join("; ")
        );
    }
    let file = SafeTensors::deserialize(&bytes)
        .with_context(|| format!("{} is not a safetensors file", path.display()))?;
    let view = file
        .tensor("lifted")
        .with_context(|| format!("{}: no `lifted` tensor", path.display()))?;
    let shape: Vec<i64> = view.shape().iter().map(|&s| s as i64).collect();
    let lifted = Tensor::f_from_data_size(view.data(), &shape, Kind::Half)?;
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
    Ok(CachedRender { key, lifted, rows })
}
