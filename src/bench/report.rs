//! One bench run's numbers: the flat keys scripts read (`mcmot bench --json`) and the table a
//! person reads.
use super::decode_cost::DecodeCost;
use super::http_load::HttpLoad;
use super::model_step::ModelStep;
use super::pytorch_reference::PytorchStep;
use super::timing::Timings;
use serde::Serialize;
use std::fmt::Write;

/// Everything measured, by part.
#[derive(Debug, Clone, Serialize)]
pub struct Measurements {
    pub ours: ModelStep,
    pub ours_with_grad: Timings,
    /// Ours with the default NCHW layout: what channels-last saves.
    pub ours_contiguous: ModelStep,
    pub ours_one_thread: ModelStep,
    pub pytorch: PytorchStep,
    pub matmul_gflops: f64,
    pub large: Option<ModelStep>,
    pub decode: DecodeCost,
    pub http_one_session: HttpLoad,
    pub http_concurrent: HttpLoad,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Our model step, median, ms.
    pub model_step_ms: f64,
    /// The same model in PyTorch eager mode, same inputs and threads, median, ms.
    pub pytorch_step_ms: f64,
    pub ratio_vs_pytorch: f64,
    /// The fp32 matmul peak of this machine with the same threads.
    pub matmul_gflops: f64,
    /// Our model step's achieved rate (FLOPs counted by torch's FlopCounterMode).
    pub model_gflops: f64,
    /// One session's end-to-end timestep over HTTP, median, ms.
    pub http_step_ms: f64,
    /// (http_step_ms − model_step_ms) / model_step_ms.
    pub http_overhead_fraction: f64,
    pub timesteps_per_s: f64,
    /// With `CONCURRENT_SESSIONS` sessions posting at once.
    pub timesteps_per_s_8: f64,
    pub measurements: Measurements,
}

impl BenchReport {
    pub fn new(m: Measurements) -> Self {
        let model_step_ms = m.ours.no_grad.median_ms;
        let http_step_ms = m.http_one_session.step.median_ms;
        Self {
            model_step_ms,
            pytorch_step_ms: m.pytorch.no_grad.median_ms,
            ratio_vs_pytorch: model_step_ms / m.pytorch.no_grad.median_ms,
            matmul_gflops: m.matmul_gflops,
            model_gflops: m.pytorch.summary.forward_flops / (model_step_ms * 1e-3) / 1e9,
            http_step_ms,
            http_overhead_fraction: (http_step_ms - model_step_ms) / model_step_ms,
            timesteps_per_s: m.http_one_session.timesteps_per_s,
            timesteps_per_s_8: m.http_concurrent.timesteps_per_s,
            measurements: m,
        }
    }

    /// The human-readable table.
    pub fn table(&self) -> String {
        let m = &self.measurements;
        let mut rows: Vec<(String, String)> = Vec::new();
        let mut row = |name: String, value: String| rows.push((name, value));
        let step = |s: &ModelStep| {
            format!(
                "{} cameras {}x{}, {} threads",
                s.cameras, s.image_size[0], s.image_size[1], s.threads
            )
        };
        let ours = &m.ours;
        row(
            format!("model step, ours ({}, {})", ours.config, step(ours)),
            format!(
                "median {:.1} ms, p90 {:.1} ms",
                ours.no_grad.median_ms, ours.no_grad.p90_ms
            ),
        );
        row(
            format!(
                "model step, PyTorch {} eager, same model and inputs",
                m.pytorch.summary.torch_version
            ),
            format!(
                "median {:.1} ms, p90 {:.1} ms",
                m.pytorch.no_grad.median_ms, m.pytorch.no_grad.p90_ms
            ),
        );
        row(
            "ratio ours / PyTorch".into(),
            format!("{:.3}", self.ratio_vs_pytorch),
        );
        let worst_diff = m
            .pytorch
            .summary
            .max_abs_diff
            .values()
            .copied()
            .fold(0.0, f64::max);
        row(
            "outputs, max |ours − PyTorch|".into(),
            format!("{worst_diff:.2e}"),
        );
        row(
            "model step with autograd recording (not served)".into(),
            format!("median {:.1} ms", m.ours_with_grad.median_ms),
        );
        row(
            "model step in the NCHW layout (served: channels-last)".into(),
            format!("median {:.1} ms", m.ours_contiguous.no_grad.median_ms),
        );
        row(
            "model step on 1 thread".into(),
            format!("median {:.1} ms", m.ours_one_thread.no_grad.median_ms),
        );
        row(
            "scene cache build (once per session, not per step)".into(),
            format!("{:.1} ms", ours.prepare_ms),
        );
        if let Some(large) = &m.large {
            row(
                format!("model step, {} ({})", large.config, step(large)),
                format!(
                    "median {:.0} ms, p90 {:.0} ms",
                    large.no_grad.median_ms, large.no_grad.p90_ms
                ),
            );
        }
        row(
            "fp32 matmul peak (same threads)".into(),
            format!("{:.1} GFLOP/s", self.matmul_gflops),
        );
        row(
            format!(
                "model GFLOP/s ({:.2} GFLOP per step)",
                m.pytorch.summary.forward_flops / 1e9
            ),
            format!(
                "{:.1} GFLOP/s ({:.0}% of peak)",
                self.model_gflops,
                100.0 * self.model_gflops / self.matmul_gflops
            ),
        );
        let d = &m.decode;
        row(
            format!(
                "decode + resize per frame ({}x{} JPEG -> {}x{})",
                d.source_size[0], d.source_size[1], d.model_size[0], d.model_size[1]
            ),
            format!("median {:.1} ms", d.per_frame.median_ms),
        );
        row(
            format!("decode + resize per timestep ({} cameras)", d.cameras),
            format!("median {:.1} ms", d.per_timestep.median_ms),
        );
        for load in [&m.http_one_session, &m.http_concurrent] {
            row(
                format!("HTTP timestep, {} session(s)", load.sessions),
                format!(
                    "median {:.1} ms, p90 {:.1} ms; server decode {:.1} / model {:.1} / track {:.1} ms; {:.2} timesteps/s",
                    load.step.median_ms,
                    load.step.p90_ms,
                    load.server_decode_ms,
                    load.server_model_ms,
                    load.server_track_ms,
                    load.timesteps_per_s
                ),
            );
        }
        row(
            "HTTP overhead (end to end − model step) / model step".into(),
            format!("{:.1}%", 100.0 * self.http_overhead_fraction),
        );
        let width = rows
            .iter()
            .map(|(name, _)| name.chars().count())
            .max()
            .unwrap_or(0);
        let mut table = String::new();
        for (name, value) in rows {
            let _ = writeln!(table, "{name:<width$}  {value}");
        }
        table
    }
}
