//! One bench run's numbers: the flat keys scripts read (`mcmot bench --json`) and the table a
//! person reads.
use super::decode_cost::DecodeCost;
use super::http_load::HttpLoad;
use super::model_step::ModelStep;
use super::precision_quality::PrecisionQuality;
use super::pytorch_reference::PytorchStep;
use super::suite_quality::{mean_over, SuiteSet};
use super::timing::Timings;
use super::CONCURRENT_SESSIONS;
use serde::Serialize;
use std::fmt::Write;

/// Everything measured, by part.
#[derive(Debug, Clone, Serialize)]
pub struct Measurements {
    /// As served in fp32: batch norms folded into the convs, channels-last.
    pub ours: ModelStep,
    /// Channels-last with the batch norms apart: what folding saves.
    pub ours_unfolded: ModelStep,
    pub ours_with_grad: Timings,
    /// Ours with the default NCHW layout: what channels-last saves.
    pub ours_contiguous: ModelStep,
    pub ours_one_thread: ModelStep,
    /// Ours in bf16; measured only where the hardware has native bf16.
    pub ours_bf16: Option<ModelStep>,
    pub pytorch: PytorchStep,
    /// PyTorch under bf16 autocast; measured only where the hardware has native bf16.
    pub pytorch_bf16: Option<PytorchStep>,
    /// AMX / AVX512-BF16 on this CPU, or CUDA.
    pub bf16_native: bool,
    pub matmul_gflops: f64,
    pub bf16_matmul_gflops: f64,
    pub large: Option<ModelStep>,
    /// A held-out sequence tracked in fp32 and in bf16 (a trained `--model`, native bf16).
    pub precision_quality: Option<PrecisionQuality>,
    pub decode: DecodeCost,
    pub http_one_session: HttpLoad,
    pub http_concurrent: HttpLoad,
    /// The backbone's multiply-adds per camera at the model's image size, billions.
    pub backbone_gmac_per_camera: Option<f64>,
    /// A distilled student (`--student`), timed in the same run.
    pub student: Option<StudentMeasurements>,
    /// The suites read (`--suite`, `--student-suite`), one per seed set.
    pub suite: Vec<SuiteSet>,
}

/// The student's step, interleaved with the teacher's, and its service end to end.
#[derive(Debug, Clone, Serialize)]
pub struct StudentMeasurements {
    pub backbone_gmac_per_camera: Option<f64>,
    pub step: ModelStep,
    pub http_one_session: HttpLoad,
    pub http_concurrent: HttpLoad,
}

/// The student's flat keys, beside the teacher's.
#[derive(Debug, Clone, Serialize)]
pub struct StudentReport {
    pub backbone_gmac_per_camera: Option<f64>,
    /// A timestep's GFLOP: the teacher's, less twice the backbones' multiply-adds saved on
    /// every camera (everything after the backbone is the same model).
    pub model_gflop: Option<f64>,
    pub model_step_ms: f64,
    pub http_step_ms: f64,
    pub timesteps_per_s: f64,
    pub timesteps_per_s_8: f64,
    pub batching_gain: f64,
    /// One session's end-to-end timestep over the teacher's bare PyTorch fp32 forward.
    pub end_to_end_vs_pytorch: f64,
    /// The mean over `--student-suite`'s seed sets of each suite's mean IDF1 (BEV at 1 m).
    pub suite_mean_idf1: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Our model step at our best precision, median, ms.
    pub model_step_ms: f64,
    pub model_step_ms_fp32: f64,
    /// `null` where the hardware has no native bf16 (it is not timed there).
    pub model_step_ms_bf16: Option<f64>,
    /// The same model in PyTorch eager mode, same inputs and threads, fp32, median, ms.
    pub pytorch_step_ms: f64,
    pub pytorch_step_ms_fp32: f64,
    /// PyTorch under bf16 autocast; `null` without native bf16.
    pub pytorch_step_ms_bf16: Option<f64>,
    /// Ours at our best precision over PyTorch at its best.
    pub ratio_vs_pytorch: f64,
    /// Ours with the batch norms apart over ours folded (fp32).
    pub fold_speedup: f64,
    /// The fp32 matmul peak of this machine with the same threads.
    pub matmul_gflops: f64,
    pub bf16_matmul_gflops: f64,
    pub bf16_native: bool,
    /// IDF1 and MOTA points (BEV at 1 m) bf16 loses against fp32 on a held-out sequence.
    pub bf16_idf1_points_lost: Option<f64>,
    pub bf16_mota_points_lost: Option<f64>,
    /// A timestep's GFLOP (counted by torch's FlopCounterMode on the PyTorch reference).
    pub model_gflop: f64,
    /// Our model step's achieved rate.
    pub model_gflops: f64,
    /// One session's end-to-end timestep over HTTP, median, ms.
    pub http_step_ms: f64,
    /// (http_step_ms − model_step_ms) / model_step_ms.
    pub http_overhead_fraction: f64,
    pub timesteps_per_s: f64,
    /// With `CONCURRENT_SESSIONS` sessions posting at once.
    pub timesteps_per_s_8: f64,
    /// timesteps_per_s_8 / timesteps_per_s: what batching across sessions buys.
    pub batching_gain: f64,
    /// One session's end-to-end timestep over PyTorch's bare fp32 forward of the same model.
    pub end_to_end_vs_pytorch: f64,
    pub backbone_gmac_per_camera: Option<f64>,
    /// The mean over `--suite`'s seed sets of each suite's mean IDF1 (BEV at 1 m).
    pub suite_mean_idf1: Option<f64>,
    pub student: Option<StudentReport>,
    pub measurements: Measurements,
}

