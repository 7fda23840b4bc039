//! One tracking session over a model: feeds the tracker's tracks as track queries, runs the
//! model, and hands its per-query outputs to the tracker. Offline `mcmot track` and the
//! service both step through this, so they cannot drift apart.
use super::motion_state::MotionState;
use super::{
    Detection, Elapsed, Embedding, GroundMap, GroundMaps, QueryOutput, SortTracker, Track, Tracker,
    TrackerConfig, TrackerKind,
};
use crate::appearance::{looks, view_crops, Frames};
use crate::model::cylinder_codec::CylinderCodec;
use crate::model::mcmot::{Mcmot, ModelOutput, StepInput};
use crate::model::queries::TrackQueries;
use crate::model::scene::SceneCache;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

/// The association's whole state: its tracks (embeddings, filters, looks) and id counter.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum Association {
    Queries(Tracker),
    Sort(SortTracker),
    SortHeatmap(SortTracker),
}

impl Association {
    pub fn kind(&self) -> TrackerKind {
        match self {
            Association::Queries(_) => TrackerKind::Queries,
            Association::Sort(_) => TrackerKind::Sort,
            Association::SortHeatmap(_) => TrackerKind::SortHeatmap,
        }
    }
}

#[derive(Debug, Clone)]
pub struct OnlineTracker {
    association: Association,
    codec: CylinderCodec,
    /// The motion features of the last step, for a model with association heads.
    motion: Option<MotionState>,
    /// Compute the detections' looks and the ground maps even when the config reads none
    /// (`OfflineRun::record`, whose outputs serve configs that may).
    recording: bool,
}

impl OnlineTracker {
    /// A tracker of `config`'s kind, with no tracks yet.
    pub fn new(config: TrackerConfig, codec: CylinderCodec) -> Self {
        let association = match config {
            TrackerConfig::Queries(config) => Association::Queries(Tracker::new(config)),
            TrackerConfig::Sort(config) => Association::Sort(SortTracker::new(config, None, None)),
            TrackerConfig::SortHeatmap(config) => Association::SortHeatmap(SortTracker::new(
                config.sort,
                Some(config.looks),
                Some(config.learned),
            )),
        };
        Self {
            association,
            codec,
            motion: None,
            recording: false,
        }
    }

    /// A tracker that goes on from a saved state (a session snapshot, src/serve/persist):
    /// its association and the motion features of its last step. The codec follows from
    /// the scene, so it is not part of the state.
    pub fn resume(
        association: Association,
        motion: Option<MotionState>,
        codec: CylinderCodec,
    ) -> Self {
        Self {
            association,
            codec,
            motion,
            recording: false,
        }
    }

    /// This tracker, computing every detection's look and the ground maps whatever its
    /// config reads.
    pub fn recording(mut self) -> Self {
        self.recording = true;
        self
    }

    pub fn association(&self) -> &Association {
        &self.association
    }

    /// The motion features of the last step, when the model has association heads.
    pub fn motion(&self) -> Option<&MotionState> {
        self.motion.as_ref()
    }

    /// Whether the detections need their looks computed.
    fn needs_looks(&self) -> bool {
        match &self.association {
            Association::SortHeatmap(t) => self.recording || t.reads_looks(),
            Association::Queries(_) | Association::Sort(_) => false,
        }
    }

    /// Whether the observations need the BEV heatmap; the cells of the cameras a timestep
    /// lacks.
    fn needs_maps(&self) -> (bool, bool) {
        match &self.association {
            Association::Sort(t) | Association::SortHeatmap(t) => {
                let (heat, absent) = t.reads_maps();
                (self.recording || heat, self.recording || absent)
            }
            Association::Queries(_) => (false, false),
        }
    }

    /// Live tracks, every status.
    pub fn tracks(&self) -> Vec<&Track> {
        match &self.association {
            Association::Queries(t) => t.tracks().collect(),
            Association::Sort(t) | Association::SortHeatmap(t) => t.tracks().collect(),
        }
    }

