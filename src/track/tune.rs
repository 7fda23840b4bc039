//! `mcmot tune`'s search: a grid over a tracker's knobs, each candidate tracked on held-out
//! sequences and scored in BEV, the best by `threshold_search::best_config`. The SORT kinds
//! feed nothing back into the model, so its outputs are recorded once for the whole grid.
use super::offline::OfflineRun;
use super::threshold_search::{best_config, ScoredConfig};
use super::TrackerConfig;
use crate::eval::dataset_eval::{BevTruth, MAIN_BEV_THRESHOLD};
use anyhow::{Context, Result};

/// One axis of the grid: a knob of the tracker config and the command-line flag that gives
/// its candidates.
#[derive(Debug, Clone, Copy)]
pub struct Axis {
    /// The knob's name in the config (`TrackerConfig::knob`).
    pub knob: &'static str,
    /// The flag, without its dashes.
    pub flag: &'static str,
    pub help: &'static str,
}

/// Every axis `tune` searches, in the order the grid nests them and its table prints them.
pub const AXES: [Axis; 24] = [
    Axis {
        knob: "det_thresh",
        flag: "candidates",
        help: "Detection thresholds to try.",
    },
    Axis {
        knob: "track_thresh",
        flag: "track-candidates",
        help: "Track thresholds to try with each detection threshold (SORT kinds: the \
               weak-detection floor; 1 turns the second pass off).",
    },
    Axis {
        knob: "reid_thresh",
        flag: "reid-thresh-candidates",
        help: "`queries`: scores at which an inactive track's query revives its track.",
    },
    Axis {
        knob: "nms_dist",
        flag: "nms-dist-candidates",
        help: "Metres within which a new detection duplicates a kept track.",
    },
    Axis {
        knob: "min_hits",
        flag: "min-hits-candidates",
        help: "SORT kinds: detections in a row before a new track is reported.",
    },
    Axis {
        knob: "inactive_patience",
        flag: "patience-candidates",
        help: "Steps an unseen track is kept (SORT kinds: coasts on its prediction).",
    },
    Axis {
        knob: "match_dist",
        flag: "match-dist-candidates",
        help: "SORT kinds: association gates, metres from the predicted position.",
    },
    Axis {
        knob: "gate_chi2",
        flag: "gate-chi2-candidates",
        help: "SORT kinds: Mahalanobis gates, squared (9.21: the 99 % quantile).",
    },
    Axis {
        knob: "measure_std",
        flag: "measure-std-candidates",
        help: "SORT kinds: the Kalman filter's detection noise, metres.",
    },
    Axis {
        knob: "accel_std",
        flag: "accel-std-candidates",
        help: "SORT kinds: the Kalman filter's process noise, m/s².",
    },
    Axis {
        knob: "edge_margin",
        flag: "edge-margin-candidates",
        help: "SORT kinds: metres from the area's edge within which weak detections continue \
               no track (0: off).",
    },
    Axis {
        knob: "report_coasting",
        flag: "report-coasting-candidates",
        help: "SORT kinds: steps a confirmed track that missed its detection is still reported, \
               at its prediction (0: off).",
    },
    Axis {
        knob: "look_weight",
        flag: "look-weight-candidates",
        help: "`sort-heatmap`: metres of association cost per unit of colour distance.",
    },
    Axis {
        knob: "look_gate",
        flag: "look-gate-candidates",
        help: "`sort-heatmap`: colour-distance gates (2.5 never binds).",
    },
    Axis {
        knob: "reid_patience",
        flag: "reid-patience-candidates",
        help: "`sort-heatmap`: steps an unseen track may still be re-identified by its look \
               (0: never).",
    },
    Axis {
        knob: "reid_gate",
        flag: "reid-gate-candidates",
        help: "`sort-heatmap`: re-identification colour gates.",
    },
    Axis {
        knob: "motion_weight",
        flag: "motion-weight-candidates",
        help: "`sort-heatmap`: how much the motion head's previous positions match tracks \
               seen the step before, against the Kalman prediction (0: the filter alone).",
    },
    Axis {
        knob: "embedding_weight",
        flag: "embedding-weight-candidates",
        help: "`sort-heatmap`: metres of association cost per unit of cosine distance between \
               embeddings.",
    },
    Axis {
        knob: "embedding_gate",
        flag: "embedding-gate-candidates",
        help: "`sort-heatmap`: embedding cosine-distance gates (2 never binds).",
    },
    Axis {
        knob: "embedding_reid_patience",
        flag: "embedding-reid-patience-candidates",
        help: "`sort-heatmap`: steps an unseen track may still be re-identified by its \
               embedding (0: never).",
    },
    Axis {
        knob: "embedding_reid_gate",
        flag: "embedding-reid-gate-candidates",
        help: "`sort-heatmap`: re-identification embedding gates.",
    },
    Axis {
        knob: "coast_support",
        flag: "coast-support-candidates",
        help: "SORT kinds: heatmap probability at a missed track's prediction that keeps it \
               reported while it coasts (0: off).",
    },
    Axis {
        knob: "weak_match_dist",
        flag: "weak-match-dist-candidates",
        help: "SORT kinds: the second pass's cap on the distance from a track's prediction to \
               a weak detection, metres (0: `match_dist`).",
    },
    Axis {
        knob: "absent_view_thresh",
        flag: "absent-view-thresh-candidates",
        help: "SORT kinds: the score a detection needs to start a track where a camera the \
               timestep lacks would see (0: `det_thresh`).",
    },
];

