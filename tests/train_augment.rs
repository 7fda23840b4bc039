//! Training augmentation: each seeded transform changes a camera's image as specified, per
//! camera, reproducibly; bad knobs name their field. (The transforms are photometric only,
//! so a sample's targets, which come from the annotations, are untouched by construction.)
use mcmot::perturb::calibration_noise::mean_shift;
use mcmot::train::augment::AugmentConfig;
use mcmot::train::sample_view::draw_view;
use mcmot::train::TrainConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

fn grey(cameras: i64, value: f64) -> Tensor {
    Tensor::full([cameras, 3, 24, 32], value, (Kind::Float, Device::Cpu))
}

fn apply(config: &AugmentConfig, images: &Tensor, seed: u64) -> Tensor {
    config.validate().unwrap();
    config
        .apply(images, &mut ChaCha8Rng::seed_from_u64(seed))
        .unwrap()
}

fn mean(t: &Tensor) -> f64 {
    t.mean(Kind::Double).double_value(&[])
}

#[test]
fn defaults_change_nothing() {
    let images = Tensor::rand([2, 3, 24, 32], (Kind::Float, Device::Cpu));
    let out = apply(&AugmentConfig::default(), &images, 1);
    assert!(!AugmentConfig::default().is_active());
    assert_eq!(mean(&(&out - &images).abs()), 0.0);
}

#[test]
fn channel_gains_differ_per_camera_and_channel_within_their_range_and_repeat_by_seed() {
    let config = AugmentConfig {
        channel_gain: [0.7, 1.3],
        ..Default::default()
    };
    let images = grey(4, 0.5);
    let out = apply(&config, &images, 7);
    let mut gains = Vec::new();
    for camera in 0..4 {
        for channel in 0..3 {
            let plane = out.get(camera).get(channel);
            let value = plane.double_value(&[0, 0]);
            assert!(
                (plane.max().double_value(&[]) - plane.min().double_value(&[])).abs() < 1e-6,
                "one gain for the whole plane"
            );
            let gain = value / 0.5;
            assert!((0.7 - 1e-6..=1.3 + 1e-6).contains(&gain), "gain {gain}");
            gains.push(gain);
        }
    }
    let mut distinct = gains.clone();
    distinct.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    assert!(distinct.len() > 6, "independent gains: {gains:?}");
    assert_eq!(
        mean(&(&out - apply(&config, &images, 7)).abs()),
        0.0,
        "same seed"
    );
    assert!(
        mean(&(&out - apply(&config, &images, 8)).abs()) > 0.0,
        "other seed"
    );
}

#[test]
fn brightness_gamma_and_saturation_map_values_as_specified() {
    let fixed = |brightness: f64, gamma: f64, saturation: f64| AugmentConfig {
        brightness: [brightness, brightness],
        gamma: [gamma, gamma],
        saturation: [saturation, saturation],
        ..Default::default()
    };
    let out = apply(&fixed(0.5, 1.0, 1.0), &grey(2, 0.6), 1);
    assert!(
        (mean(&out) - 0.3).abs() < 1e-6,
        "brightness 0.5: {}",
        mean(&out)
    );
    let out = apply(&fixed(1.0, 2.0, 1.0), &grey(2, 0.5), 1);
    assert!((mean(&out) - 0.25).abs() < 1e-6, "gamma 2: {}", mean(&out));
    // Saturation 0: every pixel becomes its grey (the mean of its channels).
    let colour = Tensor::from_slice(&[0.9f32, 0.3, 0.0])
        .view([1, 3, 1, 1])
        .expand([1, 3, 4, 4], false)
        .contiguous();
    let out = apply(&fixed(1.0, 1.0, 0.0), &colour, 1);
    for channel in 0..3 {
        let v = out.get(0).get(channel).double_value(&[0, 0]);
        assert!((v - 0.4).abs() < 1e-6, "channel {channel}: {v}");
    }
}

#[test]
fn hue_turns_colours_keeps_greys_and_their_mean() {
    let config = AugmentConfig {
        hue_degrees: 120.0,
        ..Default::default()
    };
    assert!(mean(&(apply(&config, &grey(2, 0.5), 1) - 0.5).abs()) < 1e-6);
    // A 120 degree turn moves red to green or blue; any turn keeps the channel mean.
    let red = Tensor::from_slice(&[0.8f32, 0.2, 0.2])
        .view([1, 3, 1, 1])
        .expand([1, 3, 2, 2], false)
        .contiguous();
    let out = apply(&config, &red, 3);
    let rgb: Vec<f64> = (0..3)
        .map(|c| out.get(0).get(c).double_value(&[0, 0]))
        .collect();
    assert!(
        (rgb.iter().sum::<f64>() / 3.0 - 0.4).abs() < 1e-5,
        "{rgb:?}"
    );
    assert!(rgb[0] < 0.8 - 1e-3, "red turned: {rgb:?}");
}