    /// The track queries of the next step, on the model's device.
    pub fn track_queries(&self, model: &Mcmot) -> TrackQueries {
        let d = model.config().d_model;
        let device = model.device();
        let Association::Queries(tracker) = &self.association else {
            return TrackQueries::empty(d, device);
        };
        let queries = tracker.track_queries();
        if queries.is_empty() {
            return TrackQueries::empty(d, device);
        }
        let t = queries.len() as i64;
        let embeddings: Vec<f32> = queries
            .iter()
            .flat_map(|q| q.embedding.iter().copied())
            .collect();
        let cylinders: Vec<f32> = queries
            .iter()
            .flat_map(|q| {
                self.codec
                    .encode(&q.cylinder)
                    .map(|v| v.clamp(0.0, 1.0) as f32)
            })
            .collect();
        TrackQueries {
            embeddings: Tensor::from_slice(&embeddings)
                .view([t, d])
                .to_device(device),
            cylinders: Tensor::from_slice(&cylinders)
                .view([t, 4])
                .to_device(device),
        }
    }

    /// One timestep: images [V, 3, H, W] at the model's size, in the cache's camera order.
    /// On error the tracker is left exactly as it was.
    pub fn step(&mut self, model: &Mcmot, images: &Tensor, cache: &SceneCache) -> Result<()> {
        self.step_after(model, images, cache, Elapsed::ONE_STEP)
    }

    /// `step` for a timestep `elapsed` after the one before (timestamps, `track::Elapsed`).
    pub fn step_after(
        &mut self,
        model: &Mcmot,
        images: &Tensor,
        cache: &SceneCache,
        elapsed: Elapsed,
    ) -> Result<()> {
        let step = SessionStep {
            tracker: self,
            images,
            cache,
            elapsed,
        };
        let observation = observe_batch(model, &[step])?
            .pop()
            .expect("one observation per session");
        self.apply(&observation)
    }

    /// What this tracker sees of one timestep `elapsed` after the one before (the model's
    /// output for its current track queries, and the looks of the heatmap's peaks), without
    /// applying it.
    pub fn observe(
        &self,
        model: &Mcmot,
        images: &Tensor,
        cache: &SceneCache,
        elapsed: Elapsed,
    ) -> Result<Observation> {
        let step = SessionStep {
            tracker: self,
            images,
            cache,
            elapsed,
        };
        let mut observations = observe_batch(model, &[step])?;
        Ok(observations.pop().expect("one observation per session"))
    }

    /// Whether the association heads must run: a config that reads their motion, or their
    /// embeddings on a model without an appearance head (whose embeddings replace theirs), or
    /// a recording (`recording`), whose outputs serve configs that may. The session's motion
    /// state then advances every step.
    fn reads_association(&self, has_appearance: bool) -> bool {
        match &self.association {
            Association::SortHeatmap(t) => {
                self.recording || t.reads_motion() || (t.reads_embeddings() && !has_appearance)
            }
            Association::Queries(_) | Association::Sort(_) => false,
        }
    }

    /// The score above which detections need embeddings: those the config associates, when
    /// it reads them; every detection in a recording; `None` when none does.
    fn embedding_floor(&self) -> Option<f64> {
        match &self.association {
            Association::SortHeatmap(_) if self.recording => Some(f64::NEG_INFINITY),
            Association::SortHeatmap(t) => t.reads_embeddings().then(|| t.score_floor()),
            Association::Queries(_) | Association::Sort(_) => None,
        }
    }

    /// Whether this association reads the decoder's queries (SORT on the heatmap does not).
    fn reads_decoder(&self) -> bool {
        !matches!(self.association, Association::SortHeatmap(_))
    }

    /// Whether the model's input depends on this tracker's state (its track queries).
    pub fn feeds_back(&self) -> bool {
        matches!(self.association, Association::Queries(_))
    }

    /// Hands an observation (made for this tracker's current track queries) to the tracker.
    pub fn apply(&mut self, observation: &Observation) -> Result<()> {
        let output = &observation.output;
        let tracks = output.num_track_queries as usize;
        let motion = output
            .association
            .as_ref()
            .map(|maps| MotionState::from_tensor(&maps.motion_features));
        self.update_association(observation, tracks)?;
        self.motion = motion;
        Ok(())
    }

