//! `absent_view_thresh`: where a camera the timestep lacks would see, the BEV mean is over
//! fewer views, so a detection there starts a track only above the higher threshold; it
//! still continues the tracks it belongs to, and elsewhere nothing changes.
mod track_support;

use mcmot::geometry::Area;
use mcmot::model::bev::BevGrid;
use mcmot::track::*;
use track_support::detection;

const AREA: Area = Area::new(0.0, 10.0, 0.0, 10.0);

/// 1 on the left half of the area (x < 5), where the absent camera would see.
fn left_half() -> GroundMap {
    let grid = BevGrid::new(AREA, 0.5);
    let mut values = Vec::new();
    for row in 0..grid.rows {
        for column in 0..grid.columns {
            let (x, _) = grid.cell_center(row, column);
            values.push(if x < 5.0 { 1.0 } else { 0.0 });
        }
    }
    GroundMap::new(&grid, values).unwrap()
}

fn tracker(absent_view_thresh: f64) -> SortTracker {
    let config = SortConfig {
        min_hits: 1,
        absent_view_thresh,
        ..SortConfig::default()
    };
    SortTracker::new(config, None, None)
}

fn positions(sort: &SortTracker) -> Vec<(u64, f64)> {
    sort.tracks()
        .filter(|t| t.status == TrackStatus::Active)
        .map(|t| (t.id, t.cylinder.x))
        .collect()
}

#[test]
fn a_detection_where_an_absent_camera_looks_needs_the_higher_score_to_start_a_track() {
    let map = left_half();
    let maps = GroundMaps {
        absent_views: Some(&map),
        ..GroundMaps::default()
    };
    let dets = [
        detection(0.7, 2.0, 5.0),
        detection(0.9, 3.0, 2.0),
        detection(0.7, 8.0, 5.0),
    ];
    let mut sort = tracker(0.8);
    sort.update_in_area(&dets, AREA, Elapsed::ONE_STEP, maps)
        .unwrap();
    assert_eq!(
        positions(&sort),
        vec![(1, 3.0), (2, 8.0)],
        "the 0.7 at x = 2 is where the absent camera looks"
    );

    // Off (0), or with every camera present (no map), the 0.7 starts its track.
    let mut off = tracker(0.0);
    off.update_in_area(&dets, AREA, Elapsed::ONE_STEP, maps)
        .unwrap();
    assert_eq!(positions(&off).len(), 3);
    let mut all_present = tracker(0.8);
    all_present
        .update_in_area(&dets, AREA, Elapsed::ONE_STEP, GroundMaps::default())
        .unwrap();
    assert_eq!(positions(&all_present).len(), 3);
}

#[test]
fn a_track_goes_on_where_an_absent_camera_looks() {
    let map = left_half();
    let mut sort = tracker(0.8);
    let no_map = GroundMaps::default();
    sort.update_in_area(&[detection(0.7, 2.0, 5.0)], AREA, Elapsed::ONE_STEP, no_map)
        .unwrap();
    let absent = GroundMaps {
        absent_views: Some(&map),
        ..GroundMaps::default()
    };
    sort.update_in_area(&[detection(0.7, 2.2, 5.0)], AREA, Elapsed::ONE_STEP, absent)
        .unwrap();
    assert_eq!(positions(&sort), vec![(1, 2.2)]);
}

#[test]
fn absent_view_thresh_is_a_probability() {
    let mut config = TrackerConfig::Sort(SortConfig::default());
    config.set_knob("absent_view_thresh", 1.5).unwrap();
    let message = format!("{:#}", config.validate().unwrap_err());
    assert!(message.contains("absent_view_thresh"), "{message}");
}
