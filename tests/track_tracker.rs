//! The online tracker's state machine and the SORT baseline (docs/design.md §9).
use mcmot::geometry::Cylinder;
use mcmot::track::*;

fn out(score: f64, x: f64, y: f64) -> QueryOutput {
    QueryOutput {
        score,
        cylinder: Cylinder {
            x,
            y,
            height: 1.7,
            radius: 0.3,
        },
        embedding: vec![x as f32, y as f32],
    }
}

fn det(score: f64, x: f64, y: f64) -> Detection {
    out(score, x, y).detection()
}

/// SORT as the tests below assume it unless they say otherwise: no second pass over weak
/// detections, and tracks coast for 3 steps.
fn sort_config() -> SortConfig {
    SortConfig {
        track_thresh: 1.0,
        inactive_patience: 3,
        ..SortConfig::default()
    }
}

fn ids(t: &Tracker, status: TrackStatus) -> Vec<u64> {
    t.tracks()
        .filter(|t| t.status == status)
        .map(|t| t.id)
        .collect()
}

/// SORT with min_hits 1: every track is reported (and keeps its id) from its first detection.
fn sort_reporting_at_once() -> SortTracker {
    SortTracker::new(
        SortConfig {
            min_hits: 1,
            ..sort_config()
        },
        None,
        None,
    )
}

fn ids_and_statuses(sort: &SortTracker) -> Vec<(u64, TrackStatus)> {
    sort.tracks().map(|t| (t.id, t.status)).collect()
}

#[test]
fn detections_start_tracks_and_duplicates_are_suppressed() {
    let mut t = Tracker::new(QueriesConfig::default());
    t.update(
        &[],
        &[
            out(0.9, 0.0, 0.0),
            out(0.8, 0.1, 0.0),
            out(0.3, 5.0, 5.0),
            out(0.7, 2.0, 0.0),
        ],
    )
    .unwrap();
    assert_eq!(ids(&t, TrackStatus::Active), [1, 2]);
    assert_eq!(t.tracks().nth(1).unwrap().cylinder.x, 2.0);
    // A new detection on top of a kept track is a duplicate; one 1 m away is a new person.
    t.update(
        &[out(0.9, 0.05, 0.0), out(0.9, 2.0, 0.0)],
        &[out(0.95, 0.1, 0.1), out(0.9, 1.0, 0.0)],
    )
    .unwrap();
    assert_eq!(ids(&t, TrackStatus::Active), [1, 2, 3]);
    assert_eq!(
        t.tracks().next().unwrap().cylinder.x,
        0.05,
        "the track follows its query's output"
    );
    assert_eq!(t.track_queries()[0].embedding, [0.05f32, 0.0]);
}

#[test]
fn two_tracks_converging_on_one_person_keep_the_stronger() {
    let mut t = Tracker::new(QueriesConfig::default());
    t.update(&[], &[out(0.9, 0.0, 0.0), out(0.8, 1.0, 0.0)])
        .unwrap();
    assert_eq!(ids(&t, TrackStatus::Active), [1, 2]);
    // Track 2's query drifts onto track 1's person with a higher score: track 2 survives.
    t.update(&[out(0.7, 0.0, 0.0), out(0.95, 0.1, 0.0)], &[])
        .unwrap();
    assert_eq!(ids(&t, TrackStatus::Active), [2]);
    assert!(
        ids(&t, TrackStatus::Inactive).is_empty(),
        "the duplicate ends"
    );
    // Apart again, nothing is suppressed.
    t.update(&[out(0.9, 0.1, 0.0)], &[out(0.9, 3.0, 0.0)])
        .unwrap();
    assert_eq!(ids(&t, TrackStatus::Active), [2, 3]);
}

