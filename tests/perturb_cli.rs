//! `mcmot perturb` from the command line: each perturbation changes the images as it says,
//! per camera and reproducibly; annotations stay; dead cameras go black; a jittered
//! calibration moves projections by about the requested pixels and loads back; bad values
//! name their flag.
mod common;

use common::mcmot;
use image::RgbImage;
use mcmot::dataset::Dataset;
use mcmot::perturb::calibration_noise::mean_shift;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const CAMERAS: [&str; 3] = ["C1", "C3", "C5"];

/// One tiny rendered dataset (3 cameras, 2 frames, 160x90) shared by every test.
fn source() -> &'static Path {
    static SOURCE: OnceLock<PathBuf> = OnceLock::new();
    SOURCE.get_or_init(|| {
        let root = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("perturb_cli-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let out = root.join("source");
        let output = mcmot(&[
            "synth",
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "2",
            "--seed",
            "20001",
            "--width",
            "160",
            "--height",
            "90",
            "--people",
            "12",
            "--cameras",
            &CAMERAS.join(","),
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        out
    })
}

fn stderr(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Runs `mcmot perturb --data SOURCE --out OUT <args>` and returns the output.
fn perturb_into(out: &Path, args: &[&str]) -> std::process::Output {
    let mut all = vec![
        "perturb",
        "--data",
        source().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    mcmot(&all)
}

/// A perturbed copy in a fresh directory; panics if the command fails.
fn perturb(args: &[&str]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let output = perturb_into(&out, args);
    assert!(output.status.success(), "{}", stderr(&output));
    (dir, out)
}

fn image(root: &Path, camera: &str, frame: u32) -> RgbImage {
    let path = root
        .join("Image_subsets")
        .join(camera)
        .join(format!("{frame:08}.png"));
    image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// Every (camera, frame) image of the source and of a copy, side by side.
fn pairs(out: &Path) -> Vec<(usize, RgbImage, RgbImage)> {
    let frames: Vec<u32> = Dataset::open(source(), None)
        .unwrap()
        .frames
        .iter()
        .map(|f| f.frame)
        .collect();
    let mut pairs = Vec::new();
    for (c, camera) in CAMERAS.iter().enumerate() {
        for &frame in &frames {
            pairs.push((c, image(source(), camera, frame), image(out, camera, frame)));
        }
    }
    pairs
}

fn report(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("perturbation.json")).unwrap()).unwrap()
}

fn camera_draw(report: &serde_json::Value, camera: usize, key: &str) -> Vec<f64> {
    let value = &report["cameras"][camera][key];
    match value.as_array() {
        Some(values) => values.iter().map(|v| v.as_f64().unwrap()).collect(),
        None => vec![value.as_f64().unwrap_or_else(|| panic!("no {key}"))],
    }
}

/// Every file under `root`, relative, sorted.
fn files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.push(path.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

fn same_bytes(a: &Path, b: &Path) -> bool {
    std::fs::read(a).unwrap() == std::fs::read(b).unwrap()
}

#[test]
fn channel_gains_scale_each_camera_by_its_own_draws_and_repeat_per_seed() {
    let (_a, first) = perturb(&["--channel-gain", "0.7,1.3", "--seed", "20005"]);
    let (_b, again) = perturb(&["--channel-gain", "0.7,1.3", "--seed", "20005"]);
    let (_c, other) = perturb(&["--channel-gain", "0.7,1.3", "--seed", "20006"]);
    for file in files(&first) {
        assert!(
            same_bytes(&first.join(&file), &again.join(&file)),
            "the same seed gives the same {}",
            file.display()
        );
    }
    let (report, other_report) = (report(&first), report(&other));
    let gains: Vec<Vec<f64>> = (0..CAMERAS.len())
        .map(|c| camera_draw(&report, c, "channel_gain"))
        .collect();
    for (c, g) in gains.iter().enumerate() {
        assert_eq!(g.len(), 3);
        assert!(g.iter().all(|v| (0.7..=1.3).contains(v)), "{g:?}");
        assert!(
            g[0] != g[1] && g[1] != g[2],
            "independent channel gains {g:?}"
        );
        assert!(
            gains[..c].iter().all(|h| h != g),
            "each camera draws its own"
        );
        assert_ne!(
            camera_draw(&other_report, c, "channel_gain"),
            *g,
            "another seed draws others"
        );
    }
    let mut checked = 0;
    for (c, before, after) in pairs(&first) {
        for (p, q) in before.pixels().zip(after.pixels()) {
            for ch in 0..3 {
                let want = p[ch] as f64 * gains[c][ch];
                if p[ch] >= 20 && want < 254.0 {
                    assert!(
                        (q[ch] as f64 - want).abs() <= 0.51,
                        "camera {c} channel {ch}: {} -> {}, gain {}",
                        p[ch],
                        q[ch],
                        gains[c][ch]
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 10_000, "{checked} values checked");
}

#[test]
fn brightness_is_one_gain_for_all_channels_of_a_camera() {
    let (_d, out) = perturb(&["--brightness", "0.7,1.3", "--seed", "20007"]);
    let report = report(&out);
    for (c, before, after) in pairs(&out) {
        let gain = camera_draw(&report, c, "brightness")[0];
        assert!((0.7..=1.3).contains(&gain));
        for (p, q) in before.pixels().zip(after.pixels()) {
            for ch in 0..3 {
                let want = p[ch] as f64 * gain;
                if want < 254.0 {
                    assert!(
                        (q[ch] as f64 - want).abs() <= 0.51,
                        "{} -> {}",
                        p[ch],
                        q[ch]
                    );
                }
            }
        }
    }
}

#[test]
fn gamma_maps_values_as_a_power_of_their_fraction() {
    let (_d, out) = perturb(&["--gamma", "0.7,1.4", "--seed", "20008"]);
    let report = report(&out);
    let gammas: Vec<f64> = (0..CAMERAS.len())
        .map(|c| camera_draw(&report, c, "gamma")[0])
        .collect();
    assert!(gammas.iter().all(|g| (0.7..=1.4).contains(g)), "{gammas:?}");
    for (c, before, after) in pairs(&out) {
        for (p, q) in before.pixels().zip(after.pixels()) {
            for ch in 0..3 {
                let want = 255.0 * (p[ch] as f64 / 255.0).powf(gammas[c]);
                assert!(
                    (q[ch] as f64 - want).abs() <= 0.51,
                    "{} -> {}",
                    p[ch],
                    q[ch]
                );
            }
        }
    }
    // Mid-grey in particular: 128 under gamma 0.5 is 255 · (128/255)^0.5 = 180.7.
    let (_e, half) = perturb(&["--gamma", "0.5,0.5"]);
    for (_, before, after) in pairs(&half) {
        for (p, q) in before.pixels().zip(after.pixels()) {
            if p[0] == 128 {
                assert_eq!(q[0], 181);
            }
        }
    }
}

#[test]
fn noise_has_the_requested_spread_and_differs_per_frame() {
    let (_d, out) = perturb(&["--noise", "6", "--seed", "20009"]);
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
    let images = pairs(&out);
    for (_, before, after) in &images {
        for (p, q) in before.pixels().zip(after.pixels()) {
            for ch in 0..3 {
                if (30..=225).contains(&p[ch]) {
                    let d = q[ch] as f64 - p[ch] as f64;
                    sum += d;
                    sum2 += d * d;
                    n += 1.0;
                }
            }
        }
    }
    let mean = sum / n;
    let std = (sum2 / n - mean * mean).sqrt();
    assert!(mean.abs() < 0.3, "noise mean {mean}");
    assert!((4.8..=7.2).contains(&std), "noise std {std}, want 6 ± 20 %");
    // Frames of one camera draw their own noise.
    let residual = |i: usize| -> Vec<i32> {
        let (_, before, after) = &images[i];
        before
            .pixels()
            .zip(after.pixels())
            .map(|(p, q)| q[0] as i32 - p[0] as i32)
            .collect()
    };
    assert_ne!(residual(0), residual(1));
}

/// Mean absolute difference between horizontal neighbours: the contrast of edges.
fn edge_energy(image: &RgbImage) -> f64 {
    let mut total = 0.0;
    for y in 0..image.height() {
        for x in 1..image.width() {
            let (a, b) = (image.get_pixel(x - 1, y), image.get_pixel(x, y));
            total += (0..3)
                .map(|c| (a[c] as f64 - b[c] as f64).abs())
                .sum::<f64>();
        }
    }
    total / (image.width() * image.height()) as f64
}

#[test]
fn blur_softens_edges() {
    let (_d, out) = perturb(&["--blur", "1.0"]);
    for (c, before, after) in pairs(&out) {
        let (sharp, soft) = (edge_energy(&before), edge_energy(&after));
        assert!(
            soft < 0.75 * sharp,
            "camera {c}: edge energy {sharp} -> {soft}"
        );
        let mean = |im: &RgbImage| im.as_raw().iter().map(|&v| v as f64).sum::<f64>();
        let (m0, m1) = (mean(&before), mean(&after));
        assert!((m1 - m0).abs() / m0 < 0.02, "blur keeps the brightness");
    }
    // The sharpest edge of an image loses contrast.
    let (_, before, after) = &pairs(&out)[0];
    let max_step = |im: &RgbImage| {
        (0..im.height())
            .flat_map(|y| (1..im.width()).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (a, b) = (im.get_pixel(x - 1, y), im.get_pixel(x, y));
                (a[1] as i32 - b[1] as i32).abs()
            })
            .max()
            .unwrap()
    };
    assert!(max_step(after) < max_step(before));
}

#[test]
fn jpeg_changes_the_image_but_stays_close_and_is_written_as_png() {
    let (_d, out) = perturb(&["--jpeg", "75"]);
    for (c, before, after) in pairs(&out) {
        let diffs: Vec<f64> = before
            .as_raw()
            .iter()
            .zip(after.as_raw())
            .map(|(&a, &b)| (a as f64 - b as f64).abs())
            .collect();
        let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        assert!(
            diffs.iter().any(|&d| d > 0.0),
            "camera {c}: JPEG changed nothing"
        );
        assert!(mean < 8.0, "camera {c}: mean |difference| {mean}");
    }
}

#[test]
fn annotations_calibrations_and_scene_are_copied_and_dead_cameras_go_black() {
    let (_d, out) = perturb(&["--drop-camera", "C3", "--seed", "20010"]);
    let copied: Vec<PathBuf> = files(source())
        .into_iter()
        .filter(|f| !f.starts_with("Image_subsets"))
        .collect();
    assert!(copied
        .iter()
        .any(|f| f.starts_with("annotations_positions")));
    assert!(copied.iter().any(|f| f.starts_with("calibrations")));
    for file in &copied {
        assert!(
            same_bytes(&source().join(file), &out.join(file)),
            "{} is copied unchanged",
            file.display()
        );
    }
    for (c, before, after) in pairs(&out) {
        if CAMERAS[c] == "C3" {
            assert!(after.as_raw().iter().all(|&v| v == 0), "C3 is black");
            assert_eq!(after.dimensions(), before.dimensions());
        } else {
            assert_eq!(before, after, "{} is untouched", CAMERAS[c]);
        }
    }
    let dataset = Dataset::open(&out, None).unwrap();
    assert_eq!(
        dataset.frames,
        Dataset::open(source(), None).unwrap().frames,
        "the annotations load back the same"
    );
}

#[test]
fn calibration_noise_moves_projections_by_about_the_requested_pixels_and_loads_back() {
    let (_d, out) = perturb(&["--calibration-noise", "2", "--seed", "20011"]);
    let (original, jittered) = (
        Dataset::open(source(), None).unwrap(),
        Dataset::open(&out, None).unwrap(),
    );
    let report = report(&out);
    for (c, (a, b)) in original.cameras.iter().zip(&jittered.cameras).enumerate() {
        let shift = mean_shift(a, b, &original.scene.area).unwrap();
        assert!(
            (1.4..=2.6).contains(&shift),
            "{}: projections moved {shift} px, want about 2",
            a.name
        );
        let recorded = report["cameras"][c]["calibration"]["mean_shift_px"]
            .as_f64()
            .unwrap();
        assert!((recorded - shift).abs() < 1e-6, "{recorded} vs {shift}");
        assert_eq!(a.k, b.k, "intrinsics stay");
        assert_ne!(a.rvec, b.rvec);
    }
    // The images and annotations are the renderer's.
    for file in files(source()) {
        if !file.starts_with("calibrations") {
            assert!(same_bytes(&source().join(&file), &out.join(&file)));
        }
    }
    assert_eq!(original.frames, jittered.frames);
    // A bigger request moves them farther.
    let (_e, far) = perturb(&["--calibration-noise", "8", "--seed", "20011"]);
    let far = Dataset::open(&far, None).unwrap();
    let shift = mean_shift(&original.cameras[0], &far.cameras[0], &original.scene.area).unwrap();
    assert!((5.6..=10.4).contains(&shift), "{shift}");
}

/// The frame numbers of the files under `root/dir`, sorted.
fn frame_files(root: &Path, dir: &str) -> Vec<u32> {
    let mut frames: Vec<u32> = std::fs::read_dir(root.join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| p.file_stem()?.to_str()?.parse().ok())
        .collect();
    frames.sort_unstable();
    frames
}

#[test]
fn an_absent_camera_misses_every_nth_frame_and_a_stride_keeps_every_nth() {
    let all = frame_files(source(), "annotations_positions");
    assert_eq!(all.len(), 2, "the source has two frames");
    let (_dir, out) = perturb(&["--absent-camera", CAMERAS[1], "--absent-every", "2"]);
    assert_eq!(frame_files(&out, "annotations_positions"), all);
    for camera in CAMERAS {
        let kept = frame_files(&out, &format!("Image_subsets/{camera}"));
        let expected = if camera == CAMERAS[1] {
            &all[..1]
        } else {
            &all[..]
        };
        assert_eq!(kept, expected, "{camera}");
    }
    let (_dir, out) = perturb(&["--frame-stride", "2"]);
    assert_eq!(frame_files(&out, "annotations_positions"), all[..1]);
    for camera in CAMERAS {
        assert_eq!(
            frame_files(&out, &format!("Image_subsets/{camera}")),
            all[..1],
            "{camera}"
        );
    }
}

#[test]
fn bad_values_name_their_flag() {
    let cases: [(&[&str], &str); 13] = [
        (&["--channel-gain", "1.2,0.8"], "--channel-gain"),
        (&["--channel-gain", "1.2"], "--channel-gain"),
        (&["--brightness", "-0.5,1"], "--brightness"),
        (&["--gamma", "0,1"], "--gamma"),
        (&["--noise", "-1"], "--noise"),
        (&["--blur", "-0.5"], "--blur"),
        (&["--jpeg", "101"], "--jpeg"),
        (&["--jpeg", "0"], "--jpeg"),
        (&["--drop-camera", "C9"], "--drop-camera"),
        (&["--calibration-noise", "-2"], "--calibration-noise"),
        (&["--absent-camera", "C9"], "--absent-camera"),
        (
            &["--absent-camera", "C1", "--absent-every", "0"],
            "--absent-every",
        ),
        (&["--frame-stride", "0"], "--frame-stride"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (args, field) in cases {
        let out = dir.path().join("out");
        let output = perturb_into(&out, args);
        assert!(!output.status.success(), "{args:?} should fail");
        let message = stderr(&output);
        assert!(
            message.contains(&format!("field `{field}`")),
            "{args:?}: {message}"
        );
        assert!(!out.exists(), "{args:?}: nothing is written");
    }
    std::fs::create_dir_all(dir.path().join("full")).unwrap();
    std::fs::write(dir.path().join("full/x"), "").unwrap();
    let output = perturb_into(&dir.path().join("full"), &["--noise", "1"]);
    assert!(
        stderr(&output).contains("field `--out`"),
        "{}",
        stderr(&output)
    );
}
