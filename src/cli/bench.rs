//! `mcmot bench`: the performance table, or its numbers as JSON with `--json`.
use crate::bench::{self, BenchPlan};
use crate::model::DeviceSpec;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// A checkpoint to time; by default a seeded random init of `--config` (the speed of a
    /// model does not depend on its weights).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// A distilled student of `--model` (`mcmot distill`): its step is timed in the same
    /// rounds, and its service end to end after the teacher's.
    #[arg(long)]
    pub student: Option<PathBuf>,
    /// The suite.json that `scripts/eval_suite.sh` wrote for `--model`, one per seed set
    /// (repeatable): its mean IDF1 is reported beside the speed.
    #[arg(long = "suite")]
    pub suites: Vec<PathBuf>,
    /// The student's suite.json on the same renders, one per `--suite`, in the same order:
    /// its mean, the drop against the teacher's and the worst row.
    #[arg(long = "student-suite")]
    pub student_suites: Vec<PathBuf>,
    /// The `bev` model config timed against PyTorch and served over HTTP.
    #[arg(long, default_value = "configs/model/small.toml")]
    pub config: PathBuf,
    /// A big model timed for latency only (at its config's image size).
    #[arg(long, default_value = "configs/model/thesis-r50.toml")]
    pub large_config: PathBuf,
    /// Skip the big model.
    #[arg(long)]
    pub no_large: bool,
    /// Scene whose cameras are rendered for the inputs.
    #[arg(long, default_value = "configs/scenes/wildtrack.toml")]
    pub scene: PathBuf,
    /// Real 1920x1080 JPEGs (`<camera>/<frame>.jpg`) for the decode cost; one rendered
    /// full-HD timestep by default.
    #[arg(long)]
    pub jpeg_dir: Option<PathBuf>,
    #[arg(long, default_value = "configs/serve.toml")]
    pub serve_config: PathBuf,
    /// Python with torch for the PyTorch eager reference (scripts/bench_pytorch.py).
    #[arg(long, default_value = ".venv/bin/python")]
    pub python: PathBuf,
    /// Torch threads for ours, PyTorch and the server (default: MCMOT_THREADS or all cores).
    #[arg(long)]
    pub threads: Option<i32>,
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Timed model steps per variant, in interleaved blocks.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Timesteps each HTTP session posts (after one warm-up); enough that 8 sessions' start
    /// and finish, when fewer of them overlap, do not dominate their throughput.
    #[arg(long, default_value_t = 30)]
    pub http_steps: usize,
    /// Working directory for the rendered inputs and exported weights.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
    /// Where the model runs: `auto` (the first CUDA device libtorch sees, else the CPU),
    /// `cpu`, `cuda` or `cuda:N`. Both precisions are timed where bf16 is native.
    #[arg(long, default_value = "auto")]
    pub device: DeviceSpec,
    /// Print the numbers as one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: BenchArgs) -> Result<()> {
    let plan = BenchPlan {
        model: args.model,
        student: args.student,
        suites: args.suites,
        student_suites: args.student_suites,
        config: args.config,
        large_config: (!args.no_large).then_some(args.large_config),
        scene: args.scene,
        jpeg_dir: args.jpeg_dir,
        serve_config: args.serve_config,
        python: args.python,
        threads: args.threads.unwrap_or_else(super::track::num_threads),
        device: args.device.resolve().context("field `--device`")?,
        warmup: args.warmup,
        runs: args.runs.max(1),
        http_steps: args.http_steps.max(1),
        out: args.out,
    };
    let report = bench::run(&plan)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(())
}
