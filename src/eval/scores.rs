//! The counts each tool accumulates per sequence, how sequences combine (sum the counts,
//! recompute the ratios, as both tools do), and the final metrics in each tool's formulas.
use serde::Serialize;

/// Which reference tool's matching, counting and ratio semantics to reproduce (docs/design.md §10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// py-motmetrics 1.4.0, the protocol of the WILDTRACK papers.
    Motmetrics,
    /// TrackEval.
    Trackeval,
}

/// HOTA's localization thresholds α = 0.05, 0.10, … 0.95 (TrackEval's `np.arange(0.05, 0.99,
/// 0.05)`, whose elements are exactly `0.05 + i·0.05`).
pub const HOTA_ALPHAS: usize = 19;

pub fn hota_alpha(index: usize) -> f64 {
    0.05 + index as f64 * 0.05
}

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ClearCounts {
    pub num_frames: usize,
    /// Ground-truth detections over all frames.
    pub num_objects: usize,
    pub num_predictions: usize,
    pub num_unique_objects: usize,
    /// Matched pairs, switches included (py-motmetrics' `num_detections`, TrackEval's `CLR_TP`).
    pub matches: usize,
    pub false_positives: usize,
    pub misses: usize,
    pub switches: usize,
    pub fragmentations: usize,
    pub mostly_tracked: usize,
    pub partially_tracked: usize,
    pub mostly_lost: usize,
    /// Sum of the MOTP term over matches: distance (py-motmetrics) or similarity (TrackEval).
    /// py-motmetrics combines MOTP as Σ motp·n, so a part without matches (motp = NaN) makes
    /// the combined MOTP NaN; storing NaN here for such a part reproduces that.
    pub match_term_sum: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct IdentityCounts {
    pub idtp: usize,
    pub idfp: usize,
    pub idfn: usize,
}

/// TrackEval's HOTA state per α: detection counts summed, association and localization as
/// per-sequence values that combine weighted by the true positives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HotaCounts {
    pub tp: [f64; HOTA_ALPHAS],
    pub fn_: [f64; HOTA_ALPHAS],
    pub fp: [f64; HOTA_ALPHAS],
    pub ass_a: [f64; HOTA_ALPHAS],
    pub ass_re: [f64; HOTA_ALPHAS],
    pub ass_pr: [f64; HOTA_ALPHAS],
    pub loc_a: [f64; HOTA_ALPHAS],
}

impl Default for HotaCounts {
    fn default() -> HotaCounts {
        let zeros = [0.0; HOTA_ALPHAS];
        HotaCounts {
            tp: zeros,
            fn_: zeros,
            fp: zeros,
            ass_a: zeros,
            ass_re: zeros,
            ass_pr: zeros,
            loc_a: [1.0; HOTA_ALPHAS],
        }
    }
}

/// Everything one evaluated sequence (or a combination of them) carries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scores {
    pub mode: Mode,
    pub clear: ClearCounts,
    pub identity: IdentityCounts,
    pub hota: HotaCounts,
    /// Whether these are several sequences combined. TrackEval returns a sequence without
    /// ground truth before computing its final fields, so its MOTA stays 0 there, while a
    /// combination recomputes MOTA from the summed counts.
    pub combined: bool,
}

/// Final metrics. Ratios are fractions; NaN where the tool's formula is 0/0 (py-motmetrics
/// does not guard its divisions, TrackEval divides by `max(1, ·)`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub mota: f64,
    /// The tool's raw MOTP: mean match distance (py-motmetrics: 1 − IoU or metres) or mean
    /// match similarity (TrackEval: IoU).
    pub motp: f64,
    pub idf1: f64,
    pub idp: f64,
    pub idr: f64,
    pub precision: f64,
    pub recall: f64,
    pub hota: f64,
    pub deta: f64,
    pub assa: f64,
    pub loca: f64,
    pub detre: f64,
    pub detpr: f64,
    pub assre: f64,
    pub asspr: f64,
    pub mt: usize,
    pub pt: usize,
    pub ml: usize,
    pub fp: usize,
    #[serde(rename = "fn")]
    pub fn_: usize,
    pub idsw: usize,
    pub frag: usize,
    pub idtp: usize,
    pub idfp: usize,
    pub idfn: usize,
    pub num_objects: usize,
    pub num_predictions: usize,
    pub num_unique_objects: usize,
    pub num_frames: usize,
}

