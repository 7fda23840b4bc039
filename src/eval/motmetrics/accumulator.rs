//! `MOTAccumulator.update`: per frame, first carry forward each object's last-ever pairing if
//! that hypothesis is present and within the threshold, then assign the rest maximizing the
//! number of pairs and minimizing their total distance second, then misses and false positives.
use crate::eval::assignment::motmetrics_assignment;
use crate::eval::frame_data::TrackId;
use crate::eval::pairwise::PairwiseFrame;
use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    Match,
    Switch,
    Miss,
    FalsePositive,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    pub kind: EventKind,
    pub object: Option<TrackId>,
    pub hypothesis: Option<TrackId>,
    /// The pair's distance for matches and switches.
    pub distance: f64,
}

/// The events of every frame, in the order py-motmetrics records them.
pub fn accumulate(frames: &[PairwiseFrame]) -> Vec<Vec<Event>> {
    // An object's last-ever hypothesis; never forgotten (max_switch_time is infinite).
    let mut last_pairing: HashMap<TrackId, TrackId> = HashMap::new();
    frames
        .iter()
        .map(|frame| frame_events(frame, &mut last_pairing))
        .collect()
}

fn frame_events(frame: &PairwiseFrame, last_pairing: &mut HashMap<TrackId, TrackId>) -> Vec<Event> {
    let (oids, hids) = (&frame.gt_ids, &frame.pred_ids);
    let mut distances = frame.distances.clone();
    let mut object_done = vec![false; oids.len()];
    let mut hypothesis_done = vec![false; hids.len()];
    let mut events = Vec::new();
    let pair = |i: usize, j: usize, kind, events: &mut Vec<Event>| {
        events.push(Event {
            kind,
            object: Some(oids[i]),
            hypothesis: Some(hids[j]),
            distance: frame.distances.get(i, j),
        });
    };
    if !oids.is_empty() && !hids.is_empty() {
        for (i, oid) in oids.iter().enumerate() {
            let Some(previous) = last_pairing.get(oid) else {
                continue;
            };
            let Some(j) = (0..hids.len()).find(|&j| !hypothesis_done[j] && hids[j] == *previous)
            else {
                continue;
            };
            if distances.get(i, j).is_finite() {
                object_done[i] = true;
                hypothesis_done[j] = true;
                pair(i, j, EventKind::Match, &mut events);
            }
        }
        for (i, &object) in object_done.iter().enumerate() {
            for (j, &hypothesis) in hypothesis_done.iter().enumerate() {
                if object || hypothesis {
                    distances.set(i, j, f64::NAN);
                }
            }
        }
        for (i, j) in motmetrics_assignment(&distances) {
            let switched = last_pairing.get(&oids[i]).is_some_and(|h| *h != hids[j]);
            let kind = if switched {
                EventKind::Switch
            } else {
                EventKind::Match
            };
            pair(i, j, kind, &mut events);
            object_done[i] = true;
            hypothesis_done[j] = true;
            last_pairing.insert(oids[i], hids[j]);
        }
    }
    for (i, &oid) in oids.iter().enumerate() {
        if !object_done[i] {
            events.push(Event {
                kind: EventKind::Miss,
                object: Some(oid),
                hypothesis: None,
                distance: f64::NAN,
            });
        }
    }
    for (j, &hid) in hids.iter().enumerate() {
        if !hypothesis_done[j] {
            events.push(Event {
                kind: EventKind::FalsePositive,
                object: None,
                hypothesis: Some(hid),
                distance: f64::NAN,
            });
        }
    }
    events
}
