//! The time between timesteps (docs/design.md §9): a timestamped interval of Δ seconds is a
//! prediction over Δ and counts as Δ / dt whole steps against the patience knobs; without
//! timestamps every timestep is one step.
use mcmot::geometry::{Area, Cylinder};
use mcmot::track::elapsed::ClockError;
use mcmot::track::*;

const DT: f64 = 0.5;

fn det(x: f64) -> Detection {
    QueryOutput {
        score: 0.9,
        cylinder: Cylinder {
            x,
            y: 5.0,
            height: 1.7,
            radius: 0.3,
        },
        embedding: vec![x as f32],
    }
    .detection()
}

fn area() -> Area {
    Area::new(-10.0, 20.0, -10.0, 20.0)
}

fn after(seconds: f64) -> Elapsed {
    Elapsed::between(Some(100.0), Some(100.0 + seconds), DT).unwrap()
}

fn ids(sort: &SortTracker) -> Vec<u64> {
    sort.tracks().map(|t| t.id).collect()
}

#[test]
fn timestamps_give_the_interval_in_steps_and_must_keep_increasing() {
    assert_eq!(Elapsed::between(None, None, DT), Ok(Elapsed::ONE_STEP));
    assert_eq!(Elapsed::between(None, Some(7.0), DT), Ok(Elapsed::ONE_STEP));
    assert_eq!(after(1.0).steps(), 2.0);
    assert_eq!(after(1.0).seconds(DT), 1.0);
    // A jittering clock still counts whole steps, and every timestep at least one.
    assert_eq!(after(0.98).whole_steps(), 2);
    assert_eq!(after(0.1).whole_steps(), 1);
    assert_eq!(after(1e30).whole_steps(), u32::MAX);
    assert_eq!(
        Elapsed::between(Some(3.0), Some(3.0), DT),
        Err(ClockError::NotIncreasing {
            last: 3.0,
            now: 3.0
        })
    );
    assert_eq!(
        Elapsed::between(Some(3.0), None, DT),
        Err(ClockError::Missing { last: 3.0 })
    );
}

/// A walker at 1 m/s seen every 0.5 s, then after a 1.5 s gap (a client that fell behind):
/// its track predicts over the whole interval and keeps the walker, where a tracker that
/// took the gap for one step predicts 1 m short, past `match_dist`, and starts a new track.
#[test]
fn a_longer_interval_is_a_longer_prediction_not_a_new_track() {
    let config = SortConfig {
        min_hits: 1,
        match_dist: 0.6,
        inactive_patience: 5,
        track_thresh: 1.0,
        ..SortConfig::default()
    };
    let walk = |timed: bool| {
        let mut sort = SortTracker::new(config, None, None);
        for step in 0..6 {
            let x = f64::from(step) * 0.5;
            sort.update_in_area(&[det(x)], area(), after(0.5), GroundMaps::default())
                .unwrap();
        }
        let gap = if timed { after(1.5) } else { Elapsed::ONE_STEP };
        sort.update_in_area(&[det(4.0)], area(), gap, GroundMaps::default())
            .unwrap();
        ids(&sort)
    };
    assert_eq!(walk(true), [1]);
    assert_eq!(walk(false), [1, 2], "one step's prediction falls 1 m short");
}

#[test]
fn an_interval_counts_its_whole_steps_against_the_patience() {
    let config = SortConfig {
        min_hits: 1,
        inactive_patience: 2,
        track_thresh: 1.0,
        ..SortConfig::default()
    };
    let unseen_for = |elapsed: Elapsed| {
        let mut sort = SortTracker::new(config, None, None);
        sort.update_in_area(
            &[det(0.0)],
            area(),
            Elapsed::ONE_STEP,
            GroundMaps::default(),
        )
        .unwrap();
        sort.update_in_area(&[], area(), elapsed, GroundMaps::default())
            .unwrap();
        sort.tracks().map(|t| t.inactive_steps).collect::<Vec<_>>()
    };
    assert_eq!(unseen_for(Elapsed::ONE_STEP), [1]);
    assert_eq!(unseen_for(after(1.0)), [2], "1 s is two steps of 0.5 s");
    assert!(
        unseen_for(after(1.5)).is_empty(),
        "three steps outlast a patience of 2"
    );

    // The queries tracker counts the same way.
    let queries = |elapsed: Elapsed| {
        let mut tracker = Tracker::new(QueriesConfig {
            inactive_patience: 2,
            ..QueriesConfig::default()
        });
        let seen = QueryOutput {
            score: 0.9,
            ..query(0.0)
        };
        let missed = QueryOutput {
            score: 0.1,
            ..query(0.0)
        };
        tracker.update(&[], &[seen]).unwrap();
        tracker.update(std::slice::from_ref(&missed), &[]).unwrap();
        tracker
            .update_after(std::slice::from_ref(&missed), &[], elapsed)
            .unwrap();
        tracker.tracks().count()
    };
    assert_eq!(queries(Elapsed::ONE_STEP), 1);
    assert_eq!(queries(after(1.0)), 0);
}

fn query(x: f64) -> QueryOutput {
    QueryOutput {
        score: 0.0,
        cylinder: det(x).cylinder,
        embedding: vec![x as f32],
    }
}
