//! `mcmot perturb`: a copy of a dataset (annotations, calibrations, scene.toml unchanged) whose
//! camera images are rewritten with seeded, per-camera perturbations — colour casts,
//! brightness, gamma, sensor noise, blur, JPEG, dead cameras — or whose written calibration is
//! slightly wrong. Every draw comes from (seed, camera index) (`seed`), so a run is
//! reproducible; what was drawn is written to `perturbation.json` at the copy's root.
pub mod calibration_noise;
mod frame_selection;
pub mod photometric;
pub mod seed;

use crate::dataset::output_dir::ensure_empty_output;
use crate::dataset::wildtrack::{ANNOTATION_DIR, IMAGE_DIR};
use crate::dataset::Dataset;
use anyhow::{bail, Context, Result};
use calibration_noise::{write_jittered_calibration, Jitter};
use frame_selection::{copy_kept_annotations, FrameSelection};
use photometric::Photometric;
use rand::Rng;
use seed::{stream, Stream};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// What `perturb_dataset` writes at the copy's root: the options and every camera's draws.
pub const REPORT_FILE: &str = "perturbation.json";
const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// A closed interval a per-camera value is drawn from, uniformly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
}

impl Range {
    /// Parses `LO,HI`; errors name `field` (the flag).
    pub fn parse(field: &str, text: &str) -> Result<Self> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let [lo, hi] = parts.as_slice() else {
            bail!("field `{field}`: expected LO,HI (two numbers), got `{text}`");
        };
        let number = |s: &str| {
            s.parse::<f64>()
                .with_context(|| format!("field `{field}`: `{s}` is not a number"))
        };
        Ok(Self {
            lo: number(lo)?,
            hi: number(hi)?,
        })
    }

    fn validate(&self, field: &str, min: f64, min_inclusive: bool) -> Result<()> {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            bail!("field `{field}`: LO and HI must be finite numbers");
        }
        if self.lo > self.hi {
            bail!(
                "field `{field}`: LO {} is greater than HI {}",
                self.lo,
                self.hi
            );
        }
        let below = if min_inclusive {
            self.lo < min
        } else {
            self.lo <= min
        };
        if below {
            let bound = if min_inclusive { ">=" } else { ">" };
            bail!("field `{field}`: LO must be {bound} {min}, got {}", self.lo);
        }
        Ok(())
    }

    fn draw(&self, rng: &mut impl Rng) -> f64 {
        if self.lo == self.hi {
            self.lo
        } else {
            rng.random_range(self.lo..=self.hi)
        }
    }
}

/// The perturbations of one run; every one is off by default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerturbConfig {
    pub seed: u64,
    /// Independent R, G and B gains per camera: a colour cast, a white balance.
    pub channel_gain: Option<Range>,
    /// One gain for all channels per camera: exposure.
    pub brightness: Option<Range>,
    /// One gamma per camera: v ↦ v^gamma on values in [0, 1].
    pub gamma: Option<Range>,
    /// Gaussian sensor noise, standard deviation in 0–255 units, per pixel and channel.
    pub noise: Option<f64>,
    /// Gaussian blur, standard deviation in pixels.
    pub blur: Option<f64>,
    /// Re-encode every image through JPEG at this quality (1–100).
    pub jpeg: Option<u32>,
    /// Cameras whose images become black frames: dead cameras.
    pub drop_cameras: Vec<String>,
    /// Jitter each written calibration so that projections move by about this many pixels.
    pub calibration_noise: Option<f64>,
    /// Cameras whose image file is left out of one frame in `absent_every`: a camera that
    /// drops frames (the service and `mcmot track` track those frames from the others).
    pub absent_cameras: Vec<String>,
    /// An absent camera misses the frames at positions N−1, 2N−1, … of the sequence.
    pub absent_every: usize,
    /// Keep only every Nth frame (positions 0, N, 2N, …), images and annotations: a client
    /// that posts at 1/N of the rate (1: every frame).
    pub frame_stride: usize,
}

impl Default for PerturbConfig {
    /// No perturbation: every frame and camera copied as it is.
    fn default() -> Self {
        Self {
            seed: 0,
            channel_gain: None,
            brightness: None,
            gamma: None,
            noise: None,
            blur: None,
            jpeg: None,
            drop_cameras: Vec::new(),
            calibration_noise: None,
            absent_cameras: Vec::new(),
            absent_every: 3,
            frame_stride: 1,
        }
    }
}

