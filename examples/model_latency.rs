//! Forward latency of a model config on this machine: V synthetic cameras around a
//! WILDTRACK-sized area (12 m × 36 m), random images at the config's size, no gradients.
//!
//!     cargo run --release --example model_latency -- [config.toml] [cameras] [steps]
use mcmot::geometry::Camera;
use mcmot::model::{Mcmot, ModelConfig, SceneGeometry, TrackQueries};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::time::Instant;
use tch::{Device, Kind, Tensor};

const AREA: [f64; 4] = [-3.0, 9.0, -9.0, 27.0];

/// A 1920×1080 camera on a circle around the area, 5 m up, looking at its centre.
fn camera(i: usize, count: usize) -> anyhow::Result<Camera> {
    let angle = i as f64 / count as f64 * std::f64::consts::TAU;
    let centre = Vector3::new(3.0, 9.0, 0.0);
    let eye = centre + Vector3::new(14.0 * angle.cos(), 24.0 * angle.sin(), 5.0);
    let forward = (centre - eye).normalize();
    let right = forward.cross(&Vector3::z()).normalize();
    let down = forward.cross(&right);
    let rotation = Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]);
    let k = Matrix3::new(1200.0, 0.0, 960.0, 0.0, 1200.0, 540.0, 0.0, 0.0, 1.0);
    let rvec = Rotation3::from_matrix_unchecked(rotation).scaled_axis();
    Ok(Camera::new(
        format!("C{}", i + 1),
        k,
        [0.0; 5],
        rvec,
        -(rotation * eye),
        1920,
        1080,
    )?)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let config_path = args
        .get(1)
        .map_or("configs/model/small.toml", String::as_str);
    let cameras: usize = args.get(2).map_or(Ok(7), |s| s.parse())?;
    let steps: usize = args.get(3).map_or(Ok(10), |s| s.parse())?;
    let config = ModelConfig::from_file(config_path.as_ref())?;
    let [width, height] = config.image_size;
    tch::manual_seed(0);
    let model = Mcmot::new(config, Device::Cpu)?;
    let scene = SceneGeometry::new(
        (0..cameras)
            .map(|i| camera(i, cameras))
            .collect::<anyhow::Result<_>>()?,
        AREA,
    )?;
    let prepare_start = Instant::now();
    let cache = model.prepare(&scene)?;
    let prepare_ms = prepare_start.elapsed().as_secs_f64() * 1e3;
    let images = Tensor::rand(
        [cameras as i64, 3, height as i64, width as i64],
        (Kind::Float, Device::Cpu),
    );
    let tracks = TrackQueries::empty(model.config().d_model, Device::Cpu);
    tch::no_grad(|| model.forward(&images, &cache, &tracks, false))?; // warm-up
    let mut times: Vec<f64> = (0..steps)
        .map(|_| {
            let start = Instant::now();
            tch::no_grad(|| model.forward(&images, &cache, &tracks, false))
                .map(|_| start.elapsed().as_secs_f64() * 1e3)
        })
        .collect::<anyhow::Result<_>>()?;
    times.sort_by(f64::total_cmp);
    println!(
        "{}",
        serde_json::json!({
            "config": model.config().name,
            "cameras": cameras,
            "image_size": [width, height],
            "threads": tch::get_num_threads(),
            "trainable_parameters": model.trainable_parameter_count(),
            "prepare_ms": prepare_ms,
            "forward_ms_median": times[times.len() / 2],
            "forward_ms_min": times[0],
            "steps": steps,
        })
    );
    Ok(())
}
