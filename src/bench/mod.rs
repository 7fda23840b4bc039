//! `mcmot bench`: our model step against the same model in PyTorch eager mode and
//! against the machine's matmul peak, the service's decode cost, and the end-to-end HTTP
//! latency and throughput, all measured in one run on the same machine and threads.
pub mod decode_cost;
pub mod http_load;
pub mod interleaved;
pub mod jpeg_frames;
pub mod matmul_peak;
pub mod model_step;
pub mod precision_quality;
pub mod pytorch_reference;
pub mod report;
pub mod server_process;
pub mod suite_quality;
pub mod timing;

use crate::dataset::{Dataset, SceneConfig};
use crate::model::checkpoint;
use crate::model::config::{Architecture, ModelConfig};
use crate::model::mcmot::Mcmot;
use crate::model::precision::bf16_is_native;
use crate::model::scene::SceneGeometry;
use crate::preprocess::scene_geometry;
use crate::preprocess::to_model_input;
use crate::synth::{rendered_cameras, write_dataset, SynthConfig};
use anyhow::{bail, Context, Result};
use http_load::HttpLoad;
use interleaved::Variants;
use model_step::{ModelStep, StepInputs};
use precision_quality::PrecisionQuality;
use report::{BenchReport, Measurements, StudentMeasurements};
use std::path::{Path, PathBuf};
use tch::Kind;

/// The rendered sequence every timing uses.
const SERVED_SEED: u64 = 8;
/// Frames and seed of the held-out sequence tracked in both precisions (the demo's seed).
const QUALITY_FRAMES: usize = 40;
const QUALITY_SEED: u64 = 9001;

/// Sessions posting at once in the throughput run (`timesteps_per_s_8`).
pub const CONCURRENT_SESSIONS: usize = 8;

/// What to measure, and how long.
#[derive(Debug, Clone)]
pub struct BenchPlan {
    /// The served model: a checkpoint, or a seeded random init of `config` (speed does not
    /// depend on the weights).
    pub model: Option<PathBuf>,
    /// A distilled student of `model` (`mcmot distill`), timed beside it.
    pub student: Option<PathBuf>,
    /// `scripts/eval_suite.sh`'s suite.json of `model`, one per seed set.
    pub suites: Vec<PathBuf>,
    /// The student's, on the same renders, in the same order.
    pub student_suites: Vec<PathBuf>,
    pub config: PathBuf,
    /// The big model, measured for latency only.
    pub large_config: Option<PathBuf>,
    pub scene: PathBuf,
    /// Real full-HD JPEGs (`<camera>/<frame>.jpg`) for the decode cost; rendered if `None`.
    pub jpeg_dir: Option<PathBuf>,
    pub serve_config: PathBuf,
    pub python: PathBuf,
    pub threads: i32,
    pub device: tch::Device,
    pub warmup: usize,
    pub runs: usize,
    pub http_steps: usize,
    pub out: PathBuf,
}