#[test]
fn tracks_sleep_wake_up_under_their_id_and_expire() {
    let config = QueriesConfig {
        inactive_patience: 2,
        ..QueriesConfig::default()
    };
    let mut t = Tracker::new(config);
    t.update(&[], &[out(0.9, 0.0, 0.0)]).unwrap();
    t.update(&[out(0.2, 0.0, 0.0)], &[]).unwrap();
    assert_eq!(ids(&t, TrackStatus::Inactive), [1]);
    assert_eq!(
        t.tracks().next().unwrap().cylinder.x,
        0.0,
        "a sleeping track keeps its last confident cylinder"
    );
    t.update(&[out(0.9, 0.4, 0.0)], &[]).unwrap();
    assert_eq!(
        ids(&t, TrackStatus::Active),
        [1],
        "revived under the same id"
    );
    // Asleep for `inactive_patience` steps: gone, and its id is never given out again.
    for _ in 0..3 {
        let outputs: Vec<_> = t.tracks().map(|_| out(0.1, 0.4, 0.0)).collect();
        t.update(&outputs, &[]).unwrap();
    }
    assert_eq!(t.tracks().len(), 0);
    t.update(&[], &[out(0.9, 0.4, 0.0)]).unwrap();
    assert_eq!(ids(&t, TrackStatus::Active), [2]);
}

#[test]
fn a_mismatched_output_count_is_an_error_and_changes_nothing() {
    let mut t = Tracker::new(QueriesConfig::default());
    t.update(&[], &[out(0.9, 0.0, 0.0)]).unwrap();
    let before = t.clone();
    assert!(t.update(&[], &[out(0.9, 3.0, 0.0)]).is_err());
    assert_eq!(t, before);
}

#[test]
fn bad_tracker_config_is_rejected() {
    for (bad, field) in [
        (
            TrackerConfig::Queries(QueriesConfig {
                det_thresh: 1.5,
                ..QueriesConfig::default()
            }),
            "det_thresh",
        ),
        (
            TrackerConfig::Sort(SortConfig {
                min_hits: 0,
                ..SortConfig::default()
            }),
            "min_hits",
        ),
        (
            TrackerConfig::SortHeatmap(SortHeatmapConfig {
                looks: LookConfig {
                    reid_gate: 0.0,
                    ..LookConfig::default()
                },
                ..SortHeatmapConfig::default()
            }),
            "reid_gate",
        ),
    ] {
        let message = bad.validate().unwrap_err().to_string();
        assert!(message.contains(field), "{message}");
    }
}

#[test]
fn each_kind_has_exactly_its_knobs_and_an_override_of_another_kinds_is_refused() {
    let queries = TrackerConfig::default_for(TrackerKind::Queries);
    let heatmap = TrackerConfig::default_for(TrackerKind::SortHeatmap);
    assert_eq!(queries.knob("reid_thresh"), Some(0.4));
    assert_eq!(queries.knob("min_hits"), None);
    assert_eq!(
        TrackerConfig::default_for(TrackerKind::Sort).knob("look_gate"),
        None
    );
    assert_eq!(heatmap.knob("look_gate"), Some(2.5));
    let overridden = heatmap.with_overrides(Some(0.7), Some(0.2), None).unwrap();
    assert_eq!(overridden.knob("det_thresh"), Some(0.7));
    assert_eq!(overridden.knob("track_thresh"), Some(0.2));
    let message = heatmap
        .with_overrides(None, None, Some(0.3))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("`reid_thresh`") && message.contains("sort-heatmap"),
        "{message}"
    );
    let mut config = heatmap;
    let message = config.set_knob("min_hits", 1.5).unwrap_err().to_string();
    assert!(
        message.contains("min_hits") && message.contains("whole"),
        "{message}"
    );
}

