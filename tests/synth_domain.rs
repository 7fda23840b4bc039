//! Domain randomization (`mcmot synth --randomize`): each kind changes the images as it says,
//! leaves the crowd and its annotations where they were, is the seed's own, and is off by
//! default.
mod common;

use mcmot::dataset::Dataset;
use mcmot::geometry::Cylinder;
use mcmot::synth::{
    Appearance, BodyShape, DomainRandomization, Fill, Light, Pattern, Randomization,
};
use rand::SeedableRng;
use std::path::{Path, PathBuf};
use std::process::Command;

fn synth(out: &Path, randomize: Option<&str>) {
    let mut args = vec![
        "synth",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--seed",
        "3",
        "--width",
        "160",
        "--height",
        "90",
        "--people",
        "10",
        "--cameras",
        "C1,C4,C6",
    ];
    if let Some(list) = randomize {
        args.extend(["--randomize", list]);
    }
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(&args)
        .current_dir(common::repo())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

fn render(dir: &Path, name: &str, randomize: Option<&str>) -> PathBuf {
    let out = dir.join(name);
    synth(&out, randomize);
    out
}

fn mean_rgb(dataset: &Dataset, camera: usize) -> [f64; 3] {
    let image = dataset.load_image(0, camera).unwrap();
    let mut sum = [0.0; 3];
    for pixel in image.pixels() {
        (0..3).for_each(|c| sum[c] += pixel.0[c] as f64);
    }
    let n = (image.width() * image.height()) as f64;
    sum.map(|s| s / n)
}

fn images_differ(a: &Dataset, b: &Dataset, camera: usize) -> bool {
    a.load_image(0, camera).unwrap() != b.load_image(0, camera).unwrap()
}

/// Same people at the same places with the same ids in both datasets.
fn same_crowd(a: &Dataset, b: &Dataset) {
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        let ids = |f: &mcmot::dataset::FrameAnnotation| {
            f.persons
                .iter()
                .map(|p| (p.person_id, p.position_id))
                .collect::<Vec<_>>()
        };
        assert_eq!(ids(fa), ids(fb), "frame {}", fa.frame);
    }
}

#[test]
fn each_randomization_changes_the_images_and_not_the_targets() {
    let dir = tempfile::tempdir().unwrap();
    let plain = Dataset::open(&render(dir.path(), "plain", None), None).unwrap();
    for kind in ["camera-response", "lighting", "textures", "body-shapes"] {
        let randomized = Dataset::open(&render(dir.path(), kind, Some(kind)), None).unwrap();
        assert!(
            (0..3).any(|camera| images_differ(&plain, &randomized, camera)),
            "{kind} changed no image"
        );
        same_crowd(&plain, &randomized);
        if kind != "body-shapes" {
            // The annotations (boxes from the cylinders, visibility from the silhouettes)
            // depend on neither colours nor light.
            for (a, b) in plain.frames.iter().zip(&randomized.frames) {
                assert_eq!(a.persons, b.persons, "{kind}, frame {}", a.frame);
            }
        }
    }
    // A camera response is one per camera: the colour balance differs between cameras.
    let response = Dataset::open(&dir.path().join("camera-response"), None).unwrap();
    let ratio = |d: &Dataset, camera: usize| {
        let [r, g, _] = mean_rgb(d, camera);
        r / g
    };
    let shifts: Vec<f64> = (0..3)
        .map(|camera| ratio(&response, camera) / ratio(&plain, camera))
        .collect();
    assert!(
        shifts.iter().any(|s| (s - shifts[0]).abs() > 0.01),
        "every camera got the same cast: {shifts:?}"
    );
}

#[test]
fn randomization_is_the_seeds_own_and_off_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let a = render(dir.path(), "a", Some("all"));
    let b = render(dir.path(), "b", Some("all"));
    let image = |root: &Path| std::fs::read(root.join("Image_subsets/C4/00000005.png")).unwrap();
    assert_eq!(image(&a), image(&b), "same seed, same bytes");

    let none = DomainRandomization::default();
    assert!(none.camera_response(3, 0).is_identity());
    assert_eq!(none.light(3, 0), Light::FRONTAL);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let look = Appearance::sample(&mut rng);
    assert_eq!(none.style(3, 7, look), look);
    assert_eq!(look.pattern, Pattern::Plain);
    assert_eq!(look.shape, BodyShape::STANDARD);
    let all = DomainRandomization::from_list(&[Randomization::All]);
    assert!(all.camera_response && all.lighting && all.textures && all.body_shapes);
    assert_eq!(
        DomainRandomization::from_list(&[Randomization::Lighting]),
        DomainRandomization {
            lighting: true,
            ..DomainRandomization::default()
        }
    );
}

#[test]
fn patterns_and_shapes_stay_inside_the_cylinder() {
    let cylinder = Cylinder {
        x: 0.0,
        y: 0.0,
        height: 1.8,
        radius: 0.3,
    };
    let styled = DomainRandomization::from_list(&[Randomization::All]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let mut patterns = std::collections::BTreeSet::new();
    for id in 0..200 {
        let look = styled.style(5, id, Appearance::sample(&mut rng));
        patterns.insert(
            format!("{:?}", look.pattern)
                .split(' ')
                .next()
                .unwrap()
                .to_owned(),
        );
        let bands = look.bands(&cylinder);
        assert_eq!(bands.first().unwrap().z_bottom, 0.0);
        assert!((bands.last().unwrap().z_top - 1.8).abs() < 1e-9);
        for pair in bands.windows(2) {
            assert!(
                (pair[0].z_top - pair[1].z_bottom).abs() < 1e-9,
                "bands leave no gap"
            );
        }
        assert!(bands
            .iter()
            .all(|b| b.radius > 0.0 && b.radius <= 0.3 + 1e-12));
        if let Pattern::Checks { colour, .. } = look.pattern {
            let checked = bands
                .iter()
                .find(|b| matches!(b.fill, Fill::Columns { .. }))
                .unwrap();
            let across: Vec<_> = (0..9).map(|i| checked.colour_at(i as f32 / 8.0)).collect();
            assert!(across.contains(&colour) && across.contains(&look.shirt));
        }
    }
    assert_eq!(patterns.len(), 5, "patterns drawn: {patterns:?}");
}