impl BenchReport {
    pub fn new(m: Measurements) -> Self {
        let fp32_ms = m.ours.no_grad.median_ms;
        let bf16_ms = m.ours_bf16.as_ref().map(|s| s.no_grad.median_ms);
        let model_step_ms = bf16_ms.map_or(fp32_ms, |b| b.min(fp32_ms));
        let pytorch_fp32_ms = m.pytorch.no_grad.median_ms;
        let pytorch_bf16_ms = m.pytorch_bf16.as_ref().map(|p| p.no_grad.median_ms);
        let pytorch_best_ms = pytorch_bf16_ms.map_or(pytorch_fp32_ms, |b| b.min(pytorch_fp32_ms));
        let http_step_ms = m.http_one_session.step.median_ms;
        let lost = m.precision_quality.map(|q| q.points_lost());
        let model_gflop = m.pytorch.summary.forward_flops / 1e9;
        let student = m.student.as_ref().map(|s| {
            let http_step_ms = s.http_one_session.step.median_ms;
            let saved_gmac = m.backbone_gmac_per_camera.zip(s.backbone_gmac_per_camera);
            StudentReport {
                backbone_gmac_per_camera: s.backbone_gmac_per_camera,
                model_gflop: saved_gmac.map(|(teacher, student)| {
                    model_gflop - 2.0 * s.step.cameras as f64 * (teacher - student)
                }),
                model_step_ms: s.step.no_grad.median_ms,
                http_step_ms,
                timesteps_per_s: s.http_one_session.timesteps_per_s,
                timesteps_per_s_8: s.http_concurrent.timesteps_per_s,
                batching_gain: s.http_concurrent.timesteps_per_s
                    / s.http_one_session.timesteps_per_s,
                end_to_end_vs_pytorch: http_step_ms / pytorch_fp32_ms,
                suite_mean_idf1: mean_over(m.suite.iter().map(|set| set.student.as_ref())),
            }
        });
        Self {
            model_step_ms,
            model_step_ms_fp32: fp32_ms,
            model_step_ms_bf16: bf16_ms,
            pytorch_step_ms: pytorch_fp32_ms,
            pytorch_step_ms_fp32: pytorch_fp32_ms,
            pytorch_step_ms_bf16: pytorch_bf16_ms,
            ratio_vs_pytorch: model_step_ms / pytorch_best_ms,
            fold_speedup: m.ours_unfolded.no_grad.median_ms / fp32_ms,
            matmul_gflops: m.matmul_gflops,
            bf16_matmul_gflops: m.bf16_matmul_gflops,
            bf16_native: m.bf16_native,
            bf16_idf1_points_lost: lost.map(|l| l.0),
            bf16_mota_points_lost: lost.map(|l| l.1),
            model_gflop,
            model_gflops: model_gflop / (model_step_ms * 1e-3),
            http_step_ms,
            http_overhead_fraction: (http_step_ms - model_step_ms) / model_step_ms,
            timesteps_per_s: m.http_one_session.timesteps_per_s,
            timesteps_per_s_8: m.http_concurrent.timesteps_per_s,
            batching_gain: m.http_concurrent.timesteps_per_s / m.http_one_session.timesteps_per_s,
            end_to_end_vs_pytorch: http_step_ms / pytorch_fp32_ms,
            backbone_gmac_per_camera: m.backbone_gmac_per_camera,
            suite_mean_idf1: mean_over(m.suite.iter().map(|set| Some(&set.teacher))),
            student,
            measurements: m,
        }
    }

