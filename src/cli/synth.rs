//! `mcmot synth`: render a synthetic dataset in the WILDTRACK format (docs/design.md §6).
use crate::dataset::output_dir::ensure_empty_output;
use crate::dataset::SceneConfig;
use crate::synth::{generate, SynthConfig};
use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Scene config with the calibrations to render from.
    #[arg(long, default_value = "configs/scenes/wildtrack.toml")]
    pub scene: PathBuf,
    /// Output dataset directory; must be empty or absent.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of frames (timesteps) to render.
    #[arg(long, default_value_t = 400)]
    pub frames: usize,
    /// Random seed; the same seed gives the same dataset, byte for byte.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Rendered image width; the written calibration is scaled to it.
    #[arg(long, default_value_t = 480)]
    pub width: u32,
    /// Rendered image height.
    #[arg(long, default_value_t = 270)]
    pub height: u32,
    /// How many people walk in the scene at once.
    #[arg(long, default_value_t = 20)]
    pub people: usize,
    /// Seconds between frames.
    #[arg(long, default_value_t = 0.5)]
    pub frame_interval: f64,
    /// A new site look (ground, walls, props) every N frames, so that one sequence trains a
    /// model on many sites; one look for the whole sequence by default.
    #[arg(long)]
    pub backdrop_every: Option<usize>,
    /// Keep only these cameras (ids, comma-separated, e.g. `C1,C5`), in scene order.
    #[arg(long, value_delimiter = ',')]
    pub cameras: Option<Vec<String>>,
}

pub fn run(args: SynthArgs) -> Result<()> {
    let config = SynthConfig {
        frames: args.frames,
        seed: args.seed,
        width: args.width,
        height: args.height,
        people: args.people,
        frame_interval: args.frame_interval,
        backdrop_every: args.backdrop_every,
        ..SynthConfig::default()
    };
    config.validate()?;
    let mut scene = SceneConfig::read(&args.scene)?;
    if let Some(ids) = &args.cameras {
        scene = keep_cameras(scene, ids)?;
    }
    let cameras: Vec<_> = scene
        .load_cameras(&scene.calibration_root()?)?
        .iter()
        .map(|c| c.scaled_to(config.width, config.height))
        .collect();
    ensure_empty_output(&args.out)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let progress = ProgressBar::new(config.frames as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, {elapsed} (eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    progress.set_message(format!("synth {} cameras", cameras.len()));
    let frames = generate(&scene, &cameras, &args.out, &config, threads, &|| {
        progress.inc(1)
    })?;
    progress.finish();
    let people: std::collections::BTreeSet<i64> = frames
        .iter()
        .flat_map(|f| f.people.iter().map(|p| p.id))
        .collect();
    tracing::info!(
        frames = frames.len(),
        cameras = cameras.len(),
        identities = people.len(),
        out = %args.out.display(),
        "synthetic dataset written"
    );
    Ok(())
}

/// The scene restricted to the cameras named, kept in scene order.
fn keep_cameras(mut scene: SceneConfig, ids: &[String]) -> Result<SceneConfig> {
    if ids.is_empty() {
        bail!("field `--cameras`: name at least one camera");
    }
    for id in ids {
        if !scene.cameras.iter().any(|c| &c.id == id) {
            bail!(
                "field `--cameras`: no camera `{id}` in scene `{}` (it has {})",
                scene.name,
                scene.camera_ids().join(", ")
            );
        }
    }
    scene.cameras.retain(|c| ids.contains(&c.id));
    Ok(scene)
}
