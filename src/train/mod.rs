//! Training (docs/design.md §8): matcher, set criterion with the dense BEV losses, Trackformer's
//! track-query sampling, AdamW with parameter groups, and the loop.
pub mod appearance_config;
pub mod appearance_set;
pub mod appearance_trainer;
pub mod association_loss;
pub mod augment;
pub mod config;
pub mod criterion;
pub mod curves;
pub mod distill_config;
pub mod distill_loss;
pub mod distiller;
pub mod feature_cache;
pub mod heads_config;
pub mod heads_trainer;
pub mod init_backbone;
pub mod init_checkpoint;
pub mod matcher;
pub mod optimizer;
pub mod run_log;
pub mod sample_view;
pub mod track_queries;
pub mod trainer;
pub mod training_set;
pub mod weighted_pick;

pub use config::TrainConfig;
pub use trainer::{TrainOptions, Trainer};