    /// The human-readable table.
    pub fn table(&self) -> String {
        let mut rows = Rows::default();
        self.model_rows(&mut rows);
        self.peak_rows(&mut rows);
        self.service_rows(&mut rows);
        self.student_rows(&mut rows);
        for set in &self.measurements.suite {
            let (label, value) = set.describe();
            rows.push(label, value);
        }
        rows.table()
    }

    /// Our model step in each variant, against PyTorch's.
    fn model_rows(&self, rows: &mut Rows) {
        let m = &self.measurements;
        let ours = &m.ours;
        let absent = || "not timed: no native bf16 (AMX / AVX512-BF16) here".to_string();
        rows.push(
            format!("model step, ours fp32 ({}, {})", ours.config, step(ours)),
            median(&ours.no_grad),
        );
        rows.push(
            "model step, ours bf16",
            m.ours_bf16
                .as_ref()
                .map_or_else(absent, |b| median(&b.no_grad)),
        );
        let torch = &m.pytorch.summary.torch_version;
        rows.push(
            format!("model step, PyTorch {torch} eager fp32, same model and inputs"),
            median(&m.pytorch.no_grad),
        );
        rows.push(
            format!("model step, PyTorch {torch} eager bf16 autocast"),
            m.pytorch_bf16
                .as_ref()
                .map_or_else(absent, |p| median(&p.no_grad)),
        );
        rows.push(
            "ratio ours / PyTorch (each at its best precision)",
            format!("{:.3}", self.ratio_vs_pytorch),
        );
        rows.push(
            "model step with batch norms apart (before folding)",
            format!(
                "median {:.1} ms (folding: {:.2}x)",
                m.ours_unfolded.no_grad.median_ms, self.fold_speedup
            ),
        );
        let worst_diff = m
            .pytorch
            .summary
            .max_abs_diff
            .values()
            .copied()
            .fold(0.0, f64::max);
        rows.push("outputs, max |ours − PyTorch|", format!("{worst_diff:.2e}"));
        rows.push(
            "model step with autograd recording (not served)",
            format!("median {:.1} ms", m.ours_with_grad.median_ms),
        );
        rows.push(
            "model step in the NCHW layout (served: channels-last)",
            format!("median {:.1} ms", m.ours_contiguous.no_grad.median_ms),
        );
        rows.push(
            "model step on 1 thread",
            format!("median {:.1} ms", m.ours_one_thread.no_grad.median_ms),
        );
        rows.push(
            "scene cache build (once per session, not per step)",
            format!("{:.1} ms", ours.prepare_ms),
        );
        if let Some(large) = &m.large {
            rows.push(
                format!("model step, {} ({})", large.config, step(large)),
                format!(
                    "median {:.0} ms, p90 {:.0} ms",
                    large.no_grad.median_ms, large.no_grad.p90_ms
                ),
            );
        }
    }

