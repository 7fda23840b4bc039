//! The BEV lifting is geometrically right: features at a person's projections land in that
//! person's cell and nowhere 2 m away, and invalid samples are masked.
mod model_support;

use mcmot::model::bev::{BevGrid, BevSamplingGrid};
use mcmot::model::{Mcmot, SceneGeometry, ViewPooling};
use model_support::*;
use nalgebra::Point3;
use tch::{Device, Kind, Tensor};

const AREA: mcmot::geometry::Area = mcmot::geometry::Area::new(-4.0, 4.0, -4.0, 4.0);
const CELL: f64 = 0.25;
const HEIGHTS: [f64; 3] = [0.2, 0.9, 1.6];
const STRIDE: i64 = 2;

#[test]
fn a_cylinders_projections_lift_to_its_cell_only() {
    let (width, height) = (320u32, 180u32);
    let cameras = corner_cameras(width, height);
    let grid = BevGrid::new(AREA, CELL);
    let [fh, fw] = [height as i64 / STRIDE, width as i64 / STRIDE];
    // A 1.8 m person standing at a cell centre: it spans all three heights.
    let (row, column) = (18, 21);
    let (x, y) = grid.cell_center(row, column);
    let mut features = vec![0f32; cameras.len() * (fh * fw) as usize];
    for (v, camera) in cameras.iter().enumerate() {
        for z in HEIGHTS {
            let pixel = camera.project(&Point3::new(x, y, z)).expect("in front");
            let (fx, fy) = (pixel.x / STRIDE as f64, pixel.y / STRIDE as f64);
            for i in 0..fh {
                for j in 0..fw {
                    if (j as f64 - fx).hypot(i as f64 - fy) <= 1.5 {
                        features[v * (fh * fw) as usize + (i * fw + j) as usize] = 1.0;
                    }
                }
            }
        }
    }
    let features = Tensor::from_slice(&features).view([cameras.len() as i64, 1, fh, fw]);
    let sampling = BevSamplingGrid::new(&cameras, grid, &HEIGHTS, [fh, fw], STRIDE, Device::Cpu);
    let lifted = sampling.lift(&features, ViewPooling::Mean);
    assert_eq!(lifted.size(), [1, 3, grid.rows, grid.columns]);
    let cells_away = (2.0 / CELL) as i64;
    for z in 0..3 {
        let at = lifted.double_value(&[0, z, row, column]);
        assert!(
            at > 0.5,
            "height {}: the person's cell gets {at}",
            HEIGHTS[z as usize]
        );
        for (dr, dc) in [
            (cells_away, 0),
            (-cells_away, 0),
            (0, cells_away),
            (0, -cells_away),
        ] {
            let away = lifted.double_value(&[0, z, row + dr, column + dc]);
            assert_eq!(
                away, 0.0,
                "height {}: 2 m away ({dr}, {dc}) gets {away}",
                HEIGHTS[z as usize]
            );
        }
    }
}

#[test]
fn samples_behind_the_camera_or_outside_the_image_are_masked() {
    // Standing at the origin, looking along +x with a ~53° field of view.
    let camera = look_at("C1", [0.0, 0.0, 1.5], [5.0, 0.0, 1.0], 160, 90, 160.0);
    let grid = BevGrid::new(AREA, CELL);
    let sampling = BevSamplingGrid::new(
        std::slice::from_ref(&camera),
        grid,
        &HEIGHTS,
        [45, 80],
        STRIDE,
        Device::Cpu,
    );
    let cell = |x: f64, y: f64| {
        (
            ((y - AREA.ymin) / CELL) as i64,
            ((x - AREA.xmin) / CELL) as i64,
        )
    };
    let mask_at =
        |(r, c): (i64, i64), z: i64| sampling.mask.double_value(&[0, 0, z * grid.rows + r, c]);
    // Behind: projecting these would land inside the image, mirrored, if not masked.
    assert!(camera.project(&Point3::new(-3.0, 0.1, 0.9)).is_none());
    assert_eq!(mask_at(cell(-3.0, 0.1), 1), 0.0, "behind the camera");
    assert_eq!(
        mask_at(cell(1.0, 3.5), 1),
        0.0,
        "outside the image, to the side"
    );
    assert_eq!(mask_at(cell(3.0, 0.1), 1), 1.0, "straight ahead is seen");
    // Constant features lift to 1 where seen and 0 where masked, never to mirrored samples.
    let ones = Tensor::ones([1, 4, 45, 80], (Kind::Float, Device::Cpu));
    let lifted = sampling.lift(&ones, ViewPooling::Mean);
    let (r, c) = cell(-3.0, 0.1);
    assert_eq!(lifted.double_value(&[0, 4, r, c]), 0.0);
    let (r, c) = cell(3.0, 0.1);
    assert!((lifted.double_value(&[0, 4, r, c]) - 1.0).abs() < 1e-6);
}