/// Every combination of the candidates (`candidates[i]` for `AXES[i]`; an empty list keeps
/// `base`'s own value), each validated. An axis the kind has no knob for may not be given.
pub fn grid(
    base: TrackerConfig,
    candidates: &[Vec<f64>; AXES.len()],
) -> Result<Vec<TrackerConfig>> {
    let mut configs = vec![base];
    for (axis, values) in AXES.iter().zip(candidates) {
        if values.is_empty() {
            continue;
        }
        // Each value alone on the valid base: a bad one is this flag's fault.
        for &value in values {
            let mut config = base;
            config
                .set_knob(axis.knob, value)
                .and_then(|()| config.validate())
                .with_context(|| format!("field `--{}`", axis.flag))?;
        }
        let mut expanded = Vec::with_capacity(configs.len() * values.len());
        for config in &configs {
            for &value in values {
                let mut config = *config;
                config.set_knob(axis.knob, value)?;
                expanded.push(config);
            }
        }
        configs = expanded;
    }
    for config in &configs {
        config
            .validate()
            .with_context(|| format!("candidate {}", describe(config)))?;
    }
    Ok(configs)
}

/// The axes' knobs of `config` as `name value` pairs (those of its kind).
pub fn describe(config: &TrackerConfig) -> String {
    AXES.iter()
        .filter_map(|axis| Some(format!("{} {}", axis.knob, config.knob(axis.knob)?)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Tracks every candidate on every run (all of one kind, each run's split with its truth)
/// and returns the best by mean IDF1, then MOTA; `scored` sees each candidate's means.
pub fn search(
    runs: &mut [(OfflineRun<'_>, BevTruth)],
    candidates: Vec<TrackerConfig>,
    mut scored: impl FnMut(&TrackerConfig, f64, f64),
) -> Result<Option<ScoredConfig>> {
    let feeds_back = runs.iter().any(|(run, _)| run.config.kind().feeds_back());
    let recorded = if feeds_back {
        None
    } else {
        Some(
            runs.iter()
                .map(|(run, _)| run.record())
                .collect::<Result<Vec<_>>>()?,
        )
    };
    let count = runs.len() as f64;
    best_config(candidates, |config| {
        let (mut idf1, mut mota) = (0.0, 0.0);
        for (i, (run, truth)) in runs.iter_mut().enumerate() {
            let rows = match &recorded {
                Some(recorded) => recorded[i].track(config)?,
                None => {
                    run.config = config;
                    run.run()?
                }
            };
            let metrics = truth.score(&rows, MAIN_BEV_THRESHOLD)?.metrics();
            idf1 += metrics.idf1 / count;
            mota += metrics.mota / count;
        }
        scored(&config, idf1, mota);
        Ok((idf1, mota))
    })
}