#[test]
fn sort_keeps_identities_of_two_walkers_through_a_missed_detection() {
    let mut sort = SortTracker::new(sort_config(), None, None);
    let mut seen = Vec::new();
    for step in 0..12 {
        let s = step as f64 * 0.65; // 1.3 m/s at 0.5 s per step
        let mut dets = vec![det(0.9, s, 0.0), det(0.9, 10.0 - s, 3.0)];
        if step == 6 {
            dets.pop(); // the second walker is missed once
        }
        sort.update(&dets).unwrap();
        let mut active: Vec<(u64, f64)> = sort
            .tracks()
            .filter(|t| t.status == TrackStatus::Active)
            .map(|t| (t.id, t.cylinder.y))
            .collect();
        active.sort_by_key(|a| a.0);
        seen.push(active);
    }
    for (step, active) in seen.iter().enumerate() {
        // New tracks are tentative (unreported) until their second detection.
        let expected: Vec<u64> = match step {
            0 => vec![],
            6 => vec![1],
            _ => vec![1, 2],
        };
        assert_eq!(
            active.iter().map(|a| a.0).collect::<Vec<_>>(),
            expected,
            "step {step}"
        );
    }
    assert!(seen[11][1].1 > 2.0, "id 2 is still the walker at y = 3");
}

#[test]
fn sort_reports_no_one_frame_flicker_and_suppresses_duplicate_detections() {
    let mut sort = SortTracker::new(sort_config(), None, None);
    let mut ids_seen = std::collections::BTreeSet::new();
    for step in 0..6 {
        let s = step as f64 * 0.65;
        // A walker detected twice, 10 cm apart (two queries on one person) ...
        let mut dets = vec![det(0.9, s, 0.0), det(0.8, s + 0.1, 0.0)];
        // ... and a false detection that appears once, far away.
        if step == 3 {
            dets.push(det(0.95, 20.0, 5.0));
        }
        sort.update(&dets).unwrap();
        for t in sort.tracks().filter(|t| t.status == TrackStatus::Active) {
            ids_seen.insert(t.id);
        }
    }
    assert_eq!(ids_seen.into_iter().collect::<Vec<_>>(), vec![1]);
}

#[test]
fn sort_weak_detections_continue_followed_tracks_but_never_start_one() {
    let config = SortConfig {
        det_thresh: 0.5,
        track_thresh: 0.2,
        ..sort_config()
    };
    let mut sort = SortTracker::new(config, None, None);
    let active_ids = |sort: &SortTracker| -> Vec<u64> {
        sort.tracks()
            .filter(|t| t.status == TrackStatus::Active)
            .map(|t| t.id)
            .collect()
    };
    for step in 0..8 {
        let s = step as f64 * 0.65;
        // The walker fades to a weak score from step 3 on; a weak ghost far away never
        // becomes a track; a weak detection below `track_thresh` is ignored.
        let score = if step < 3 { 0.9 } else { 0.3 };
        let dets = vec![
            det(score, s, 0.0),
            det(0.3, 20.0, 5.0),
            det(0.1, 10.0, 10.0),
        ];
        sort.update(&dets).unwrap();
        let expected: Vec<u64> = if step == 0 { vec![] } else { vec![1] };
        assert_eq!(active_ids(&sort), expected, "step {step}");
    }
    let walker = sort.tracks().next().unwrap();
    assert!(
        (walker.cylinder.x - 7.0 * 0.65).abs() < 0.3,
        "the weak detections moved it"
    );
    assert!((walker.score - 0.3).abs() < 1e-9);

    // A track that missed a step is coasting: a weak detection does not revive it, a
    // strong one does.
    let mut sort = SortTracker::new(config, None, None);
    for step in 0..6 {
        let s = step as f64 * 0.65;
        let dets = match step {
            0..=2 => vec![det(0.9, s, 0.0)],
            3 => vec![],
            4 => vec![det(0.3, s, 0.0)],
            _ => vec![det(0.9, s, 0.0)],
        };
        sort.update(&dets).unwrap();
        let expected: Vec<u64> = match step {
            0 | 3 | 4 => vec![],
            _ => vec![1],
        };
        assert_eq!(active_ids(&sort), expected, "coasting, step {step}");
    }
}

