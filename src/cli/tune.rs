//! `mcmot tune`: choose a checkpoint's detection threshold (and optionally its track
//! threshold and SORT's confirmation count) for one association on validation frames (never
//! the test sequence) and store them in the checkpoint, so `track` and `serve` use what was
//! measured. docs/design.md §7: an undertrained class head fires on every query at 0.5.
use crate::cli::compute_args::ComputeArgs;
use crate::cli::dataset_args::DatasetArgs;
use crate::cli::frame_seconds::FrameSecondsArgs;
use crate::cli::track::num_threads;
use crate::dataset::{Dataset, Split};
use crate::eval::dataset_eval::{BevTruth, MAIN_BEV_THRESHOLD};
use crate::model::checkpoint;
use crate::preprocess::camera_indices;
use crate::track::offline::OfflineRun;
use crate::track::stored_config::{read_tracker_config, store_tracker_config};
use crate::track::threshold_search::ScoredConfig;
use crate::track::tune::{describe, grid, search, AXES};
use crate::track::{TrackerConfig, TrackerKind};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// Checkpoint (safetensors) to tune.
    #[arg(long)]
    pub model: PathBuf,
    #[command(flatten)]
    pub dataset: DatasetArgs,
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// The association the thresholds are for (stored with them); by default the one the
    /// checkpoint was tuned for, else `queries`.
    #[arg(long, value_enum)]
    pub tracker: Option<TrackerKind>,
    /// Only these cameras (comma-separated ids), for a model trained on them.
    #[arg(long, value_delimiter = ',')]
    pub cameras: Option<Vec<String>>,
    /// Another checkpoint whose stored tracker config gives every knob that has no
    /// candidates of its own (by default the model's own): a fine-tuned or distilled model
    /// tuned at its teacher's knobs.
    #[arg(long)]
    pub knobs_from: Option<PathBuf>,
    #[command(flatten)]
    pub grid: GridArgs,
    /// Every sequence, the extra ones too, steps by its frames' capture times: tune for a
    /// client that posts timestamps, at whatever rate each sequence's frames are.
    #[command(flatten)]
    pub time: FrameSecondsArgs,
    /// More held-out sequences (WILDTRACK layout, every frame) to score each candidate on as
    /// well; the choice then goes by the mean IDF1 (then MOTA) over all of them. Never a test
    /// sequence.
    #[arg(long)]
    pub extra_data: Vec<PathBuf>,
    /// Where to write the tuned checkpoint; the input file itself by default.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The candidates of every axis of `track::tune::AXES`, one flag each, as the table names it
/// (boxed: a list per axis would make every command's arguments as large).
#[derive(Debug, Clone)]
pub struct GridArgs {
    pub candidates: Box<[Vec<f64>; AXES.len()]>,
}

/// `--candidates`' default: the detection threshold is always searched.
const DEFAULT_DET_CANDIDATES: &str = "0.3,0.4,0.5,0.6,0.7,0.8,0.9";

impl clap::Args for GridArgs {
    fn augment_args(mut command: clap::Command) -> clap::Command {
        for (i, axis) in AXES.iter().enumerate() {
            let mut arg = clap::Arg::new(axis.flag)
                .long(axis.flag)
                .value_delimiter(',')
                .num_args(1..)
                .value_parser(clap::value_parser!(f64))
                .action(clap::ArgAction::Append);
            arg = if i == 0 {
                arg.default_value(DEFAULT_DET_CANDIDATES).help(axis.help)
            } else {
                arg.help(format!("{} The checkpoint's own by default.", axis.help))
            };
            command = command.arg(arg);
        }
        command
    }

    fn augment_args_for_update(command: clap::Command) -> clap::Command {
        Self::augment_args(command)
    }
}

impl clap::FromArgMatches for GridArgs {
    fn from_arg_matches(matches: &clap::ArgMatches) -> Result<Self, clap::Error> {
        Ok(Self {
            candidates: Box::new(AXES.map(|axis| {
                matches
                    .get_many::<f64>(axis.flag)
                    .map(|values| values.copied().collect())
                    .unwrap_or_default()
            })),
        })
    }

    fn update_from_arg_matches(&mut self, matches: &clap::ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(matches)?;
        Ok(())
    }
}

pub fn run(args: TuneArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    if args.grid.candidates[0].is_empty() {
        bail!("field `--candidates`: give at least one threshold");
    }
    let dataset = args.dataset.open()?;
    let extra = open_extra_data(&args.extra_data)?;
    let (device, precision) = args.compute.resolve()?;
    let model = checkpoint::load_for_inference(&args.model, device, precision)
        .with_context(|| format!("cannot load model {}", args.model.display()))?;
    let (field, knobs) = match &args.knobs_from {
        Some(path) => ("--knobs-from", path),
        None => ("--model", &args.model),
    };
    let stored = read_tracker_config(knobs, args.tracker).context(field)?;
    let kind = stored.kind();
    let configs = grid(stored, &args.grid.candidates)?;
    let sequences: Vec<(&Dataset, Split)> = std::iter::once((&dataset, args.dataset.split))
        .chain(extra.iter().map(|d| (d, Split::All)))
        .collect();
    let mut runs = sequences
        .iter()
        .map(|&(dataset, split)| {
            let run = OfflineRun {
                model: &model,
                dataset,
                split,
                cameras: camera_indices(dataset, args.cameras.as_deref())?,
                config: stored,
                frame_seconds: args.time.frame_seconds,
                progress: false,
            };
            Ok((run, BevTruth::new(dataset, split)))
        })
        .collect::<Result<Vec<_>>>()?;
    let scope = match extra.len() {
        0 => format!("{:?} split", args.dataset.split),
        n => format!(
            "mean of the {:?} split and {n} more sequences",
            args.dataset.split
        ),
    };
    // The axes this kind has, as columns.
    let columns: Vec<&str> = AXES
        .iter()
        .map(|axis| axis.knob)
        .filter(|knob| stored.knob(knob).is_some())
        .collect();
    println!(
        "{}  IDF1    MOTA   (BEV at {MAIN_BEV_THRESHOLD} m, {scope}, {})",
        columns.join("  "),
        kind.name()
    );
    let best = search(&mut runs, configs, |config, idf1, mota| {
        println!("{}", score_row(&columns, config, idf1, mota));
    })?;
    let ScoredConfig { config, idf1, mota } =
        best.context("no candidate threshold gave a finite IDF1")?;
    let out = args.out.as_ref().unwrap_or(&args.model);
    store_tracker_config(&args.model, &config, out)?;
    println!(
        "{} (IDF1 {:.1}%, MOTA {:.1}%) stored in {}",
        describe(&config),
        100.0 * idf1,
        100.0 * mota,
        out.display()
    );
    Ok(())
}

/// The `--extra-data` sequences, every frame of each held out.
fn open_extra_data(paths: &[PathBuf]) -> Result<Vec<Dataset>> {
    paths
        .iter()
        .map(|path| {
            Dataset::open(path, None)
                .with_context(|| format!("field `--extra-data`: cannot open {}", path.display()))
        })
        .collect()
}

/// One candidate's row of the table: its knobs of `columns`, each as wide as its name, then
/// its scores.
fn score_row(columns: &[&str], config: &TrackerConfig, idf1: f64, mota: f64) -> String {
    let cells: Vec<String> = columns
        .iter()
        .map(|knob| {
            let value = config.knob(knob).expect("every candidate is of one kind");
            format!("{value:>width$}", width = knob.len())
        })
        .collect();
    format!(
        "{}  {:>5.1}%  {:>5.1}%",
        cells.join("  "),
        100.0 * idf1,
        100.0 * mota
    )
}
