//! DETR's Hungarian matcher (docs/design.md §8): cost = w_cls·(−p(person)) + w_L1·‖Δ cylinder‖₁ on
//! normalized cylinders, solved as a rectangular linear sum assignment (SciPy's algorithm).
use anyhow::{anyhow, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MatcherWeights {
    pub class: f64,
    pub l1: f64,
    /// Weight of the foot-point distance in normalized ground units (0 = off).
    pub ground: f64,
}

impl Default for MatcherWeights {
    fn default() -> Self {
        Self {
            class: 1.0,
            l1: 5.0,
            ground: 0.0,
        }
    }
}

/// Minimum-cost assignment of a `rows` × `cols` row-major matrix; pairs sorted by row.
pub fn linear_sum_assignment(
    rows: usize,
    cols: usize,
    cost: &[f64],
) -> Result<Vec<(usize, usize)>> {
    let (r, c) = lsap::solve(rows, cols, &cost.to_vec(), false)
        .map_err(|e| anyhow!("linear sum assignment failed: {e:?}"))?;
    Ok(r.into_iter().zip(c).collect())
}

/// Matches queries (person scores, normalized cylinders) to ground-truth cylinders;
/// returns (query, target) pairs, one per target when there are enough queries.
pub fn match_queries(
    scores: &[f64],
    cylinders: &[[f64; 4]],
    targets: &[[f64; 4]],
    weights: &MatcherWeights,
) -> Result<Vec<(usize, usize)>> {
    let (q, g) = (scores.len(), targets.len());
    let mut cost = Vec::with_capacity(q * g);
    for (score, cylinder) in scores.iter().zip(cylinders) {
        for target in targets {
            let l1: f64 = cylinder
                .iter()
                .zip(target)
                .map(|(a, b)| (a - b).abs())
                .sum();
            let ground =
                ((cylinder[0] - target[0]).powi(2) + (cylinder[1] - target[1]).powi(2)).sqrt();
            cost.push(-weights.class * score + weights.l1 * l1 + weights.ground * ground);
        }
    }
    linear_sum_assignment(q, g, &cost)
}
