//! `mcmot eval` on a synthetic dataset (rendered by `mcmot synth`): its own ground truth scores
//! perfectly everywhere, and a copy with one id swap and one dropped frame gives exactly the
//! counts that the edit implies.
use mcmot::dataset::{Dataset, Split};
use mcmot::eval::bev_tracks::{write_bev_tracks, BevTrackRow};
use mcmot::eval::dataset_eval::{mot_frame_number, score_bev, xywh, BevTruth, BEV_THRESHOLDS};
use mcmot::eval::misses_by_views::{recall_by_views, ViewsRecall};
use mcmot::eval::motchallenge::{write_motchallenge, MotRow};
use mcmot::eval::Point;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn synth_dataset(dir: &Path) -> Dataset {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/scenes/wildtrack.toml");
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args([
            "synth", "--frames", "24", "--people", "6", "--width", "160", "--height", "90",
        ])
        .args(["--cameras", "C1,C5", "--seed", "3", "--scene"])
        .arg(&scene)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    Dataset::open(dir, None).unwrap()
}

fn ground_truth_tracks(dataset: &Dataset) -> Vec<BevTrackRow> {
    dataset
        .frames
        .iter()
        .flat_map(|f| {
            dataset
                .targets(f)
                .into_iter()
                .map(|(id, cylinder)| BevTrackRow {
                    frame: i64::from(f.frame),
                    id,
                    cylinder,
                    score: 1.0,
                })
        })
        .collect()
}

fn ground_truth_boxes(dataset: &Dataset, camera: usize) -> Vec<MotRow> {
    let mut rows = Vec::new();
    for (index, frame) in dataset.frames.iter().enumerate() {
        for person in &frame.persons {
            if let Some(bbox) = &person.views[camera] {
                rows.push(MotRow {
                    frame: mot_frame_number(index),
                    id: person.person_id,
                    bbox: xywh(bbox),
                    confidence: 1.0,
                    world: None::<Point>,
                });
            }
        }
    }
    rows
}

fn eval_json(data: &Path, pred: &Path) -> Value {
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["eval", "--split", "all", "--json", "--data"])
        .arg(data)
        .arg("--pred")
        .arg(pred)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn own_ground_truth_scores_perfectly_in_bev_and_every_camera() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let dataset = synth_dataset(&data);
    let pred = dir.path().join("pred");
    std::fs::create_dir_all(pred.join("mot")).unwrap();
    write_bev_tracks(&pred.join("tracks_bev.csv"), &ground_truth_tracks(&dataset)).unwrap();
    for (k, camera) in dataset.cameras.iter().enumerate() {
        let file = pred.join("mot").join(format!("{}.txt", camera.name));
        write_motchallenge(&file, &ground_truth_boxes(&dataset, k)).unwrap();
    }
    let report = eval_json(&data, &pred);
    let mut rows: Vec<(String, &Value)> = Vec::new();
    for (t, row) in report["bev"].as_object().unwrap() {
        rows.push((format!("bev {t}"), row));
    }
    for (name, row) in report["cameras"].as_object().unwrap() {
        rows.push((name.clone(), row));
    }
    assert_eq!(rows.len(), 2 + 2 + 1);
    for (name, row) in rows {
        assert!(row["num_objects"].as_u64().unwrap() > 0, "{name}");
        for metric in ["mota", "idf1", "hota", "motp", "precision", "recall"] {
            assert_eq!(row[metric].as_f64(), Some(1.0), "{name}: {metric}");
        }
        for count in ["fp", "fn", "idsw", "frag"] {
            assert_eq!(row[count].as_u64(), Some(0), "{name}: {count}");
        }
    }
}

#[test]
fn one_id_swap_and_one_dropped_frame_give_the_expected_counts() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = synth_dataset(&dir.path().join("data"));
    let truth = ground_truth_tracks(&dataset);
    let frames: Vec<i64> = dataset.frames.iter().map(|f| i64::from(f.frame)).collect();
    let at =
        |frame: i64| -> Vec<&BevTrackRow> { truth.iter().filter(|r| r.frame == frame).collect() };

    // The swap: two people more than 1 m apart, both tracked before frame `k` and present
    // from `k` to the end.
    let (k, a, b) = frames[1..frames.len() - 1]
        .iter()
        .find_map(|&k| {
            let later = |id: i64| {
                frames
                    .iter()
                    .filter(|&&f| f >= k)
                    .all(|&f| at(f).iter().any(|r| r.id == id))
            };
            let earlier = |id: i64| truth.iter().any(|r| r.id == id && r.frame < k);
            let now = at(k);
            now.iter()
                .flat_map(|p| now.iter().map(move |q| (*p, *q)))
                .find_map(|(p, q)| {
                    let apart =
                        (p.cylinder.x - q.cylinder.x).hypot(p.cylinder.y - q.cylinder.y) > 1.0;
                    (p.id < q.id
                        && apart
                        && earlier(p.id)
                        && earlier(q.id)
                        && later(p.id)
                        && later(q.id))
                    .then_some((k, p.id, q.id))
                })
        })
        .expect("the synthetic crowd has two people walking to the end");
    // The drop: a later frame, so that it cannot hide the pairing the swap breaks.
    let dropped = *frames
        .iter()
        .find(|&&f| f > k)
        .expect("a frame after the swap");

    let edited: Vec<BevTrackRow> = truth
        .iter()
        .filter(|r| r.frame != dropped)
        .map(|r| {
            let swap = |id| {
                if id == a {
                    b
                } else if id == b {
                    a
                } else {
                    id
                }
            };
            BevTrackRow {
                id: if r.frame >= k { swap(r.id) } else { r.id },
                ..*r
            }
        })
        .collect();

    let num_dropped = at(dropped).len();
    let seen_before_and_after = at(dropped)
        .iter()
        .filter(|p| {
            truth.iter().any(|r| r.id == p.id && r.frame < dropped)
                && truth.iter().any(|r| r.id == p.id && r.frame > dropped)
        })
        .count();
    for threshold in BEV_THRESHOLDS {
        let m = score_bev(&dataset, Split::All, &edited, threshold)
            .unwrap()
            .metrics();
        assert_eq!(m.num_objects, truth.len());
        assert_eq!(m.num_predictions, truth.len() - num_dropped);
        assert_eq!(
            (m.fp, m.fn_, m.idsw),
            (0, num_dropped, 2),
            "at {threshold} m"
        );
        assert_eq!(m.frag, seen_before_and_after);
        let expected_mota = 1.0 - (num_dropped + 2) as f64 / truth.len() as f64;
        assert!((m.mota - expected_mota).abs() < 1e-12);
        assert!(m.idf1 < 1.0 && m.hota < 1.0);
    }
}

