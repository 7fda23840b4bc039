//! Shared test helpers: paths to the repo's configs and to the real calibrations, annotations and
//! camera frames in tests/fixtures/real (its README says what each is).
#![allow(dead_code)]
use std::path::{Path, PathBuf};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn real_data() -> PathBuf {
    repo().join("tests").join("fixtures").join("real")
}

pub fn scene_config(name: &str) -> PathBuf {
    repo()
        .join("configs")
        .join("scenes")
        .join(format!("{name}.toml"))
}

pub fn wildtrack_cameras() -> Vec<mcmot::geometry::Camera> {
    let scene = mcmot::dataset::SceneConfig::read(&scene_config("wildtrack")).unwrap();
    scene
        .load_cameras(&scene.calibration_root().unwrap())
        .unwrap()
}

/// Runs the `mcmot` binary from the repo root and returns its output.
pub fn mcmot(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap()
}

/// Whether `colour` is at (x, y) or one pixel beside it (lines are drawn at rounded positions).
pub fn near(sheet: &image::RgbImage, x: u32, y: u32, colour: image::Rgb<u8>) -> bool {
    (x.saturating_sub(1)..=x + 1)
        .any(|px| (y.saturating_sub(1)..=y + 1).any(|py| *sheet.get_pixel(px, py) == colour))
}

/// Whether a box drawn on a contact-sheet tile has its left edge, halfway down, in `colour`;
/// the tile starts at `tile_left`, 4 px below the top, and shows its image at twice the size.
pub fn left_edge_drawn(
    sheet: &image::RgbImage,
    bbox: &mcmot::geometry::BBox,
    tile_left: u32,
    colour: image::Rgb<u8>,
) -> bool {
    let (x, y) = (
        (bbox.x1 * 2.0) as u32 + tile_left,
        (bbox.y1 + bbox.y2) as u32 + 4,
    );
    near(sheet, x, y, colour)
}

/// Every file under `root`, as (path relative to it, bytes), sorted by path.
pub fn files_under(root: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let name = path.strip_prefix(root).unwrap().display().to_string();
                files.push((name, std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

/// Renders a tiny scene into `out`: cameras C1 and C5 at 192 x 108, 3 people who stay in view.
/// Seed 5 with 10 frames is the overfit scene (configs/train/tiny-overfit.toml and the
/// committed overfit checkpoint).
pub fn render_tiny_scene(out: &Path, frames: u32, seed: u64) {
    let (out, frames, seed) = (
        out.to_str().expect("a UTF-8 path"),
        frames.to_string(),
        seed.to_string(),
    );
    let rendered = mcmot(&[
        "synth",
        "--frames",
        &frames,
        "--seed",
        &seed,
        "--people",
        "3",
        "--cameras",
        "C1,C5",
        "--width",
        "192",
        "--height",
        "108",
        "--out",
        out,
    ]);
    assert!(rendered.status.success(), "synth: {rendered:?}");
}

/// Renders `people` in the WILDTRACK rig for `frames` frames with `seed` into `dir/clean`, and
/// a copy with per-camera colour casts (channel gains in [0.7, 1.3], perturb seed `seed + 1`)
/// into `dir/cast`; returns both roots.
pub fn render_clean_and_cast(
    dir: &Path,
    frames: u32,
    seed: u64,
    people: u32,
) -> (PathBuf, PathBuf) {
    let (clean, cast) = (dir.join("clean"), dir.join("cast"));
    let s = |p: &Path| p.to_str().expect("a UTF-8 path").to_string();
    let (frames, people) = (frames.to_string(), people.to_string());
    let (seed, cast_seed) = (seed.to_string(), (seed + 1).to_string());
    let rendered = mcmot(&[
        "synth",
        "--out",
        &s(&clean),
        "--frames",
        &frames,
        "--seed",
        &seed,
        "--people",
        &people,
    ]);
    assert!(rendered.status.success(), "synth: {rendered:?}");
    let perturbed = mcmot(&[
        "perturb",
        "--data",
        &s(&clean),
        "--out",
        &s(&cast),
        "--seed",
        &cast_seed,
        "--channel-gain",
        "0.7,1.3",
    ]);
    assert!(perturbed.status.success(), "perturb: {perturbed:?}");
    (clean, cast)
}

/// How well embeddings tell people apart across two renders `a` and `b` of the same people:
/// how many of `a` have their own id nearest in `b`, the mean distance to their own embedding
/// in `b`, and the mean distance to everyone else's.
pub fn separation(
    a: &[(i64, &mcmot::track::Embedding)],
    b: &[(i64, &mcmot::track::Embedding)],
) -> (usize, f64, f64) {
    let mut closest_is_self = 0;
    let (mut same, mut others, mut pairs) = (0.0, 0.0, 0);
    for (id, mine) in a {
        let nearest = b
            .iter()
            .min_by(|x, y| mine.distance(x.1).total_cmp(&mine.distance(y.1)))
            .expect("b is not empty");
        closest_is_self += usize::from(nearest.0 == *id);
        for (other, theirs) in b {
            if other == id {
                same += mine.distance(theirs);
            } else {
                others += mine.distance(theirs);
                pairs += 1;
            }
        }
    }
    (
        closest_is_self,
        same / a.len() as f64,
        others / f64::from(pairs),
    )
}
