//! Trackformer's track-query training (docs/design.md §8): a previous frame run without gradient
//! gives the track queries, with false negatives dropped and false positives added; the
//! current frame is then matched in three parts.
use super::config::TrackQueryConfig;
use super::matcher::{match_queries, MatcherWeights};
use crate::model::heads::LayerOutput;
use crate::model::mcmot::ModelOutput;
use crate::model::queries::TrackQueries;
use anyhow::Result;
use rand::Rng;
use tch::{Kind, Tensor};

/// Track queries for the current frame and the identity each one carries (None = a false
/// positive, whose target is no-object).
pub struct SampledTracks {
    pub queries: TrackQueries,
    pub ids: Vec<Option<i64>>,
}

pub fn layer_predictions(layer: &LayerOutput) -> (Vec<f64>, Vec<[f64; 4]>) {
    let scores: Vec<f64> =
        Vec::try_from(layer.person_scores().detach().to_kind(Kind::Double)).expect("flat scores");
    let flat: Vec<f64> = Vec::try_from(
        layer
            .cylinders
            .detach()
            .to_kind(Kind::Double)
            .flatten(0, -1),
    )
    .expect("flat cylinders");
    let cylinders = flat.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    (scores, cylinders)
}

impl SampledTracks {
    pub fn none(d_model: i64, device: tch::Device) -> Self {
        Self {
            queries: TrackQueries::empty(d_model, device),
            ids: Vec::new(),
        }
    }
}

/// Picks the previous frame's outputs that become track queries. With `clip_gradient` their
/// embeddings keep their graph, so the next frame's loss reaches the previous frame (the
/// reference cylinders are detached either way, as in MOTR).
pub fn sample_track_queries(
    previous: &ModelOutput,
    previous_targets: &[(i64, [f64; 4])],
    matcher: &MatcherWeights,
    config: &TrackQueryConfig,
    rng: &mut impl Rng,
) -> Result<SampledTracks> {
    let (scores, cylinders) = layer_predictions(previous.last());
    let target_cylinders: Vec<[f64; 4]> = previous_targets.iter().map(|t| t.1).collect();
    let pairs = match_queries(&scores, &cylinders, &target_cylinders, matcher)?;
    let mut chosen: Vec<(usize, Option<i64>)> = Vec::new();
    for &(query, target) in &pairs {
        if rng.random::<f64>() >= config.false_negative {
            chosen.push((query, Some(previous_targets[target].0)));
        }
    }
    let mut unmatched: Vec<usize> = (0..scores.len())
        .filter(|q| pairs.iter().all(|p| p.0 != *q))
        .collect();
    unmatched.sort_by(|a, b| scores[*b].total_cmp(&scores[*a]));
    let false_positives = (0..chosen.len())
        .filter(|_| rng.random::<f64>() < config.false_positive)
        .count();
    chosen.extend(
        unmatched
            .into_iter()
            .take(false_positives)
            .map(|q| (q, None)),
    );

    let index = Tensor::from_slice(&chosen.iter().map(|c| c.0 as i64).collect::<Vec<_>>())
        .to_device(previous.embeddings.device());
    let embeddings = if config.clip_gradient {
        previous.embeddings.shallow_clone()
    } else {
        previous.embeddings.detach()
    };
    Ok(SampledTracks {
        queries: TrackQueries {
            embeddings: embeddings.index_select(0, &index),
            cylinders: previous.last().cylinders.detach().index_select(0, &index),
        },
        ids: chosen.into_iter().map(|c| c.1).collect(),
    })
}

/// The three-part matching of one layer: a track query whose id is still there gets it, one
/// whose id left gets no-object, and the other targets are Hungarian-matched to the object
/// queries. Returns the target row of every query.
pub fn assign_targets(
    layer: &LayerOutput,
    track_ids: &[Option<i64>],
    targets: &[(i64, [f64; 4])],
    matcher: &MatcherWeights,
) -> Result<Vec<Option<usize>>> {
    let (scores, cylinders) = layer_predictions(layer);
    let num_tracks = track_ids.len();
    let mut assignment: Vec<Option<usize>> = vec![None; scores.len()];
    let mut claimed = vec![false; targets.len()];
    for (query, id) in track_ids.iter().enumerate() {
        if let Some(row) = id.and_then(|id| targets.iter().position(|t| t.0 == id)) {
            assignment[query] = Some(row);
            claimed[row] = true;
        }
    }
    let free: Vec<usize> = (0..targets.len()).filter(|&g| !claimed[g]).collect();
    let free_cylinders: Vec<[f64; 4]> = free.iter().map(|&g| targets[g].1).collect();
    let pairs = match_queries(
        &scores[num_tracks..],
        &cylinders[num_tracks..],
        &free_cylinders,
        matcher,
    )?;
    for (query, target) in pairs {
        assignment[num_tracks + query] = Some(free[target]);
    }
    Ok(assignment)
}