#[test]
fn sort_weak_detections_are_taken_only_within_weak_match_dist() {
    // A walker at 1.3 m/s seen for three steps, then only a weak detection 1.5 m off its
    // path, one interval of 1 s (two steps) later: the filter's gate reaches it.
    let run = |weak_match_dist: f64| -> Option<TrackStatus> {
        let config = SortConfig {
            det_thresh: 0.5,
            track_thresh: 0.2,
            min_hits: 1,
            match_dist: 3.0,
            measure_std: 0.4,
            accel_std: 0.5,
            weak_match_dist,
            ..sort_config()
        };
        let mut sort = SortTracker::new(config, None, None);
        for step in 0..3 {
            sort.update(&[det(0.9, step as f64 * 0.65, 0.0)]).unwrap();
        }
        let area = mcmot::geometry::Area::new(-10.0, 10.0, -10.0, 10.0);
        let two_steps = Elapsed::between(Some(0.0), Some(1.0), 0.5).unwrap();
        sort.update_in_area(
            &[det(0.3, 2.6, 1.5)],
            area,
            two_steps,
            GroundMaps::default(),
        )
        .unwrap();
        let status = sort.tracks().next().map(|t| t.status);
        status
    };
    // Off (0: match_dist caps it): the weak detection moves the track 1.5 m sideways.
    assert_eq!(run(0.0), Some(TrackStatus::Active));
    // At 1 m the track misses instead.
    assert_eq!(run(1.0), Some(TrackStatus::Inactive));
    let mut bad = TrackerConfig::Sort(sort_config());
    bad.set_knob("weak_match_dist", -1.0).unwrap();
    let message = format!("{:#}", bad.validate().unwrap_err());
    assert!(message.contains("weak_match_dist"), "{message}");
}

#[test]
fn sort_reports_the_detection_it_took_not_the_filters_smoothed_position() {
    // A walker turns: a filter that trusts its detections little would still be heading on.
    let mut sort = SortTracker::new(
        SortConfig {
            measure_std: 0.6,
            ..sort_config()
        },
        None,
        None,
    );
    let path = [(0.0, 0.0), (0.7, 0.0), (1.4, 0.0), (2.1, 0.0), (2.1, 0.7)];
    for &(x, y) in &path {
        sort.update(&[det(0.9, x, y)]).unwrap();
    }
    let track = sort.tracks().next().unwrap();
    assert_eq!((track.cylinder.x, track.cylinder.y), (2.1, 0.7));
}

#[test]
fn sort_weak_detections_at_the_areas_edge_continue_no_track() {
    // A walker leaves a 10 x 10 m area through x = 10, fading as the model stops seeing
    // an annotated person; another fades the same way in the middle.
    let area = mcmot::geometry::Area::new(0.0, 10.0, 0.0, 10.0);
    let run = |edge_margin: f64| -> Vec<Vec<u64>> {
        let config = SortConfig {
            det_thresh: 0.5,
            track_thresh: 0.2,
            min_hits: 1,
            edge_margin,
            ..sort_config()
        };
        let mut sort = SortTracker::new(config, None, None);
        (0..4)
            .map(|step| {
                let score = if step < 2 { 0.9 } else { 0.3 };
                let x = 8.8 + 0.3 * step as f64;
                let dets = [det(score, x, 5.0), det(score, 5.0, 2.0 + 0.3 * step as f64)];
                sort.update_in_area(&dets, area, Elapsed::ONE_STEP, GroundMaps::default())
                    .unwrap();
                let mut active: Vec<u64> = sort
                    .tracks()
                    .filter(|t| t.status == TrackStatus::Active)
                    .map(|t| t.id)
                    .collect();
                active.sort();
                active
            })
            .collect()
    };
    // Off: both follow their weak detections.
    assert_eq!(run(0.0), vec![vec![1, 2]; 4]);
    // Within 0.5 m of the edge (x > 9.5 from step 3) the weak detection is dropped; a strong
    // one near the edge (step 1, x 9.1) and a weak one inside still count.
    assert_eq!(run(0.5), vec![vec![1, 2], vec![1, 2], vec![1, 2], vec![2]]);
    let mut bad = TrackerConfig::Sort(sort_config());
    bad.set_knob("edge_margin", -1.0).unwrap();
    let message = format!("{:#}", bad.validate().unwrap_err());
    assert!(message.contains("edge_margin"), "{message}");
}

