//! Training the association heads on the feature cache (docs/training.md): the checkpoint's
//! backbone, lift, BEV encoder and dense head stay frozen (unless `train_detection`), so a
//! step runs only the BEV encoder forward and the heads forward and backward. Each clip is a
//! step of one render and an earlier step (1..=`max_gap` back) of the same render or, for
//! half the clips, of another: the motion head learns where each person was, and one person
//! must embed alike across time, cameras and colour casts.
use super::association_loss::{
    contrastive_loss, embeddings_at, identity_loss, motion_loss, motion_targets,
};
use super::criterion::{dense_loss, dense_targets};
use super::feature_cache::{read_render, render_path, CachedRender};
use super::heads_config::HeadsConfig;
use super::optimizer::AdamW;
use super::training_set::TrainingSet;
use super::weighted_pick::pick_by_weight;
use crate::dataset::{FrameAnnotation, Split};
use crate::model::checkpoint::{load_adding, read_config};
use crate::model::mcmot::Mcmot;
use crate::track::stored_config::{read_tracker_config, save_with_tracker};
use crate::track::{TrackerConfig, TrackerKind};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use tch::{nn, Device, Kind, Tensor};

pub const HEADS_CHECKPOINT: &str = "heads.safetensors";
pub const HEADS_LOG: &str = "heads-log.jsonl";

pub struct HeadsOptions {
    /// The frozen checkpoint the heads are added to.
    pub init: PathBuf,
    /// (dataset, its feature cache directory) pairs.
    pub data: Vec<(PathBuf, PathBuf)>,
    pub out: PathBuf,
    pub progress: bool,
    pub device: Device,
}

/// One dataset with its cached renders.
struct CachedSet {
    set: TrainingSet,
    renders: Vec<CachedRender>,
    /// The training split in time order.
    frames: Vec<FrameAnnotation>,
}

/// Which steps a clip pairs (`HeadsTrainer::draw_clip`).
struct Clip {
    set: usize,
    /// Index of the later step in the set's training frames.
    at: usize,
    gap: usize,
    /// Renders of the later and the earlier step.
    renders: (usize, usize),
}

/// One optimizer step's mean losses and its time.
#[derive(Debug, Clone, Serialize)]
pub struct HeadsStep {
    pub step: u64,
    pub loss: f64,
    pub motion: f64,
    pub contrastive: f64,
    pub identity: f64,
    pub seconds: f64,
}

pub struct HeadsTrainer {
    config: HeadsConfig,
    model: Mcmot,
    sets: Vec<CachedSet>,
    /// Identity classes of (set, person id), for the cosine classifier.
    classes: HashMap<(usize, i64), i64>,
    /// The classifier lives outside the model: it is for training only.
    classifier: nn::VarStore,
    tracker: TrackerConfig,
}

impl HeadsTrainer {
    pub fn new(config: HeadsConfig, options: &HeadsOptions) -> Result<Self> {
        let mut model_config = read_config(&options.init).context("--init")?;
        model_config
            .bev
            .as_mut()
            .context("--init: the association heads need a `bev` model")?
            .association = Some(config.heads.clone());
        model_config.validate()?;
        tch::manual_seed(config.seed as i64);
        let mut model = Mcmot::new(model_config, options.device)?;
        load_adding(&model, &options.init, is_association_parameter).context("--init")?;
        model.use_channels_last();
        let tracker = heads_tracker(&options.init)?;
        let mut sets = Vec::new();
        for (data, cache) in &options.data {
            let set = TrainingSet::open(&model, data, None, None)
                .with_context(|| format!("dataset {}", data.display()))?;
            let renders = (0..config.renders)
                .map(|r| read_render(&render_path(cache, r), &model, &set.dataset))
                .collect::<Result<Vec<_>>>()?;
            let frames = set.dataset.split(Split::Train).to_vec();
            if frames.len() as i64 <= config.heads.max_gap {
                bail!(
                    "dataset {}: too few training frames for a clip",
                    data.display()
                );
            }
            sets.push(CachedSet {
                set,
                renders,
                frames,
            });
        }
        let mut classes = HashMap::new();
        for (s, cached) in sets.iter().enumerate() {
            for frame in &cached.frames {
                for person in &frame.persons {
                    let next = classes.len() as i64;
                    classes.entry((s, person.person_id)).or_insert(next);
                }
            }
        }
        let classifier = nn::VarStore::new(options.device);
        let _ = (classifier.root() / "id_classifier").var(
            "weight",
            &[classes.len() as i64, config.heads.embedding_dim],
            nn::Init::Randn {
                mean: 0.0,
                stdev: 1.0,
            },
        );
        std::fs::create_dir_all(&options.out)
            .with_context(|| format!("cannot create {}", options.out.display()))?;
        Ok(Self {
            config,
            model,
            sets,
            classes,
            classifier,
            tracker,
        })
    }

