//! Choosing tracker thresholds on validation frames: `mcmot tune` and the trainer's end-of-run
//! search both try candidate configs and keep the one that tracks best, by this one rule.
use super::TrackerConfig;
use anyhow::Result;

/// A candidate config and its validation scores (BEV at the main threshold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredConfig {
    pub config: TrackerConfig,
    pub idf1: f64,
    pub mota: f64,
}

/// Scores every candidate with `score` (→ IDF1, MOTA) and returns the best: the highest IDF1,
/// then MOTA; on a tie the earlier candidate stays; a non-finite IDF1 never wins. `None` when
/// no candidate had a finite IDF1.
pub fn best_config(
    candidates: impl IntoIterator<Item = TrackerConfig>,
    mut score: impl FnMut(TrackerConfig) -> Result<(f64, f64)>,
) -> Result<Option<ScoredConfig>> {
    let mut best: Option<ScoredConfig> = None;
    for config in candidates {
        let (idf1, mota) = score(config)?;
        let better = best
            .as_ref()
            .is_none_or(|b| (idf1, mota) > (b.idf1, b.mota));
        if better && idf1.is_finite() {
            best = Some(ScoredConfig { config, idf1, mota });
        }
    }
    Ok(best)
}