#[test]
fn sort_reports_a_missed_track_at_its_prediction_for_report_coasting_steps() {
    // A walker at 1 m/s along x (0.5 m a step), in the middle of a 20 x 10 m area, whom the
    // model misses from step 3 on; another stands near the edge at x 19.8 and is missed too.
    let area = mcmot::geometry::Area::new(0.0, 20.0, 0.0, 10.0);
    let run = |report_coasting: u32| -> Vec<Vec<(u64, TrackStatus, f64)>> {
        let config = SortConfig {
            min_hits: 1,
            inactive_patience: 3,
            edge_margin: 0.5,
            measure_std: 0.05,
            report_coasting,
            ..sort_config()
        };
        let mut sort = SortTracker::new(config, None, None);
        (0..6)
            .map(|step| {
                let dets = if step < 3 {
                    vec![det(0.9, 5.0 + 0.5 * step as f64, 5.0), det(0.9, 19.8, 2.0)]
                } else {
                    Vec::new()
                };
                sort.update_in_area(&dets, area, Elapsed::ONE_STEP, GroundMaps::default())
                    .unwrap();
                sort.tracks()
                    .map(|t| (t.id, t.status, t.cylinder.x))
                    .collect()
            })
            .collect()
    };
    let statuses = |steps: &[Vec<(u64, TrackStatus, f64)>], id: u64| -> Vec<Option<TrackStatus>> {
        steps
            .iter()
            .map(|tracks| tracks.iter().find(|t| t.0 == id).map(|t| t.1))
            .collect()
    };
    use TrackStatus::{Active, Inactive, Predicted};
    // Off: a miss makes a track inactive, as before.
    let off = run(0);
    let missed_then_inactive = [
        Some(Active),
        Some(Active),
        Some(Active),
        Some(Inactive),
        Some(Inactive),
    ];
    assert_eq!(statuses(&off, 1)[..5], missed_then_inactive);
    // Two steps: reported at the filter's prediction, then inactive; never beyond the
    // patience (the track is dropped after step 5's fourth miss would exceed it).
    let two = run(2);
    assert_eq!(
        statuses(&two, 1),
        [
            Some(Active),
            Some(Active),
            Some(Active),
            Some(Predicted),
            Some(Predicted),
            Some(Inactive)
        ]
    );
    // The prediction walks on at the walker's pace: past the last detection at x 6.
    let x3 = two[3].iter().find(|t| t.0 == 1).unwrap().2;
    let x4 = two[4].iter().find(|t| t.0 == 1).unwrap().2;
    assert!(x3 > 6.2 && x3 < 6.8 && x4 > x3 + 0.3, "{x3} {x4}");
    // The one predicted within edge_margin of the area's edge is not reported.
    assert_eq!(statuses(&two, 2)[3..5], [Some(Inactive), Some(Inactive)]);
    // Rows of the track file are the reported tracks: detected or predicted.
    assert!(Predicted.is_reported() && Active.is_reported() && !Inactive.is_reported());
    let mut bad = TrackerConfig::Sort(sort_config());
    let message = format!("{:#}", bad.set_knob("report_coasting", 0.5).unwrap_err());
    assert!(message.contains("report_coasting"), "{message}");
}

