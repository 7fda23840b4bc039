//! py-motmetrics' CLEAR counts from the accumulator's events: MOTA/MOTP terms, MT/PT/ML by the
//! tracked ratio (MT ≥ 0.8, ML < 0.2) and fragmentations as tracked → missed transitions.
use super::accumulator::{Event, EventKind};
use crate::eval::frame_data::TrackId;
use crate::eval::scores::ClearCounts;
use std::collections::HashMap;

pub fn clear_counts(frames: &[Vec<Event>]) -> ClearCounts {
    let mut counts = ClearCounts {
        num_frames: frames.len(),
        ..ClearCounts::default()
    };
    let mut distance_sum = 0.0;
    let mut history: HashMap<TrackId, Vec<EventKind>> = HashMap::new();
    for event in frames.iter().flatten() {
        match event.kind {
            EventKind::Match => counts.matches += 1,
            EventKind::Switch => {
                counts.matches += 1;
                counts.switches += 1;
            }
            EventKind::Miss => counts.misses += 1,
            EventKind::FalsePositive => counts.false_positives += 1,
        }
        if matches!(event.kind, EventKind::Match | EventKind::Switch) {
            distance_sum += event.distance;
        }
        if let Some(object) = event.object {
            history.entry(object).or_default().push(event.kind);
        }
    }
    counts.num_objects = counts.matches + counts.misses;
    counts.num_predictions = counts.matches + counts.false_positives;
    counts.num_unique_objects = history.len();
    // 0/0 in py-motmetrics' MOTP, and NaN again in its combined MOTP (Σ motp·n).
    counts.match_term_sum = if counts.matches == 0 {
        f64::NAN
    } else {
        distance_sum
    };
    for kinds in history.values() {
        let tracked = kinds.iter().filter(|k| **k != EventKind::Miss).count();
        let ratio = tracked as f64 / kinds.len() as f64;
        if ratio >= 0.8 {
            counts.mostly_tracked += 1;
        } else if ratio >= 0.2 {
            counts.partially_tracked += 1;
        } else {
            counts.mostly_lost += 1;
        }
        counts.fragmentations += fragmentations(kinds);
    }
    counts
}

/// Transitions from tracked to missed between the first and last tracked frame.
fn fragmentations(kinds: &[EventKind]) -> usize {
    let tracked = |k: &EventKind| *k != EventKind::Miss;
    let (Some(first), Some(last)) = (
        kinds.iter().position(tracked),
        kinds.iter().rposition(tracked),
    ) else {
        return 0;
    };
    kinds[first..=last]
        .windows(2)
        .filter(|w| tracked(&w[0]) && !tracked(&w[1]))
        .count()
}
