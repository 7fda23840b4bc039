//! The worker's registry of sessions: each one's scene cache and tracker, made for the
//! served model from the session's cameras and area. The public side of a session (its
//! record, last timestep and tracks) is in `session_registry`.
use super::jobs::StepJob;
use crate::geometry::{Area, Camera};
use crate::model::bev::BevGrid;
use crate::model::cylinder_codec::CylinderCodec;
use crate::model::{Architecture, Mcmot, SceneCache, SceneGeometry};
use crate::serve::error::ApiError;
use crate::serve::persist::snapshot::SessionState;
use crate::serve::session_registry::SessionRecord;
use crate::serve::wire::TrackView;
use crate::track::motion_state::MotionState;
use crate::track::online::{observe_batch, Association, Observation, SessionStep};
use crate::track::{Elapsed, OnlineTracker, TrackerConfig, TrackerKind};
use std::collections::HashMap;
use std::sync::Arc;

/// One session's model state.
pub struct ModelSession {
    cache: SceneCache,
    pub tracker: OnlineTracker,
    cameras: Arc<Vec<Camera>>,
}

impl ModelSession {
    pub fn state(&self, record: SessionRecord) -> SessionState {
        SessionState {
            record,
            tracker: self.tracker.association().clone(),
            motion: self.tracker.motion().cloned(),
        }
    }

    /// The tracker's tracks, as answers show them.
    pub fn tracks(&self) -> Vec<TrackView> {
        self.tracker
            .tracks()
            .into_iter()
            .map(|t| TrackView::new(t, &self.cameras))
            .collect()
    }
}

/// The served model and the model state of every open session.
pub struct ModelSessions {
    model: Mcmot,
    tracker_kind: TrackerKind,
    tracker_config: TrackerConfig,
    /// A session's BEV grid may have at most this many cells (`max_bev_cells`).
    max_bev_cells: i64,
    sessions: HashMap<String, ModelSession>,
}

impl ModelSessions {
    pub fn new(model: Mcmot, tracker_config: TrackerConfig, max_bev_cells: i64) -> Self {
        Self {
            model,
            tracker_kind: tracker_config.kind(),
            tracker_config,
            max_bev_cells,
            sessions: HashMap::new(),
        }
    }

    pub fn model(&self) -> &Mcmot {
        &self.model
    }

    pub fn len(&self) -> usize {
        self.sessions.len()
    }

    pub fn contains(&self, id: &str) -> bool {
        self.sessions.contains_key(id)
    }

    pub fn get(&self, id: &str) -> Option<&ModelSession> {
        self.sessions.get(id)
    }

    pub fn get_mut(&mut self, id: &str) -> Option<&mut ModelSession> {
        self.sessions.get_mut(id)
    }

    pub fn insert(&mut self, id: String, session: ModelSession) {
        self.sessions.insert(id, session);
    }

    pub fn remove(&mut self, id: &str) {
        self.sessions.remove(id);
    }

    /// A new session's model state, tracking from scratch.
    pub fn open(&self, cameras: &Arc<Vec<Camera>>, area: Area) -> Result<ModelSession, ApiError> {
        let (cache, codec) = self.prepare_scene(cameras, area)?;
        Ok(ModelSession {
            cache,
            tracker: OnlineTracker::new(self.tracker_config, codec),
            cameras: Arc::clone(cameras),
        })
    }

    /// A snapshot's session (already checked against this model): the scene cache is built
    /// again from its record's cameras and area, the association goes on from its state.
    pub fn resume(
        &self,
        record: &SessionRecord,
        association: Association,
        motion: Option<MotionState>,
    ) -> Result<ModelSession, ApiError> {
        let kind = association.kind();
        if kind != self.tracker_kind {
            return Err(ApiError::invalid(
                "snapshot_foreign_tracker",
                "body",
                format!(
                    "the snapshot's session tracks with `{kind:?}`, this server with `{:?}` \
                     (`tracker_kind`)",
                    self.tracker_kind
                ),
            ));
        }
        let (cache, codec) = self.prepare_scene(&record.cameras, record.area)?;
        Ok(ModelSession {
            cache,
            tracker: OnlineTracker::resume(association, motion, codec),
            cameras: Arc::clone(&record.cameras),
        })
    }

    pub fn tracker_config(&self) -> &TrackerConfig {
        &self.tracker_config
    }

    /// The model's observations of each job's timestep (open sessions, distinct), each
    /// `elapsed` after its session's last, as one forward; the sessions' trackers are not
    /// updated yet. A timestep that lacks cameras is lifted from the ones it has.
    pub fn observe(&self, jobs: &[(StepJob, Elapsed)]) -> Result<Vec<Observation>, ApiError> {
        let partial: Vec<Option<SceneCache>> = jobs
            .iter()
            .map(|(job, _)| {
                let session = &self.sessions[&job.key];
                job.missing_cameras
                    .then(|| session.cache.select_cameras(&job.cameras))
                    .transpose()
                    .map_err(|e| ApiError::invalid("missing_camera", "cameras", e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        let inputs: Vec<SessionStep<'_>> = jobs
            .iter()
            .zip(&partial)
            .map(|((job, elapsed), partial)| {
                let session = &self.sessions[&job.key];
                SessionStep {
                    tracker: &session.tracker,
                    images: &job.images,
                    cache: partial.as_ref().unwrap_or(&session.cache),
                    elapsed: *elapsed,
                }
            })
            .collect();
        observe_batch(&self.model, &inputs)
            .map_err(|e| ApiError::internal(format!("model step failed: {e:#}")))
    }

    /// The model's cache and codec for a session's scene, refused (before anything large is
    /// allocated) where this service or model cannot take it.
    fn prepare_scene(
        &self,
        cameras: &[Camera],
        area: Area,
    ) -> Result<(SceneCache, CylinderCodec), ApiError> {
        let scene = SceneGeometry::new(cameras.to_vec(), area)
            .map_err(|e| ApiError::invalid("invalid_calibration", "cameras", e.to_string()))?;
        // Before anything is allocated for it: the grid's memory grows with its cells.
        self.check_bev_cells(area)?;
        let cache = self.model.prepare(&scene).map_err(|e| {
            ApiError::invalid(
                "scene_unsupported",
                "cameras",
                format!("the served model cannot take this scene: {e:#}"),
            )
        })?;
        if cache
            .bev
            .as_ref()
            .is_some_and(|grid| grid.mask.sum(tch::Kind::Float).double_value(&[]) == 0.0)
        {
            return Err(ApiError::invalid(
                "area_not_seen",
                "cameras",
                "no camera sees any part of the area: check the calibration and the area",
            ));
        }
        Ok((cache, self.model.codec(&scene)))
    }

    /// A BEV model's grid over `area` has at most `max_bev_cells` cells.
    fn check_bev_cells(&self, area: Area) -> Result<(), ApiError> {
        if self.model.config().architecture != Architecture::Bev {
            return Ok(());
        }
        let cell = self.model.config().bev().cell_size;
        let grid = BevGrid::new(area, cell);
        let cells = grid.rows.saturating_mul(grid.columns);
        if cells <= self.max_bev_cells {
            return Ok(());
        }
        Err(ApiError::invalid(
            "area_too_large",
            "area",
            format!(
                "the area is {} x {} cells of {cell} m; this service takes at most {} cells \
                 (`max_bev_cells`)",
                grid.columns, grid.rows, self.max_bev_cells
            ),
        ))
    }
}