#[test]
fn sort_with_min_hits_one_reports_a_track_at_its_first_detection() {
    let mut sort = sort_reporting_at_once();
    sort.update(&[det(0.9, 0.0, 0.0)]).unwrap();
    assert_eq!(ids_and_statuses(&sort), [(1, TrackStatus::Active)]);
    // Confirmed at once, so a miss lets it coast under its id instead of ending it.
    sort.update(&[]).unwrap();
    assert_eq!(ids_and_statuses(&sort), [(1, TrackStatus::Inactive)]);
    sort.update(&[det(0.9, 0.1, 0.0)]).unwrap();
    assert_eq!(ids_and_statuses(&sort), [(1, TrackStatus::Active)]);
}

#[test]
fn sort_coasts_for_the_configs_patience_and_gates_at_its_match_distance() {
    let config = SortConfig {
        min_hits: 1,
        inactive_patience: 1,
        match_dist: 2.0,
        ..SortConfig::default()
    };
    let mut sort = SortTracker::new(config, None, None);
    sort.update(&[det(0.9, 0.0, 0.0)]).unwrap();
    sort.update(&[]).unwrap();
    // 1.5 m from where it stood: inside the 2 m gate, so the coasting track takes it.
    sort.update(&[det(0.9, 1.5, 0.0)]).unwrap();
    let ids: Vec<u64> = sort.tracks().map(|t| t.id).collect();
    assert_eq!(ids, [1]);
    // Two misses are more than a patience of one.
    sort.update(&[]).unwrap();
    sort.update(&[]).unwrap();
    assert_eq!(sort.tracks().count(), 0);
}

#[test]
fn kalman_mahalanobis_distance_is_the_innovation_in_standard_deviations() {
    use mcmot::track::kalman::GroundKalman;
    // Fresh: position variance 0.15², plus detection noise 0.15², so S = 2·0.0225·I.
    let filter = GroundKalman::new(0.0, 0.0, 1.0, 0.15);
    let d2 = filter.mahalanobis_squared()(0.3, 0.0);
    assert!((d2 - 0.09 / 0.045).abs() < 1e-12, "{d2}");
    assert!((filter.mahalanobis_squared()(0.0, -0.3) - d2).abs() < 1e-12);
    // A prediction adds the velocity's uncertainty: the same offset is fewer deviations.
    let mut predicted = filter.clone();
    predicted.predict(0.5);
    assert!(predicted.mahalanobis_squared()(0.3, 0.0) < d2 / 5.0);
}

#[test]
fn sort_gate_is_wide_for_a_new_track_and_near_a_metre_for_a_steady_one() {
    // Seen once, its velocity unknown: a detection 1.5 m on still continues it ...
    let mut sort = sort_reporting_at_once();
    sort.update(&[det(0.9, 0.0, 0.0)]).unwrap();
    sort.update(&[det(0.9, 1.5, 0.0)]).unwrap();
    assert_eq!(ids_and_statuses(&sort), [(1, TrackStatus::Active)]);
    // ... but never one past the cap in metres.
    let mut sort = sort_reporting_at_once();
    sort.update(&[det(0.9, 0.0, 0.0)]).unwrap();
    sort.update(&[det(0.9, 2.1, 0.0)]).unwrap();
    assert_eq!(
        ids_and_statuses(&sort),
        [(1, TrackStatus::Inactive), (2, TrackStatus::Active)]
    );

    // Walking steadily at 1.3 m/s, the filter is sure of it: 1.4 m to the side of where it
    // must be is another person, who gets a new id while the walker coasts; 0.4 m to the
    // side is still the walker.
    let steady_walker_then_aside = |aside: f64| -> Vec<(u64, TrackStatus)> {
        let mut sort = sort_reporting_at_once();
        for step in 0..8 {
            sort.update(&[det(0.9, step as f64 * 0.65, 0.0)]).unwrap();
        }
        sort.update(&[det(0.9, 8.0 * 0.65, aside)]).unwrap();
        ids_and_statuses(&sort)
    };
    assert_eq!(
        steady_walker_then_aside(1.4),
        [(1, TrackStatus::Inactive), (2, TrackStatus::Active)]
    );
    assert_eq!(steady_walker_then_aside(0.4), [(1, TrackStatus::Active)]);
}

