//! `mcmot export-trackeval` round trip: TrackEval itself (scripts/trackeval_score.py in the
//! .venv-eval that make test builds) scores the exported folder, and its HOTA, DetA, AssA,
//! MOTA, MOTP and IDF1 per camera and combined are `mcmot eval --mode trackeval`'s.
use mcmot::dataset::Dataset;
use mcmot::eval::bev_tracks::BevTrackRow;
use mcmot::eval::dataset_eval::write_predictions;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn succeeded(output: Output) -> Output {
    assert!(
        output.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn mcmot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(args)
        .output()
        .unwrap()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The people's own positions with tracking mistakes: two ids swapped half-way, every seventh
/// position dropped and every fifth moved 0.3 m (lower IoU in the cameras).
fn imperfect_tracks(dataset: &Dataset) -> Vec<BevTrackRow> {
    let half = dataset.frames.len() / 2;
    let mut tracks = Vec::new();
    for (index, frame) in dataset.frames.iter().enumerate() {
        for (k, (id, mut cylinder)) in dataset.targets(frame).into_iter().enumerate() {
            if (index + k) % 7 == 3 {
                continue;
            }
            if (index + k) % 5 == 1 {
                cylinder.x += 0.3;
            }
            let id = match id {
                1 if index >= half => 2,
                2 if index >= half => 1,
                id => id,
            };
            tracks.push(BevTrackRow {
                frame: i64::from(frame.frame),
                id,
                cylinder,
                score: 0.9,
            });
        }
    }
    tracks
}

fn trackeval_python() -> PathBuf {
    let python = repo().join(".venv-eval/bin/python");
    assert!(
        python.is_file(),
        "{} is missing: `make test` builds it from scripts/requirements-trackeval.txt",
        python.display()
    );
    python
}

#[test]
fn trackeval_scores_the_export_as_eval_does() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    succeeded(mcmot(&[
        "synth",
        "--frames",
        "30",
        "--people",
        "6",
        "--width",
        "240",
        "--height",
        "135",
        "--cameras",
        "C1,C4,C5",
        "--seed",
        "5",
        "--out",
        path(&data),
    ]));
    let dataset = Dataset::open(&data, None).unwrap();
    let pred = dir.path().join("pred");
    write_predictions(&pred, &dataset, &imperfect_tracks(&dataset)).unwrap();

    // `all` starts at the dataset's first frame, `test` in the middle: both renumber from 1.
    for split in ["all", "test"] {
        let out = dir.path().join(format!("trackeval-{split}"));
        let common = [
            "--split",
            split,
            "--data",
            path(&data),
            "--pred",
            path(&pred),
        ];
        let mut export = vec!["export-trackeval", "--out", path(&out)];
        export.extend(common);
        let printed = String::from_utf8(succeeded(mcmot(&export)).stdout).unwrap();
        assert!(printed.contains("DO_PREPROC=False"), "{printed}");
        let gt_set = format!("MCMOT-{split}");
        assert!(out
            .join("gt/seqmaps")
            .join(format!("{gt_set}.txt"))
            .is_file());
        for camera in ["C1", "C4", "C5"] {
            let sequence = out.join("gt").join(&gt_set).join(camera);
            assert!(sequence.join("seqinfo.ini").is_file() && sequence.join("gt/gt.txt").is_file());
            let data_file = format!("trackers/{gt_set}/mcmot/data/{camera}.txt");
            assert!(out.join(data_file).is_file());
        }

        let scores = dir.path().join(format!("trackeval-{split}.json"));
        succeeded(
            Command::new(trackeval_python())
                .arg(repo().join("scripts/trackeval_score.py"))
                .args([path(&out), "MCMOT", split, "mcmot", path(&scores)])
                .output()
                .unwrap(),
        );
        let trackeval: Value =
            serde_json::from_str(&std::fs::read_to_string(&scores).unwrap()).unwrap();
        let mut eval = vec!["eval", "--mode", "trackeval", "--json"];
        eval.extend(common);
        let report: Value = serde_json::from_slice(&succeeded(mcmot(&eval)).stdout).unwrap();
        assert_eq!(report["mode"], "trackeval");

        for (sequence, ours) in [
            ("C1", "C1"),
            ("C4", "C4"),
            ("C5", "C5"),
            ("COMBINED_SEQ", "combined"),
        ] {
            let (theirs, ours) = (&trackeval[sequence], &report["cameras"][ours]);
            let label = format!("{split} {sequence}");
            for (their_key, our_key) in [
                ("hota", "hota"),
                ("deta", "deta"),
                ("assa", "assa"),
                ("mota", "mota"),
                ("motp", "motp_raw"),
                ("idf1", "idf1"),
            ] {
                let (t, o) = (theirs[their_key].as_f64(), ours[our_key].as_f64());
                let (t, o) = (
                    t.unwrap(),
                    o.unwrap_or_else(|| panic!("{label}: {our_key}")),
                );
                assert!(
                    (t - o).abs() < 1e-6,
                    "{label} {their_key}: TrackEval {t}, mcmot {o}"
                );
            }
            for key in ["fp", "fn", "idsw"] {
                assert_eq!(theirs[key], ours[key], "{label} {key}");
            }
        }
        // Not a trivial case: TrackEval sees the mistakes.
        let combined = &trackeval["COMBINED_SEQ"];
        assert!(combined["hota"].as_f64().unwrap() < 0.99, "{combined}");
        assert!(combined["fn"].as_u64().unwrap() > 0, "{combined}");
    }
}

#[test]
fn export_refuses_a_folder_that_holds_files_and_a_bad_name() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    succeeded(mcmot(&[
        "synth",
        "--frames",
        "4",
        "--people",
        "2",
        "--width",
        "160",
        "--height",
        "90",
        "--cameras",
        "C1",
        "--seed",
        "1",
        "--out",
        path(&data),
    ]));
    let dataset = Dataset::open(&data, None).unwrap();
    let pred = dir.path().join("pred");
    write_predictions(&pred, &dataset, &imperfect_tracks(&dataset)).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("old.txt"), "").unwrap();
    let base = [
        "export-trackeval",
        "--data",
        path(&data),
        "--pred",
        path(&pred),
    ];
    let mut args = base.to_vec();
    args.extend(["--out", path(&out)]);
    let failed = mcmot(&args);
    let message = String::from_utf8_lossy(&failed.stderr);
    assert!(
        !failed.status.success() && message.contains("not empty"),
        "{message}"
    );

    let fresh = dir.path().join("fresh");
    let mut args = base.to_vec();
    args.extend(["--out", path(&fresh), "--benchmark", "MOT-17"]);
    let failed = mcmot(&args);
    let message = String::from_utf8_lossy(&failed.stderr);
    assert!(
        !failed.status.success() && message.contains("--benchmark"),
        "{message}"
    );
}
