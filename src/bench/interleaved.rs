//! Our model step in each variant against the same model in PyTorch eager mode, timed in
//! alternating rounds so that a slow phase of the machine hits all of them alike.
use super::model_step::{ModelStep, StepInputs};
use super::pytorch_reference::{self, PytorchStep, ReferenceProcess};
use super::timing::Timings;
use super::{load_model, BenchPlan};
use crate::model::checkpoint::load_for_inference;
use crate::model::mcmot::Mcmot;
use crate::model::scene::{SceneCache, SceneGeometry};
use anyhow::{Context, Result};
use std::path::Path;
use tch::{Kind, Tensor};

/// Alternating blocks of our steps and PyTorch's (each `runs / ROUNDS` steps long).
const INTERLEAVED_ROUNDS: usize = 5;

/// The bench's model in each layout and precision it is timed in.
pub struct Variants {
    /// As served: batch norms folded into the convs, channels-last, fp32.
    pub served: Mcmot,
    /// As served before folding.
    unfolded: Mcmot,
    /// In NCHW, unfolded.
    contiguous: Mcmot,
    /// As served in bf16, where the hardware has native bf16.
    bf16: Option<Mcmot>,
    /// A distilled student (`--student`), as served: timed in the same rounds, so its ratio
    /// to the teacher and to PyTorch holds however the machine's speed drifts.
    pub student: Option<Mcmot>,
}

impl Variants {
    pub fn load(plan: &BenchPlan, bf16_native: bool) -> Result<Self> {
        let served = load_model(plan, Some(Kind::Float))?;
        let mut unfolded = load_model(plan, None)?;
        unfolded.use_channels_last();
        let contiguous = load_model(plan, None)?;
        let bf16 = bf16_native
            .then(|| load_model(plan, Some(Kind::BFloat16)))
            .transpose()?;
        let student = plan
            .student
            .as_ref()
            .map(|path| {
                load_for_inference(path, plan.device, Kind::Float)
                    .with_context(|| format!("field `--student`: {}", path.display()))
            })
            .transpose()?;
        Ok(Self {
            served,
            unfolded,
            contiguous,
            bf16,
            student,
        })
    }
}

/// Every variant's step, ours and PyTorch's.
pub struct Steps {
    pub ours: ModelStep,
    pub ours_unfolded: ModelStep,
    pub ours_contiguous: ModelStep,
    pub ours_bf16: Option<ModelStep>,
    pub ours_with_grad: Timings,
    pub ours_one_thread: ModelStep,
    pub pytorch: PytorchStep,
    pub pytorch_bf16: Option<PytorchStep>,
    pub student: Option<ModelStep>,
}

/// Each variant's step times over all rounds, ms.
#[derive(Default)]
struct Samples {
    ours: Vec<f64>,
    pytorch: Vec<f64>,
    unfolded: Vec<f64>,
    contiguous: Vec<f64>,
    with_grad: Vec<f64>,
    bf16: Vec<f64>,
    pytorch_bf16: Vec<f64>,
    student: Vec<f64>,
}

/// Our variants and PyTorch's (fp32, and bf16 autocast where native) on the same inputs.
struct Contenders<'a> {
    ours: StepInputs<'a>,
    unfolded: StepInputs<'a>,
    contiguous: StepInputs<'a>,
    bf16: Option<StepInputs<'a>>,
    student: Option<StepInputs<'a>>,
    reference: ReferenceProcess,
    reference_bf16: Option<ReferenceProcess>,
}

impl<'a> Contenders<'a> {
    /// Our variants on `ours`' inputs, and PyTorch's processes on the model exported to
    /// `reference_dir` (bf16 where ours has a bf16 variant).
    fn start(
        plan: &BenchPlan,
        variants: &'a Variants,
        ours: StepInputs<'a>,
        reference_dir: &Path,
    ) -> Result<Self> {
        let start = |kind| {
            ReferenceProcess::start(
                &plan.python,
                reference_dir,
                plan.threads,
                plan.warmup,
                kind,
                plan.device,
            )
        };
        Ok(Self {
            reference: start(Kind::Float)?,
            reference_bf16: variants
                .bf16
                .is_some()
                .then(|| start(Kind::BFloat16))
                .transpose()?,
            unfolded: StepInputs {
                model: &variants.unfolded,
                ..ours
            },
            contiguous: StepInputs {
                model: &variants.contiguous,
                ..ours
            },
            bf16: variants
                .bf16
                .as_ref()
                .map(|model| StepInputs { model, ..ours }),
            student: variants
                .student
                .as_ref()
                .map(|model| StepInputs { model, ..ours }),
            ours,
        })
    }

