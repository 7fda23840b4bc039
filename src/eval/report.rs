//! Human-readable tables and machine-readable JSON of the same metrics.
use super::scores::Metrics;
use serde_json::{Map, Value};

/// The metrics as a JSON object keyed by lower-case names; ratios are fractions, and a ratio
/// the tool leaves undefined (0/0) is `null`.
pub fn metrics_json(metrics: &Metrics) -> Map<String, Value> {
    Metrics::NAMES
        .iter()
        .map(|&name| {
            let value = metrics.value(name).expect("every listed name has a value");
            let json = serde_json::Number::from_f64(value).map_or(Value::Null, |n| {
                if value.fract() == 0.0 && is_count(name) {
                    Value::from(value as u64)
                } else {
                    Value::Number(n)
                }
            });
            (name.to_owned(), json)
        })
        .collect()
}

fn is_count(name: &str) -> bool {
    matches!(
        name,
        "mt" | "pt" | "ml" | "fp" | "fn" | "idsw" | "frag" | "idtp" | "idfp" | "idfn"
    ) || name.starts_with("num_")
}

/// How the MOTP column reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotpColumn {
    /// The tool's own value (mean distance or mean IoU).
    Raw,
    /// A fraction printed in percent: the caller has put the papers' MOTP (e.g. 1 − d̄ /
    /// threshold on the ground plane) in place of the tool's own.
    Percent,
}

const COLUMNS: [(&str, &str); 18] = [
    ("IDF1", "idf1"),
    ("IDP", "idp"),
    ("IDR", "idr"),
    ("Rcll", "recall"),
    ("Prcn", "precision"),
    ("GT", "num_unique_objects"),
    ("MT", "mt"),
    ("PT", "pt"),
    ("ML", "ml"),
    ("FP", "fp"),
    ("FN", "fn"),
    ("IDs", "idsw"),
    ("FM", "frag"),
    ("MOTA", "mota"),
    ("MOTP", "motp"),
    ("HOTA", "hota"),
    ("DetA", "deta"),
    ("AssA", "assa"),
];

/// A table with one row per `(label, metrics, motp column)`: ratios in percent, one decimal.
pub fn render_table(rows: &[(String, Metrics, MotpColumn)]) -> String {
    let label_width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0).max(5);
    let mut out = format!("{:<label_width$}", "");
    for (title, _) in COLUMNS {
        out += &format!(" {title:>7}");
    }
    out.push('\n');
    for (label, metrics, motp) in rows {
        out += &format!("{label:<label_width$}");
        for (_, name) in COLUMNS {
            let value = metrics.value(name).expect("every column is a metric");
            let cell = match (name, motp) {
                ("motp", MotpColumn::Raw) => format!("{value:.3}"),
                ("motp", MotpColumn::Percent) => percent(value),
                _ if is_count(name) => format!("{value}"),
                _ => percent(value),
            };
            out += &format!(" {cell:>7}");
        }
        out.push('\n');
    }
    out
}

/// A fraction in percent with one decimal; `-` where it is undefined.
pub fn percent(fraction: f64) -> String {
    if fraction.is_finite() {
        format!("{:.1}%", fraction * 100.0)
    } else {
        "-".to_owned()
    }
}
