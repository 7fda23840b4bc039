//! The contract generates a client that works: openapi-python-client (pinned in
//! scripts/requirements-openapi.txt, installed into .venv by `make test`) turns
//! api/openapi.yaml into a Python package, offline, and tests/openapi_client.py drives the real
//! `mcmot serve` with it: a session opened, one timestep of images posted as file parts, the
//! tracks read back as the server holds them.
mod serve_support;

use serde_json::Value;
use serve_support::{checked, client, path, repo, Fixture};
use std::path::{Path, PathBuf};
use std::process::Command;

const TOKEN: &str = "openapi-client-token";
/// The fixture's frame posted: the tiny model starts tracks on it, so the generated client
/// parses some.
const FRAME_INDEX: usize = 4;
/// The generated package's name, given to the generator and imported by the script.
const PACKAGE: &str = "mcmot_api";
/// The generator's config: no post hooks, which would run ruff (and could reach the network).
const GENERATOR_CONFIG: &str = "post_hooks: []\npackage_name_override: mcmot_api\n";

/// The venv's python, with the generator and the generated client's dependencies.
fn python() -> Command {
    let python = repo().join(".venv/bin/python");
    let probe = Command::new(&python)
        .args(["-c", "import openapi_python_client, httpx, attrs"])
        .output();
    assert!(
        probe.is_ok_and(|o| o.status.success()),
        "{} lacks openapi-python-client: run `make test`, which installs \
         scripts/requirements-openapi.txt",
        python.display()
    );
    let mut command = Command::new(python);
    command.current_dir(repo());
    command
}

/// Generates the client from api/openapi.yaml into `dir`; the package's directory.
fn generate(dir: &Path) -> PathBuf {
    let config = dir.join("generator.yaml");
    std::fs::write(&config, GENERATOR_CONFIG).unwrap();
    let package = dir.join(PACKAGE);
    let output = python()
        .args(["-m", "openapi_python_client", "generate", "--meta", "none"])
        .args(["--path", path(&repo().join("api/openapi.yaml"))])
        .args(["--config", path(&config), "--output-path", path(&package)])
        .output()
        .unwrap();
    checked("openapi-python-client generate", output);
    package
}

#[test]
fn the_generated_client_posts_a_timestep_and_reads_the_tracks_back() {
    let fixture = Fixture::new();
    let dataset = fixture.dataset();
    let package = generate(fixture.dir.path());
    // Camera parts are files: read as text, they would be sent as `str(bytes)`.
    let body_model = std::fs::read_to_string(package.join("models/post_frames_body.py")).unwrap();
    assert!(
        body_model.contains("additional_properties: dict[str, File]"),
        "the generated PostFramesBody does not take files:\n{body_model}"
    );

    let server = fixture.serve(&[("auth_tokens", TOKEN)]);
    let frame = dataset.frames[FRAME_INDEX].frame;
    let images: Vec<String> = dataset
        .cameras
        .iter()
        .enumerate()
        .map(|(c, camera)| {
            let image = dataset.image_path(frame, c).unwrap();
            format!("{}={}", camera.name, image.display())
        })
        .collect();
    let mut script = python();
    script
        .arg(repo().join("tests/openapi_client.py"))
        .args([
            "--client-dir",
            path(fixture.dir.path()),
            "--package",
            PACKAGE,
        ])
        .args([
            "--url",
            &server.url,
            "--token",
            TOKEN,
            "--scene",
            "synth-duo",
        ])
        .args(["--timestep", &frame.to_string()]);
    for image in &images {
        script.args(["--image", image]);
    }
    let printed: Value = serde_json::from_str(&checked(
        "tests/openapi_client.py",
        script.output().unwrap(),
    ))
    .unwrap();

    assert_eq!(printed["answer"]["timestep"], frame);
    let session = printed["session_id"].as_str().unwrap();
    let tracks: Value = client()
        .get(format!("{}/v1/sessions/{session}/tracks", server.url))
        .bearer_auth(TOKEN)
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(tracks["timestep"], frame, "the posted timestep was taken");
    assert!(
        !tracks["tracks"].as_array().unwrap().is_empty(),
        "the tiny model tracks someone on frame {frame}"
    );
    assert_eq!(
        printed["tracks"], tracks,
        "the generated client reads the tracks as the server holds them"
    );
    assert_eq!(
        printed["answer"]["tracks"], tracks["tracks"],
        "the answer holds the tracks after its timestep"
    );
}
