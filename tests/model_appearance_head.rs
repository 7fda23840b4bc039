//! The learned appearance head and its training pieces: shapes, a detection's embedding as
//! the shown-weighted mean of its crops', the supervised contrastive loss against a hand
//! computation, the colour cast of a step's crops, and the recipe's checks.
use mcmot::appearance::view_crops::{ViewCrops, CROP_CHANNELS, CROP_COLUMNS, CROP_ROWS};
use mcmot::model::appearance_head::{AppearanceConfig, AppearanceHead};
use mcmot::train::appearance_config::{AppearanceRecipe, CropAugment};
use mcmot::train::appearance_trainer::cast;
use mcmot::train::association_loss::supervised_contrastive;
use rand::SeedableRng;
use tch::{nn, Device, Kind, Tensor};

const CROP: usize = CROP_CHANNELS * CROP_ROWS * CROP_COLUMNS;

fn head() -> AppearanceHead {
    tch::manual_seed(3);
    let vs = nn::VarStore::new(Device::Cpu);
    AppearanceHead::new(&(vs.root() / "appearance"), &AppearanceConfig::default())
}

fn random_crops(n: usize) -> ViewCrops {
    let values = Vec::<f32>::try_from(Tensor::rand(
        [(n * CROP) as i64],
        (Kind::Float, Device::Cpu),
    ))
    .unwrap();
    ViewCrops {
        values,
        detection: vec![0; n],
        camera: (0..n).collect(),
        shown: vec![1.0; n],
    }
}

#[test]
fn crops_embed_to_unit_rows_and_a_detection_to_the_weighted_mean_of_its_crops() {
    let head = head();
    let mut crops = random_crops(3);
    crops.detection = vec![0, 2, 0];
    crops.shown = vec![0.25, 1.0, 0.75];
    let rows = tch::no_grad(|| head.forward(&crops.to_tensor()));
    assert_eq!(rows.size(), [3, 64]);
    let norms = rows.norm_scalaropt_dim(2, [1], false);
    assert!(norms.allclose(
        &Tensor::ones([3], (Kind::Float, Device::Cpu)),
        1e-5,
        1e-5,
        false
    ));
    let embedded = tch::no_grad(|| head.embed(&crops, 4, Device::Cpu));
    assert!(
        embedded[1].is_none() && embedded[3].is_none(),
        "no crop, no embedding"
    );
    let by_hand = rows.get(0) * 0.25 + rows.get(2) * 0.75;
    let by_hand = &by_hand / by_hand.norm();
    let got = Tensor::from_slice(embedded[0].as_ref().unwrap());
    assert!(
        got.allclose(&by_hand, 1e-5, 1e-5, false),
        "{got} vs {by_hand}"
    );
    let single = Tensor::from_slice(embedded[2].as_ref().unwrap());
    assert!(single.allclose(&rows.get(1), 1e-5, 1e-5, false));
}

#[test]
fn the_supervised_contrastive_loss_matches_a_hand_computation() {
    // Three unit vectors in the plane; the first two are one person.
    let angles = [0.0f64, 0.5, 2.0];
    let e: Vec<[f64; 2]> = angles.iter().map(|a| [a.cos(), a.sin()]).collect();
    let labels = [7i64, 7, 9];
    let t = 0.5;
    let sim = |i: usize, j: usize| (e[i][0] * e[j][0] + e[i][1] * e[j][1]) / t;
    // Anchors 0 and 1 have one positive each; anchor 2 has none and does not count.
    let term = |i: usize, p: usize| {
        let denominator: f64 = (0..3).filter(|&a| a != i).map(|a| sim(i, a).exp()).sum();
        -(sim(i, p).exp() / denominator).ln()
    };
    let expected = (term(0, 1) + term(1, 0)) / 2.0;
    let embeddings = Tensor::from_slice(&e.concat())
        .view([3, 2])
        .to_kind(Kind::Float);
    let got = supervised_contrastive(&embeddings, &Tensor::from_slice(&labels), t)
        .unwrap()
        .double_value(&[]);
    assert!((got - expected).abs() < 1e-5, "{got} vs {expected}");
    let strangers = Tensor::from_slice(&[1i64, 2, 3]);
    assert!(supervised_contrastive(&embeddings, &strangers, t).is_none());
}

#[test]
fn a_cast_changes_each_camera_alike_and_leaves_hidden_samples_blank() {
    let crops = random_crops(4).to_tensor();
    // Crop 3 shows nothing.
    let _ = crops.get(3).fill_(0.0);
    let _ = crops.narrow(1, 3, 1).fill_(1.0);
    let _ = crops.get(3).narrow(0, 3, 1).fill_(0.0);
    let cameras = [0i64, 1, 0, 1];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let same = cast(&crops, &cameras, &CropAugment::default(), &mut rng);
    assert!(
        same.allclose(&crops, 1e-6, 1e-6, false),
        "no augmentation, no change"
    );
    let augment = CropAugment {
        channel_gain: [0.7, 1.3],
        ..Default::default()
    };
    let cast_crops = cast(&crops, &cameras, &augment, &mut rng);
    assert_eq!(
        cast_crops.get(3).abs().sum(Kind::Float).double_value(&[]),
        0.0
    );
    // Gains only: each camera's crops are scaled by its own gain per channel.
    let ratio = |k: i64| {
        (cast_crops.get(k).narrow(0, 0, 3) / crops.get(k).narrow(0, 0, 3).clamp_min(1e-3))
            .clamp_max(10.0)
    };
    let unclipped = |k: i64| cast_crops.get(k).narrow(0, 0, 3).lt(0.999);
    let (r0, r2) = (ratio(0), ratio(2));
    let both = unclipped(0)
        .logical_and(&unclipped(2))
        .logical_and(&crops.get(0).narrow(0, 0, 3).gt(0.05))
        .logical_and(&crops.get(2).narrow(0, 0, 3).gt(0.05));
    let channel_mean = |r: &Tensor, c: i64| {
        r.get(c)
            .masked_select(&both.get(c))
            .mean(Kind::Float)
            .double_value(&[])
    };
    for c in 0..3 {
        let (a, b) = (channel_mean(&r0, c), channel_mean(&r2, c));
        assert!(
            (a - b).abs() < 1e-3,
            "channel {c}: camera 0's crops {a} vs {b}"
        );
        assert!((0.7..=1.3).contains(&a), "gain {a}");
    }
}

#[test]
fn the_shipped_recipe_reads_and_bad_fields_are_named() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/train/appearance.toml");
    let recipe = AppearanceRecipe::read(&path).unwrap();
    for (edit, field) in [
        (
            Box::new(|r: &mut AppearanceRecipe| r.frames = 0) as Box<dyn Fn(&mut AppearanceRecipe)>,
            "frames",
        ),
        (Box::new(|r: &mut AppearanceRecipe| r.window = 2), "window"),
        (
            Box::new(|r: &mut AppearanceRecipe| r.temperature = 0.0),
            "temperature",
        ),
        (
            Box::new(|r: &mut AppearanceRecipe| r.position_jitter = -1.0),
            "position_jitter",
        ),
        (
            Box::new(|r: &mut AppearanceRecipe| r.augment.gamma = [1.2, 0.8]),
            "augment.gamma",
        ),
    ] {
        let mut bad = recipe.clone();
        edit(&mut bad);
        let error = bad.validate().unwrap_err().to_string();
        assert!(error.contains(field), "{field}: {error}");
    }
}