#[test]
fn noise_has_the_drawn_sigma() {
    let config = AugmentConfig {
        noise_sigma: 10.0,
        ..Default::default()
    };
    let images = Tensor::full([8, 3, 64, 64], 0.5, (Kind::Float, Device::Cpu));
    let out = apply(&config, &images, 3);
    // σ is uniform in [0, 10] per camera: the largest camera's σ is near 10, none above.
    let sigmas: Vec<f64> = (0..8)
        .map(|c| 255.0 * (out.get(c) - 0.5).std(true).double_value(&[]))
        .collect();
    assert!(sigmas.iter().all(|&s| s <= 10.5), "{sigmas:?}");
    assert!(sigmas.iter().any(|&s| s > 5.0), "{sigmas:?}");
    assert!(mean(&out) > 0.49 && mean(&out) < 0.51, "zero-mean noise");
}

#[test]
fn blur_softens_an_edge_and_keeps_flat_images() {
    let config = AugmentConfig {
        blur_probability: 1.0,
        blur_sigma: 1.5,
        ..Default::default()
    };
    let flat = apply(&config, &grey(1, 0.4), 2);
    assert!(
        (mean(&(&flat - 0.4).abs())) < 1e-5,
        "a flat image stays flat"
    );
    let edge = Tensor::cat(
        &[
            Tensor::zeros([1, 3, 16, 16], (Kind::Float, Device::Cpu)),
            Tensor::ones([1, 3, 16, 16], (Kind::Float, Device::Cpu)),
        ],
        3,
    );
    let out = apply(&config, &edge, 2);
    let step = |t: &Tensor| t.double_value(&[0, 0, 8, 16]) - t.double_value(&[0, 0, 8, 15]);
    assert!(
        step(&out) < 0.9 * step(&edge),
        "edge step {} after blur",
        step(&out)
    );
}

#[test]
fn jpeg_changes_a_textured_image_a_little() {
    let config = AugmentConfig {
        jpeg_probability: 1.0,
        jpeg_quality: [40, 40],
        ..Default::default()
    };
    tch::manual_seed(5);
    let images = Tensor::rand([1, 3, 32, 32], (Kind::Float, Device::Cpu)) * 0.2 + 0.4;
    let out = apply(&config, &images, 4);
    let diff = mean(&(&out - &images).abs());
    assert!(diff > 0.001 && diff < 0.1, "mean |diff| {diff}");
}

#[test]
fn a_dropped_camera_is_black_and_the_others_are_not() {
    let config = AugmentConfig {
        camera_dropout: 1.0,
        ..Default::default()
    };
    assert_eq!(mean(&apply(&config, &grey(3, 0.5), 1)), 0.0);
    let half = AugmentConfig {
        camera_dropout: 0.5,
        ..Default::default()
    };
    let out = apply(&half, &grey(16, 0.5), 9);
    let dropped = (0..16).filter(|&c| mean(&out.get(c)) == 0.0).count();
    assert!(dropped > 0 && dropped < 16, "{dropped} of 16 dropped");
    for c in 0..16 {
        let m = mean(&out.get(c));
        assert!(m == 0.0 || (m - 0.5).abs() < 1e-6, "camera {c}: {m}");
    }
}