fn seen_in(score: f64, x: f64, y: f64, shirt: [f32; 3]) -> Detection {
    Detection {
        look: Some(mcmot::appearance::Look {
            torso: shirt,
            legs: [0.1; 3],
        }),
        ..det(score, x, y)
    }
}

const RED: [f32; 3] = [0.8, 0.1, 0.1];
const BLUE: [f32; 3] = [0.1, 0.1, 0.8];

/// Where the track that started at x = 0 is after two people 3 m apart (red at 0, blue at 3)
/// are next seen 1.2 m and 1.8 m along, blue first: each nearer to the other's start.
fn red_track_x_after_crossing(look_weight: f64) -> f64 {
    let mut sort = SortTracker::new(
        SortConfig {
            min_hits: 1,
            ..sort_config()
        },
        Some(LookConfig {
            look_weight,
            ..LookConfig::default()
        }),
        None,
    );
    sort.update(&[seen_in(0.9, 0.0, 0.0, RED), seen_in(0.9, 3.0, 0.0, BLUE)])
        .unwrap();
    sort.update(&[seen_in(0.9, 1.2, 0.0, BLUE), seen_in(0.9, 1.8, 0.0, RED)])
        .unwrap();
    let red = sort.tracks().find(|t| t.id == 1).unwrap();
    assert_eq!(sort.tracks().count(), 2);
    red.cylinder.x
}

#[test]
fn sort_with_looks_keeps_ids_on_the_colours_where_distance_alone_swaps_them() {
    // The filter's corrected position lies between its prediction and the detection.
    assert!(
        red_track_x_after_crossing(0.0) < 1.5,
        "by distance alone the red track takes the nearer, blue detection"
    );
    assert!(
        red_track_x_after_crossing(4.0) > 1.5,
        "with looks it takes the red one"
    );
}

#[test]
fn sort_look_gate_starts_a_new_id_for_other_colours_and_ignores_a_missing_look() {
    let mut sort = SortTracker::new(
        SortConfig {
            min_hits: 1,
            ..sort_config()
        },
        Some(LookConfig {
            look_gate: 0.35,
            ..LookConfig::default()
        }),
        None,
    );
    sort.update(&[seen_in(0.9, 0.0, 0.0, RED)]).unwrap();
    sort.update(&[det(0.9, 0.2, 0.0)]).unwrap();
    assert_eq!(
        ids_and_statuses(&sort),
        [(1, TrackStatus::Active)],
        "a detection no camera shows is gated by position alone"
    );
    sort.update(&[seen_in(0.9, 0.4, 0.0, BLUE)]).unwrap();
    assert_eq!(
        ids_and_statuses(&sort),
        [(1, TrackStatus::Inactive), (2, TrackStatus::Active)]
    );
}

/// A red walker seen at x = 0, 0.7 and 1.4, then unseen for `unseen` steps, then someone in
/// `shirt` 4 m to the side of where it was last seen: the tracker after that step.
fn after_a_return(reid_patience: u32, unseen: usize, shirt: [f32; 3]) -> SortTracker {
    let mut sort = SortTracker::new(
        SortConfig {
            min_hits: 1,
            ..sort_config()
        },
        Some(LookConfig {
            look_gate: 0.35,
            reid_patience,
            ..LookConfig::default()
        }),
        None,
    );
    for step in 0..3 {
        sort.update(&[seen_in(0.9, 0.7 * step as f64, 0.0, RED)])
            .unwrap();
    }
    for _ in 0..unseen {
        sort.update(&[]).unwrap();
    }
    sort.update(&[seen_in(0.9, 1.4, 4.0, shirt)]).unwrap();
    sort
}

