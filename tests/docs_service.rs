//! docs/service.md's table of serve config keys is the code's: every key of `ServeConfig`,
//! its `MCMOT_SERVE_*` variable and its default, and no key the code lacks.
use mcmot::serve::config::ServeConfig;
use std::collections::BTreeMap;
use std::path::Path;

const BEGIN: &str = "<!-- serve-config-keys: begin -->";
const END: &str = "<!-- serve-config-keys: end -->";
/// How the table writes a default that is no value (an `Option` that is `None`, no tokens).
const UNSET: &str = "unset";

struct DocRow {
    env: String,
    default: String,
}

/// The rows between the markers, by key: `| key | env | default | meaning |`.
fn documented_keys() -> BTreeMap<String, DocRow> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/service.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let (_, rest) = text.split_once(BEGIN).expect("the table's begin marker");
    let (table, _) = rest.split_once(END).expect("the table's end marker");
    let mut rows = BTreeMap::new();
    for line in table.lines().map(str::trim).filter(|l| l.starts_with('|')) {
        let cells: Vec<String> = line
            .trim_matches('|')
            .split('|')
            .map(|cell| cell.trim().trim_matches('`').to_owned())
            .collect();
        if cells[0] == "key" || cells[0].starts_with("---") {
            continue;
        }
        let row = DocRow {
            env: cells[1].clone(),
            default: cells[2].clone(),
        };
        assert!(
            rows.insert(cells[0].clone(), row).is_none(),
            "{} is listed twice",
            cells[0]
        );
    }
    rows
}

/// The code's defaults, written as the table writes them.
fn code_defaults() -> BTreeMap<String, String> {
    let serde_json::Value::Object(fields) = serde_json::to_value(ServeConfig::default()).unwrap()
    else {
        panic!("ServeConfig serializes to an object");
    };
    fields
        .into_iter()
        .map(|(key, value)| {
            let written = match value {
                serde_json::Value::Null => UNSET.to_owned(),
                serde_json::Value::Array(items) if items.is_empty() => UNSET.to_owned(),
                serde_json::Value::String(text) => text,
                other => other.to_string(),
            };
            (key, written)
        })
        .collect()
}

#[test]
fn the_documented_keys_are_the_configs_keys_with_its_defaults() {
    let documented = documented_keys();
    let code = code_defaults();
    let missing: Vec<_> = code
        .keys()
        .filter(|k| !documented.contains_key(*k))
        .collect();
    let extra: Vec<_> = documented
        .keys()
        .filter(|k| !code.contains_key(*k))
        .collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "docs/service.md lacks {missing:?}; the code lacks {extra:?}"
    );
    for (key, default) in &code {
        assert_eq!(&documented[key].default, default, "default of `{key}`");
    }
}

#[test]
fn each_variable_is_its_keys_and_accepts_the_documented_default() {
    let defaults = serde_json::to_value(ServeConfig::default()).unwrap();
    for (key, row) in documented_keys() {
        assert_eq!(
            row.env,
            format!("MCMOT_SERVE_{}", key.to_uppercase()),
            "variable of `{key}`"
        );
        if row.default == UNSET {
            continue;
        }
        // The documented default, written as that variable, loads and is the default.
        let config = ServeConfig::load(None, [(row.env.clone(), row.default.clone())])
            .unwrap_or_else(|err| panic!("{}={}: {err:#}", row.env, row.default));
        assert_eq!(
            serde_json::to_value(config).unwrap()[&key],
            defaults[&key],
            "{}={}",
            row.env,
            row.default
        );
    }
}
