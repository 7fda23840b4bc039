//! `mcmot synth`: render a synthetic dataset in the WILDTRACK format (docs/design.md §6).
use crate::dataset::SceneConfig;
use crate::synth::{
    random_rig, rendered_cameras, write_dataset, DomainRandomization, Randomization, RigSpec,
    SynthConfig,
};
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
    /// Render from a random camera rig of this seed in place of --scene's cameras: 3 to 8
    /// cameras at random positions, heights, orientations and focal lengths around an area of
    /// random size (written to the dataset's scene.toml and calibrations/).
    #[arg(long, conflicts_with_all = ["scene", "cameras"])]
    pub random_rig: Option<u64>,
    /// Domain randomization, comma-separated: `camera-response` (each camera its own white
    /// balance, exposure and tone curve), `lighting` (each site look its own light direction
    /// and strength), `textures` (striped, checked and logo shirts), `body-shapes`
    /// (proportions), or `all`.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub randomize: Vec<Randomization>,
    /// With --random-rig: exactly this many cameras.
    #[arg(long, requires = "random_rig")]
    pub rig_cameras: Option<usize>,
    /// With --random-rig: exactly this area, `WIDTHxDEPTH` in metres (e.g. `20x14`).
    #[arg(long, requires = "random_rig", value_parser = parse_area)]
    pub rig_area: Option<(f64, f64)>,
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
        domain: DomainRandomization::from_list(&args.randomize),
        ..SynthConfig::default()
    };
    config.validate()?;
    let (scene, cameras) = match args.random_rig {
        Some(rig_seed) => {
            let spec = RigSpec::default()
                .with_cameras(args.rig_cameras)
                .with_area(args.rig_area);
            let rig = random_rig(&spec, rig_seed, config.width, config.height)?;
            (rig.scene, rig.cameras)
        }
        None => {
            let mut scene = SceneConfig::read(&args.scene)?;
            if let Some(ids) = &args.cameras {
                scene = keep_cameras(scene, ids)?;
            }
            let cameras = rendered_cameras(&scene, config.width, config.height)?;
            (scene, cameras)
        }
    };
    let progress = ProgressBar::new(config.frames as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, {elapsed} (eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    progress.set_message(format!("synth {} cameras", cameras.len()));
    let frames = write_dataset(&scene, &cameras, &args.out, &config, &|| progress.inc(1))?;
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

/// `WIDTHxDEPTH` in metres, e.g. `20x14`.
fn parse_area(text: &str) -> Result<(f64, f64), String> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, d)| Some((w.trim().parse::<f64>().ok()?, d.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((w, d)) if w.is_finite() && d.is_finite() && w > 0.0 && d > 0.0 => Ok((w, d)),
        _ => Err(format!(
            "`{text}` is not WIDTHxDEPTH in metres with both positive, e.g. 20x14"
        )),
    }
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
