//! The matcher's assignment equals scipy.optimize.linear_sum_assignment
//! (fixtures from scripts/matcher_fixtures.py).
use mcmot::train::matcher::{linear_sum_assignment, match_queries, MatcherWeights};
use serde::Deserialize;

#[derive(Deserialize)]
struct Case {
    rows: usize,
    cols: usize,
    cost: Vec<f64>,
    row_ind: Vec<usize>,
    col_ind: Vec<usize>,
    total: f64,
}

#[test]
fn assignment_equals_scipy_on_rectangular_matrices() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/train/scipy_lsa.json"
    );
    let cases: Vec<Case> = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert!(cases.len() >= 100);
    for (i, case) in cases.iter().enumerate() {
        let pairs = linear_sum_assignment(case.rows, case.cols, &case.cost).unwrap();
        let total: f64 = pairs
            .iter()
            .map(|&(r, c)| case.cost[r * case.cols + c])
            .sum();
        assert!(
            (total - case.total).abs() < 1e-9,
            "case {i}: total {total} vs SciPy {}",
            case.total
        );
        assert_eq!(pairs.len(), case.rows.min(case.cols), "case {i}");
        // Integer-cost cases have ties, where any optimal assignment is right; the others are unique.
        if i % 5 != 0 {
            let expected: Vec<(usize, usize)> = case
                .row_ind
                .iter()
                .copied()
                .zip(case.col_ind.iter().copied())
                .collect();
            assert_eq!(pairs, expected, "case {i}");
        }
    }
}

#[test]
fn queries_match_their_nearest_confident_targets() {
    let scores = [0.9, 0.1, 0.8];
    let cylinders = [
        [0.1, 0.1, 0.5, 0.5],
        [0.5, 0.5, 0.5, 0.5],
        [0.9, 0.9, 0.5, 0.5],
    ];
    let targets = [[0.88, 0.9, 0.5, 0.5], [0.12, 0.1, 0.5, 0.5]];
    let pairs = match_queries(&scores, &cylinders, &targets, &MatcherWeights::default()).unwrap();
    assert_eq!(pairs, [(0, 1), (2, 0)]);
    assert!(
        match_queries(&scores, &cylinders, &[], &MatcherWeights::default())
            .unwrap()
            .is_empty()
    );
}
