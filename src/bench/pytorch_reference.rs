//! The same model in PyTorch eager mode (scripts/bench_pytorch.py), side by side with ours:
//! we export our weights, inputs, cached sampling grids and outputs; the script loads them,
//! checks it computes the same outputs, and times its own forward with the same threads.
use super::model_step::StepInputs;
use super::timing::Timings;
use crate::model::checkpoint::{save, write_tensors};
use crate::model::queries::TrackQueries;
use crate::model::scene::SceneCache;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use tch::{Device, Kind, Tensor};

pub const SCRIPT: &str = "scripts/bench_pytorch.py";

/// The script's first line: how it compares with ours, before any timing.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReferenceSummary {
    pub threads: i32,
    /// Matmul and convolution FLOPs of one forward, by torch's FlopCounterMode.
    pub forward_flops: f64,
    /// Largest absolute difference of each output from ours.
    pub max_abs_diff: BTreeMap<String, f64>,
    /// Outputs beyond the script's tolerance (1e-3): any makes the comparison void.
    pub parity_failures: Vec<String>,
    pub torch_version: String,
}

/// The PyTorch side of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PytorchStep {
    #[serde(flatten)]
    pub summary: ReferenceSummary,
    pub no_grad: Timings,
}

/// Writes `model.safetensors` and `inputs.safetensors` into `dir` (the script's contract).
pub fn export(inputs: &StepInputs, cache: &SceneCache, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    save(inputs.model, &dir.join("model.safetensors"))?;
    let grid = cache
        .bev
        .as_ref()
        .context("the PyTorch reference covers the `bev` architecture only")?;
    let tracks = TrackQueries::empty(inputs.model.config().d_model, inputs.model.device());
    let output = tch::no_grad(|| inputs.model.forward(inputs.images, cache, &tracks, false))?;
    let dense = output
        .dense
        .as_ref()
        .context("a `bev` model has dense maps")?;
    let proposals = output
        .proposals
        .as_ref()
        .context("a `bev` model has proposals")?;
    let last = output.last();
    let bev = grid.bev;
    let tensors = BTreeMap::from([
        ("images".to_string(), inputs.images.shallow_clone()),
        ("lift_grid".to_string(), grid.grid.shallow_clone()),
        ("lift_mask".to_string(), grid.mask.shallow_clone()),
        ("area".to_string(), Tensor::from_slice(&bev.area.bounds())),
        (
            "cell_size".to_string(),
            Tensor::from_slice(&[bev.cell_size]),
        ),
        (
            "grid_rows_columns".to_string(),
            Tensor::from_slice(&[bev.rows as f64, bev.columns as f64]),
        ),
        (
            "expected_heatmap".to_string(),
            dense.heatmap.shallow_clone(),
        ),
        (
            "expected_proposals".to_string(),
            proposals.cylinders.shallow_clone(),
        ),
        ("expected_logits".to_string(), last.logits.shallow_clone()),
        (
            "expected_cylinders".to_string(),
            last.cylinders.shallow_clone(),
        ),
    ]);
    write_tensors(&dir.join("inputs.safetensors"), &tensors, HashMap::new())
}

/// The script running on an exported `dir`, timing blocks of steps when asked, so that its
/// blocks and ours alternate and slow phases of the machine hit both alike.
pub struct ReferenceProcess {
    child: Child,
    requests: Option<ChildStdin>,
    answers: BufReader<ChildStdout>,
    pub summary: ReferenceSummary,
}

impl ReferenceProcess {
    /// Starts the script (it loads, checks parity, counts FLOPs and warms up); fails if it
    /// disagrees with our outputs. Its log goes to `dir/pytorch.log`.
    /// `kind` bf16 runs it under PyTorch's bf16 autocast (its parity is then reported, not
    /// enforced: bf16 rounding is beyond the fp32 tolerance by design).
    pub fn start(
        python: &Path,
        dir: &Path,
        threads: i32,
        warmup: usize,
        kind: Kind,
        device: Device,
    ) -> Result<Self> {
        let bf16 = kind == Kind::BFloat16;
        let log_path = dir.join(if bf16 {
            "pytorch-bf16.log"
        } else {
            "pytorch.log"
        });
        let log = File::create(&log_path)
            .with_context(|| format!("cannot create {}", log_path.display()))?;
        let mut child = Command::new(python)
            .arg(SCRIPT)
            .arg("--dir")
            .arg(dir)
            .args(["--threads", &threads.to_string()])
            .args([
                "--warmup",
                &warmup.to_string(),
                "--steps",
                "1",
                "--interleaved",
            ])
            .args(bf16.then_some("--bf16"))
            .args(["--device", &torch_device(device)])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .with_context(|| format!("cannot run {} {SCRIPT}", python.display()))?;
        let requests = child.stdin.take();
        let mut answers = BufReader::new(child.stdout.take().context("no stdout")?);
        let mut line = String::new();
        answers.read_line(&mut line)?;
        let status = child.try_wait()?;
        let failed = |why: String| {
            let log = std::fs::read_to_string(&log_path).unwrap_or_default();
            anyhow::anyhow!("{SCRIPT} {why}: {}", log.trim())
        };
        if line.trim().is_empty() || status.is_some_and(|s| !s.success()) {
            let _ = child.wait();
            return Err(failed("failed".into()));
        }
        let summary: ReferenceSummary = serde_json::from_str(line.trim())
            .map_err(|e| failed(format!("printed an unreadable summary ({e}): {line}")))?;
        if !summary.parity_failures.is_empty() {
            let _ = child.wait();
            return Err(failed(format!(
                "computes different {:?} than ours (max |diff| {:?})",
                summary.parity_failures, summary.max_abs_diff
            )));
        }
        Ok(Self {
            child,
            requests,
            answers,
            summary,
        })
    }

    /// Milliseconds of each of `steps` forwards in PyTorch.
    pub fn forward_times(&mut self, steps: usize) -> Result<Vec<f64>> {
        let requests = self.requests.as_mut().context("the reference was closed")?;
        writeln!(requests, "{steps}")?;
        requests.flush()?;
        let mut line = String::new();
        self.answers.read_line(&mut line)?;
        serde_json::from_str(line.trim())
            .with_context(|| format!("{SCRIPT} answered {line:?} to a timing request"))
    }
}

impl Drop for ReferenceProcess {
    fn drop(&mut self) {
        // Closing stdin ends the script's request loop.
        drop(self.requests.take());
        let _ = self.child.wait();
    }
}

/// Fails in one line, before anything is timed, where `python` lacks what the reference
/// script imports (`make demo` installs torch only; `make bench` adds the rest).
pub fn check_python(python: &Path) -> Result<()> {
    let probe = Command::new(python)
        .args(["-c", "import torch, safetensors"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    match probe {
        Ok(status) if status.success() => Ok(()),
        _ => anyhow::bail!(
            "the PyTorch reference needs torch and safetensors in {}: run `make bench`, which \
             installs scripts/requirements-bench.txt",
            python.display()
        ),
    }
}

/// PyTorch's name of a device.
fn torch_device(device: Device) -> String {
    match device {
        Device::Cuda(index) => format!("cuda:{index}"),
        _ => "cpu".into(),
    }
}
