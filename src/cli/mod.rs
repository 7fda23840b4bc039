//! The `mcmot` command line: one file per subcommand, each with its clap `Args` and a `run`.
pub mod bench;
pub mod cache_features;
pub mod calib_check;
pub mod compute_args;
pub mod dataset_args;
pub mod distill;
pub mod draw;
pub mod draw_bev;
pub mod eval;
pub mod export_trackeval;
pub mod frame_seconds;
pub mod init;
pub mod inspect;
pub mod metrics;
pub mod model_info;
pub mod perturb;
pub mod replay;
pub mod serve;
pub mod synth;
pub mod track;
pub mod train;
pub mod train_appearance;
pub mod train_heads;
pub mod tune;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "mcmot",
    version,
    about = "Multi-camera multi-object tracking in 3D"
)]
pub struct Cli {
    /// Log as JSON lines instead of human-readable text.
    #[arg(long, global = true)]
    pub log_json: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// List a model config's parameter names, shapes and counts.
    ModelInfo(model_info::ModelInfoArgs),
    /// Write a randomly initialized checkpoint for a model config.
    Init(init::InitArgs),
    /// Summarize a dataset: frames, cameras, people, boxes, 3D targets.
    Inspect(inspect::InspectArgs),
    /// Train a model with a recipe on a WILDTRACK-format dataset.
    Train(train::TrainArgs),
    /// Cache a checkpoint's frozen backbone-and-lift features of a dataset, for several
    /// augmented renders of every frame (what `train-heads` reads).
    CacheFeatures(cache_features::CacheFeaturesArgs),
    /// Train the association heads (motion, re-identification) of a frozen checkpoint on
    /// feature caches.
    TrainHeads(train_heads::TrainHeadsArgs),
    /// Train the learned appearance head of a frozen checkpoint on its training renders'
    /// crops of each annotated person.
    TrainAppearance(train_appearance::TrainAppearanceArgs),
    /// Train a cheaper backbone (the student) to reproduce a checkpoint's own (the teacher);
    /// the rest of the checkpoint carries over.
    Distill(distill::DistillArgs),
    /// Track a dataset split offline with a checkpoint; writes files `mcmot eval` scores.
    Track(track::TrackArgs),
    /// Choose a checkpoint's detection threshold for one tracker on validation frames.
    Tune(tune::TuneArgs),
    /// Render a synthetic multi-camera dataset in the WILDTRACK format.
    Synth(synth::SynthArgs),
    /// Draw one frame's boxes and 3D targets on all cameras as one PNG contact sheet.
    Draw(draw::DrawArgs),
    /// Draw a split's ground-truth paths and a tracker's paths from above as one PNG.
    DrawBev(draw_bev::DrawBevArgs),
    /// Check a calibration: the ground grid, tracked area and world axes projected into every
    /// camera as one PNG, and the annotated feet's reprojection error per camera.
    CalibCheck(calib_check::CalibCheckArgs),
    /// Score tracking results against ground truth (MOTChallenge or BEV files): CLEAR,
    /// identity and HOTA in py-motmetrics' or TrackEval's semantics.
    Metrics(metrics::MetricsArgs),
    /// Score a prediction directory on a dataset split: the WILDTRACK protocol in BEV at 1 m
    /// and 0.5 m, and per camera in 2D at IoU 0.5.
    Eval(eval::EvalArgs),
    /// Write a dataset split and a prediction directory as TrackEval's MOTChallenge folders
    /// (2D boxes, one sequence per camera).
    ExportTrackeval(export_trackeval::ExportTrackevalArgs),
    /// Time the model against PyTorch eager and the matmul peak, and the service end to end.
    Bench(bench::BenchArgs),
    /// Run the HTTP tracking service: sessions, one timestep of frames per request.
    Serve(serve::ServeArgs),
    /// Stream a dataset through a running service; writes the files `mcmot track` writes.
    Replay(replay::ReplayArgs),
    /// Copy a dataset with seeded per-camera image perturbations, dead cameras or a jittered
    /// calibration (the robustness suite's scenarios).
    Perturb(perturb::PerturbArgs),
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::ModelInfo(args) => model_info::run(args),
        Command::Init(args) => init::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Track(args) => track::run(args),
        Command::Train(args) => train::run(args),
        Command::CacheFeatures(args) => cache_features::run(args),
        Command::TrainHeads(args) => train_heads::run(args),
        Command::TrainAppearance(args) => train_appearance::run(args),
        Command::Distill(args) => distill::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Draw(args) => draw::run(args),
        Command::DrawBev(args) => draw_bev::run(args),
        Command::CalibCheck(args) => calib_check::run(args),
        Command::Metrics(args) => metrics::run(args),
        Command::Eval(args) => eval::run(args),
        Command::ExportTrackeval(args) => export_trackeval::run(args),
        Command::Serve(args) => serve::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Perturb(args) => perturb::run(args),
    }
}

/// Logs go to stderr so that `--json` output on stdout stays machine-readable.
pub fn init_logging(json: bool) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    if json {
        builder.json().init();
    } else {
        builder.init();
    }
}
