//! `mcmot model-info` and `mcmot init` from the command line.
mod model_support;

use mcmot::model::checkpoint::load;
use model_support::*;
use std::process::Command;

fn mcmot(args: &[&str]) -> std::process::Output {
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(args)
        .output()
        .expect("mcmot runs");
    assert!(
        output.status.success(),
        "mcmot {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

#[test]
fn model_info_lists_names_shapes_and_the_total() {
    let config = root().join("configs/model/tiny-bev.toml");
    let output = mcmot(&[
        "model-info",
        "--config",
        config.to_str().expect("utf-8"),
        "--json",
    ]);
    let info: serde_json::Value = serde_json::from_slice(&output.stdout).expect("json");
    let parameters = info["parameters"].as_array().expect("parameters");
    let total: i64 = parameters
        .iter()
        .map(|p| {
            p["shape"]
                .as_array()
                .expect("shape")
                .iter()
                .map(|d| d.as_i64().expect("int"))
                .product::<i64>()
        })
        .sum();
    assert_eq!(info["total"].as_i64(), Some(total));
    let names: Vec<&str> = parameters
        .iter()
        .map(|p| p["name"].as_str().expect("name"))
        .collect();
    assert!(
        names.contains(&"class_embed.weight") && names.contains(&"bev.head.heatmap.bias"),
        "{names:?}"
    );
}

#[test]
fn init_writes_a_loadable_checkpoint_that_depends_only_on_the_seed() {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = root().join("configs/model/tiny-global.toml");
    let config = config.to_str().expect("utf-8");
    let paths: Vec<_> = ["a", "b", "c"]
        .iter()
        .map(|n| dir.path().join(format!("{n}.safetensors")))
        .collect();
    for (path, seed) in paths.iter().zip(["7", "7", "8"]) {
        mcmot(&[
            "init",
            "--config",
            config,
            "--out",
            path.to_str().expect("utf-8"),
            "--seed",
            seed,
        ]);
    }
    let bytes: Vec<Vec<u8>> = paths
        .iter()
        .map(|p| std::fs::read(p).expect("written"))
        .collect();
    assert_eq!(bytes[0], bytes[1], "same seed, same weights");
    assert_ne!(bytes[0], bytes[2], "another seed, other weights");
    let model = load(&paths[0], tch::Device::Cpu).expect("loads strictly");
    assert_eq!(model.config().name, "tiny-global");
}

#[test]
fn a_bad_config_fails_with_the_field_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.toml");
    let text =
        std::fs::read_to_string(root().join("configs/model/tiny-global.toml")).expect("config");
    std::fs::write(&path, text.replace("heads = 4", "heads = 3")).expect("written");
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["model-info", "--config", path.to_str().expect("utf-8")])
        .output()
        .expect("mcmot runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("`heads`") && stderr.contains("divisible"),
        "{stderr}"
    );
}