impl Scores {
    /// Combines sequences or cameras: counts add up, ratios are recomputed from the sums.
    /// `parts` must be non-empty and all of one mode.
    pub fn combine(parts: &[Scores]) -> Scores {
        assert!(!parts.is_empty(), "combining needs at least one sequence");
        let mode = parts[0].mode;
        let mut clear = ClearCounts::default();
        let mut identity = IdentityCounts::default();
        for part in parts {
            let c = &part.clear;
            clear.num_frames += c.num_frames;
            clear.num_objects += c.num_objects;
            clear.num_predictions += c.num_predictions;
            clear.num_unique_objects += c.num_unique_objects;
            clear.matches += c.matches;
            clear.false_positives += c.false_positives;
            clear.misses += c.misses;
            clear.switches += c.switches;
            clear.fragmentations += c.fragmentations;
            clear.mostly_tracked += c.mostly_tracked;
            clear.partially_tracked += c.partially_tracked;
            clear.mostly_lost += c.mostly_lost;
            clear.match_term_sum += c.match_term_sum;
            identity.idtp += part.identity.idtp;
            identity.idfp += part.identity.idfp;
            identity.idfn += part.identity.idfn;
        }
        Scores {
            mode,
            clear,
            identity,
            hota: combine_hota(parts.iter().map(|p| &p.hota)),
            combined: true,
        }
    }

    pub fn metrics(&self) -> Metrics {
        let (c, id) = (&self.clear, &self.identity);
        let [tp, fp, fn_, idsw] =
            [c.matches, c.false_positives, c.misses, c.switches].map(|v| v as f64);
        let [idtp, idfp, idfn] = [id.idtp, id.idfp, id.idfn].map(|v| v as f64);
        let (objects, predictions) = (c.num_objects as f64, c.num_predictions as f64);
        let hota = HotaSummary::from(&self.hota);
        let (mota, motp, precision, recall, idp, idr, idf1) = match self.mode {
            Mode::Motmetrics => (
                1.0 - (fn_ + idsw + fp) / objects,
                c.match_term_sum / tp,
                tp / (fp + tp),
                tp / objects,
                idtp / (idtp + idfp),
                idtp / (idtp + idfn),
                2.0 * idtp / (objects + predictions),
            ),
            Mode::Trackeval => (
                if c.num_objects == 0 && !self.combined {
                    0.0
                } else {
                    (tp - fp - idsw) / (tp + fn_).max(1.0)
                },
                c.match_term_sum / tp.max(1.0),
                tp / (tp + fp).max(1.0),
                tp / (tp + fn_).max(1.0),
                idtp / (idtp + idfp).max(1.0),
                idtp / (idtp + idfn).max(1.0),
                idtp / (idtp + 0.5 * idfp + 0.5 * idfn).max(1.0),
            ),
        };
        Metrics {
            mota,
            motp,
            idf1,
            idp,
            idr,
            precision,
            recall,
            hota: hota.hota,
            deta: hota.deta,
            assa: hota.assa,
            loca: hota.loca,
            detre: hota.detre,
            detpr: hota.detpr,
            assre: hota.assre,
            asspr: hota.asspr,
            mt: c.mostly_tracked,
            pt: c.partially_tracked,
            ml: c.mostly_lost,
            fp: c.false_positives,
            fn_: c.misses,
            idsw: c.switches,
            frag: c.fragmentations,
            idtp: id.idtp,
            idfp: id.idfp,
            idfn: id.idfn,
            num_objects: c.num_objects,
            num_predictions: c.num_predictions,
            num_unique_objects: c.num_unique_objects,
            num_frames: c.num_frames,
        }
    }
}