pub fn run(plan: &BenchPlan) -> Result<BenchReport> {
    // Read first: a bad file is named before the minutes of timing.
    let suite = suite_quality::compare(&plan.suites, &plan.student_suites)?;
    pytorch_reference::check_python(&plan.python)?;
    tch::set_num_threads(plan.threads);
    let bf16_native = bf16_is_native(plan.device);
    let variants = Variants::load(plan, bf16_native)?;
    let config = variants.served.config().clone();
    let served = synth(
        plan,
        "data-model-size",
        config.image_size,
        plan.http_steps + 1,
    )?;

    let scene = scene_geometry(&served, &(0..served.cameras.len()).collect::<Vec<_>>())?;
    let images = first_timestep(&served, config.image_size)?;
    tracing::info!(config = %config.name, threads = plan.threads, bf16_native, "ours vs PyTorch eager, interleaved");
    let reference_dir = plan.out.join("pytorch");
    let steps = interleaved::measure(plan, &variants, &scene, &images, &reference_dir)?;

    let matmul_gflops =
        matmul_peak::matmul_gflops(plan.runs, Kind::Float, plan.device, bf16_native)?;
    let bf16_matmul_gflops =
        matmul_peak::matmul_gflops(plan.runs, Kind::BFloat16, plan.device, bf16_native)?;
    let large = plan
        .large_config
        .as_ref()
        .map(|path| large_step(plan, path, &served, &scene))
        .transpose()?;
    let precision_quality = match (&plan.model, bf16_native) {
        (Some(path), true) => Some(held_out_quality(plan, path, config.image_size)?),
        _ => None,
    };

    tracing::info!("timing JPEG decode and resize");
    let jpegs = full_hd_jpegs(plan)?;
    let decode = decode_cost::measure(&jpegs, served.cameras.len(), config.image_size, plan.runs)?;

    tracing::info!("timing the HTTP service end to end");
    let served_model = match &plan.model {
        Some(path) => path.clone(),
        None => reference_dir.join("model.safetensors"),
    };
    let (http_one_session, http_concurrent) = http_loads(plan, &served_model, &served)?;
    let student = match (&plan.student, steps.student, &variants.student) {
        (Some(path), Some(step), Some(model)) => {
            tracing::info!("timing the student's HTTP service end to end");
            let (http_one_session, http_concurrent) = http_loads(plan, path, &served)?;
            Some(StudentMeasurements {
                backbone_gmac_per_camera: gmac(model),
                step,
                http_one_session,
                http_concurrent,
            })
        }
        _ => None,
    };

    Ok(BenchReport::new(Measurements {
        ours: steps.ours,
        ours_unfolded: steps.ours_unfolded,
        ours_with_grad: steps.ours_with_grad,
        ours_contiguous: steps.ours_contiguous,
        ours_one_thread: steps.ours_one_thread,
        ours_bf16: steps.ours_bf16,
        pytorch: steps.pytorch,
        pytorch_bf16: steps.pytorch_bf16,
        bf16_native,
        matmul_gflops,
        bf16_matmul_gflops,
        large,
        precision_quality,
        decode,
        http_one_session,
        http_concurrent,
        backbone_gmac_per_camera: gmac(&variants.served),
        student,
        suite,
    }))
}

/// The backbone's multiply-adds per camera, in billions (`None` for a ResNet).
fn gmac(model: &Mcmot) -> Option<f64> {
    model.backbone_multiply_adds().map(|macs| macs as f64 / 1e9)
}

/// The large model's step (a seeded random init: speed does not depend on the weights).
fn large_step(
    plan: &BenchPlan,
    config: &Path,
    served: &Dataset,
    scene: &SceneGeometry,
) -> Result<ModelStep> {
    let large_config = ModelConfig::from_file(config)?;
    tracing::info!(config = %large_config.name, "timing the large model");
    tch::manual_seed(0);
    let mut large_model = Mcmot::new(large_config.clone(), plan.device)?;
    large_model.prepare_for_inference(Kind::Float);
    let large_images = first_timestep(served, large_config.image_size)?;
    let large_inputs = StepInputs {
        model: &large_model,
        scene,
        images: &large_images,
    };
    large_inputs.measure(1, 3)
}

/// The trained `model` tracking a held-out sequence in fp32 and in bf16.
fn held_out_quality(plan: &BenchPlan, model: &Path, size: [u32; 2]) -> Result<PrecisionQuality> {
    tracing::info!("tracking a held-out sequence in fp32 and bf16");
    let held_out = synth_seeded(plan, "data-quality", size, QUALITY_FRAMES, QUALITY_SEED)?;
    precision_quality::compare(model, &held_out)
}

