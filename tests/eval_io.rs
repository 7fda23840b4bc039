//! The writers and readers round-trip exactly, and prediction directories written for a
//! dataset read back as written (the files `mcmot track` produces and `mcmot eval` reads).
use mcmot::eval::bev_tracks::{read_bev_tracks, write_bev_tracks, BevTrackRow};
use mcmot::eval::motchallenge::{read_motchallenge, write_motchallenge, MotRow};
use mcmot::eval::{Point, XywhBox};
use mcmot::geometry::Cylinder;

#[test]
fn motchallenge_rows_round_trip_exactly() {
    let rows = vec![
        MotRow {
            frame: 1,
            id: 3,
            bbox: XywhBox {
                x: 0.1,
                y: 2.0 / 3.0,
                w: 10.25,
                h: 1e-7,
            },
            confidence: 0.875,
            world: Some(Point {
                x: -1.5,
                y: 12.345678901234567,
            }),
        },
        MotRow {
            frame: 2,
            id: -4,
            bbox: XywhBox {
                x: -3.0,
                y: 0.0,
                w: 5.0,
                h: 6.0,
            },
            confidence: 1.0,
            world: None,
        },
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c1.txt");
    write_motchallenge(&path, &rows).unwrap();
    assert_eq!(read_motchallenge(&path).unwrap(), rows);
}

#[test]
fn bev_rows_round_trip_exactly() {
    let rows = vec![BevTrackRow {
        frame: 1995,
        id: 7,
        cylinder: Cylinder {
            x: 0.1 + 0.2,
            y: -8.75,
            height: 1.83,
            radius: 0.31,
        },
        score: 0.6180339887498949,
    }];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tracks_bev.csv");
    write_bev_tracks(&path, &rows).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("frame,id,x,y,height,radius,score\n1995,7,"));
    assert_eq!(read_bev_tracks(&path).unwrap(), rows);
}

#[test]
fn motchallenge_reader_accepts_whitespace_and_drops_rows_below_confidence_minus_one() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gt.txt");
    std::fs::write(
        &path,
        "1, 1, 10, 10, 5, 5, 1\n\n1 2 20 20 5 5 -2\n2\t3\t1\t1\t2\t2\t0\n",
    )
    .unwrap();
    let rows = read_motchallenge(&path).unwrap();
    assert_eq!(rows.iter().map(|r| r.id).collect::<Vec<_>>(), vec![1, 3]);
}