/// TrackEval's `HOTA.combine_sequences`.
fn combine_hota<'a>(parts: impl Iterator<Item = &'a HotaCounts> + Clone) -> HotaCounts {
    let mut combined = HotaCounts::default();
    for a in 0..HOTA_ALPHAS {
        combined.tp[a] = parts.clone().map(|p| p.tp[a]).sum();
        combined.fn_[a] = parts.clone().map(|p| p.fn_[a]).sum();
        combined.fp[a] = parts.clone().map(|p| p.fp[a]).sum();
        let weighted = |field: fn(&HotaCounts) -> &[f64; HOTA_ALPHAS]| -> f64 {
            parts.clone().map(|p| field(p)[a] * p.tp[a]).sum::<f64>()
        };
        let tp = combined.tp[a];
        combined.ass_re[a] = weighted(|p| &p.ass_re) / tp.max(1.0);
        combined.ass_pr[a] = weighted(|p| &p.ass_pr) / tp.max(1.0);
        combined.ass_a[a] = weighted(|p| &p.ass_a) / tp.max(1.0);
        combined.loc_a[a] = weighted(|p| &p.loc_a).max(1e-10) / tp.max(1e-10);
    }
    combined
}

/// TrackEval's final HOTA fields, each averaged over α as its summaries report them.
struct HotaSummary {
    hota: f64,
    deta: f64,
    assa: f64,
    loca: f64,
    detre: f64,
    detpr: f64,
    assre: f64,
    asspr: f64,
}

impl From<&HotaCounts> for HotaSummary {
    fn from(h: &HotaCounts) -> HotaSummary {
        let mean =
            |f: &dyn Fn(usize) -> f64| (0..HOTA_ALPHAS).map(f).sum::<f64>() / HOTA_ALPHAS as f64;
        let det_a = |a: usize| h.tp[a] / (h.tp[a] + h.fn_[a] + h.fp[a]).max(1.0);
        HotaSummary {
            hota: mean(&|a| (det_a(a) * h.ass_a[a]).sqrt()),
            deta: mean(&det_a),
            assa: mean(&|a| h.ass_a[a]),
            loca: mean(&|a| h.loc_a[a]),
            detre: mean(&|a| h.tp[a] / (h.tp[a] + h.fn_[a]).max(1.0)),
            detpr: mean(&|a| h.tp[a] / (h.tp[a] + h.fp[a]).max(1.0)),
            assre: mean(&|a| h.ass_re[a]),
            asspr: mean(&|a| h.ass_pr[a]),
        }
    }
}

impl Metrics {
    /// Every metric's lower-case name, as JSON reports and tables use them.
    pub const NAMES: [&'static str; 29] = [
        "mota",
        "motp",
        "idf1",
        "idp",
        "idr",
        "precision",
        "recall",
        "hota",
        "deta",
        "assa",
        "loca",
        "detre",
        "detpr",
        "assre",
        "asspr",
        "mt",
        "pt",
        "ml",
        "fp",
        "fn",
        "idsw",
        "frag",
        "idtp",
        "idfp",
        "idfn",
        "num_objects",
        "num_predictions",
        "num_unique_objects",
        "num_frames",
    ];

    /// The metric called `name` (one of [`Metrics::NAMES`]).
    pub fn value(&self, name: &str) -> Option<f64> {
        let v = match name {
            "mota" => self.mota,
            "motp" => self.motp,
            "idf1" => self.idf1,
            "idp" => self.idp,
            "idr" => self.idr,
            "precision" => self.precision,
            "recall" => self.recall,
            "hota" => self.hota,
            "deta" => self.deta,
            "assa" => self.assa,
            "loca" => self.loca,
            "detre" => self.detre,
            "detpr" => self.detpr,
            "assre" => self.assre,
            "asspr" => self.asspr,
            "mt" => self.mt as f64,
            "pt" => self.pt as f64,
            "ml" => self.ml as f64,
            "fp" => self.fp as f64,
            "fn" => self.fn_ as f64,
            "idsw" => self.idsw as f64,
            "frag" => self.frag as f64,
            "idtp" => self.idtp as f64,
            "idfp" => self.idfp as f64,
            "idfn" => self.idfn as f64,
            "num_objects" => self.num_objects as f64,
            "num_predictions" => self.num_predictions as f64,
            "num_unique_objects" => self.num_unique_objects as f64,
            "num_frames" => self.num_frames as f64,
            _ => return None,
        };
        Some(v)
    }
}