#[test]
fn written_prediction_directories_read_back_and_score() {
    use mcmot::eval::dataset_eval::{
        project_tracks, read_predictions, score_dataset, write_predictions,
    };
    let dir = tempfile::tempdir().unwrap();
    let dataset = synth_dataset(&dir.path().join("data"));
    let tracks = ground_truth_tracks(&dataset);
    let pred = dir.path().join("pred");
    write_predictions(&pred, &dataset, &tracks).unwrap();
    let read = read_predictions(&pred, &dataset).unwrap();
    assert_eq!(read.bev, tracks);
    assert_eq!(read.cameras, project_tracks(&dataset, &tracks).unwrap());
    assert!(read.cameras.iter().all(|rows| !rows.is_empty()));
    let scores = score_dataset(
        &BevTruth::new(&dataset, Split::Test),
        &read,
        mcmot::eval::Mode::Motmetrics,
    )
    .unwrap();
    for (_, s) in &scores.bev {
        assert_eq!(s.metrics().mota, 1.0);
    }
    for (_, counts) in &scores.bev_detection {
        assert_eq!((counts.moda(), counts.modp()), (1.0, 1.0));
    }
    // Without mot/, the camera boxes are the same projection of the tracks.
    std::fs::remove_dir_all(pred.join("mot")).unwrap();
    assert_eq!(read_predictions(&pred, &dataset).unwrap(), read);
    // A track at a frame the dataset lacks is an error, not a silent miss.
    let mut wrong = tracks.clone();
    wrong[0].frame = 3;
    let message = score_bev(&dataset, Split::All, &wrong, 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("frame 3 is not a frame of the dataset"),
        "{message}"
    );
}

#[test]
fn recall_by_views_counts_the_misses_where_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let dataset = synth_dataset(&data);
    let views_of = |frame: i64, id: i64| {
        let annotation = dataset.frames.iter().find(|f| i64::from(f.frame) == frame);
        let person = annotation
            .unwrap()
            .persons
            .iter()
            .find(|p| p.person_id == id);
        person.unwrap().views.iter().flatten().count()
    };
    // Track only the people both cameras see: every one-camera person is a miss.
    let truth = ground_truth_tracks(&dataset);
    let tracked: Vec<BevTrackRow> = truth
        .iter()
        .filter(|r| views_of(r.frame, r.id) == 2)
        .copied()
        .collect();
    let seen_once = truth.len() - tracked.len();
    assert!(
        seen_once > 0 && !tracked.is_empty(),
        "the crowd has both kinds"
    );

    let rows = recall_by_views(&BevTruth::new(&dataset, Split::All), &tracked, 1.0).unwrap();
    let expected = [
        ViewsRecall {
            views: 1,
            objects: seen_once,
            missed: seen_once,
        },
        ViewsRecall {
            views: 2,
            objects: tracked.len(),
            missed: 0,
        },
    ];
    assert_eq!(rows, expected);
    let totals = score_bev(&dataset, Split::All, &tracked, 1.0)
        .unwrap()
        .metrics();
    assert_eq!(totals.fn_, seen_once, "the same misses as the score");

    let pred = dir.path().join("pred");
    std::fs::create_dir_all(&pred).unwrap();
    write_bev_tracks(&pred.join("tracks_bev.csv"), &tracked).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["eval", "--split", "all", "--json", "--by-views", "--data"])
        .arg(&data)
        .arg("--pred")
        .arg(&pred)
        .output()
        .unwrap();
    assert!(output.status.success());
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    let json = &report["bev_recall_by_views"];
    assert_eq!(json[0]["cameras"], 1);
    assert_eq!(json[0]["fn"].as_u64(), Some(seen_once as u64));
    assert_eq!(json[0]["recall"].as_f64(), Some(0.0));
    assert_eq!(json[1]["cameras"], 2);
    assert_eq!(json[1]["recall"].as_f64(), Some(1.0));
}