impl PerturbConfig {
    /// Checks every option; errors name the flag.
    pub fn validate(&self) -> Result<()> {
        if let Some(r) = &self.channel_gain {
            r.validate("--channel-gain", 0.0, true)?;
        }
        if let Some(r) = &self.brightness {
            r.validate("--brightness", 0.0, true)?;
        }
        if let Some(r) = &self.gamma {
            r.validate("--gamma", 0.0, false)?;
        }
        for (field, value) in [
            ("--noise", self.noise),
            ("--blur", self.blur),
            ("--calibration-noise", self.calibration_noise),
        ] {
            if let Some(v) = value {
                if !(v.is_finite() && v >= 0.0) {
                    bail!("field `{field}`: must be a finite number >= 0, got {v}");
                }
            }
        }
        if let Some(blur) = self.blur {
            if blur > 100.0 {
                bail!("field `--blur`: sigma {blur} is more than 100 pixels");
            }
        }
        if let Some(q) = self.jpeg {
            if !(1..=100).contains(&q) {
                bail!("field `--jpeg`: quality must be in 1..=100, got {q}");
            }
        }
        for (field, value) in [
            ("--absent-every", self.absent_every),
            ("--frame-stride", self.frame_stride),
        ] {
            if !(1..=1000).contains(&value) {
                bail!("field `{field}`: must be in 1..=1000, got {value}");
            }
        }
        Ok(())
    }
}

/// What one camera drew, as written to `perturbation.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraDraw {
    pub id: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channel_gain: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub brightness: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    pub dropped: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Jitter>,
}

impl CameraDraw {
    /// The image transform of this camera under `config`.
    pub fn photometric(&self, config: &PerturbConfig) -> Photometric {
        let channel = self.channel_gain.unwrap_or([1.0; 3]);
        let brightness = self.brightness.unwrap_or(1.0);
        Photometric {
            blur: config.blur.filter(|&s| s > 0.0).map(|s| s as f32),
            gains: channel.map(|g| (g * brightness) as f32),
            gamma: self.gamma.map(|g| g as f32),
            noise: config.noise.filter(|&s| s > 0.0).map(|s| s as f32),
            jpeg: config.jpeg.map(|q| q as u8),
            black: self.dropped,
        }
    }
}

/// The record of one run.
#[derive(Debug, Clone, Serialize)]
pub struct PerturbReport {
    pub options: PerturbConfig,
    pub cameras: Vec<CameraDraw>,
    /// Images rewritten (the others were copied as they were).
    pub images_rewritten: usize,
    pub images_copied: usize,
}

/// Each camera's photometric draws (in scene order); calibrations are drawn separately.
pub fn draw_cameras(config: &PerturbConfig, camera_ids: &[String]) -> Vec<CameraDraw> {
    camera_ids
        .iter()
        .enumerate()
        .map(|(index, id)| {
            let draw = |what, range: &Option<Range>| {
                range.map(|r| r.draw(&mut stream(config.seed, index, what, 0)))
            };
            let channel_gain = config.channel_gain.map(|r| {
                let mut rng = stream(config.seed, index, Stream::ChannelGain, 0);
                [r.draw(&mut rng), r.draw(&mut rng), r.draw(&mut rng)]
            });
            CameraDraw {
                id: id.clone(),
                channel_gain,
                brightness: draw(Stream::Brightness, &config.brightness),
                gamma: draw(Stream::Gamma, &config.gamma),
                dropped: config.drop_cameras.contains(id),
                calibration: None,
            }
        })
        .collect()
}

