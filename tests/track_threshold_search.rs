//! The one rule `mcmot tune` and the trainer choose thresholds by.
use mcmot::track::threshold_search::best_config;
use mcmot::track::{TrackerConfig, TrackerKind};

fn with_det(det_thresh: f64) -> TrackerConfig {
    TrackerConfig::default_for(TrackerKind::Queries)
        .with_overrides(Some(det_thresh), None, None)
        .unwrap()
}

/// The chosen det_thresh when candidate i scores `scores[i]`.
fn chosen(scores: &[(f64, f64)]) -> Option<f64> {
    let candidates = (0..scores.len()).map(|i| with_det(i as f64 / 10.0));
    best_config(candidates, |c| {
        Ok(scores[(c.det_thresh() * 10.0).round() as usize])
    })
    .unwrap()
    .map(|best| best.config.det_thresh())
}

#[test]
fn highest_idf1_then_mota_and_ties_keep_the_earlier() {
    assert_eq!(chosen(&[(0.5, 0.9), (0.7, 0.1), (0.6, 0.9)]), Some(0.1));
    assert_eq!(chosen(&[(0.7, 0.1), (0.7, 0.3), (0.7, 0.2)]), Some(0.1));
    assert_eq!(chosen(&[(0.7, 0.3), (0.7, 0.3)]), Some(0.0));
}

#[test]
fn a_non_finite_idf1_never_wins() {
    assert_eq!(chosen(&[(f64::NAN, 0.9), (0.2, -0.5)]), Some(0.1));
    assert_eq!(chosen(&[(f64::NAN, 0.9), (f64::NAN, 0.1)]), None);
}

#[test]
fn a_failing_candidate_is_an_error() {
    let result = best_config([with_det(0.5)], |_| anyhow::bail!("no frames"));
    assert!(result.unwrap_err().to_string().contains("no frames"));
}
