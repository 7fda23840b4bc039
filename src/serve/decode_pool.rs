//! Decoding a timestep's images off the async runtime, a bounded number of requests at once:
//! decoding holds a request's pixels in memory, so beyond `max_concurrent_decodes` a request
//! is refused (503 with Retry-After) rather than queued.
use super::config::{ImageSizePolicy, ServeConfig};
use super::decode::{decode_timestep, DecodeLimits, DecodedTimestep};
use super::error::ApiError;
use super::metrics::Metrics;
use crate::geometry::Camera;
use axum::body::Bytes;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::Semaphore;

pub struct DecodePool {
    permits: Arc<Semaphore>,
    policy: ImageSizePolicy,
    /// [width, height] of the model's input images.
    model_size: [u32; 2],
    limits: DecodeLimits,
    retry_after_s: u64,
    metrics: Arc<Metrics>,
}

/// A timestep's images decoded, and how long that took.
pub struct Decoded {
    pub timestep: DecodedTimestep,
    pub elapsed: Duration,
}

impl DecodePool {
    pub fn new(config: &ServeConfig, model_size: [u32; 2], metrics: Arc<Metrics>) -> Self {
        Self {
            permits: Arc::new(Semaphore::new(config.max_concurrent_decodes)),
            policy: config.image_size_policy,
            model_size,
            limits: DecodeLimits {
                max_image_pixels: config.max_image_pixels,
                max_request_pixels: config.max_request_pixels,
            },
            retry_after_s: config.retry_after_s,
            metrics,
        }
    }

    /// `images[i]` is camera `cameras[i]`'s encoded image; `with_frames` also makes viewers'
    /// frames of them.
    pub async fn decode(
        &self,
        cameras: Arc<Vec<Camera>>,
        images: Vec<Bytes>,
        with_frames: bool,
    ) -> Result<Decoded, ApiError> {
        let Ok(permit) = Arc::clone(&self.permits).try_acquire_owned() else {
            return Err(ApiError::busy_decoding(self.retry_after_s));
        };
        let (policy, model_size, limits) = (self.policy, self.model_size, self.limits);
        let start = Instant::now();
        let timestep = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            decode_timestep(&cameras, &images, policy, model_size, limits, with_frames)
        })
        .await
        .map_err(|e| ApiError::internal(format!("image decoding stopped: {e}")))??;
        let elapsed = start.elapsed();
        self.metrics.decode_seconds.observe(elapsed.as_secs_f64());
        Ok(Decoded { timestep, elapsed })
    }
}
