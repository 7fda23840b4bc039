//! `mcmot draw --tracks` and `mcmot draw-bev`: a tracker's cylinders are drawn where the
//! service's boxes are, in each track id's colour, and a whole split is drawn from above.
mod common;

use common::{left_edge_drawn, mcmot};
use mcmot::dataset::Dataset;
use mcmot::eval::bev_tracks::{write_bev_tracks, BevTrackRow};
use mcmot::viz::id_colour;
use std::path::Path;

/// Track ids differ from person ids, so a box in a track's colour cannot be an annotation.
const TRACK_ID_OFFSET: i64 = 100;

/// A two-camera synthetic dataset and a "tracker output" that is its ground truth under
/// other ids.
fn dataset_with_tracks(dir: &Path) -> Dataset {
    let data = dir.join("data");
    let synth = mcmot(&[
        "synth",
        "--out",
        data.to_str().unwrap(),
        "--frames",
        "3",
        "--width",
        "160",
        "--height",
        "90",
        "--cameras",
        "C1,C5",
    ]);
    assert!(
        synth.status.success(),
        "{}",
        String::from_utf8_lossy(&synth.stderr)
    );
    let dataset = Dataset::open(&data, None).unwrap();
    let rows: Vec<BevTrackRow> = dataset
        .frames
        .iter()
        .flat_map(|frame| {
            dataset
                .targets(frame)
                .into_iter()
                .map(|(id, cylinder)| BevTrackRow {
                    frame: i64::from(frame.frame),
                    id: id + TRACK_ID_OFFSET,
                    cylinder,
                    score: 0.9,
                })
        })
        .collect();
    let pred = dir.join("pred");
    std::fs::create_dir_all(&pred).unwrap();
    write_bev_tracks(&pred.join("tracks_bev.csv"), &rows).unwrap();
    dataset
}

#[test]
fn tracks_are_drawn_as_the_services_boxes_in_their_track_colour() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = dataset_with_tracks(dir.path());
    let png = dir.path().join("sheet.png");
    let draw = mcmot(&[
        "draw",
        dataset.root.to_str().unwrap(),
        "--frame",
        "5",
        "--tracks",
        dir.path().join("pred").to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
        "--tile-width",
        "320",
    ]);
    assert!(
        draw.status.success(),
        "{}",
        String::from_utf8_lossy(&draw.stderr)
    );
    let sheet = image::open(&png).unwrap().to_rgb8();
    let frame = dataset.frames.iter().find(|f| f.frame == 5).unwrap();
    let mut checked = 0;
    for (camera_index, left) in [(0usize, 4u32), (1, 4 + 324)] {
        let camera = &dataset.cameras[camera_index];
        // The largest visible projected box: its left edge, halfway down, in the track's colour.
        let Some((id, bbox)) = dataset
            .targets(frame)
            .into_iter()
            .filter_map(|(id, c)| Some((id + TRACK_ID_OFFSET, c.visible_box(camera)?)))
            .max_by(|a, b| a.1.area().total_cmp(&b.1.area()))
        else {
            continue;
        };
        assert!(
            left_edge_drawn(&sheet, &bbox, left, id_colour(id)),
            "camera {camera_index}: box of track {id} not drawn"
        );
        checked += 1;
    }
    assert!(checked > 0);
}

#[test]
fn bev_picture_of_a_split_and_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = dataset_with_tracks(dir.path());
    let png = dir.path().join("bev.png");
    let (data, pred) = (dataset.root.to_str().unwrap(), dir.path().join("pred"));
    let draw = mcmot(&[
        "draw-bev",
        "--data",
        data,
        "--pred",
        pred.to_str().unwrap(),
        "--split",
        "all",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(
        draw.status.success(),
        "{}",
        String::from_utf8_lossy(&draw.stderr)
    );
    let picture = image::open(&png).unwrap().to_rgb8();
    assert_eq!(picture.width(), 1400);
    // Two panels (ground truth over tracks), each as wide as the site is long.
    assert!(
        picture.height() > 2 * 1400 * 12 / 36,
        "{}",
        picture.height()
    );
    let first_track = dataset.targets(&dataset.frames[0])[0].0 + TRACK_ID_OFFSET;
    let [r, g, b] = id_colour(first_track).0;
    assert!(
        picture.pixels().any(|p| p.0 == [r, g, b]),
        "track {first_track}'s path is drawn in its colour"
    );

    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for command in [
        vec![
            "draw-bev",
            "--data",
            data,
            "--pred",
            empty.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
        vec![
            "draw",
            data,
            "--frame",
            "0",
            "--tracks",
            empty.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
    ] {
        let failed = mcmot(&command);
        let message = String::from_utf8_lossy(&failed.stderr);
        assert!(!failed.status.success());
        assert!(message.contains("tracks_bev.csv"), "{message}");
        assert!(
            message.contains("field `--pred`") || message.contains("field `--tracks`"),
            "{message}"
        );
    }
}
