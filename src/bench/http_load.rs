//! End-to-end timesteps through the HTTP service: latency with one session, throughput with
//! several sessions posting at once (each its own client thread, as separate cameras rigs).
use super::timing::Timings;
use crate::dataset::Dataset;
use crate::serve::replay_client::{read_timestep, ApiClient, CameraImage};
use crate::serve::wire::CreateSession;
use anyhow::{Context, Result};
use serde::Serialize;
use std::sync::Barrier;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct HttpLoad {
    pub sessions: usize,
    /// Client-side latency of one timestep: request sent → tracks parsed.
    pub step: Timings,
    /// Medians of the server's own `timings_ms` parts.
    pub server_decode_ms: f64,
    pub server_model_ms: f64,
    pub server_track_ms: f64,
    /// Timesteps answered per second over all sessions.
    pub timesteps_per_s: f64,
    /// Posts the service refused as busy (503: decoders busy or queue full) during the run;
    /// each cost its client the Retry-After wait before it posted again.
    pub busy_rejections: u64,
}

/// Each of `sessions` clients opens a session on `dataset`'s calibration and posts the
/// dataset's first `steps` frames in order (after one untimed warm-up frame).
pub fn run(url: &str, dataset: &Dataset, sessions: usize, steps: usize) -> Result<HttpLoad> {
    let frames: Vec<Vec<CameraImage>> = dataset
        .frames
        .iter()
        .take(steps + 1)
        .map(|f| read_timestep(dataset, f.frame))
        .collect::<Result<_>>()?;
    let request = CreateSession::inline(dataset);
    let rejected_before = busy_rejections(url)?;
    // Every client opens its session and warms up before the clock starts.
    let ready = Barrier::new(sessions + 1);
    let (per_session, elapsed) = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..sessions)
            .map(|_| scope.spawn(|| post_sequence(url, &request, &frames, &ready)))
            .collect();
        ready.wait();
        let start = Instant::now();
        let results = workers
            .into_iter()
            .map(|w| w.join().expect("a bench client thread panicked"))
            .collect::<Result<Vec<_>>>();
        results.map(|r| (r, start.elapsed().as_secs_f64()))
    })?;
    let timed = per_session.iter().map(Vec::len).sum::<usize>();
    let samples: Vec<_> = per_session.into_iter().flatten().collect();
    let median = |part: usize| {
        Timings::from_samples(samples.iter().map(|(_, server)| server[part]).collect()).median_ms
    };
    Ok(HttpLoad {
        sessions,
        step: Timings::from_samples(samples.iter().map(|(client, _)| *client).collect()),
        server_decode_ms: median(0),
        server_model_ms: median(1),
        server_track_ms: median(2),
        timesteps_per_s: timed as f64 / elapsed,
        busy_rejections: busy_rejections(url)? - rejected_before,
    })
}

/// The service's count of requests refused as busy so far, from its Prometheus metrics.
fn busy_rejections(url: &str) -> Result<u64> {
    let text = reqwest::blocking::get(format!("{url}/metrics"))
        .and_then(|response| response.error_for_status()?.text())
        .context("cannot read the service's /metrics")?;
    Ok(busy_rejections_in(&text))
}

/// The requests refused as busy (decoders busy or queue full) in a `/metrics` text.
pub fn busy_rejections_in(metrics: &str) -> u64 {
    metrics
        .lines()
        .filter(|line| {
            ["decoders_busy", "queue_full"].iter().any(|reason| {
                line.starts_with(&format!(
                    "mcmot_rejected_requests_total{{reason=\"{reason}\"}} "
                ))
            })
        })
        .filter_map(|line| line.rsplit(' ').next()?.parse::<u64>().ok())
        .sum()
}

/// (client latency, server [decode, model, track]) of each timestep after the first.
fn post_sequence(
    url: &str,
    request: &CreateSession,
    frames: &[Vec<CameraImage>],
    ready: &Barrier,
) -> Result<Vec<(f64, [f64; 3])>> {
    // A failed client still reaches the barrier, or the others would wait forever.
    let opened = ApiClient::new(url, None).and_then(|client| {
        let session = client.open_session(request)?;
        client.post_timestep(&session.session_id, 0, None, &frames[0])?;
        Ok((client, session))
    });
    ready.wait();
    let (client, session) = opened?;
    let mut samples = Vec::with_capacity(frames.len());
    for (timestep, images) in frames.iter().enumerate().skip(1) {
        let start = Instant::now();
        let answer = client
            .post_timestep(&session.session_id, timestep as u32, None, images)
            .with_context(|| format!("session {}", session.session_id))?;
        let latency = start.elapsed().as_secs_f64() * 1e3;
        let t = answer.timings_ms;
        samples.push((latency, [t.decode, t.model, t.track]));
    }
    client.close_session(&session.session_id)?;
    Ok(samples)
}
