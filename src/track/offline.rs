//! Offline tracking over a dataset split: images from disk, one `OnlineTracker` step per frame.
use super::online::{Observation, OnlineTracker};
use super::records::bev_rows;
use super::{Elapsed, TrackerConfig, TrackerKind};
use crate::dataset::{Dataset, Split};
use crate::eval::bev_tracks::BevTrackRow;
use crate::model::cylinder_codec::CylinderCodec;
use crate::model::mcmot::Mcmot;
use crate::model::scene::SceneCache;
use crate::preprocess::{read_image_for_model, scene_geometry, to_model_input};
use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressStyle};
use tch::Tensor;

pub struct OfflineRun<'a> {
    pub model: &'a Mcmot,
    pub dataset: &'a Dataset,
    pub split: Split,
    pub cameras: Vec<usize>,
    /// The association and its knobs.
    pub config: TrackerConfig,
    /// Seconds per frame number (WILDTRACK: 0.1): each frame steps the tracker by the time
    /// since the one before, as the service does with timestamps. `None`: one step a frame.
    pub frame_seconds: Option<f64>,
    pub progress: bool,
}

impl OfflineRun<'_> {
    /// Tracks every frame of the split in order; returns the active tracks of every frame.
    pub fn run(&self) -> Result<Vec<BevTrackRow>> {
        let mut online = OnlineTracker::new(self.config, self.codec()?);
        let mut rows = Vec::new();
        let mut last_timestamp = None;
        self.for_each_frame(|frame, input, cache| {
            let elapsed = self.elapsed(&mut last_timestamp, frame)?;
            online.step_after(self.model, input, cache, elapsed)?;
            rows.extend(bev_rows(frame, online.tracks()));
            Ok(())
        })?;
        Ok(rows)
    }

    /// The model's output at every frame, for an association that feeds nothing back into
    /// the model (the SORT kinds): one model pass then serves any number of tracker configs.
    pub fn record(&self) -> Result<RecordedRun> {
        let codec = self.codec()?;
        // Each step's motion features feed the next step, so the tracker steps as it records.
        let mut online = OnlineTracker::new(self.config, codec.clone()).recording();
        if online.feeds_back() {
            bail!(
                "the {} association feeds its tracks back into the model, so its model outputs \
                 cannot be recorded once and replayed",
                self.config.kind().name()
            );
        }
        let mut frames = Vec::new();
        let mut last_timestamp = None;
        self.for_each_frame(|frame, input, cache| {
            let elapsed = self.elapsed(&mut last_timestamp, frame)?;
            let observation = online.observe(self.model, input, cache, elapsed)?;
            online.apply(&observation)?;
            frames.push((frame, observation));
            Ok(())
        })?;
        Ok(RecordedRun {
            frames,
            kind: self.config.kind(),
            codec,
        })
    }

    /// The interval from the frame before (whose capture time `last_timestamp` holds) to
    /// `frame`, by `frame_seconds`; one step without it.
    fn elapsed(&self, last_timestamp: &mut Option<f64>, frame: u32) -> Result<Elapsed> {
        let timestamp = self.frame_seconds.map(|s| f64::from(frame) * s);
        let elapsed = Elapsed::between(*last_timestamp, timestamp, self.config.dt())?;
        *last_timestamp = timestamp;
        Ok(elapsed)
    }

    fn codec(&self) -> Result<CylinderCodec> {
        Ok(self
            .model
            .codec(&scene_geometry(self.dataset, &self.cameras)?))
    }

    /// Calls `visit` with each frame of the split in order, as model input.
    fn for_each_frame(
        &self,
        mut visit: impl FnMut(u32, &Tensor, &SceneCache) -> Result<()>,
    ) -> Result<()> {
        self.config.kind().check_model(self.model.config())?;
        let frames = self.dataset.split(self.split);
        if frames.is_empty() {
            bail!(
                "dataset {}: the {:?} split has no frames",
                self.dataset.root.display(),
                self.split
            );
        }
        let scene = scene_geometry(self.dataset, &self.cameras)?;
        let cache: SceneCache = self.model.prepare(&scene)?;
        let [width, height] = self.model.config().image_size;
        let bar = if self.progress {
            ProgressBar::new(frames.len() as u64).with_style(
                ProgressStyle::with_template(
                    "tracking {bar:40} {pos}/{len} frames {per_sec} eta {eta}",
                )
                .expect("a valid template"),
            )
        } else {
            ProgressBar::hidden()
        };
        let mut partial_frames = 0;
        for frame in frames {
            // A camera without an image at this frame dropped it: as the service does, the
            // frame is tracked from the cameras it has.
            let files = self.dataset.present_images(frame.frame, &self.cameras)?;
            let present: Vec<usize> = files.iter().map(|(i, _)| *i).collect();
            let images = files
                .iter()
                .map(|(_, path)| read_image_for_model(path, width, height))
                .collect::<Result<Vec<_>>>()?;
            let input = to_model_input(&images, width, height)?;
            if present.len() == self.cameras.len() {
                visit(frame.frame, &input, &cache)?;
            } else {
                partial_frames += 1;
                visit(frame.frame, &input, &cache.select_cameras(&present)?)?;
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        if partial_frames > 0 {
            tracing::warn!(
                frames = partial_frames,
                "frames lacked some camera's image; they were tracked from the cameras present"
            );
        }
        Ok(())
    }
}

/// A split's observations, recorded once by `OfflineRun::record`.
pub struct RecordedRun {
    frames: Vec<(u32, Observation)>,
    kind: TrackerKind,
    codec: CylinderCodec,
}

impl RecordedRun {
    /// What `OfflineRun::run` with this tracker config would return, without the model.
    pub fn track(&self, config: TrackerConfig) -> Result<Vec<BevTrackRow>> {
        if config.kind() != self.kind {
            bail!(
                "outputs recorded for the {} tracker cannot be replayed by the {} tracker",
                self.kind.name(),
                config.kind().name()
            );
        }
        let mut online = OnlineTracker::new(config, self.codec.clone());
        let mut rows = Vec::new();
        for (frame, output) in &self.frames {
            online.apply(output)?;
            rows.extend(bev_rows(*frame, online.tracks()));
        }
        Ok(rows)
    }
}