    fn update_association(&mut self, observation: &Observation, tracks: usize) -> Result<()> {
        let (output, elapsed, area) = (&observation.output, observation.elapsed, self.codec.area);
        match &mut self.association {
            Association::Queries(t) => {
                let outputs = query_outputs(output, &self.codec);
                let (track_outputs, object_outputs) = outputs.split_at(tracks);
                t.update_after(track_outputs, object_outputs, elapsed)
            }
            Association::Sort(t) => {
                let detections: Vec<Detection> = query_outputs(output, &self.codec)[tracks..]
                    .iter()
                    .map(|query| query.detection())
                    .collect();
                t.update_in_area(&detections, area, elapsed, observation.maps())
            }
            // The heatmap's peaks only: this observation has no decoder output.
            Association::SortHeatmap(t) => {
                t.update_in_area(&observation.peaks, area, elapsed, observation.maps())
            }
        }
    }
}

/// One session's timestep, for `observe_batch`.
pub struct SessionStep<'a> {
    pub tracker: &'a OnlineTracker,
    /// [V, 3, H, W] at the model's size, in `cache`'s camera order.
    pub images: &'a Tensor,
    /// The session's scene cache, or its `select_cameras` for a timestep that lacks some.
    pub cache: &'a SceneCache,
    /// Since the session's last timestep.
    pub elapsed: Elapsed,
}

/// One timestep of several sessions as one model forward (`Mcmot::forward_batch`); each
/// observation equals that session's `observe` (for one elapsed step).
pub fn observe_batch(model: &Mcmot, sessions: &[SessionStep<'_>]) -> Result<Vec<Observation>> {
    let queries: Vec<TrackQueries> = sessions
        .iter()
        .map(|s| s.tracker.track_queries(model))
        .collect();
    let previous: Vec<Option<Tensor>> = sessions
        .iter()
        .map(|s| {
            s.tracker
                .motion
                .as_ref()
                .map(|m| m.to_tensor(model.device()))
        })
        .collect();
    let steps: Vec<StepInput<'_>> = sessions
        .iter()
        .zip(&queries)
        .zip(&previous)
        .map(|((session, tracks), previous)| StepInput {
            images: session.images,
            cache: session.cache,
            tracks,
            decode: session.tracker.reads_decoder(),
            previous: previous.as_ref(),
            gap: session.elapsed.steps(),
            associate: session
                .tracker
                .reads_association(model.appearance().is_some()),
        })
        .collect();
    let start = std::time::Instant::now();
    let outputs = tch::no_grad(|| model.forward_batch(&steps, false))?;
    let forward_ms = start.elapsed().as_secs_f64() * 1e3;
    let observations = sessions
        .iter()
        .zip(outputs)
        .map(|(session, output)| {
            let peaks = match session.tracker.association {
                Association::SortHeatmap(_) => heatmap_peaks(&output, model, session)?,
                Association::Queries(_) | Association::Sort(_) => Vec::new(),
            };
            let (needs_heat, needs_absent) = session.tracker.needs_maps();
            let grid = session.cache.bev.as_ref().map(|grid| &grid.bev);
            let heat = match (grid, &output.dense) {
                (Some(grid), Some(dense)) if needs_heat => {
                    Some(GroundMap::from_logits(grid, &dense.heatmap)?)
                }
                _ => None,
            };
            let absent_views = match (grid, &session.cache.absent_views) {
                (Some(grid), Some(cells)) if needs_absent => {
                    Some(GroundMap::from_tensor(grid, cells)?)
                }
                _ => None,
            };
            Ok(Observation {
                output,
                peaks,
                heat,
                absent_views,
                elapsed: session.elapsed,
            })
        })
        .collect();
    let looks_ms = start.elapsed().as_secs_f64() * 1e3 - forward_ms;
    tracing::debug!(sessions = sessions.len(), forward_ms, looks_ms, "observed");
    observations
}

/// The heatmap's peaks as detections, each with its look in this timestep's images (when
/// the tracker reads looks) and its motion and embedding (when the model has the heads; the
/// appearance head's embedding, from the images, in a model that has one).
fn heatmap_peaks(
    output: &ModelOutput,
    model: &Mcmot,
    session: &SessionStep<'_>,
) -> Result<Vec<Detection>> {
    let (tracker, images, cache) = (session.tracker, session.images, session.cache);
    let codec = &tracker.codec;
    let mut peaks = proposal_outputs(output, codec)?;
    if let (Some(maps), Some(proposals), Some(grid)) =
        (&output.association, &output.proposals, &cache.bev)
    {
        let area = codec.area;
        let points = proposals.cylinders.narrow(1, 0, 2);
        for (peak, at) in peaks.iter_mut().zip(maps.at(&grid.bev, &points)) {
            peak.previous = Some([
                area.xmin + at.previous[0] * area.width(),
                area.ymin + at.previous[1] * area.depth(),
            ]);
            peak.embedding = Some(Embedding(at.embedding));
        }
    }
    let appearance = model.appearance().zip(tracker.embedding_floor());
    if appearance.is_none() && !tracker.needs_looks() {
        return Ok(peaks);
    }
    let cylinders: Vec<_> = peaks.iter().map(|p| p.cylinder).collect();
    let scores: Vec<_> = peaks.iter().map(|p| p.score).collect();
    let frames = Frames::from_tensor(images)?;
    if let Some((head, floor)) = appearance {
        let crops = view_crops(&cylinders, &scores, floor, &frames, &cache.cameras)?;
        let embeddings = head.embed(&crops, peaks.len(), model.device());
        for (peak, embedding) in peaks.iter_mut().zip(embeddings) {
            peak.embedding = embedding.map(Embedding);
        }
    }
    if !tracker.needs_looks() {
        return Ok(peaks);
    }
    for (peak, look) in peaks
        .iter_mut()
        .zip(looks(&cylinders, &scores, &frames, &cache.cameras)?)
    {
        peak.look = look;
    }
    Ok(peaks)
}

/// What the association sees of one timestep.
#[derive(Debug)]
pub struct Observation {
    pub output: ModelOutput,
    /// `sort-heatmap`: the heatmap's peaks as detections, with their looks; empty otherwise.
    pub peaks: Vec<Detection>,
    /// The SORT kinds on a `bev` model: the heatmap, for `coast_support`.
    pub heat: Option<GroundMap>,
    /// Likewise, a timestep that lacks some cameras: the cells those would see, for
    /// `absent_view_thresh`.
    pub absent_views: Option<GroundMap>,
    /// Since the session's last timestep: what the tracker predicts over.
    pub elapsed: Elapsed,
}

impl Observation {
    pub fn maps(&self) -> GroundMaps<'_> {
        GroundMaps {
            heat: self.heat.as_ref(),
            absent_views: self.absent_views.as_ref(),
        }
    }
}

