//! Our model's step latency: one forward over all cameras, exactly as the service's worker
//! runs it (cached scene geometry, no track queries yet, no gradients).
use super::timing::Timings;
use crate::model::mcmot::Mcmot;
use crate::model::queries::TrackQueries;
use crate::model::scene::{SceneCache, SceneGeometry};
use serde::Serialize;
use std::time::Instant;
use tch::Tensor;

#[derive(Debug, Clone, Serialize)]
pub struct ModelStep {
    pub config: String,
    pub cameras: usize,
    pub image_size: [u32; 2],
    pub threads: i32,
    /// The forward as served: no autograd.
    pub no_grad: Timings,
    /// Building the scene cache (camera scaling, sampling grids, encodings): paid once per
    /// session, and per step if it were not cached.
    pub prepare_ms: f64,
}

pub struct StepInputs<'a> {
    pub model: &'a Mcmot,
    pub scene: &'a SceneGeometry,
    /// [V, 3, H, W] RGB in [0, 1] at the model's size.
    pub images: &'a Tensor,
}

impl StepInputs<'_> {
    /// The session cache and how long it took to build.
    pub fn cache(&self) -> anyhow::Result<(SceneCache, f64)> {
        let start = Instant::now();
        let cache = self.model.prepare(self.scene)?;
        Ok((cache, start.elapsed().as_secs_f64() * 1e3))
    }

    /// Milliseconds of each of `runs` forwards, with or without autograd recording.
    pub fn forward_times(
        &self,
        cache: &SceneCache,
        runs: usize,
        record_autograd: bool,
    ) -> anyhow::Result<Vec<f64>> {
        let device = self.model.device();
        let tracks = TrackQueries::empty(self.model.config().d_model, device);
        let forward = || {
            let output = self.model.forward(self.images, cache, &tracks, false);
            // CUDA kernels are queued: the step ends when they have run.
            if let tch::Device::Cuda(index) = device {
                tch::Cuda::synchronize(index as i64);
            }
            output
        };
        (0..runs)
            .map(|_| {
                let start = Instant::now();
                if record_autograd {
                    forward()?;
                } else {
                    tch::no_grad(forward)?;
                }
                Ok(start.elapsed().as_secs_f64() * 1e3)
            })
            .collect()
    }

    /// The summary row for no-grad timings measured elsewhere (e.g. interleaved).
    pub fn step(&self, no_grad: Timings, prepare_ms: f64) -> ModelStep {
        let config = self.model.config();
        ModelStep {
            config: config.name.clone(),
            cameras: self.scene.cameras.len(),
            image_size: config.image_size,
            threads: tch::get_num_threads(),
            no_grad,
            prepare_ms,
        }
    }

    /// `warmup` untimed, then `runs` timed no-grad forwards.
    pub fn measure(&self, warmup: usize, runs: usize) -> anyhow::Result<ModelStep> {
        let (cache, prepare_ms) = self.cache()?;
        self.forward_times(&cache, warmup, false)?;
        let times = self.forward_times(&cache, runs, false)?;
        Ok(self.step(Timings::from_samples(times), prepare_ms))
    }
}