    pub fn model(&self) -> &Mcmot {
        &self.model
    }

    /// The parameters the run trains, by name.
    fn parameters(&self) -> Vec<(String, Tensor)> {
        let train_detection = self.config.train_detection;
        let mut parameters: Vec<(String, Tensor)> = self
            .model
            .var_store()
            .variables()
            .into_iter()
            .filter(|(name, _)| {
                is_association_parameter(name)
                    || (train_detection && name.starts_with("bev.") && !name.contains("running_"))
            })
            .collect();
        parameters.extend(self.classifier.variables());
        parameters
    }

    /// A clip: a set (by its training frames), a step of it, the gap back to the earlier
    /// step, and the renders of the two.
    fn draw_clip(&self, rng: &mut ChaCha8Rng) -> Clip {
        let weights: Vec<usize> = self.sets.iter().map(|s| s.frames.len()).collect();
        let set = pick_by_weight(&weights, rng);
        let max_gap = self.config.heads.max_gap as usize;
        let cached = &self.sets[set];
        let at = rng.random_range(max_gap..cached.frames.len());
        let gap = rng.random_range(1..=max_gap);
        let renders = cached.renders.len();
        let r1 = rng.random_range(0..renders);
        // Half the clips pair two renders (identity across casts and rigs), half stay in one
        // render, as a session's steps do.
        let r2 = if renders > 1 && rng.random_bool(0.5) {
            (r1 + rng.random_range(1..renders)) % renders
        } else {
            r1
        };
        Clip {
            set,
            at,
            gap,
            renders: (r1, r2),
        }
    }

    /// One clip's losses (motion, contrastive, identity, detection), each `None` when the
    /// clip has nothing to score it on.
    fn clip_loss(&mut self, rng: &mut ChaCha8Rng) -> Result<[Option<Tensor>; 4]> {
        let Clip {
            set: s,
            at,
            gap,
            renders: (r1, r2),
        } = self.draw_clip(rng);
        let cached = &mut self.sets[s];
        let (now, then) = (cached.frames[at].clone(), cached.frames[at - gap].clone());
        let lifted = |r: usize, frame: u32| {
            cached.renders[r]
                .frame(frame)
                .with_context(|| format!("feature cache: frame {frame} missing"))
        };
        let ((lifted_now, colours_now), (lifted_then, colours_then)) =
            (lifted(r1, now.frame)?, lifted(r2, then.frame)?);
        let cameras = |r: usize| cached.renders[r].key.render.cameras.clone();
        let targets_now = cached.set.targets(&now, &cameras(r1));
        let targets_then = cached.set.targets(&then, &cameras(r2));
        let grid = cached.set.grid.context("a `bev` model has a grid")?;
        let model = &self.model;
        let (memory_now, dense_now) = if self.config.train_detection {
            model.encode_lifted(&lifted_now, true)?
        } else {
            tch::no_grad(|| model.encode_lifted(&lifted_now, false))?
        };
        let (memory_then, _) = tch::no_grad(|| model.encode_lifted(&lifted_then, false))?;
        let previous = model
            .motion_features(&memory_then)
            .context("the model has association heads")?;
        let maps_now = model
            .associate(
                &memory_now,
                colours_now.as_ref(),
                Some(&previous),
                gap as f64,
            )
            .context("the model has association heads")?;
        let embedding_then = model
            .embed(&memory_then, colours_then.as_ref())
            .context("the model has association heads")?;
        let (points, offsets) = motion_targets(&targets_now, &targets_then, &grid);
        let motion = motion_loss(&maps_now.motion, &grid, &points, &offsets);
        let mut contrastive = None;
        let mut identity = None;
        if !targets_now.is_empty() && !targets_then.is_empty() {
            let a = embeddings_at(&maps_now.embedding, &grid, &targets_now);
            let b = embeddings_at(&embedding_then, &grid, &targets_then);
            let ids = |t: &[(i64, [f64; 4])]| t.iter().map(|(id, _)| *id).collect::<Vec<_>>();
            let (ids_a, ids_b) = (ids(&targets_now), ids(&targets_then));
            contrastive = contrastive_loss(&a, &ids_a, &b, &ids_b, self.config.temperature);
            let classes: Vec<i64> = ids_a
                .iter()
                .chain(&ids_b)
                .map(|id| self.classes[&(s, *id)])
                .collect();
            let weights = self
                .classifier
                .variables()
                .remove("id_classifier.weight")
                .expect("the classifier has its weight");
            identity = Some(identity_loss(
                &Tensor::cat(&[a, b], 0),
                &classes,
                &weights,
                self.config.id_scale,
            ));
        }
        let detection = self.config.train_detection.then(|| {
            let cylinders: Vec<[f64; 4]> = targets_now.iter().map(|(_, c)| *c).collect();
            let (heat, offset, size) =
                dense_loss(&dense_now, &dense_targets(&grid, &cylinders, 1.0));
            heat + offset + size
        });
        Ok([motion, contrastive, identity, detection])
    }