/// The heatmap peaks as detections: the peak's probability as score, the dense head's
/// cylinder (offset, height and radius maps at the peak).
pub fn proposal_outputs(output: &ModelOutput, codec: &CylinderCodec) -> Result<Vec<Detection>> {
    let proposals = output
        .proposals
        .as_ref()
        .context("the sort-heatmap tracker needs a `bev` model (heatmap proposals)")?;
    let scores: Vec<f64> = Vec::try_from(proposals.scores.to_kind(Kind::Double).flatten(0, -1))
        .expect("scores are a flat double tensor");
    Ok(scores
        .into_iter()
        .zip(codec.decode_rows(&proposals.cylinders))
        .map(|(score, cylinder)| Detection {
            score,
            cylinder,
            look: None,
            previous: None,
            embedding: None,
        })
        .collect())
}

/// The last decoder layer as one `QueryOutput` per query, rows = [tracks; objects].
pub fn query_outputs(output: &ModelOutput, codec: &CylinderCodec) -> Vec<QueryOutput> {
    let last = output.last();
    let scores: Vec<f64> = Vec::try_from(last.person_scores().to_kind(Kind::Double).flatten(0, -1))
        .expect("scores are a flat double tensor");
    let cylinders = codec.decode_rows(&last.cylinders);
    let embeddings = output.embeddings.to_kind(Kind::Float).contiguous();
    let d = embeddings.size()[1] as usize;
    let flat: Vec<f32> =
        Vec::try_from(embeddings.flatten(0, -1)).expect("embeddings are flat floats");
    scores
        .into_iter()
        .zip(cylinders)
        .zip(flat.chunks(d.max(1)))
        .map(|((score, cylinder), embedding)| QueryOutput {
            score,
            cylinder,
            embedding: embedding.to_vec(),
        })
        .collect()
}
