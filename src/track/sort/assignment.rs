//! Hungarian assignment with a gate: pairs costing `GATED_COST` are never matched.
use anyhow::Result;

/// Cost of a pair beyond the gate: large enough that no gated pair is ever preferred.
pub(super) const GATED_COST: f64 = 1e6;

/// Hungarian assignment on `cost` (rows `tracks`, `cols` columns, row-major): the pairs
/// under the gate, as (track, column) indices.
pub(super) fn assign(tracks: &[usize], cols: usize, cost: Vec<f64>) -> Result<Vec<(usize, usize)>> {
    if tracks.is_empty() || cols == 0 {
        return Ok(Vec::new());
    }
    let (row_ids, col_ids) = lsap::solve(tracks.len(), cols, &cost, false)
        .map_err(|e| anyhow::anyhow!("assignment failed: {e:?}"))?;
    Ok(row_ids
        .into_iter()
        .zip(col_ids)
        .filter(|&(i, j)| cost[i * cols + j] < GATED_COST)
        .map(|(i, j)| (tracks[i], j))
        .collect())
}
