//! Helpers shared by the evaluation tests: fixture paths and comparison with the reference
//! tools' values, which the fixture script stores with NaN and infinities as strings.
use mcmot::eval::Metrics;
use serde_json::Value;
use std::path::PathBuf;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/eval")
        .join(name)
}

pub fn load_json(name: &str) -> Value {
    let text = std::fs::read_to_string(fixture(name)).expect("fixture exists");
    serde_json::from_str(&text).expect("fixture is JSON")
}

fn expected_number(value: &Value) -> f64 {
    match value {
        Value::Number(n) => n.as_f64().expect("finite"),
        Value::String(s) if s == "nan" => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        other => panic!("unexpected fixture value {other}"),
    }
}

/// Every metric the reference row holds, to 1e-6; returns the mismatches as text.
pub fn mismatches(context: &str, expected: &Value, actual: &Metrics) -> Vec<String> {
    let row = expected.as_object().expect("a row is an object");
    let mut wrong = Vec::new();
    for (name, value) in row {
        let want = expected_number(value);
        let got = actual
            .value(name)
            .unwrap_or_else(|| panic!("mcmot has no metric `{name}`"));
        let same = if want.is_nan() {
            got.is_nan()
        } else if want.is_infinite() {
            got == want
        } else {
            (got - want).abs() <= 1e-6
        };
        if !same {
            wrong.push(format!("{context}: {name} expected {want}, got {got}"));
        }
    }
    wrong
}
