//! `mcmot perturb`: a copy of a dataset with seeded, per-camera image perturbations, dead
//! cameras or an imprecise calibration, for the robustness suite (`scripts/eval_suite.sh`).
use crate::perturb::{perturb_dataset, PerturbConfig, Range, REPORT_FILE};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct PerturbArgs {
    /// Dataset root in the WILDTRACK layout.
    #[arg(long)]
    pub data: PathBuf,
    /// Scene config; defaults to the dataset's own scene.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Output dataset directory; must be empty or absent.
    #[arg(long)]
    pub out: PathBuf,
    /// Random seed; each camera's draws derive from (seed, camera index).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Independent R, G, B gains per camera, each uniform in [LO, HI]: a colour cast.
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub channel_gain: Option<String>,
    /// One gain for all channels per camera, uniform in [LO, HI].
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub brightness: Option<String>,
    /// One gamma per camera, uniform in [LO, HI]: v -> v^gamma on values in [0, 1].
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub gamma: Option<String>,
    /// Gaussian sensor noise per pixel and channel, standard deviation in 0-255 units.
    #[arg(long, value_name = "SIGMA", allow_hyphen_values = true)]
    pub noise: Option<f64>,
    /// Gaussian blur, standard deviation in pixels.
    #[arg(long, value_name = "SIGMA", allow_hyphen_values = true)]
    pub blur: Option<f64>,
    /// Re-encode every image through JPEG at this quality (1-100); written back as PNG.
    #[arg(long, value_name = "QUALITY")]
    pub jpeg: Option<u32>,
    /// Replace this camera's images by black frames (repeat or comma-separate for several).
    #[arg(long = "drop-camera", value_name = "ID", value_delimiter = ',')]
    pub drop_camera: Vec<String>,
    /// Jitter each camera's written pose so that projections move by about this many pixels.
    #[arg(long, value_name = "PIXELS", allow_hyphen_values = true)]
    pub calibration_noise: Option<f64>,
    /// Leave this camera's image file out of one frame in `--absent-every` (repeat or
    /// comma-separate for several): a camera that drops frames.
    #[arg(long = "absent-camera", value_name = "ID", value_delimiter = ',')]
    pub absent_camera: Vec<String>,
    /// An absent camera misses every Nth frame of the sequence (3: a third of them).
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub absent_every: usize,
    /// Keep only every Nth frame, images and annotations: a client posting at 1/N the rate
    /// (track or replay it with `--frame-seconds`).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub frame_stride: usize,
}

impl PerturbArgs {
    pub fn config(&self) -> Result<PerturbConfig> {
        let range = |flag: &str, text: &Option<String>| {
            text.as_deref().map(|t| Range::parse(flag, t)).transpose()
        };
        let config = PerturbConfig {
            seed: self.seed,
            channel_gain: range("--channel-gain", &self.channel_gain)?,
            brightness: range("--brightness", &self.brightness)?,
            gamma: range("--gamma", &self.gamma)?,
            noise: self.noise,
            blur: self.blur,
            jpeg: self.jpeg,
            drop_cameras: self.drop_camera.clone(),
            calibration_noise: self.calibration_noise,
            absent_cameras: self.absent_camera.clone(),
            absent_every: self.absent_every,
            frame_stride: self.frame_stride,
        };
        config.validate()?;
        Ok(config)
    }
}

pub fn run(args: PerturbArgs) -> Result<()> {
    let config = args.config()?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let progress = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{msg} {pos} images, {elapsed}").expect("valid template"),
    );
    progress.set_message("perturb");
    let report = perturb_dataset(
        &args.data,
        args.scene.as_deref(),
        &args.out,
        &config,
        threads,
        &|| progress.inc(1),
    )?;
    progress.finish_and_clear();
    for camera in &report.cameras {
        tracing::info!(
            camera = %camera.id,
            channel_gain = ?camera.channel_gain,
            brightness = ?camera.brightness,
            gamma = ?camera.gamma,
            dropped = camera.dropped,
            calibration_shift_px = ?camera.calibration.as_ref().map(|j| j.mean_shift_px),
            "camera perturbed"
        );
    }
    tracing::info!(
        rewritten = report.images_rewritten,
        copied = report.images_copied,
        out = %args.out.display(),
        report = REPORT_FILE,
        "perturbed dataset written"
    );
    Ok(())
}