    /// The machine's matmul peaks, bf16's cost in tracking quality, and the share of the
    /// peak our model step reaches.
    fn peak_rows(&self, rows: &mut Rows) {
        let m = &self.measurements;
        rows.push(
            "fp32 matmul peak (same threads)",
            format!("{:.1} GFLOP/s", self.matmul_gflops),
        );
        rows.push(
            format!(
                "bf16 matmul peak ({})",
                if m.bf16_native { "native" } else { "emulated" }
            ),
            format!("{:.1} GFLOP/s", self.bf16_matmul_gflops),
        );
        rows.push(
            "bf16 vs fp32 tracking, held-out sequence (IDF1 / MOTA points lost)",
            match m.precision_quality {
                Some(q) => {
                    let (idf1, mota) = q.points_lost();
                    format!(
                        "{idf1:+.2} / {mota:+.2} (fp32 {:.1}% / {:.1}%)",
                        100.0 * q.idf1_fp32,
                        100.0 * q.mota_fp32
                    )
                }
                None => "not measured: needs --model and native bf16".into(),
            },
        );
        rows.push(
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
    }

    /// What the service adds: decoding the frames, and HTTP end to end.
    fn service_rows(&self, rows: &mut Rows) {
        let m = &self.measurements;
        let d = &m.decode;
        rows.push(
            format!(
                "decode + resize per frame ({}x{} JPEG -> {}x{})",
                d.source_size[0], d.source_size[1], d.model_size[0], d.model_size[1]
            ),
            format!("median {:.1} ms", d.per_frame.median_ms),
        );
        rows.push(
            format!("decode + resize per timestep ({} cameras)", d.cameras),
            format!("median {:.1} ms", d.per_timestep.median_ms),
        );
        for load in [&m.http_one_session, &m.http_concurrent] {
            rows.push(
                format!("HTTP timestep, {} session(s)", load.sessions),
                format!(
                    "median {:.1} ms, p90 {:.1} ms; server decode {:.1} / model {:.1} / track {:.1} ms; {:.2} timesteps/s; {} refused busy",
                    load.step.median_ms,
                    load.step.p90_ms,
                    load.server_decode_ms,
                    load.server_model_ms,
                    load.server_track_ms,
                    load.timesteps_per_s,
                    load.busy_rejections
                ),
            );
        }
        rows.push(
            format!("batching gain ({CONCURRENT_SESSIONS} sessions / 1 session)"),
            format!("{:.2}x", self.batching_gain),
        );
        rows.push(
            "HTTP overhead (end to end − model step) / model step",
            format!("{:.1}%", 100.0 * self.http_overhead_fraction),
        );
    }
}

impl BenchReport {
    /// The student beside the teacher, where one was given.
    fn student_rows(&self, rows: &mut Rows) {
        let gmac = |g: Option<f64>| g.map_or("-".to_string(), |g| format!("{g:.3}"));
        rows.push(
            "backbone GMAC per camera",
            gmac(self.backbone_gmac_per_camera),
        );
        rows.push(
            "end to end, 1 session / PyTorch fp32 forward",
            format!("{:.2}x", self.end_to_end_vs_pytorch),
        );
        let (Some(student), Some(m)) = (&self.student, &self.measurements.student) else {
            return;
        };
        rows.push(
            format!("student ({}): backbone GMAC per camera", m.step.config),
            format!(
                "{} (a timestep: {} GFLOP)",
                gmac(student.backbone_gmac_per_camera),
                student
                    .model_gflop
                    .map_or("-".to_string(), |g| format!("{g:.2}"))
            ),
        );
        rows.push(
            "student: model step (same rounds as ours)",
            median(&m.step.no_grad),
        );
        rows.push(
            "student: HTTP timestep, 1 session",
            format!(
                "median {:.1} ms; {:.2} timesteps/s; {:.2}x PyTorch's fp32 forward",
                student.http_step_ms, student.timesteps_per_s, student.end_to_end_vs_pytorch
            ),
        );
        rows.push(
            format!("student: {CONCURRENT_SESSIONS} sessions"),
            format!(
                "{:.2} timesteps/s (batching gain {:.2}x)",
                student.timesteps_per_s_8, student.batching_gain
            ),
        );
    }
}

/// A model step's setting: cameras, image size, threads.
fn step(s: &ModelStep) -> String {
    format!(
        "{} cameras {}x{}, {} threads",
        s.cameras, s.image_size[0], s.image_size[1], s.threads
    )
}

fn median(t: &Timings) -> String {
    format!("median {:.1} ms, p90 {:.1} ms", t.median_ms, t.p90_ms)
}

/// The table's (name, value) rows, in order.
#[derive(Default)]
struct Rows(Vec<(String, String)>);

impl Rows {
    fn push(&mut self, name: impl Into<String>, value: String) {
        self.0.push((name.into(), value));
    }

    /// The rows with their values aligned in one column.
    fn table(self) -> String {
        let width = self
            .0
            .iter()
            .map(|(name, _)| name.chars().count())
            .max()
            .unwrap_or(0);
        let mut table = String::new();
        for (name, value) in self.0 {
            let _ = writeln!(table, "{name:<width$}  {value}");
        }
        table
    }
}