#[test]
fn sort_reidentifies_a_lost_track_by_its_look_within_its_patience_and_reach() {
    // Unseen for 6 steps (3 s), beyond the 3 steps it coasts: a person walks 4 m in that time.
    let sort = after_a_return(10, 6, RED);
    assert_eq!(
        ids_and_statuses(&sort),
        [(1, TrackStatus::Active)],
        "same look: same id"
    );
    let revived = sort.tracks().next().unwrap().cylinder;
    assert!(
        (revived.x - 1.4).abs() < 1e-9 && (revived.y - 4.0).abs() < 1e-9,
        "the revived track starts afresh at the detection, got {revived:?}"
    );
    let ids = |reid_patience, unseen, shirt| {
        ids_and_statuses(&after_a_return(reid_patience, unseen, shirt))
    };
    assert_eq!(
        ids(0, 6, RED),
        [(2, TrackStatus::Active)],
        "without re-identification the lost track is gone and a new id starts"
    );
    assert_eq!(
        ids(5, 6, RED),
        [(2, TrackStatus::Active)],
        "past its re-identification patience the track is gone"
    );
    assert_eq!(
        ids(10, 6, BLUE),
        [(1, TrackStatus::Inactive), (2, TrackStatus::Active)],
        "another look is someone else"
    );
    assert_eq!(
        ids(10, 1, RED),
        [(1, TrackStatus::Inactive), (2, TrackStatus::Active)],
        "4 m in 1 s is farther than a person walks"
    );
}

/// A detection the association heads describe: where it was a step before, and who it is.
fn described(x: f64, previous: [f64; 2], embedding: [f32; 2]) -> Detection {
    Detection {
        previous: Some(previous),
        embedding: Some(Embedding(embedding.to_vec())),
        ..det(0.9, x, 0.0)
    }
}

/// Where the track that started at x = 0 is after two people 3 m apart (first at 0, second at
/// 3) are next seen 1.8 m and 1.2 m along, each nearer to the other's start: by the motion
/// head's previous positions, by the embeddings, or by neither.
fn first_track_x_after_crossing(learned: LearnedConfig) -> f64 {
    let mut sort = SortTracker::new(
        SortConfig {
            min_hits: 1,
            ..sort_config()
        },
        None,
        Some(learned),
    );
    sort.update(&[
        described(0.0, [0.0, 0.0], [1.0, 0.0]),
        described(3.0, [3.0, 0.0], [0.0, 1.0]),
    ])
    .unwrap();
    sort.update(&[
        described(1.2, [3.0, 0.0], [0.0, 1.0]),
        described(1.8, [0.0, 0.0], [1.0, 0.0]),
    ])
    .unwrap();
    let first = sort.tracks().find(|t| t.id == 1).unwrap();
    assert_eq!(sort.tracks().count(), 2);
    first.cylinder.x
}

#[test]
fn sort_keeps_ids_by_the_motion_heads_previous_positions_or_the_embeddings() {
    let off = LearnedConfig::default();
    assert!(
        first_track_x_after_crossing(off) < 1.5,
        "by the Kalman prediction alone the first track takes the nearer detection"
    );
    let motion = LearnedConfig {
        motion_weight: 1.0,
        ..off
    };
    assert!(
        first_track_x_after_crossing(motion) > 1.5,
        "the detection that came from 0"
    );
    let embeddings = LearnedConfig {
        embedding_weight: 4.0,
        ..off
    };
    assert!(
        first_track_x_after_crossing(embeddings) > 1.5,
        "the one that embeds alike"
    );
    let gated = LearnedConfig {
        embedding_gate: 0.5,
        ..off
    };
    assert!(
        first_track_x_after_crossing(gated) > 1.5,
        "the gate keeps the other one out"
    );
}