#[test]
fn the_cached_sampling_grid_equals_a_fresh_one() {
    tch::manual_seed(0);
    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    let cameras = corner_cameras(192, 128);
    let scene = SceneGeometry::new(cameras, AREA).expect("valid scene");
    let cache = model.prepare(&scene).expect("cache builds");
    let cached = cache.bev.as_ref().expect("bev cache");
    let scaled: Vec<_> = scene.cameras.iter().map(|c| c.scaled_to(96, 64)).collect();
    let bev = model.config().bev();
    let fresh = BevSamplingGrid::new(
        &scaled,
        BevGrid::new(AREA, bev.cell_size),
        &bev.heights,
        cache.feature_hw,
        8,
        Device::Cpu,
    );
    assert!(cached.grid.equal(&fresh.grid) && cached.mask.equal(&fresh.mask));
    // The same cache serves every step: two steps on the same images agree exactly.
    let images = Tensor::rand([4, 3, 64, 96], (Kind::Float, Device::Cpu));
    let tracks = mcmot::model::TrackQueries::empty(32, Device::Cpu);
    let a = tch::no_grad(|| model.forward(&images, &cache, &tracks, false)).expect("forward");
    let b = tch::no_grad(|| {
        model.forward(
            &images,
            &model.prepare(&scene).expect("cache"),
            &tracks,
            false,
        )
    })
    .expect("forward");
    assert!(a.last().cylinders.equal(&b.last().cylinders));
}

#[test]
fn mean_max_keeps_what_one_camera_sees_and_counts_the_cameras() {
    let cameras = corner_cameras(160, 90);
    let grid = BevGrid::new(AREA, CELL);
    let sampling = BevSamplingGrid::new(&cameras, grid, &HEIGHTS, [45, 80], STRIDE, Device::Cpu);
    // Only the first camera sees something (everywhere); the others see nothing.
    let features = Tensor::zeros(
        [cameras.len() as i64, 2, 45, 80],
        (Kind::Float, Device::Cpu),
    );
    let _ = features.get(0).fill_(1.0);
    let lifted = sampling.lift(&features, ViewPooling::MeanMax);
    assert_eq!(lifted.size(), [1, 3 * 5, grid.rows, grid.columns]);
    let (row, column) = (grid.rows / 2, grid.columns / 2);
    for z in 0..3i64 {
        let seen_by = sampling
            .mask
            .select(2, z * grid.rows + row)
            .select(2, column)
            .sum(Kind::Float)
            .double_value(&[]);
        assert_eq!(seen_by, cameras.len() as f64, "the centre is in every view");
        let at = |channel: i64| lifted.double_value(&[0, z * 5 + channel, row, column]);
        let n = cameras.len() as f64;
        assert!((at(0) - 1.0 / n).abs() < 1e-6, "mean dilutes: {}", at(0));
        assert!(
            (at(2) - 1.0).abs() < 1e-6,
            "max keeps the one view: {}",
            at(2)
        );
        assert_eq!(at(4), n, "the camera count");
    }
}

/// A timestep that lacks cameras (design §7, real cameras): the session's cache narrowed to
/// the cameras present pools over those alone, each camera keeping its slot, and the model
/// on it equals a model on a scene of only those cameras.
#[test]
fn a_timestep_without_some_cameras_lifts_only_the_ones_it_has() {
    let cameras = corner_cameras(160, 90);
    let grid = BevGrid::new(AREA, CELL);
    let sampling = BevSamplingGrid::new(&cameras, grid, &HEIGHTS, [45, 80], STRIDE, Device::Cpu);
    // Camera v sees the value v + 1 everywhere; cameras 1 and 3 sent no frame.
    let present = [0usize, 2];
    let values: Vec<f32> = present.iter().map(|&v| v as f32 + 1.0).collect();
    let features = Tensor::from_slice(&values)
        .view([2, 1, 1, 1])
        .expand([2, 1, 45, 80], false)
        .contiguous();
    let index = Tensor::from_slice(&[0i64, 2]);
    let lifted = sampling
        .select_cameras(&index)
        .lift(&features, ViewPooling::Mean);
    let (row, column) = (grid.rows / 2, grid.columns / 2);
    for z in 0..3 {
        let at = lifted.double_value(&[0, z, row, column]);
        assert!(
            (at - 2.0).abs() < 1e-6,
            "the mean of 1 and 3, not of 4 views: {at}"
        );
    }

    tch::manual_seed(0);
    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    let whole = SceneGeometry::new(cameras.clone(), AREA).expect("valid scene");
    let cache = model.prepare(&whole).expect("cache builds");
    let partial = cache.select_cameras(&present).expect("two of four cameras");
    let only = SceneGeometry::with_camera_slots(
        present.iter().map(|&v| cameras[v].clone()).collect(),
        AREA,
        vec![0, 2],
    )
    .expect("valid scene");
    let images = Tensor::rand([2, 3, 64, 96], (Kind::Float, Device::Cpu));
    let tracks = mcmot::model::TrackQueries::empty(32, Device::Cpu);
    let forward = |cache| tch::no_grad(|| model.forward(&images, cache, &tracks, false));
    let a = forward(&partial).expect("forward on the narrowed cache");
    let b = forward(&model.prepare(&only).expect("cache")).expect("forward on two cameras");
    assert!(a.last().cylinders.equal(&b.last().cylinders));
    assert!(a.last().logits.equal(&b.last().logits));

    for bad in [&[][..], &[2, 0], &[0, 4]] {
        let message = cache.select_cameras(bad).unwrap_err().to_string();
        assert!(message.contains("cameras"), "{message}");
    }
}