    /// `warmup` untimed steps of each of ours (PyTorch's warm up as they start).
    fn warm_up(&self, cache: &SceneCache, warmup: usize) -> Result<()> {
        for variant in [&self.ours, &self.unfolded, &self.contiguous]
            .into_iter()
            .chain(self.bf16.as_ref())
            .chain(self.student.as_ref())
        {
            variant.forward_times(cache, warmup, false)?;
        }
        Ok(())
    }

    /// One round: `steps` timed steps of every variant in turn.
    fn round(&mut self, cache: &SceneCache, steps: usize, samples: &mut Samples) -> Result<()> {
        samples
            .ours
            .extend(self.ours.forward_times(cache, steps, false)?);
        samples.pytorch.extend(self.reference.forward_times(steps)?);
        samples
            .unfolded
            .extend(self.unfolded.forward_times(cache, steps, false)?);
        samples
            .contiguous
            .extend(self.contiguous.forward_times(cache, steps, false)?);
        samples
            .with_grad
            .extend(self.ours.forward_times(cache, steps, true)?);
        if let Some(student) = &self.student {
            samples
                .student
                .extend(student.forward_times(cache, steps, false)?);
        }
        if let (Some(bf16), Some(reference_bf16)) = (&self.bf16, &mut self.reference_bf16) {
            samples
                .bf16
                .extend(bf16.forward_times(cache, steps, false)?);
            samples
                .pytorch_bf16
                .extend(reference_bf16.forward_times(steps)?);
        }
        Ok(())
    }

    /// Every variant's step from its `samples` (PyTorch's processes end here), then ours on
    /// one thread (`per_round` steps).
    fn steps(
        self,
        plan: &BenchPlan,
        samples: Samples,
        prepare_ms: f64,
        per_round: usize,
    ) -> Result<Steps> {
        let pytorch_step = |reference: &ReferenceProcess, samples: Vec<f64>| PytorchStep {
            summary: reference.summary.clone(),
            no_grad: Timings::from_samples(samples),
        };
        let pytorch = pytorch_step(&self.reference, samples.pytorch);
        let pytorch_bf16 = self
            .reference_bf16
            .as_ref()
            .map(|r| pytorch_step(r, samples.pytorch_bf16));
        drop(self.reference);
        drop(self.reference_bf16);
        let step = |inputs: &StepInputs, samples: Vec<f64>| {
            inputs.step(Timings::from_samples(samples), prepare_ms)
        };
        let ours = step(&self.ours, samples.ours);
        let ours_unfolded = step(&self.unfolded, samples.unfolded);
        let ours_contiguous = step(&self.contiguous, samples.contiguous);
        let ours_bf16 = self.bf16.as_ref().map(|b| step(b, samples.bf16));
        let student = self.student.as_ref().map(|s| step(s, samples.student));
        tch::set_num_threads(1);
        let ours_one_thread = self.ours.measure(1, per_round)?;
        tch::set_num_threads(plan.threads);
        Ok(Steps {
            ours,
            ours_unfolded,
            ours_contiguous,
            ours_bf16,
            ours_with_grad: Timings::from_samples(samples.with_grad),
            ours_one_thread,
            pytorch,
            pytorch_bf16,
            student,
        })
    }
}

/// Times every variant on `images` of `scene`, ours interleaved with PyTorch's (exported to
/// `reference_dir`), then ours on one thread.
pub fn measure(
    plan: &BenchPlan,
    variants: &Variants,
    scene: &SceneGeometry,
    images: &Tensor,
    reference_dir: &Path,
) -> Result<Steps> {
    let ours = StepInputs {
        model: &variants.served,
        scene,
        images,
    };
    let (cache, prepare_ms) = ours.cache()?;
    pytorch_reference::export(&ours, &cache, reference_dir)?;
    let mut contenders = Contenders::start(plan, variants, ours, reference_dir)?;
    contenders.warm_up(&cache, plan.warmup)?;
    let per_round = plan.runs.div_ceil(INTERLEAVED_ROUNDS);
    let mut samples = Samples::default();
    for _ in 0..INTERLEAVED_ROUNDS {
        contenders.round(&cache, per_round, &mut samples)?;
    }
    contenders.steps(plan, samples, prepare_ms, per_round)
}
