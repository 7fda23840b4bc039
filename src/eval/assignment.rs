//! Linear sum assignment as both reference tools call it. Both use SciPy's
//! `linear_sum_assignment` (Crouse's shortest augmenting path), whose tie-breaking decides
//! which of several optimal matchings wins; the `lsap` crate is a line-by-line port of it, so
//! ties resolve exactly as they do in Python.
use super::matrix::Matrix;

/// Minimum-cost assignment over a finite cost matrix: `(row, col)` pairs, sorted by row,
/// `min(rows, cols)` of them. Costs must be finite (TrackEval passes only finite costs).
pub fn min_cost_assignment(costs: &Matrix) -> Vec<(usize, usize)> {
    if costs.is_empty() {
        return Vec::new();
    }
    let (rows, cols) = lsap::solve(costs.rows(), costs.cols(), &costs.values().to_vec(), false)
        .expect("a finite cost matrix always has a full assignment");
    rows.into_iter().zip(cols).collect()
}

/// py-motmetrics' `linear_sum_assignment` with the SciPy solver: non-finite entries are
/// forbidden pairs. They are replaced by a cost so large that the solver first maximizes the
/// number of allowed pairs and only then minimizes their total cost (`add_expensive_edges`),
/// and any forbidden pair the solver had to use is dropped (`_exclude_missing_edges`).
pub fn motmetrics_assignment(costs: &Matrix) -> Vec<(usize, usize)> {
    if costs.is_empty() {
        return Vec::new();
    }
    let finite = with_expensive_edges(costs);
    min_cost_assignment(&finite)
        .into_iter()
        .filter(|&(r, c)| costs.get(r, c).is_finite())
        .collect()
}

/// `motmetrics.lap.add_expensive_edges`, with its exact constant `2·r·c + 1`, where
/// `c = max|finite cost| + 1` and `r = min(rows, cols)`: one forbidden pair then always costs
/// more than any assignment of allowed pairs could save.
fn with_expensive_edges(costs: &Matrix) -> Matrix {
    let largest = costs
        .values()
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| v.abs())
        .fold(None, |acc: Option<f64>, v| {
            Some(acc.map_or(v, |a| a.max(v)))
        });
    match largest {
        None => Matrix::filled(costs.rows(), costs.cols(), 0.0),
        Some(largest) => {
            let c = largest + 1.0;
            let r = costs.rows().min(costs.cols()) as f64;
            let forbidden = 2.0 * r * c + 1.0;
            costs.map(|v| if v.is_finite() { v } else { forbidden })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefers_more_pairs_over_lower_cost() {
        // Pairing (0,0) alone costs 0.1, but (0,1)+(1,0) gives two pairs.
        let costs = Matrix::from_fn(2, 2, |r, c| match (r, c) {
            (0, 0) => 0.1,
            (0, 1) => 0.4,
            (1, 0) => 0.4,
            _ => f64::NAN,
        });
        assert_eq!(motmetrics_assignment(&costs), vec![(0, 1), (1, 0)]);
    }

    #[test]
    fn drops_forbidden_pairs_and_handles_all_forbidden() {
        let costs = Matrix::from_fn(2, 3, |r, c| if (r, c) == (1, 2) { 0.3 } else { f64::NAN });
        assert_eq!(motmetrics_assignment(&costs), vec![(1, 2)]);
        let none = Matrix::filled(2, 2, f64::NAN);
        assert!(motmetrics_assignment(&none).is_empty());
    }

    #[test]
    fn constant_costs_give_the_identity_like_scipy() {
        let costs = Matrix::filled(3, 3, 1.0);
        assert_eq!(min_cost_assignment(&costs), vec![(0, 0), (1, 1), (2, 2)]);
    }

    #[test]
    fn tall_matrices_return_pairs_sorted_by_row() {
        let costs = Matrix::from_fn(3, 2, |r, c| (r as f64 - c as f64).abs());
        assert_eq!(min_cost_assignment(&costs), vec![(0, 0), (1, 1)]);
    }
}
