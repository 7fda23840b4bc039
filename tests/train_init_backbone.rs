//! torchvision import: a randomly initialised torchvision resnet18 (statistics and affine terms
//! randomized too), converted by scripts/convert_torchvision.py, starts `mcmot train
//! --init-backbone`; the run lists what it loaded, ignored and left, and its checkpoint holds
//! exactly torchvision's tensors (the backbone trains at learning rate 0 with frozen batch norm,
//! so the one step changes nothing there). A backbone of another width is refused by name, and
//! an unconverted .pth with the way to convert it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> PathBuf {
    repo().join(".venv/bin/python")
}

fn succeeded(output: Output) -> String {
    let (stdout, stderr) = (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr),
    );
    assert!(output.status.success(), "{stdout}\n{stderr}");
    stdout
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A model config like tiny-train's with a ResNet-18 backbone at `c3` (layer1 to layer3 and a
/// neck), so torchvision's layer4 is not built.
fn resnet_model(dir: &Path, width: u32) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("configs/model/tiny-train.toml")).unwrap();
    let (head, rest) = text.split_once("[backbone]").unwrap();
    let (_, tail) = rest.split_once("\n\n").unwrap();
    let backbone = format!(
        "[backbone]\nkind = \"resnet18\"\noutput = \"c3\"\nneck_channels = 16\n\
         frozen_batch_norm = true\nresnet_width = {width}\n\n"
    );
    let file = dir.join(format!("resnet18-{width}.toml"));
    std::fs::write(&file, format!("{head}{backbone}{tail}")).unwrap();
    file
}

/// One step of one sample, the backbone at learning rate 0, validated once on the training
/// frames at one threshold.
fn recipe(dir: &Path, model: &Path) -> PathBuf {
    let text = format!(
        "model = {:?}\nsteps = 1\nbatch = 1\nseed = 1\nvalidate_every = 1\n\
         validation_split = \"train\"\ndet_thresh_candidates = [0.5]\n\n[optimizer]\n\
         lr_backbone = 0.0\n",
        path(model)
    );
    let file = dir.join("recipe.toml");
    std::fs::write(&file, text).unwrap();
    file
}

const TORCHVISION_RESNET18: &str = r#"
import sys, torch, torchvision
torch.manual_seed(0)
model = torchvision.models.resnet18(weights=None)
with torch.no_grad():
    for name, module in model.named_modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.weight.uniform_(0.5, 1.5)
            module.bias.uniform_(-0.5, 0.5)
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.5, 2.0)
torch.save(model.state_dict(), sys.argv[1])
"#;

/// Compares every tensor of the checkpoint's backbone body with torchvision's; prints the count.
const SAME_AS_TORCHVISION: &str = r#"
import sys, torch
from safetensors.torch import load_file
state = torch.load(sys.argv[1], weights_only=True)
trained = load_file(sys.argv[2])
body = {k[len("backbone.0.body."):]: v for k, v in trained.items() if k.startswith("backbone.0.body.")}
for name, tensor in body.items():
    assert torch.equal(tensor, state[name].float()), name
print(len(body), sorted({k.split(".")[0] for k in body}))
"#;

#[test]
fn a_torchvision_resnet18_starts_the_backbone_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    succeeded(
        Command::new(env!("CARGO_BIN_EXE_mcmot"))
            .args(["synth", "--frames", "4", "--people", "2", "--seed", "3"])
            .args(["--cameras", "C1,C5", "--width", "192", "--height", "108"])
            .args(["--out", path(&data)])
            .output()
            .unwrap(),
    );
    let pth = dir.path().join("resnet18.pth");
    succeeded(
        Command::new(python())
            .args(["-c", TORCHVISION_RESNET18, path(&pth)])
            .output()
            .unwrap(),
    );
    let converted = dir.path().join("resnet18.safetensors");
    let printed = succeeded(
        Command::new(python())
            .arg(repo().join("scripts/convert_torchvision.py"))
            .args([path(&pth), path(&converted)])
            .output()
            .unwrap(),
    );
    // resnet18: 20 convs and 20 batch norms of 4 tensors (100 tensors); fc's weight and bias
    // and the 20 counters are dropped.
    assert!(
        printed.contains("100 tensors") && printed.contains("dropped 22"),
        "{printed}"
    );

    let model = resnet_model(dir.path(), 64);
    let run = dir.path().join("run");
    let printed = succeeded(
        Command::new(env!("CARGO_BIN_EXE_mcmot"))
            .args(["train", "--config", path(&recipe(dir.path(), &model))])
            .args([
                "--data",
                path(&data),
                "--out",
                path(&run),
                "--device",
                "cpu",
            ])
            .args(["--init-backbone", path(&converted)])
            .output()
            .unwrap(),
    );
    // layer1..3 and the stem are loaded, layer4 (not built for c3) is ignored, and every other
    // tensor of the model is listed as left as initialized.
    let count = |title: &str| -> usize {
        let line = printed
            .lines()
            .find(|l| l.starts_with(title))
            .unwrap_or_else(|| panic!("no `{title}` in:\n{printed}"));
        line[title.len() + 2..line.find(')').unwrap()]
            .parse()
            .unwrap()
    };
    let layer4 = 5 + 5 * 4; // four convs in two blocks and a downsample, each with its BN
    assert_eq!(count("ignored, not built by this model config"), layer4);
    assert_eq!(count("loaded"), 100 - layer4);
    assert!(count("left as initialized") > 0);
    assert!(
        printed.contains("  backbone.0.body.layer3.1.bn2.running_var\n"),
        "{printed}"
    );
    assert!(printed.contains("  backbone.0.body.layer4.0.downsample.0.weight\n"));

    let compared = succeeded(
        Command::new(python())
            .args(["-c", SAME_AS_TORCHVISION, path(&pth)])
            .arg(run.join("latest.safetensors"))
            .output()
            .unwrap(),
    );
    assert_eq!(
        compared.trim(),
        format!(
            "{} ['bn1', 'conv1', 'layer1', 'layer2', 'layer3']",
            100 - layer4
        )
    );

    // A narrower ResNet cannot take these weights: refused before training, by tensor name.
    let narrow = resnet_model(dir.path(), 32);
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["train", "--config", path(&recipe(dir.path(), &narrow))])
        .args([
            "--data",
            path(&data),
            "--out",
            path(&dir.path().join("narrow")),
        ])
        .args(["--device", "cpu", "--init-backbone", path(&converted)])
        .output()
        .unwrap();
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{message}");
    assert!(
        message.contains("`backbone.0.body.") && message.contains("has shape"),
        "{message}"
    );

    // The unconverted .pth is refused with the way to convert it.
    let output = Command::new(env!("CARGO_BIN_EXE_mcmot"))
        .args(["train", "--config", path(&recipe(dir.path(), &model))])
        .args([
            "--data",
            path(&data),
            "--out",
            path(&dir.path().join("pth")),
        ])
        .args(["--device", "cpu", "--init-backbone", path(&pth)])
        .output()
        .unwrap();
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{message}");
    assert!(message.contains("convert_torchvision.py"), "{message}");
}
