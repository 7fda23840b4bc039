//! The crowd: people keep to the target count, enter and leave through the edges, move
//! smoothly at walking speed, never start inside each other, and vary in size and looks.
use mcmot::dataset::Area;
use mcmot::synth::{simulate, walkers::ENTRY_MARGIN, SynthConfig};
use std::collections::BTreeMap;

const AREA: Area = Area {
    xmin: -3.0,
    xmax: 9.0,
    ymin: -9.0,
    ymax: 27.0,
};

fn run(frames: usize, seed: u64) -> Vec<mcmot::synth::SynthFrame> {
    simulate(
        &AREA,
        &SynthConfig {
            frames,
            seed,
            ..SynthConfig::default()
        },
    )
}

#[test]
fn the_crowd_stays_near_its_target_size_and_turns_over() {
    let frames = run(200, 1);
    let counts: Vec<usize> = frames.iter().map(|f| f.people.len()).collect();
    let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
    assert!((17.0..=20.0).contains(&mean), "mean crowd {mean}");
    assert!(counts.iter().all(|&n| n <= 20));
    let first: Vec<i64> = frames[0].people.iter().map(|p| p.id).collect();
    let last: Vec<i64> = frames[199].people.iter().map(|p| p.id).collect();
    assert!(
        last.iter().filter(|id| first.contains(id)).count() < last.len() / 2,
        "people should come and go"
    );
}

#[test]
fn people_move_smoothly_at_walking_speed_inside_the_bounds() {
    let frames = run(100, 2);
    let mut tracks: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
    for frame in &frames {
        for p in &frame.people {
            assert!(
                p.cylinder.x >= AREA.xmin - ENTRY_MARGIN
                    && p.cylinder.x <= AREA.xmax + ENTRY_MARGIN
            );
            assert!(
                p.cylinder.y >= AREA.ymin - ENTRY_MARGIN
                    && p.cylinder.y <= AREA.ymax + ENTRY_MARGIN
            );
            tracks
                .entry(p.id)
                .or_default()
                .push((p.cylinder.x, p.cylinder.y));
        }
    }
    let mut speeds = Vec::new();
    for track in tracks.values() {
        for w in track.windows(2) {
            let speed = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1) / 0.5;
            assert!(speed < 3.0, "a jump of {speed} m/s");
            speeds.push(speed);
        }
    }
    let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
    assert!((1.0..=1.6).contains(&mean), "mean speed {mean}");
}

#[test]
fn people_vary_and_never_appear_inside_each_other() {
    let frames = run(100, 3);
    let mut seen = std::collections::BTreeSet::new();
    let mut heights = Vec::new();
    for frame in &frames {
        for p in &frame.people {
            if !seen.insert(p.id) {
                continue;
            }
            let c = p.cylinder;
            assert!((1.55..=1.95).contains(&c.height) && (0.2..=0.35).contains(&c.radius));
            heights.push(c.height);
            for other in frame.people.iter().filter(|o| o.id != p.id) {
                let gap = (other.cylinder.x - c.x).hypot(other.cylinder.y - c.y)
                    - other.cylinder.radius
                    - c.radius;
                assert!(
                    gap > -0.3,
                    "person {} appeared {gap} m inside person {}",
                    p.id,
                    other.id
                );
            }
        }
    }
    let spread = heights.iter().cloned().fold(f64::MIN, f64::max)
        - heights.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.25, "heights spread only {spread} m");
    let looks: Vec<_> = frames[0].people.iter().map(|p| p.appearance).collect();
    assert!(looks
        .iter()
        .enumerate()
        .all(|(i, a)| looks[..i].iter().all(|b| b != a)));
}
