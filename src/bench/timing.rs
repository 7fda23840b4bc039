//! Summaries of repeated timings: medians and tails, never means (one slow step from the
//! machine's other work must not move the number we publish).
use serde::Serialize;
use std::time::Instant;

/// Milliseconds over repeated runs of one thing.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timings {
    pub median_ms: f64,
    pub p90_ms: f64,
    pub min_ms: f64,
    pub runs: usize,
}

impl Timings {
    /// Nearest-rank percentiles over the samples; `samples` must not be empty.
    pub fn from_samples(mut samples: Vec<f64>) -> Self {
        assert!(!samples.is_empty(), "timings need at least one sample");
        samples.sort_by(f64::total_cmp);
        let rank = |p: f64| {
            samples[((p * samples.len() as f64).ceil() as usize).clamp(1, samples.len()) - 1]
        };
        Self {
            median_ms: rank(0.5),
            p90_ms: rank(0.9),
            min_ms: samples[0],
            runs: samples.len(),
        }
    }

    /// `warmup` untimed runs, then `runs` timed ones.
    pub fn measure<T>(
        warmup: usize,
        runs: usize,
        mut step: impl FnMut() -> anyhow::Result<T>,
    ) -> anyhow::Result<Self> {
        for _ in 0..warmup {
            step()?;
        }
        let samples = (0..runs.max(1))
            .map(|_| {
                let start = Instant::now();
                step().map(|_| start.elapsed().as_secs_f64() * 1e3)
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(Self::from_samples(samples))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let t = Timings::from_samples((1..=10).rev().map(f64::from).collect());
        assert_eq!(
            (t.median_ms, t.p90_ms, t.min_ms, t.runs),
            (5.0, 9.0, 1.0, 10)
        );
        let one = Timings::from_samples(vec![3.0]);
        assert_eq!((one.median_ms, one.p90_ms), (3.0, 3.0));
    }
}
