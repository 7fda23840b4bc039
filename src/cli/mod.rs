//! The `mcmot` command line: one file per subcommand, each with its clap `Args` and a `run`.
pub mod draw;
pub mod inspect;
pub mod metrics;
pub mod synth;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "mcmot", version, about = "Multi-camera multi-object tracking in 3D")]
pub struct Cli {
    /// Log as JSON lines instead of human-readable text.
    #[arg(long, global = true)]
    pub log_json: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Summarize a dataset: frames, cameras, people, boxes, 3D targets.
    Inspect(inspect::InspectArgs),
    /// Render a synthetic multi-camera dataset in the WILDTRACK format.
    Synth(synth::SynthArgs),
    /// Draw one frame's boxes and 3D targets on all cameras as one PNG contact sheet.
    Draw(draw::DrawArgs),
    /// Score tracking results against ground truth (MOTChallenge or BEV files): CLEAR,
    /// identity and HOTA in py-motmetrics' or TrackEval's semantics.
    Metrics(metrics::MetricsArgs),
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Inspect(args) => inspect::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Draw(args) => draw::run(args),
        Command::Metrics(args) => metrics::run(args),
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
