//! `mcmot tune`: choose a checkpoint's detection threshold (and optionally its track
//! threshold and SORT's confirmation count) for one association on validation frames (never
//! the test sequence) and store them in the checkpoint, so `track` and `serve` use what was
//! measured. docs/design.md §7: an undertrained class head fires on every query at 0.5.
use crate::cli::compute_args::ComputeArgs;
use crate::cli::dataset_args::DatasetArgs;
use crate::cli::track::num_threads;
use crate::dataset::{Dataset, Split};
use crate::eval::dataset_eval::{BevTruth, MAIN_BEV_THRESHOLD};
use crate::model::checkpoint;
use crate::preprocess::camera_indices;
use crate::track::offline::OfflineRun;
use crate::track::stored_config::{
    read_tracker_config, resolve_tracker_kind, store_tracker_config,
};
use crate::track::threshold_search::{best_config, ScoredConfig};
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
    /// Detection thresholds to try.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.3,0.4,0.5,0.6,0.7,0.8,0.9"
    )]
    pub candidates: Vec<f64>,
    /// Track thresholds to try with each detection threshold (SORT kinds: the weak-detection
    /// floor); the checkpoint's own by default. The SORT kinds run the model once for the whole
    /// grid, the queries tracker once per pair.
    #[arg(long, value_delimiter = ',')]
    pub track_candidates: Vec<f64>,
    /// SORT kinds: detections in a row before a new track is reported, to try with each pair;
    /// the checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub min_hits_candidates: Vec<u32>,
    /// Steps an unseen track is kept (SORT kinds: coasts on its prediction), to try with each
    /// of the above; the checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub patience_candidates: Vec<u32>,
    /// SORT kinds: association gates (metres from the predicted position) to try with each of
    /// the above; the checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub match_dist_candidates: Vec<f64>,
    /// `sort-heatmap`: metres of association cost per unit of colour distance to try with
    /// each of the above; the checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub look_weight_candidates: Vec<f64>,
    /// `sort-heatmap`: colour-distance gates to try with each of the above (2.5 never binds);
    /// the checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub look_gate_candidates: Vec<f64>,
    /// `sort-heatmap`: steps an unseen track may still be re-identified by its look (0:
    /// never), to try with each of the above; the checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub reid_patience_candidates: Vec<u32>,
    /// `sort-heatmap`: re-identification colour gates to try with each of the above; the
    /// checkpoint's own by default.
    #[arg(long, value_delimiter = ',')]
    pub reid_gate_candidates: Vec<f64>,
    /// More held-out sequences (WILDTRACK layout, every frame) to score each candidate on as
    /// well; the choice then goes by the mean IDF1 (then MOTA) over all of them. Never a test
    /// sequence.
    #[arg(long)]
    pub extra_data: Vec<PathBuf>,
    /// Where to write the tuned checkpoint; the input file itself by default.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: TuneArgs) -> Result<()> {
    tch::set_num_threads(num_threads());
    if args.candidates.is_empty() {
        bail!("field `--candidates`: give at least one threshold");
    }
    let dataset = args.dataset.open()?;
    let extra = args
        .extra_data
        .iter()
        .map(|path| {
            Dataset::open(path, None)
                .with_context(|| format!("field `--extra-data`: cannot open {}", path.display()))
        })
        .collect::<Result<Vec<_>>>()?;
    let (device, kind) = args.compute.resolve()?;
    let model = checkpoint::load_for_inference(&args.model, device, kind)
        .with_context(|| format!("cannot load model {}", args.model.display()))?;
    let stored = read_tracker_config(&args.model)?;
    let kind = resolve_tracker_kind(args.tracker, &args.model)?;
    let mut configs = vec![stored];
    configs = expand(&configs, &args.candidates, |c, v| c.det_thresh = v);
    let track = or_stored(&args.track_candidates, stored.track_thresh);
    configs = expand(&configs, &track, |c, v| c.track_thresh = v);
    let min_hits = or_stored(&args.min_hits_candidates, stored.min_hits);
    configs = expand(&configs, &min_hits, |c, v| c.min_hits = v);
    let patience = or_stored(&args.patience_candidates, stored.inactive_patience);
    configs = expand(&configs, &patience, |c, v| c.inactive_patience = v);
    let match_dist = or_stored(&args.match_dist_candidates, stored.match_dist);
    configs = expand(&configs, &match_dist, |c, v| c.match_dist = v);
    let look_weight = or_stored(&args.look_weight_candidates, stored.look_weight);
    configs = expand(&configs, &look_weight, |c, v| c.look_weight = v);
    let look_gate = or_stored(&args.look_gate_candidates, stored.look_gate);
    configs = expand(&configs, &look_gate, |c, v| c.look_gate = v);
    let reid_patience = or_stored(&args.reid_patience_candidates, stored.reid_patience);
    configs = expand(&configs, &reid_patience, |c, v| c.reid_patience = v);
    let reid_gate = or_stored(&args.reid_gate_candidates, stored.reid_gate);
    configs = expand(&configs, &reid_gate, |c, v| c.reid_gate = v);
    for config in &configs {
        config.validate().with_context(|| {
            format!(
                "fields `--candidates`/`--track-candidates`/`--min-hits-candidates`/\
                 `--patience-candidates`/`--match-dist-candidates`/`--look-weight-candidates`/\
                 `--look-gate-candidates`/`--reid-patience-candidates`/\
                 `--reid-gate-candidates`: {}",
                describe(config)
            )
        })?;
    }
    let sequences: Vec<(&Dataset, Split)> = std::iter::once((&dataset, args.dataset.split))
        .chain(extra.iter().map(|d| (d, Split::All)))
        .collect();
    let mut runs = sequences
        .iter()
        .map(|&(dataset, split)| {
            Ok(OfflineRun {
                model: &model,
                dataset,
                split,
                cameras: camera_indices(dataset, args.cameras.as_deref())?,
                kind,
                config: stored,
                progress: false,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let recorded = match kind {
        TrackerKind::Queries => None,
        TrackerKind::Sort | TrackerKind::SortHeatmap => Some(
            runs.iter()
                .map(OfflineRun::record)
                .collect::<Result<Vec<_>>>()?,
        ),
    };
    let scope = match extra.len() {
        0 => format!("{:?} split", args.dataset.split),
        n => format!(
            "mean of the {:?} split and {n} more sequences",
            args.dataset.split
        ),
    };
    println!(
        "det_thresh  track_thresh  min_hits  patience  match_dist  look_weight  look_gate  \
         reid_patience  reid_gate  IDF1    MOTA   (BEV at {MAIN_BEV_THRESHOLD} m, {scope}, {:?})",
        kind
    );
    let truths: Vec<BevTruth> = sequences
        .iter()
        .map(|&(dataset, split)| BevTruth::new(dataset, split))
        .collect();
    let best = best_config(configs, |config| {
        let (mut idf1, mut mota) = (0.0, 0.0);
        for (i, truth) in truths.iter().enumerate() {
            let rows = match &recorded {
                Some(recorded) => recorded[i].track(config)?,
                None => {
                    runs[i].config = config;
                    runs[i].run()?
                }
            };
            let metrics = truth.score(&rows, MAIN_BEV_THRESHOLD)?.metrics();
            idf1 += metrics.idf1 / truths.len() as f64;
            mota += metrics.mota / truths.len() as f64;
        }
        println!(
            "{:>10.2}  {:>12.2}  {:>8}  {:>8}  {:>10.2}  {:>11.2}  {:>9.2}  {:>13}  {:>9.2}  {:>5.1}%  {:>5.1}%",
            config.det_thresh,
            config.track_thresh,
            config.min_hits,
            config.inactive_patience,
            config.match_dist,
            config.look_weight,
            config.look_gate,
            config.reid_patience,
            config.reid_gate,
            100.0 * idf1,
            100.0 * mota
        );
        Ok((idf1, mota))
    })?;
    let ScoredConfig { config, idf1, mota } =
        best.context("no candidate threshold gave a finite IDF1")?;
    let out = args.out.as_ref().unwrap_or(&args.model);
    store_tracker_config(&args.model, &config, kind, out)?;
    println!(
        "{} (IDF1 {:.1}%, MOTA {:.1}%) stored in {}",
        describe(&config),
        100.0 * idf1,
        100.0 * mota,
        out.display()
    );
    Ok(())
}

/// Every config of `configs` with each of `values` set by `set`: one more axis of the grid.
fn expand<T: Copy>(
    configs: &[TrackerConfig],
    values: &[T],
    set: impl Fn(&mut TrackerConfig, T),
) -> Vec<TrackerConfig> {
    configs
        .iter()
        .flat_map(|config| {
            values.iter().map(|&value| {
                let mut config = *config;
                set(&mut config, value);
                config
            })
        })
        .collect()
}

fn describe(config: &TrackerConfig) -> String {
    format!(
        "det_thresh {}, track_thresh {}, min_hits {}, inactive_patience {}, match_dist {}, \
         look_weight {}, look_gate {}, reid_patience {}, reid_gate {}",
        config.det_thresh,
        config.track_thresh,
        config.min_hits,
        config.inactive_patience,
        config.match_dist,
        config.look_weight,
        config.look_gate,
        config.reid_patience,
        config.reid_gate
    )
}

/// The candidates given on the command line, or else the checkpoint's own value alone.
fn or_stored<T: Copy>(given: &[T], stored: T) -> Vec<T> {
    if given.is_empty() {
        vec![stored]
    } else {
        given.to_vec()
    }
}
