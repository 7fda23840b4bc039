//! Every shipped training recipe parses and names a model config that builds: a recipe that
//! only fails two hours into `make train-default` is a broken recipe.
use mcmot::model::mcmot::Mcmot;
use mcmot::train::TrainConfig;
use std::path::Path;

#[test]
fn every_recipe_in_configs_train_names_a_buildable_model() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/train");
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let recipe =
            TrainConfig::read(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        let model = recipe
            .model_config()
            .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        Mcmot::new(model, tch::Device::Cpu).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        checked.push(path.file_name().unwrap().to_string_lossy().into_owned());
    }
    checked.sort();
    assert!(
        checked.contains(&"synth-small.toml".to_string()),
        "{checked:?}"
    );
}
