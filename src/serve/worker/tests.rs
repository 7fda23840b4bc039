//! The worker's batching, run against the tiny model on a real queue.
use super::batching::Batching;
use super::jobs::{Job, StepJob};
use super::model_sessions::ModelSessions;
use super::persistence::{Durability, Persistence};
use super::runner::Worker;
use crate::dataset::SceneConfig;
use crate::geometry::Camera;
use crate::model::{Mcmot, ModelConfig};
use crate::serve::error::ApiError;
use crate::serve::metrics::Metrics;
use crate::serve::persist::seal::SnapshotSeal;
use crate::serve::persist::snapshot::ModelIdentity;
use crate::serve::queue::JobQueue;
use crate::serve::session_registry::{SessionRecord, Sessions};
use crate::serve::wire::FrameAnswer;
use crate::track::{TrackerConfig, TrackerKind};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use tch::Tensor;
use tokio::sync::oneshot;

fn tiny_model() -> Mcmot {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = ModelConfig::from_file(&root.join("configs/model/tiny-bev.toml")).unwrap();
    Mcmot::new(config, tch::Device::Cpu).unwrap()
}

fn tiny_worker(
    model: Mcmot,
    batching: Batching,
    registry: Arc<Sessions>,
    metrics: Arc<Metrics>,
) -> Worker {
    Worker::new(
        ModelSessions::new(
            model,
            TrackerConfig::default_for(TrackerKind::Queries),
            40_000,
        ),
        Persistence::new(
            Durability::Memory,
            SnapshotSeal::unkeyed(ModelIdentity([0; 32])),
        ),
        batching,
        registry,
        metrics,
    )
}

fn step(
    session_id: &str,
    timestep: i64,
) -> (Job, oneshot::Receiver<Result<FrameAnswer, ApiError>>) {
    let (reply, answer) = oneshot::channel();
    let job = Job::Step(StepJob {
        key: session_id.to_owned(),
        request_digest: String::new(),
        timestep,
        timestamp: None,
        cameras: vec![0, 1],
        cameras_used: vec!["C1".into(), "C2".into()],
        missing_cameras: false,
        images: Tensor::zeros([2, 3, 64, 96], (tch::Kind::Float, tch::Device::Cpu)),
        decode_ms: 0.0,
        reply,
    });
    (job, answer)
}

/// Queues the opening of session `id` on two WILDTRACK cameras at the tiny model's size.
fn open(
    queue: &JobQueue<Job>,
    registry: &Arc<Sessions>,
    id: &str,
) -> oneshot::Receiver<Result<(), ApiError>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = SceneConfig::read(&root.join("configs/scenes/wildtrack.toml")).unwrap();
    let cameras: Vec<Camera> = scene
        .load_cameras(&scene.calibration_root().unwrap())
        .unwrap()[..2]
        .iter()
        .map(|c| c.scaled_to(96, 64))
        .collect();
    let (reply, opened) = oneshot::channel();
    queue.push_control(Job::Open {
        record: Box::new(SessionRecord::new(id.into(), None, cameras, scene.area)),
        reservation: registry.reserve().unwrap(),
        reply,
    });
    opened
}

/// Every answer of a run of the worker over a queue of two sessions' timesteps, in order.
/// The model's weights are copied from `weights`: torch's seed is shared by every test
/// thread, so two seeded inits need not agree.
fn answers_with(
    batching: Batching,
    weights: &tch::nn::VarStore,
) -> (Vec<Result<FrameAnswer, ApiError>>, Arc<Metrics>) {
    let metrics = Arc::new(Metrics::new());
    let registry = Arc::new(Sessions::new(
        4,
        Duration::from_secs(60),
        Arc::clone(&metrics),
    ));
    let queue = JobQueue::new(8, Arc::clone(&metrics));
    let opened = [open(&queue, &registry, "a"), open(&queue, &registry, "b")];
    let mut answers = Vec::new();
    // b's second timestep 0 must be refused; a's timestep 1 waits behind a's timestep 0.
    for (id, timestep) in [("a", 0), ("b", 0), ("a", 1), ("b", 0), ("b", 1)] {
        let (job, answer) = step(id, timestep);
        queue.push_control(job);
        answers.push(answer);
    }
    queue.close();
    let mut model = tiny_model();
    model.var_store_mut().copy(weights).unwrap();
    tiny_worker(model, batching, Arc::clone(&registry), Arc::clone(&metrics)).run(&queue);
    for o in opened {
        o.blocking_recv().unwrap().unwrap();
    }
    let answers = answers
        .into_iter()
        .map(|a| a.blocking_recv().unwrap())
        .collect();
    (answers, metrics)
}

#[test]
fn queued_timesteps_of_different_sessions_run_as_one_batch_with_the_same_answers() {
    let batching = Batching {
        max_batch: 8,
        max_delay: Duration::ZERO,
    };
    let weights = tiny_model();
    let (batched, metrics) = answers_with(batching, weights.var_store());
    let (alone, _) = answers_with(Batching::OFF, weights.var_store());
    for (i, (b, a)) in batched.iter().zip(&alone).enumerate() {
        match (b, a) {
            (Ok(b), Ok(a)) => {
                assert_eq!(b.timestep, a.timestep);
                assert_eq!(b.tracks, a.tracks, "answer {i}");
            }
            (Err(b), Err(a)) => assert_eq!(b, a),
            _ => panic!("answer {i}: batched {b:?}, alone {a:?}"),
        }
    }
    assert!(batched[3].is_err(), "a repeated timestep is refused");
    // [a0, b0], then [a1] (a's next step never joins a's own batch), then [b1].
    assert_eq!(metrics.batch_size.get_sample_count(), 3);
    assert_eq!(metrics.batch_size.get_sample_sum(), 4.0);
}

#[test]
fn a_job_whose_client_went_away_is_skipped_and_changes_nothing() {
    let metrics = Arc::new(Metrics::new());
    let registry = Arc::new(Sessions::new(
        4,
        Duration::from_secs(60),
        Arc::clone(&metrics),
    ));
    let queue = JobQueue::new(8, Arc::clone(&metrics));
    let opened = open(&queue, &registry, "s");
    let (gone, dropped) = step("s", 0);
    drop(dropped);
    queue.push_control(gone);
    let (answered, answer) = step("s", 0);
    queue.push_control(answered);
    queue.close();
    tiny_worker(
        tiny_model(),
        Batching::OFF,
        Arc::clone(&registry),
        Arc::clone(&metrics),
    )
    .run(&queue);

    opened.blocking_recv().unwrap().unwrap();
    let answer = answer.blocking_recv().unwrap();
    assert!(
        answer.is_ok(),
        "timestep 0 is still new after the skipped job: {answer:?}"
    );
    assert_eq!(
        metrics
            .rejected_requests
            .with_label_values(&["client_gone"])
            .get(),
        1
    );
    assert_eq!(registry.info("s").unwrap().frames_processed, 1);
}
