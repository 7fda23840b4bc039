//! Where the ground-plane misses are: recall split by how many cameras see each person. A
//! multi-view model misses mostly the people few cameras see, which the totals hide.
use super::dataset_eval::BevTruth;
use super::motmetrics::accumulator::{accumulate, EventKind};
use super::pairwise::pairwise_frames;
use super::Euclidean;
use crate::eval::bev_tracks::BevTrackRow;
use anyhow::Result;
use std::collections::{BTreeMap, HashMap};

/// The people seen by `views` cameras, over every frame of a split.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ViewsRecall {
    pub views: usize,
    /// Ground-truth points (person-frames).
    pub objects: usize,
    /// Of those, the ones no track matched (py-motmetrics' misses at the threshold).
    pub missed: usize,
}

impl ViewsRecall {
    pub fn recall(&self) -> f64 {
        1.0 - self.missed as f64 / self.objects as f64
    }
}

/// Recall in BEV at `threshold` metres per number of cameras with a box of the person, in
/// ascending order of that number; the misses are exactly those of [`super::dataset_eval::score_bev`].
pub fn recall_by_views(
    truth: &BevTruth,
    tracks: &[BevTrackRow],
    threshold: f64,
) -> Result<Vec<ViewsRecall>> {
    let sequence = truth.sequence(tracks)?;
    let events = accumulate(&pairwise_frames(&sequence, &Euclidean { threshold }));
    let mut by_views: BTreeMap<usize, ViewsRecall> = BTreeMap::new();
    let annotations = truth.dataset().split(truth.split());
    for (annotation, frame_events) in annotations.iter().zip(&events) {
        let views: HashMap<i64, usize> = annotation
            .persons
            .iter()
            .map(|p| (p.person_id, p.views.iter().flatten().count()))
            .collect();
        let mut count = |id: i64, missed: bool| {
            let views = views[&id];
            let row = by_views.entry(views).or_insert(ViewsRecall {
                views,
                objects: 0,
                missed: 0,
            });
            row.objects += 1;
            row.missed += usize::from(missed);
        };
        for event in frame_events {
            if let Some(id) = event.object {
                count(id, event.kind == EventKind::Miss);
            }
        }
    }
    Ok(by_views.into_values().collect())
}
