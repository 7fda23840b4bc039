//! `coast_support`: SORT keeps reporting a missed track while the BEV heatmap says someone
//! stands at its prediction (two people merged into one peak), and only then.
mod track_support;

use mcmot::geometry::Area;
use mcmot::model::bev::BevGrid;
use mcmot::track::*;
use track_support::detection;

fn det(x: f64, y: f64) -> Detection {
    detection(0.9, x, y)
}

/// A heatmap over `area` at 0.5 m cells: each (x, y, p) gives p to the cells within 0.5 m
/// of (x, y); 0.01 elsewhere.
fn heat(area: Area, people: &[(f64, f64, f32)]) -> GroundMap {
    let grid = BevGrid::new(area, 0.5);
    let mut values = Vec::new();
    for row in 0..grid.rows {
        for column in 0..grid.columns {
            let (x, y) = grid.cell_center(row, column);
            let p = people
                .iter()
                .filter(|&&(px, py, _)| (px - x).hypot(py - y) <= 0.5)
                .map(|&(_, _, p)| p)
                .fold(0.01, f32::max);
            values.push(p);
        }
    }
    GroundMap::new(&grid, values).unwrap()
}

/// Two walkers 0.6 m apart at 1 m/s along x. From step 3 on the model gives one peak, at the
/// first, and heat `b_heat` where the second walks. The second's status at every step.
fn second_walker(coast_support: f64, b_heat: f32) -> Vec<Option<TrackStatus>> {
    let area = Area::new(0.0, 20.0, 0.0, 10.0);
    let config = SortConfig {
        min_hits: 1,
        track_thresh: 1.0,
        inactive_patience: 3,
        measure_std: 0.05,
        report_coasting: 1,
        coast_support,
        ..SortConfig::default()
    };
    let mut sort = SortTracker::new(config, None, None);
    (0..7)
        .map(|step| {
            let x = 5.0 + 0.5 * step as f64;
            let (a, b) = ((x, 5.0), (x, 5.6));
            let mut dets = vec![det(a.0, a.1)];
            if step < 3 {
                dets.push(det(b.0, b.1));
            }
            let map = if step < 3 {
                heat(area, &[(a.0, a.1, 0.9), (b.0, b.1, 0.9)])
            } else {
                heat(area, &[(a.0, a.1, 0.9), (b.0, b.1, b_heat)])
            };
            sort.update_in_area(
                &dets,
                area,
                Elapsed::ONE_STEP,
                GroundMaps {
                    heat: Some(&map),
                    ..GroundMaps::default()
                },
            )
            .unwrap();
            let ids: Vec<u64> = sort.tracks().map(|t| t.id).collect();
            assert!(
                ids.contains(&1),
                "the first walker keeps id 1 at step {step}"
            );
            sort.tracks().find(|t| t.id == 2).map(|t| t.status)
        })
        .collect()
}

#[test]
fn a_track_merged_into_a_neighbours_peak_is_reported_while_heat_supports_it() {
    use TrackStatus::{Active, Inactive, Predicted};
    let detected = [Some(Active), Some(Active), Some(Active)];
    // Off: reported for report_coasting (1) step, then unseen until its patience (3) ends.
    let off = second_walker(0.0, 0.6);
    assert_eq!(off[..3], detected);
    assert_eq!(
        off[3..],
        [Some(Predicted), Some(Inactive), Some(Inactive), None]
    );
    // On, with heat 0.6 at its prediction: reported for its whole patience.
    let on = second_walker(0.4, 0.6);
    assert_eq!(on[..3], detected);
    assert_eq!(
        on[3..],
        [Some(Predicted), Some(Predicted), Some(Predicted), None]
    );
    // On, but the heat there is below the threshold: as off.
    assert_eq!(second_walker(0.4, 0.2), off);
}

#[test]
fn the_heat_is_read_from_the_cell_that_holds_the_point() {
    let area = Area::new(-2.0, 2.0, 10.0, 11.0);
    let grid = BevGrid::new(area, 0.5);
    assert_eq!((grid.rows, grid.columns), (2, 8));
    let values: Vec<f32> = (0..16).map(|i| i as f32 / 16.0).collect();
    let map = GroundMap::new(&grid, values).unwrap();
    // Row 1 (y in [10.5, 11)), column 5 (x in [0.5, 1.0)).
    assert_eq!(map.at(0.7, 10.9), 13.0 / 16.0);
    assert_eq!(map.at(-2.0, 10.0), 0.0);
    for (x, y) in [(-2.1, 10.2), (0.0, 11.0), (f64::NAN, 10.2), (3.0, 9.0)] {
        assert_eq!(map.at(x, y), 0.0, "({x}, {y}) is off the grid");
    }
    assert!(GroundMap::new(&grid, vec![0.5; 15]).is_err());
}

#[test]
fn coast_support_is_a_probability() {
    let mut config = TrackerConfig::Sort(SortConfig::default());
    config.set_knob("coast_support", 1.5).unwrap();
    let message = format!("{:#}", config.validate().unwrap_err());
    assert!(message.contains("coast_support"), "{message}");
}
