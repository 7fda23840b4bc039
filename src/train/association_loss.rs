//! The losses of the association heads (docs/training.md): the motion head's L1 at the
//! people of a step against their offsets to an earlier step (TrackTacular), and the
//! embedding's supervised contrastive term across two renders and times plus a cosine
//! classifier over the training identities (EarlyBird).
use crate::model::association_maps::normalize;
use crate::model::bev::BevGrid;
use crate::model::bev_decoder::sample_memory;
use std::collections::HashMap;
use tch::{Kind, Reduction, Tensor};

/// A step's people: (id, normalized (x, y, h, r)).
pub type Targets = [(i64, [f64; 4])];

/// The motion head's targets: for each person of `current` also in `previous`, their
/// normalized position now, [N, 2], and the offset to their position then in cells, [N, 2].
pub fn motion_targets(current: &Targets, previous: &Targets, grid: &BevGrid) -> (Tensor, Tensor) {
    let before: HashMap<i64, [f64; 4]> = previous.iter().copied().collect();
    let (mut points, mut offsets) = (Vec::new(), Vec::new());
    let cells = [
        grid.area.width() / grid.cell_size,
        grid.area.depth() / grid.cell_size,
    ];
    for (id, now) in current {
        let Some(then) = before.get(id) else { continue };
        points.extend([now[0] as f32, now[1] as f32]);
        offsets.extend([
            ((then[0] - now[0]) * cells[0]) as f32,
            ((then[1] - now[1]) * cells[1]) as f32,
        ]);
    }
    let n = points.len() as i64 / 2;
    (
        Tensor::from_slice(&points).view([n, 2]),
        Tensor::from_slice(&offsets).view([n, 2]),
    )
}

/// Mean L1 of the motion map [2, rows, columns] at `points` against `offsets` (cells);
/// `None` when no person is in both steps.
pub fn motion_loss(
    motion: &Tensor,
    grid: &BevGrid,
    points: &Tensor,
    offsets: &Tensor,
) -> Option<Tensor> {
    if points.size()[0] == 0 {
        return None;
    }
    let device = motion.device();
    let predicted = sample_memory(&motion.unsqueeze(0), grid, &points.to_device(device));
    Some(predicted.l1_loss(&offsets.to_device(device), Reduction::Mean))
}

/// The embedding map [E, rows, columns] at the people's positions, unit length, [N, E].
pub fn embeddings_at(embedding: &Tensor, grid: &BevGrid, people: &Targets) -> Tensor {
    let points: Vec<f32> = people
        .iter()
        .flat_map(|(_, t)| [t[0] as f32, t[1] as f32])
        .collect();
    let points = Tensor::from_slice(&points)
        .view([people.len() as i64, 2])
        .to_device(embedding.device());
    normalize(&sample_memory(&embedding.unsqueeze(0), grid, &points))
}

/// Supervised contrastive loss (InfoNCE, both ways) between unit embeddings `a` [N, E] of
/// people `ids_a` and `b` [M, E] of `ids_b`: each person in both is pulled to their own
/// embedding in the other set and pushed from everyone else's. `None` with fewer than two
/// people in both.
pub fn contrastive_loss(
    a: &Tensor,
    ids_a: &[i64],
    b: &Tensor,
    ids_b: &[i64],
    temperature: f64,
) -> Option<Tensor> {
    let pairs: Vec<(i64, i64)> = ids_a
        .iter()
        .enumerate()
        .filter_map(|(i, id)| Some((i as i64, ids_b.iter().position(|j| j == id)? as i64)))
        .collect();
    if pairs.len() < 2 {
        return None;
    }
    let device = a.device();
    let rows = Tensor::from_slice(&pairs.iter().map(|p| p.0).collect::<Vec<_>>()).to_device(device);
    let columns =
        Tensor::from_slice(&pairs.iter().map(|p| p.1).collect::<Vec<_>>()).to_device(device);
    let logits = a.matmul(&b.transpose(0, 1)) / temperature;
    let forward = logits
        .index_select(0, &rows)
        .cross_entropy_for_logits(&columns);
    let backward = logits
        .transpose(0, 1)
        .index_select(0, &columns)
        .cross_entropy_for_logits(&rows);
    Some((forward + backward) * 0.5)
}

/// Cross-entropy of a cosine classifier: unit embeddings [N, E] against the rows of
/// `weights` [K, E] (normalized here), scaled by `scale`, for identity classes [N].
pub fn identity_loss(embeddings: &Tensor, classes: &[i64], weights: &Tensor, scale: f64) -> Tensor {
    let logits = embeddings.matmul(&normalize(weights).transpose(0, 1)) * scale;
    let classes = Tensor::from_slice(classes).to_device(embeddings.device());
    logits
        .to_kind(Kind::Float)
        .cross_entropy_for_logits(&classes)
}

/// Supervised contrastive loss (Khosla et al., 2020) over unit embeddings [N, E] of `labels`
/// [N] (i64): each embedding is pulled to every other of its label and pushed from the rest,
/// at `temperature`. The mean over the embeddings that have another of their label; `None`
/// when none has.
pub fn supervised_contrastive(
    embeddings: &Tensor,
    labels: &Tensor,
    temperature: f64,
) -> Option<Tensor> {
    let n = embeddings.size()[0];
    let device = embeddings.device();
    let itself = Tensor::eye(n, (Kind::Bool, device));
    let similarity = (embeddings.mm(&embeddings.tr()) / temperature).masked_fill(&itself, -1e9);
    let log_prob = &similarity - similarity.logsumexp([1], true);
    let positive = labels
        .unsqueeze(1)
        .eq_tensor(&labels.unsqueeze(0))
        .logical_and(&itself.logical_not())
        .to_kind(Kind::Float);
    let count = positive.sum_dim_intlist([1].as_slice(), false, Kind::Float);
    let anchors = count.gt(0.0);
    if anchors.sum(Kind::Int64).int64_value(&[]) == 0 {
        return None;
    }
    let per_anchor = -(log_prob * positive).sum_dim_intlist([1].as_slice(), false, Kind::Float)
        / count.clamp_min(1.0);
    Some(per_anchor.masked_select(&anchors).mean(Kind::Float))
}