    /// Runs the recipe; returns every step's losses and time.
    pub fn train(&mut self, options: &HeadsOptions) -> Result<Vec<HeadsStep>> {
        let mut optimizer = AdamW::new(self.config.optimizer, self.parameters());
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        let mut log = std::fs::File::create(options.out.join(HEADS_LOG))?;
        let bar = if options.progress {
            ProgressBar::new(self.config.steps).with_style(
                ProgressStyle::with_template(
                    "training heads {bar:40} {pos}/{len} steps {per_sec} eta {eta} {msg}",
                )
                .expect("a valid template"),
            )
        } else {
            ProgressBar::hidden()
        };
        let mut steps = Vec::new();
        for step in 0..self.config.steps {
            let start = std::time::Instant::now();
            optimizer.zero_grad();
            let mut sums = [0.0; 3];
            let mut total = Tensor::zeros([], (Kind::Float, options.device));
            for _ in 0..self.config.batch {
                let [motion, contrastive, identity, detection] = self.clip_loss(&mut rng)?;
                let c = &self.config;
                for (i, (term, weight)) in [
                    (motion, c.motion_weight),
                    (contrastive, c.contrastive_weight),
                    (identity, c.id_weight),
                ]
                .into_iter()
                .enumerate()
                {
                    if let Some(term) = term {
                        sums[i] += term.double_value(&[]);
                        total += term * weight;
                    }
                }
                if let Some(detection) = detection {
                    total += detection;
                }
            }
            let batch = self.config.batch as f64;
            let loss = total / batch;
            let value = loss.double_value(&[]);
            if !value.is_finite() {
                bail!("step {step}: the loss is {value}");
            }
            loss.backward();
            optimizer.step();
            let record = HeadsStep {
                step: step + 1,
                loss: value,
                motion: sums[0] / batch,
                contrastive: sums[1] / batch,
                identity: sums[2] / batch,
                seconds: start.elapsed().as_secs_f64(),
            };
            writeln!(log, "{}", serde_json::to_string(&record)?)?;
            bar.set_message(format!("loss {value:.3}"));
            bar.inc(1);
            steps.push(record);
        }
        bar.finish_and_clear();
        save_with_tracker(
            &self.model,
            &self.tracker,
            &options.out.join(HEADS_CHECKPOINT),
        )?;
        Ok(steps)
    }
}

/// A parameter of the association heads, which a checkpoint without them lacks.
pub fn is_association_parameter(name: &str) -> bool {
    name.starts_with("bev.motion.") || name.starts_with("bev.embedding.")
}

/// The tracker the trained checkpoint stores: the init checkpoint's `sort-heatmap` config
/// (its defaults if it stores another kind) with the colour looks off and the learned cues
/// on, until `mcmot tune` chooses their knobs.
fn heads_tracker(init: &Path) -> Result<TrackerConfig> {
    let mut tracker = match read_tracker_config(init, Some(TrackerKind::SortHeatmap)) {
        Ok(TrackerConfig::SortHeatmap(config)) => config,
        _ => Default::default(),
    };
    tracker.looks = Default::default();
    tracker.learned.motion_weight = 0.5;
    tracker.learned.embedding_weight = 2.0;
    Ok(TrackerConfig::SortHeatmap(tracker))
}