/// Copies the dataset at `input` (its own scene.toml, or `scene`) to `out` (empty or absent)
/// with the perturbations of `config`, on `threads` workers; `on_image` is called once per
/// camera image written.
pub fn perturb_dataset(
    input: &Path,
    scene: Option<&Path>,
    out: &Path,
    config: &PerturbConfig,
    threads: usize,
    on_image: &(dyn Fn() + Sync),
) -> Result<PerturbReport> {
    config.validate()?;
    let dataset = Dataset::open(input, scene)?;
    let ids = dataset.scene.camera_ids();
    for (field, listed) in [
        ("--drop-camera", &config.drop_cameras),
        ("--absent-camera", &config.absent_cameras),
    ] {
        if let Some(id) = listed.iter().find(|id| !ids.contains(id)) {
            bail!(
                "field `{field}`: no camera `{id}` in the dataset (it has {})",
                ids.join(", ")
            );
        }
    }
    prepare_out(input, out)?;
    let image_root = input.join(IMAGE_DIR);
    let camera_dirs: Vec<PathBuf> = ids.iter().map(|id| image_root.join(id)).collect();
    let annotations = input.join(ANNOTATION_DIR);
    copy_tree(input, out, &|p| {
        camera_dirs.iter().any(|d| d == p) || (config.frame_stride > 1 && p == annotations)
    })?;
    let frames = FrameSelection::new(&dataset, config);
    if config.frame_stride > 1 {
        copy_kept_annotations(&annotations, &out.join(ANNOTATION_DIR), &frames)?;
    }

    let mut cameras = draw_cameras(config, &ids);
    if let Some(pixels) = config.calibration_noise {
        write_jittered_calibration(&dataset, out, pixels, config.seed, &mut cameras)?;
    }

    let jobs: Vec<ImageJob> = image_jobs(&camera_dirs, &ids, out)?
        .into_iter()
        .filter(|job| frames.writes(job, &ids, config))
        .collect();
    let transforms: Vec<Photometric> = cameras.iter().map(|c| c.photometric(config)).collect();
    let rewritten = AtomicUsize::new(0);
    parallel_for(jobs.len(), threads, |i| {
        let job = &jobs[i];
        if job.write(&transforms[job.camera], config.seed)? {
            rewritten.fetch_add(1, Ordering::Relaxed);
        }
        on_image();
        Ok(())
    })?;
    let images_rewritten = rewritten.into_inner();
    let report = PerturbReport {
        options: config.clone(),
        cameras,
        images_rewritten,
        images_copied: jobs.len() - images_rewritten,
    };
    let file = out.join(REPORT_FILE);
    std::fs::write(&file, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", file.display()))?;
    Ok(report)
}

/// One camera image to write under `target`, perturbed by its camera's transform.
struct ImageJob {
    camera: usize,
    path: PathBuf,
    target: PathBuf,
}

/// Every image under `camera_dirs` (camera `ids[i]`'s under `camera_dirs[i]`) as a job, its
/// camera's directory created under `out`; other files there are copied as they are.
fn image_jobs(camera_dirs: &[PathBuf], ids: &[String], out: &Path) -> Result<Vec<ImageJob>> {
    let mut jobs = Vec::new();
    for (index, dir) in camera_dirs.iter().enumerate() {
        if !dir.is_dir() {
            continue;
        }
        let target = out.join(IMAGE_DIR).join(&ids[index]);
        std::fs::create_dir_all(&target)
            .with_context(|| format!("cannot create {}", target.display()))?;
        for path in sorted_files(dir)? {
            let is_image = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
            let name = path
                .file_name()
                .context("a file without a name")?
                .to_owned();
            if is_image {
                jobs.push(ImageJob {
                    camera: index,
                    path,
                    target: target.clone(),
                });
            } else {
                std::fs::copy(&path, target.join(&name))
                    .with_context(|| format!("cannot copy {}", path.display()))?;
            }
        }
    }
    Ok(jobs)
}

impl ImageJob {
    /// Copies the image where `transform` changes nothing, else writes it perturbed (as PNG,
    /// its noise drawn from `seed`'s stream for this camera and frame); whether it did.
    fn write(&self, transform: &Photometric, seed: u64) -> Result<bool> {
        let path = &self.path;
        if transform.is_identity() {
            let to = self
                .target
                .join(path.file_name().expect("listed files have names"));
            std::fs::copy(path, &to).with_context(|| format!("cannot copy {}", path.display()))?;
            return Ok(false);
        }
        let image = image::open(path)
            .with_context(|| format!("cannot decode {}", path.display()))?
            .to_rgb8();
        let stem = path.file_stem().expect("listed files have names");
        let mut rng = stream(seed, self.camera, Stream::Noise, frame_key(stem));
        let perturbed = transform.apply(&image, &mut rng)?;
        let to = self.target.join(stem).with_extension("png");
        perturbed
            .save_with_format(&to, image::ImageFormat::Png)
            .with_context(|| format!("cannot write {}", to.display()))?;
        Ok(true)
    }
}

/// The noise stream of a frame: its number, or for a name that is not one a hash of it.
fn frame_key(stem: &std::ffi::OsStr) -> u64 {
    let text = stem.to_string_lossy();
    text.parse().unwrap_or_else(|_| {
        // FNV-1a, offset by 2^63 so that it does not collide with small frame numbers.
        let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        hash | (1 << 63)
    })
}

/// Creates `out`, refusing a non-empty one and one inside the input.
fn prepare_out(input: &Path, out: &Path) -> Result<()> {
    ensure_empty_output(out)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let (input, out_abs) = (input.canonicalize()?, out.canonicalize()?);
    if out_abs.starts_with(&input) {
        std::fs::remove_dir(out).ok();
        bail!(
            "field `--out`: {} is inside the input dataset {}",
            out.display(),
            input.display()
        );
    }
    Ok(())
}

/// Copies `from` into `to` recursively, leaving out the directories `skip` names.
fn copy_tree(from: &Path, to: &Path, skip: &dyn Fn(&Path) -> bool) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for path in sorted_entries(from)? {
        let target = to.join(path.file_name().context("an entry without a name")?);
        if path.is_dir() {
            if !skip(&path) {
                copy_tree(&path, &target, skip)?;
            }
        } else {
            std::fs::copy(&path, &target)
                .with_context(|| format!("cannot copy {}", path.display()))?;
        }
    }
    Ok(())
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut entries = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .map(|e| Ok(e?.path()))
        .collect::<Result<Vec<_>>>()?;
    entries.sort();
    Ok(entries)
}

fn sorted_files(dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(sorted_entries(dir)?
        .into_iter()
        .filter(|p| p.is_file())
        .collect())
}

/// `job(0..n)` on `threads` workers taking indices in turn; stops at the first error.
fn parallel_for(n: usize, threads: usize, job: impl Fn(usize) -> Result<()> + Sync) -> Result<()> {
    let next = AtomicUsize::new(0);
    let error = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, n.max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n || error.lock().expect("no worker panics holding it").is_some() {
                    break;
                }
                if let Err(e) = job(i) {
                    error
                        .lock()
                        .expect("no worker panics holding it")
                        .get_or_insert(e);
                    break;
                }
            });
        }
    });
    match error.into_inner().expect("workers are done") {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
