//! The Python client's `stream-video` against the real `mcmot serve` with the bundled model: a
//! synthetic sequence made into one H.264 MP4 per camera with Debian's ffmpeg (the images as
//! a 2 fps video) and streamed at `--fps 2` tracks as well as `mcmot replay` of the images
//! (BEV IDF1 at 1 m within 2 points), and a camera whose video starts 0.2 s after the others'
//! has its frame k paired with timestep k: its tracks are the aligned videos' tracks. A camera
//! whose video lacks a stretch of frames is left out of those timesteps only, and the server
//! (which takes a timestep without some of the session's cameras) answers every timestep.
mod serve_support;

use mcmot::dataset::Dataset;
use serde_json::Value;
use serve_support::{checked, client_python, mcmot_stdout, path, repo, Server};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_mcmot");
const CAMERAS: [&str; 3] = ["C1", "C3", "C5"];
const FRAMES: usize = 20;
/// The videos' frame rate and the timesteps' rate: WILDTRACK's annotated 2 frames a second.
const FPS: f64 = 2.0;
/// The camera whose video starts late, and by how much (seconds).
const LATE_CAMERA: &str = "C3";
const LATE_S: f64 = 0.2;
/// How far apart, in points, the videos' and the images' BEV IDF1 may be.
const IDF1_POINTS: f64 = 2.0;

/// The venv's python with the client and what it imports here.
fn python() -> Command {
    client_python("httpx, av")
}

/// One camera's images as an H.264 MP4 at `FPS`, its presentation times shifted by `offset_s`,
/// without the frames whose index is in `dropped` (the others keep their times).
fn encode_video(images: &Path, out: &Path, offset_s: f64, dropped: Option<(usize, usize)>) {
    let pattern = images.join("*.png");
    let mut command = Command::new("ffmpeg");
    command
        .args(["-nostdin", "-loglevel", "error", "-y"])
        .args([
            "-framerate",
            &FPS.to_string(),
            "-pattern_type",
            "glob",
            "-i",
        ])
        .arg(&pattern)
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p"])
        .args(["-output_ts_offset", &offset_s.to_string()]);
    if let Some((first, last)) = dropped {
        // Passthrough: no duplicated frames filling the gap, as a stalled camera has none.
        command
            .args([
                "-vf",
                &format!("select='not(between(n\\,{first}\\,{last}))'"),
            ])
            .args(["-fps_mode", "passthrough"]);
    }
    let output = command.arg(out).output().unwrap_or_else(|error| {
        panic!("ffmpeg: {error}: run `make test`, which installs Debian's ffmpeg")
    });
    checked(&format!("ffmpeg on {}", images.display()), output);
}

struct Setup {
    dir: tempfile::TempDir,
    data: PathBuf,
    server: Server,
    /// The dataset's frame numbers, in order: timestep k of the videos is frame `frames[k]`.
    frames: Vec<u32>,
    /// BEV IDF1 at 1 m of `mcmot replay` on the images.
    images_idf1: f64,
}

