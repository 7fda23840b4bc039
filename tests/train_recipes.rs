//! Every shipped training recipe parses and names a model config that builds: a recipe that
//! only fails two hours into `make train-default` is a broken recipe. A heads recipe
//! (`mcmot train-heads`) parses and its heads build onto the bundled model's config, and so
//! does an appearance recipe (`mcmot train-appearance`), and a distillation recipe's student
//! (`mcmot distill`).
use mcmot::model::mcmot::Mcmot;
use mcmot::model::ModelConfig;
use mcmot::train::appearance_config::AppearanceRecipe;
use mcmot::train::distill_config::DistillRecipe;
use mcmot::train::heads_config::HeadsConfig;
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
        if let Ok(heads) = HeadsConfig::read(&path) {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
            let mut model =
                ModelConfig::from_file(&dir.join("configs/model/small-480.toml")).unwrap();
            model.bev.as_mut().unwrap().association = Some(heads.heads);
            Mcmot::new(model, tch::Device::Cpu)
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            checked.push(path.file_name().unwrap().to_string_lossy().into_owned());
            continue;
        }
        if let Ok(appearance) = AppearanceRecipe::read(&path) {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
            let mut model =
                ModelConfig::from_file(&dir.join("configs/model/small-480.toml")).unwrap();
            model.appearance = Some(appearance.head);
            Mcmot::new(model, tch::Device::Cpu)
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            checked.push(path.file_name().unwrap().to_string_lossy().into_owned());
            continue;
        }
        if let Ok(distill) = DistillRecipe::read(&path) {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
            let mut model =
                ModelConfig::from_file(&dir.join("configs/model/small-480.toml")).unwrap();
            model.backbone.kind = distill.student;
            Mcmot::new(model, tch::Device::Cpu)
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            checked.push(path.file_name().unwrap().to_string_lossy().into_owned());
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
        checked.contains(&"synth-small.toml".to_string())
            && checked.contains(&"association.toml".to_string())
            && checked.contains(&"appearance.toml".to_string())
            && checked.contains(&"distill.toml".to_string()),
        "{checked:?}"
    );
}