/// The service on `model`, end to end: one session, then `CONCURRENT_SESSIONS` at once.
fn http_loads(plan: &BenchPlan, model: &Path, served: &Dataset) -> Result<(HttpLoad, HttpLoad)> {
    let server = server_process::ServerProcess::start(&plan.serve_config, model, plan.threads)?;
    let one_session = http_load::run(&server.url, served, 1, plan.http_steps)?;
    let concurrent = http_load::run(
        &server.url,
        served,
        CONCURRENT_SESSIONS,
        plan.http_steps.div_ceil(2),
    )?;
    drop(server);
    Ok((one_session, concurrent))
}

/// The bench's model, laid out for inference in `kind`, or as trained (NCHW, BN apart).
fn load_model(plan: &BenchPlan, kind: Option<Kind>) -> Result<Mcmot> {
    let mut model = match &plan.model {
        Some(path) => checkpoint::load(path, plan.device)?,
        None => {
            tch::manual_seed(0);
            Mcmot::new(ModelConfig::from_file(&plan.config)?, plan.device)?
        }
    };
    if model.config().architecture != Architecture::Bev {
        bail!(
            "model `{}`: the PyTorch reference covers `bev` models only",
            model.config().name
        );
    }
    if let Some(kind) = kind {
        model.prepare_for_inference(kind);
    }
    Ok(model)
}

/// A fresh synthetic dataset of the scene at `size` (rendered again on every run, so the
/// numbers never depend on stale files), its frames as JPEGs.
fn synth(plan: &BenchPlan, name: &str, size: [u32; 2], frames: usize) -> Result<Dataset> {
    jpeg_frames::as_jpegs(synth_seeded(plan, name, size, frames, SERVED_SEED)?)
}

fn synth_seeded(
    plan: &BenchPlan,
    name: &str,
    size: [u32; 2],
    frames: usize,
    seed: u64,
) -> Result<Dataset> {
    let out = plan.out.join(name);
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("cannot clear {}", out.display()))?;
    }
    let scene = SceneConfig::read(&plan.scene)?;
    let config = SynthConfig {
        frames,
        seed,
        width: size[0],
        height: size[1],
        people: 20,
        frame_interval: 0.5,
        ..SynthConfig::default()
    };
    let cameras = rendered_cameras(&scene, config.width, config.height)?;
    write_dataset(&scene, &cameras, &out, &config, &|| {})?;
    Dataset::open(&out, None)
}

/// The real frames of `jpeg_dir`, or one rendered full-HD timestep (as JPEGs) where none is
/// given.
fn full_hd_jpegs(plan: &BenchPlan) -> Result<Vec<PathBuf>> {
    if let Some(dir) = &plan.jpeg_dir {
        if !dir.is_dir() {
            bail!("field `--jpeg-dir`: {} is not a directory", dir.display());
        }
        let mut jpegs = Vec::new();
        for camera in std::fs::read_dir(dir)? {
            for file in std::fs::read_dir(camera?.path())? {
                let path = file?.path();
                if path.extension().is_some_and(|e| e == "jpg") {
                    jpegs.push(path);
                }
            }
        }
        jpegs.sort();
        if jpegs.is_empty() {
            bail!(
                "field `--jpeg-dir`: no `<camera>/<frame>.jpg` under {}",
                dir.display()
            );
        }
        return Ok(jpegs);
    }
    let dataset = synth(plan, "data-1920x1080", [1920, 1080], 1)?;
    let frame = dataset
        .frames
        .first()
        .context("the rendered dataset has no frames")?;
    (0..dataset.cameras.len())
        .map(|camera| dataset.image_path(frame.frame, camera))
        .collect()
}

/// The first frame's images of every camera as the model's input.
fn first_timestep(dataset: &Dataset, size: [u32; 2]) -> Result<tch::Tensor> {
    let frame = dataset
        .frames
        .first()
        .context("the bench dataset has no frames")?;
    let images = (0..dataset.cameras.len())
        .map(|camera| dataset.load_image(frame.frame, camera))
        .collect::<Result<Vec<_>>>()?;
    to_model_input(&images, size[0], size[1])
}