/// Where a left-out camera would see (`absent_views`, real cameras): a cell is covered when
/// one of its heights projects into that camera's image, as `Camera::project` says; only a
/// timestep that lacks a camera has the map.
#[test]
fn the_cells_a_left_out_camera_sees_are_those_it_projects_into_its_image() {
    let (width, height) = (160u32, 90u32);
    let cameras = corner_cameras(width, height);
    // Wider than the cameras' views, so that some cells are out of each.
    let area = mcmot::geometry::Area::new(-12.0, 12.0, -12.0, 12.0);
    let grid = BevGrid::new(area, 0.5);
    let [fh, fw] = [height as i64 / STRIDE, width as i64 / STRIDE];
    let sampling = BevSamplingGrid::new(&cameras, grid, &HEIGHTS, [fh, fw], STRIDE, Device::Cpu);
    let left_out = [1usize, 3];
    let index = Tensor::from_slice(&[1i64, 3]);
    let covered = sampling.coverage(&index);
    assert_eq!(covered.size(), [grid.rows, grid.columns]);
    let margin = STRIDE as f64;
    let (mut seen, mut unseen) = (0, 0);
    for row in 0..grid.rows {
        for column in 0..grid.columns {
            let (x, y) = grid.cell_center(row, column);
            // Inside, outside, or within a feature cell of the border (not judged).
            let mut verdict = Some(false);
            for &v in &left_out {
                for z in HEIGHTS {
                    let Some(p) = cameras[v].project(&Point3::new(x, y, z)) else {
                        continue;
                    };
                    let (w, h) = (f64::from(width), f64::from(height));
                    let inside = p.x >= margin && p.x <= w - margin && p.y >= margin;
                    if inside && p.y <= h - margin {
                        verdict = Some(true);
                    } else if verdict == Some(false)
                        && p.x > -margin
                        && p.x < w + margin
                        && p.y > -margin
                        && p.y < h + margin
                    {
                        verdict = None;
                    }
                }
            }
            let got = covered.double_value(&[row, column]);
            match verdict {
                Some(true) => {
                    seen += 1;
                    assert_eq!(got, 1.0, "cell ({row}, {column}) is in a left-out view");
                }
                Some(false) => {
                    unseen += 1;
                    assert_eq!(got, 0.0, "cell ({row}, {column}) is in no left-out view");
                }
                None => {}
            }
        }
    }
    assert!(seen > 50 && unseen > 50, "{seen} cells seen, {unseen} not");

    let model = Mcmot::new(config("tiny-bev"), Device::Cpu).expect("model builds");
    let scene = SceneGeometry::new(cameras, AREA).expect("valid scene");
    let cache = model.prepare(&scene).expect("cache builds");
    assert!(
        cache.absent_views.is_none(),
        "the whole rig lacks no camera"
    );
    let every = cache.select_cameras(&[0, 1, 2, 3]).expect("all four");
    assert!(every.absent_views.is_none(), "every camera is present");
    let partial = cache.select_cameras(&[0, 2]).expect("two of four");
    let bev = cache.bev.as_ref().expect("a bev model").bev;
    let absent = partial.absent_views.expect("cameras 1 and 3 are absent");
    assert_eq!(absent.size(), [bev.rows, bev.columns]);
    let expected = cache.bev.as_ref().unwrap().coverage(&index);
    assert!(absent.equal(&expected));
}