impl Setup {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("data");
        let frames = FRAMES.to_string();
        mcmot_stdout(&[
            "synth",
            "--out",
            path(&data),
            "--frames",
            &frames,
            "--people",
            "8",
            "--seed",
            "31",
            "--cameras",
            &CAMERAS.join(","),
        ]);
        let mut command = Command::new(BIN);
        command
            .args(["serve", "--config", "configs/serve.toml"])
            .args(["--model", "models/default.safetensors"])
            .args(["--listen", "127.0.0.1:0"])
            .current_dir(repo())
            .env("MCMOT_THREADS", "1")
            .env("RUST_LOG", "warn");
        let server = Server::spawn(command);
        let replayed = dir.path().join("replayed");
        mcmot_stdout(&[
            "replay",
            "--server",
            &server.url,
            "--data",
            path(&data),
            "--split",
            "all",
            "--out",
            path(&replayed),
        ]);
        let images_idf1 = bev_idf1(&data, &replayed);
        let frames = Dataset::open(&data, None)
            .unwrap()
            .frames
            .iter()
            .map(|f| f.frame)
            .collect();
        Self {
            dir,
            data,
            server,
            frames,
            images_idf1,
        }
    }

    /// One MP4 per camera, `late` starting `LATE_S` after the others; `(camera, file)` pairs.
    fn videos(&self, name: &str, late: Option<&str>) -> Vec<(String, PathBuf)> {
        self.videos_with_gap(name, late, None)
    }

    /// `videos`, with `gap`'s camera missing the frames of its index range.
    fn videos_with_gap(
        &self,
        name: &str,
        late: Option<&str>,
        gap: Option<(&str, (usize, usize))>,
    ) -> Vec<(String, PathBuf)> {
        let out = self.dir.path().join(name);
        std::fs::create_dir_all(&out).unwrap();
        CAMERAS
            .iter()
            .map(|&camera| {
                let file = out.join(format!("{camera}.mp4"));
                let offset = if late == Some(camera) { LATE_S } else { 0.0 };
                let dropped = gap.filter(|(c, _)| *c == camera).map(|(_, range)| range);
                let images = self.data.join("Image_subsets").join(camera);
                encode_video(&images, &file, offset, dropped);
                (camera.to_owned(), file)
            })
            .collect()
    }

    /// `stream-video` on the videos: its CSV, `frame` being the timestep posted.
    fn stream_video(&self, videos: &[(String, PathBuf)]) -> String {
        self.stream_video_as(videos, "csv")
    }

    fn stream_video_as(&self, videos: &[(String, PathBuf)], format: &str) -> String {
        let mut command = python();
        command
            .args(["-m", "mcmot_client", "stream-video", &self.server.url])
            .args(["--data", path(&self.data), "--fps", &FPS.to_string()])
            .args(["--no-progress", "--format", format]);
        for (camera, file) in videos {
            command
                .arg("--camera")
                .arg(format!("{camera}={}", path(file)));
        }
        checked("mcmot_client stream-video", command.output().unwrap())
    }

    /// BEV IDF1 at 1 m of a `stream-video` CSV, its timesteps read as the dataset's frames.
    fn video_idf1(&self, name: &str, csv: &str) -> f64 {
        let pred = self.dir.path().join(name);
        std::fs::create_dir_all(&pred).unwrap();
        let mut lines = csv.lines();
        let mut rows = vec![lines.next().unwrap().to_owned()];
        assert_eq!(rows[0], "frame,id,x,y,height,radius,score");
        for line in lines {
            let (timestep, rest) = line.split_once(',').unwrap();
            let timestep: usize = timestep.parse().unwrap();
            assert!(
                timestep < FRAMES,
                "timestep {timestep} past the videos' end"
            );
            rows.push(format!("{},{rest}", self.frames[timestep]));
        }
        std::fs::write(pred.join("tracks_bev.csv"), rows.join("\n") + "\n").unwrap();
        bev_idf1(&self.data, &pred)
    }
}

fn bev_idf1(data: &Path, pred: &Path) -> f64 {
    let report = mcmot_stdout(&[
        "eval",
        "--data",
        path(data),
        "--pred",
        path(pred),
        "--split",
        "all",
        "--json",
    ]);
    let report: Value = serde_json::from_str(&report).unwrap();
    report["bev"]["1.0"]["idf1"].as_f64().unwrap()
}

/// One timestep the client's pairing makes of the videos.
#[derive(Debug)]
struct Step {
    index: usize,
    time: f64,
    /// Each camera paired and its frame's time.
    frames: Vec<(String, f64)>,
}

/// The timesteps `pair_frames` makes of the videos' `VideoSource`s.
fn pairing(videos: &[(String, PathBuf)]) -> Vec<Step> {
    let script = "import sys\n\
        from mcmot_client import VideoSource, pair_frames\n\
        args = sys.argv[1:]\n\
        sources = [VideoSource(c, f) for c, f in zip(args[1::2], args[2::2])]\n\
        for step in pair_frames({s.camera: s.frames() for s in sources}, float(args[0])):\n\
        \x20   print(step.index, step.time, *(f'{c}={f.time}' for c, f in step.frames.items()))\n";
    let mut command = python();
    command.args(["-c", script, &FPS.to_string()]);
    for (camera, file) in videos {
        command.arg(camera).arg(file);
    }
    let output = checked("the pairing of the videos", command.output().unwrap());
    output
        .lines()
        .map(|line| {
            let mut fields = line.split(' ');
            let index = fields.next().unwrap().parse().unwrap();
            let time = fields.next().unwrap().parse().unwrap();
            let frames = fields
                .map(|f| {
                    let (camera, time) = f.split_once('=').unwrap();
                    (camera.to_owned(), time.parse().unwrap())
                })
                .collect();
            Step {
                index,
                time,
                frames,
            }
        })
        .collect()
}

fn assert_close_to_images(what: &str, video_idf1: f64, images_idf1: f64) {
    let points = 100.0 * (video_idf1 - images_idf1).abs();
    assert!(
        points <= IDF1_POINTS,
        "{what}: BEV IDF1 {:.1} % from the videos, {:.1} % from the images: {points:.1} points \
         apart, more than {IDF1_POINTS}",
        100.0 * video_idf1,
        100.0 * images_idf1
    );
}