#[test]
fn bad_knobs_name_their_field() {
    for (config, field) in [
        (
            AugmentConfig {
                channel_gain: [1.2, 0.8],
                ..Default::default()
            },
            "channel_gain",
        ),
        (
            AugmentConfig {
                gamma: [0.0, 1.0],
                ..Default::default()
            },
            "gamma",
        ),
        (
            AugmentConfig {
                noise_sigma: -1.0,
                ..Default::default()
            },
            "noise_sigma",
        ),
        (
            AugmentConfig {
                camera_dropout: 1.5,
                ..Default::default()
            },
            "camera_dropout",
        ),
        (
            AugmentConfig {
                jpeg_quality: [90, 101],
                ..Default::default()
            },
            "jpeg_quality",
        ),
        (
            AugmentConfig {
                calibration_noise_px: [-1.0, 2.0],
                ..Default::default()
            },
            "calibration_noise_px",
        ),
        (
            AugmentConfig {
                leave_out_probability: 1.5,
                ..Default::default()
            },
            "leave_out_probability",
        ),
        (
            AugmentConfig {
                max_left_out: 0,
                ..Default::default()
            },
            "max_left_out",
        ),
    ] {
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    // Through a recipe file, too.
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("bad.toml");
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = repo.join("configs/model/tiny-bev.toml");
    std::fs::write(
        &recipe,
        format!(
            "model = {:?}\nsteps = 1\n[augment]\nbrightness = [1.5, 0.5]\n",
            model.to_str().unwrap()
        ),
    )
    .unwrap();
    let err = format!("{:#}", TrainConfig::read(&recipe).unwrap_err());
    assert!(err.contains("brightness"), "{err}");
    let unknown = dir.path().join("unknown.toml");
    std::fs::write(
        &unknown,
        format!(
            "model = {:?}\nsteps = 1\n[augment]\nhue = [0.1, 0.2]\n",
            model.to_str().unwrap()
        ),
    )
    .unwrap();
    let err = format!("{:#}", TrainConfig::read(&unknown).unwrap_err());
    assert!(err.contains("hue"), "{err}");
}

#[test]
fn the_augmented_recipe_loads() {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let config =
        TrainConfig::read(&repo.join("configs/train/synth-small-480-augment.toml")).unwrap();
    assert!(config.augment.is_active());
}

fn wildtrack_view() -> (Vec<mcmot::geometry::Camera>, mcmot::dataset::Area) {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene =
        mcmot::dataset::SceneConfig::read(&repo.join("configs/scenes/wildtrack.toml")).unwrap();
    let cameras = scene
        .load_cameras(&scene.calibration_root().unwrap())
        .unwrap()
        .iter()
        .map(|c| c.scaled_to(480, 270))
        .collect();
    (cameras, scene.area)
}

#[test]
fn geometric_knobs_are_off_by_default_and_draw_nothing() {
    let config = AugmentConfig::default();
    assert!(!config.is_geometric());
    let (cameras, area) = wildtrack_view();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let view = draw_view(&config, &cameras, &area, &mut rng).unwrap();
    assert_eq!(view.positions, (0..7).collect::<Vec<_>>());
    assert_eq!(view.cameras, cameras);
    // The image knobs alone decide whether images are touched.
    let geometric = AugmentConfig {
        leave_out_probability: 0.5,
        ..Default::default()
    };
    assert!(geometric.is_geometric() && !geometric.is_active());
}

#[test]
fn cameras_left_out_are_between_one_and_the_most_and_one_stays() {
    let config = AugmentConfig {
        leave_out_probability: 1.0,
        max_left_out: 3,
        ..Default::default()
    };
    let (cameras, area) = wildtrack_view();
    let mut counts = std::collections::BTreeSet::new();
    for seed in 0..60 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let view = draw_view(&config, &cameras, &area, &mut rng).unwrap();
        let kept = view.positions.len();
        assert!((4..=6).contains(&kept), "seed {seed}: {kept} kept");
        assert!(view.positions.windows(2).all(|w| w[0] < w[1]), "in order");
        for (&p, camera) in view.positions.iter().zip(&view.cameras) {
            assert_eq!(
                camera, &cameras[p],
                "no noise asked: the calibration is the true one"
            );
        }
        counts.insert(kept);
    }
    assert_eq!(counts.len(), 3, "every count drawn: {counts:?}");
    // A one-camera run has nothing to leave out.
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let lone = draw_view(&config, &cameras[..1], &area, &mut rng).unwrap();
    assert_eq!(lone.positions, [0]);
}

#[test]
fn calibration_noise_moves_projections_by_the_drawn_pixels() {
    let config = AugmentConfig {
        calibration_noise_px: [2.0, 2.0],
        ..Default::default()
    };
    let (cameras, area) = wildtrack_view();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let view = draw_view(&config, &cameras, &area, &mut rng).unwrap();
    for (true_camera, given) in cameras.iter().zip(&view.cameras) {
        let shift = mean_shift(true_camera, given, &area).unwrap();
        assert!((shift - 2.0).abs() < 0.2, "{}: {shift} px", given.name);
        assert_eq!(given.k, true_camera.k, "the pose moves, not the lens");
    }
    let again = draw_view(&config, &cameras, &area, &mut ChaCha8Rng::seed_from_u64(4)).unwrap();
    assert_eq!(again.cameras, view.cameras, "the sample's seed decides");
}
