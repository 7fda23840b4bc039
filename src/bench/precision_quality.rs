//! What bf16 costs in tracking quality: one held-out sequence tracked by the same checkpoint
//! and its stored tracker in fp32 and in bf16, both scored in BEV at 1 m.
use crate::dataset::{Dataset, Split};
use crate::eval::dataset_eval::{BevTruth, MAIN_BEV_THRESHOLD};
use crate::model::checkpoint;
use crate::track::offline::OfflineRun;
use crate::track::stored_config::read_tracker_config;
use anyhow::Result;
use serde::Serialize;
use std::path::Path;
use tch::{Device, Kind};

#[derive(Debug, Clone, Copy, Serialize)]
pub struct PrecisionQuality {
    pub idf1_fp32: f64,
    pub idf1_bf16: f64,
    pub mota_fp32: f64,
    pub mota_bf16: f64,
}

impl PrecisionQuality {
    /// IDF1 and MOTA points (percent) lost to bf16 (negative: bf16 scored higher).
    pub fn points_lost(&self) -> (f64, f64) {
        (
            100.0 * (self.idf1_fp32 - self.idf1_bf16),
            100.0 * (self.mota_fp32 - self.mota_bf16),
        )
    }
}

/// Tracks every frame of `dataset` with `model` (its stored tracker and config) in each
/// precision.
pub fn compare(model: &Path, dataset: &Dataset) -> Result<PrecisionQuality> {
    let config = read_tracker_config(model, None)?;
    let truth = BevTruth::new(dataset, Split::All);
    let cameras: Vec<usize> = (0..dataset.cameras.len()).collect();
    let mut scores = Vec::with_capacity(2);
    for compute in [Kind::Float, Kind::BFloat16] {
        let model = checkpoint::load_for_inference(model, Device::Cpu, compute)?;
        let run = OfflineRun {
            model: &model,
            dataset,
            split: Split::All,
            cameras: cameras.clone(),
            config,
            frame_seconds: None,
            progress: false,
        };
        let rows = run.run()?;
        scores.push(truth.score(&rows, MAIN_BEV_THRESHOLD)?.metrics());
    }
    Ok(PrecisionQuality {
        idf1_fp32: scores[0].idf1,
        idf1_bf16: scores[1].idf1,
        mota_fp32: scores[0].mota,
        mota_bf16: scores[1].mota,
    })
}