#[test]
fn videos_of_the_cameras_track_as_their_images_replay() {
    let setup = Setup::new();
    let videos = setup.videos("aligned", None);
    let csv = setup.stream_video(&videos);
    let timesteps: std::collections::BTreeSet<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert!(
        timesteps.len() > FRAMES / 2,
        "tracks at most timesteps: {timesteps:?}"
    );
    let video_idf1 = setup.video_idf1("video_pred", &csv);
    eprintln!(
        "BEV IDF1 at 1 m: videos {:.1} %, images {:.1} %",
        100.0 * video_idf1,
        100.0 * setup.images_idf1
    );
    assert!(setup.images_idf1 > 0.8, "a comparison worth making");
    assert_close_to_images("aligned videos", video_idf1, setup.images_idf1);
}

#[test]
fn a_camera_starting_late_pairs_its_frames_with_the_right_timesteps() {
    let setup = Setup::new();
    let late = setup.videos("late", Some(LATE_CAMERA));
    // The clock starts at the others' first frame; the late camera's frame k comes LATE_S
    // after timestep k, inside the default tolerance (a quarter of a second at 2 fps).
    let steps = pairing(&late);
    assert_eq!(steps.len(), FRAMES, "one timestep per frame: {steps:?}");
    for (k, step) in steps.iter().enumerate() {
        assert_eq!(step.index, k);
        let expected = k as f64 / FPS;
        assert!((step.time - expected).abs() < 1e-6, "{step:?}");
        let cameras: Vec<&str> = step.frames.iter().map(|(c, _)| c.as_str()).collect();
        assert_eq!(cameras, CAMERAS, "timestep {k} has every camera");
        for (camera, frame_time) in &step.frames {
            let shift = if camera == LATE_CAMERA { LATE_S } else { 0.0 };
            assert!(
                (frame_time - expected - shift).abs() < 1e-3,
                "timestep {k}: {camera}'s frame at {frame_time} s, not its frame {k}"
            );
        }
    }
    // Through the server: the same tracks as the aligned videos give, and as good as the
    // images'.
    let late_csv = setup.stream_video(&late);
    let aligned_csv = setup.stream_video(&setup.videos("aligned", None));
    assert!(
        late_csv == aligned_csv,
        "a late start changes the tracks:\n{late_csv}\n---\n{aligned_csv}"
    );
    let late_idf1 = setup.video_idf1("late_pred", &late_csv);
    assert_close_to_images("videos with a late camera", late_idf1, setup.images_idf1);
}

/// The frames the dropping-out camera lacks: indices 8 to 11, 4.0 s to 5.5 s.
const GAP: (&str, (usize, usize)) = ("C5", (8, 11));

#[test]
fn a_camera_that_drops_out_is_left_out_of_those_timesteps_only() {
    let setup = Setup::new();
    let videos = setup.videos_with_gap("gap", None, Some(GAP));
    let (gap_camera, (first, last)) = GAP;
    let in_gap = |k: usize| (first..=last).contains(&k);
    let steps = pairing(&videos);
    assert_eq!(steps.len(), FRAMES, "one timestep per frame: {steps:?}");
    for (k, step) in steps.iter().enumerate() {
        assert_eq!(step.index, k);
        let cameras: Vec<&str> = step.frames.iter().map(|(c, _)| c.as_str()).collect();
        let expected: Vec<&str> = CAMERAS
            .into_iter()
            .filter(|&c| !(c == gap_camera && in_gap(k)))
            .collect();
        assert_eq!(cameras, expected, "timestep {k}'s cameras");
        for (camera, frame_time) in &step.frames {
            let expected = k as f64 / FPS;
            assert!(
                (frame_time - expected).abs() < 1e-3,
                "timestep {k}: {camera}'s frame at {frame_time} s"
            );
        }
    }
    // The server takes the timesteps without the camera and says which cameras it used.
    let answers = setup.stream_video_as(&videos, "jsonl");
    let answers: Vec<Value> = answers
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(answers.len(), FRAMES, "every timestep answered");
    for (k, answer) in answers.iter().enumerate() {
        assert_eq!(answer["timestep"], k);
        assert_eq!(answer["timestamp"].as_f64(), Some(k as f64 / FPS));
        let used: Vec<&str> = answer["cameras_used"]
            .as_array()
            .unwrap_or_else(|| panic!("timestep {k}: no cameras_used in {answer}"))
            .iter()
            .map(|c| c.as_str().unwrap())
            .collect();
        let expected = if in_gap(k) { 2 } else { 3 };
        assert_eq!(used.len(), expected, "timestep {k} used {used:?}");
        assert_eq!(
            used.contains(&gap_camera),
            !in_gap(k),
            "timestep {k} used {used:?}"
        );
    }
}
