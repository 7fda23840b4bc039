//! deploy/ (Kubernetes manifests, the Envoy router), the Dockerfiles and .dockerignore, checked
//! offline: kubernetes-validate (its bundled schemas, strict), the router's config against
//! Envoy's API (envoy-data-plane), hadolint, and the invariants the server relies on. The Python
//! tools come from scripts/requirements-deploy.txt, which `make test` installs in .venv.
use mcmot::serve::config::ServeConfig;
use mcmot::serve::session_key::new_session_id;
use serde::Deserialize;
use serde_yaml::Value;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn venv_tool(name: &str) -> PathBuf {
    let path = root().join(".venv/bin").join(name);
    assert!(
        path.exists(),
        "{} is missing: `make test` installs scripts/requirements-deploy.txt into .venv",
        path.display()
    );
    path
}

fn run(mut command: Command, stdin: &str) -> Output {
    let mut child = command
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

fn manifest_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("deploy"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    assert!(files.len() >= 2, "{files:?}");
    files
}

/// Every object of every manifest.
fn objects() -> Vec<Value> {
    let mut all = Vec::new();
    for file in manifest_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        for document in serde_yaml::Deserializer::from_str(&text) {
            let value = Value::deserialize(document).unwrap();
            if !value.is_null() {
                all.push(value);
            }
        }
    }
    all
}

fn object<'a>(all: &'a [Value], kind: &str, name: &str) -> &'a Value {
    all.iter()
        .find(|o| o["kind"] == kind && o["metadata"]["name"] == name)
        .unwrap_or_else(|| panic!("no {kind} {name} in deploy/"))
}

fn of_kind<'a>(all: &'a [Value], kind: &'a str) -> impl Iterator<Item = &'a Value> {
    all.iter().filter(move |o| o["kind"] == kind)
}

fn str_of(value: &Value) -> &str {
    value
        .as_str()
        .unwrap_or_else(|| panic!("not a string: {value:?}"))
}

fn list(value: &Value) -> &[Value] {
    value.as_sequence().map_or(&[], |s| s.as_slice())
}

fn container<'a>(deployment: &'a Value, name: &str) -> &'a Value {
    list(&deployment["spec"]["template"]["spec"]["containers"])
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no container {name}"))
}

/// The container's literal variables (valueFrom ones have no value to check here).
fn env_of(container: &Value) -> Vec<(String, String)> {
    list(&container["env"])
        .iter()
        .filter(|e| e["value"].is_string())
        .map(|e| {
            (
                str_of(&e["name"]).to_owned(),
                str_of(&e["value"]).to_owned(),
            )
        })
        .collect()
}

/// What the kubelet would inject for `service` if service links were on.
fn service_link_variables(service: &Value) -> Vec<(String, String)> {
    let name = str_of(&service["metadata"]["name"])
        .to_uppercase()
        .replace('-', "_");
    let mut vars = vec![
        (format!("{name}_SERVICE_HOST"), "10.0.0.10".to_owned()),
        (format!("{name}_PORT"), "tcp://10.0.0.10:80".to_owned()),
    ];
    for port in list(&service["spec"]["ports"]) {
        let number = port["port"].as_u64().unwrap();
        vars.push((format!("{name}_SERVICE_PORT"), number.to_string()));
        if let Some(port_name) = port["name"].as_str() {
            let port_name = port_name.to_uppercase().replace('-', "_");
            vars.push((
                format!("{name}_SERVICE_PORT_{port_name}"),
                number.to_string(),
            ));
        }
        let prefix = format!("{name}_PORT_{number}_TCP");
        vars.push((prefix.clone(), format!("tcp://10.0.0.10:{number}")));
        vars.push((format!("{prefix}_PROTO"), "tcp".to_owned()));
        vars.push((format!("{prefix}_PORT"), number.to_string()));
        vars.push((format!("{prefix}_ADDR"), "10.0.0.10".to_owned()));
    }
    vars
}

fn serve_config(env: Vec<(String, String)>) -> anyhow::Result<ServeConfig> {
    ServeConfig::load(Some(&root().join("configs/serve.toml")), env)
}

fn envoy_config(all: &[Value]) -> Value {
    let config_map = object(all, "ConfigMap", "mcmot-router");
    serde_yaml::from_str(str_of(&config_map["data"]["envoy.yaml"])).unwrap()
}

/// Seconds a preStop hook waits: `exec: sleep N` or the kubelet's own `sleep` action.
fn pre_stop_seconds(container: &Value) -> u64 {
    let pre_stop = &container["lifecycle"]["preStop"];
    if let Some(seconds) = pre_stop["sleep"]["seconds"].as_u64() {
        return seconds;
    }
    let command: Vec<&str> = list(&pre_stop["exec"]["command"])
        .iter()
        .map(str_of)
        .collect();
    match command.as_slice() {
        ["sleep", seconds] => seconds.parse().unwrap(),
        other => panic!("preStop is not a plain sleep: {other:?}"),
    }
}

#[test]
fn manifests_pass_kubernetes_validate_strict() {
    let python = venv_tool("python");
    let files = manifest_files();
    // The bundled newest schemas and an older cluster's.
    for version in ["1.37.0", "1.30.0"] {
        let mut command = Command::new(&python);
        command
            .args([
                "-m",
                "kubernetes_validate",
                "--strict",
                "--quiet",
                "-k",
                version,
            ])
            .args(&files);
        let output = run(command, "");
        assert!(output.status.success(), "{version}:\n{}", text(&output));
    }
    // Strict really rejects what Kubernetes would silently drop: a misspelt probe.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.yaml");
    let good = std::fs::read_to_string(root().join("deploy/mcmot.yaml")).unwrap();
    std::fs::write(&bad, good.replace("livenessProbe:", "livenesProbe:")).unwrap();
    let mut command = Command::new(&python);
    command.args(["-m", "kubernetes_validate", "--strict", "--quiet"]);
    command.arg(&bad);
    let output = run(command, "");
    assert!(!output.status.success());
    assert!(text(&output).contains("livenesProbe"), "{}", text(&output));
}

/// Parses the router's config as Envoy's Bootstrap message: every field name, enum value and
/// typed_config (by its @type) must exist in Envoy's API.
const ENVOY_CHECK: &str = r#"
import importlib, sys, yaml
from envoy_data_plane.envoy.config.bootstrap.v3 import Bootstrap
config = yaml.safe_load(sys.stdin)
def register(node):
    if isinstance(node, dict):
        if "@type" in node:
            name = node["@type"].split("/", 1)[1].rsplit(".", 1)[0]
            importlib.import_module("envoy_data_plane." + name)
        for value in node.values():
            register(value)
    elif isinstance(node, list):
        for value in node:
            register(value)
register(config)
Bootstrap.from_dict(config)
"#;

#[test]
fn router_config_is_valid_envoy() {
    let all = objects();
    let config = str_of(&object(&all, "ConfigMap", "mcmot-router")["data"]["envoy.yaml"]);
    let python = venv_tool("python");
    let check = |yaml: &str| {
        let mut command = Command::new(&python);
        command.args(["-c", ENVOY_CHECK]);
        run(command, yaml)
    };
    let output = check(config);
    assert!(output.status.success(), "{}", text(&output));
    // A misspelt field deep inside a typed_config is caught.
    let typo = config.replace("pass_through_mode", "pass_through_mod");
    assert_ne!(typo, config);
    let output = check(&typo);
    assert!(!output.status.success());
    assert!(
        text(&output).contains("pass_through_mod"),
        "{}",
        text(&output)
    );
}

/// Envoy's first-match route selection and header hash policies (with regex_rewrite), replayed
/// with Python's re (the same syntax as RE2 for these patterns) on request paths.
const ROUTE_REPLAY: &str = r#"
import json, re, sys
routes, paths = json.load(sys.stdin)
answers = []
for path in paths:
    bare = path.split("?", 1)[0]
    for route in routes:
        match = route["match"]
        if "path" in match:
            hit = bare == match["path"]
        elif "prefix" in match:
            hit = bare.startswith(match["prefix"])
        elif "safe_regex" in match:
            hit = re.fullmatch(match["safe_regex"]["regex"], bare) is not None
        else:
            sys.exit("unknown route match: %r" % match)
        if hit:
            break
    else:
        sys.exit("no route for " + path)
    keys = []
    for policy in route["route"].get("hash_policy", []):
        header = policy["header"]
        # Only the pseudo-header :path is on these requests.
        if header["header_name"] != ":path":
            continue
        value = path
        rewrite = header.get("regex_rewrite")
        if rewrite:
            value = re.sub(rewrite["pattern"]["regex"], rewrite["substitution"], value)
        keys.append(value)
    answers.append([route["name"], route["route"]["cluster"], "".join(keys) or None])
print(json.dumps(answers))
"#;

#[test]
fn router_pins_each_session_by_its_id_over_the_headless_service() {
    let all = objects();
    let envoy = envoy_config(&all);
    let resources = &envoy["static_resources"];
    let hcm = &resources["listeners"][0]["filter_chains"][0]["filters"][0]["typed_config"];
    let routes = &hcm["route_config"]["virtual_hosts"][0]["routes"];

    let id = new_session_id();
    let other = new_session_id();
    let paths = [
        format!("/v1/sessions/{id}/frames"),
        format!("/v1/sessions/{id}/tracks?since=3"),
        format!("/v1/sessions/{id}"),
        format!("/v1/sessions/{other}/frames"),
        "/v1/sessions".to_owned(),
        "/v1/sessions/restore".to_owned(),
        "/healthz".to_owned(),
        "/readyz".to_owned(),
        "/metrics".to_owned(),
    ];
    let input = serde_json::to_string(&(serde_json::to_value(routes).unwrap(), &paths)).unwrap();
    let mut command = Command::new(venv_tool("python"));
    command.args(["-c", ROUTE_REPLAY]);
    let output = run(command, &input);
    assert!(output.status.success(), "{}", text(&output));
    let answers: Vec<(String, String, Option<String>)> =
        serde_json::from_slice(&output.stdout).unwrap();
    let routed: Vec<(&str, Option<&str>)> = answers
        .iter()
        .map(|(route, _, key)| (route.as_str(), key.as_deref()))
        .collect();
    // Every request about one session hashes on exactly its id, whatever the rest of the path.
    for (path, answer) in paths.iter().zip(&routed).take(3) {
        assert_eq!(*answer, ("session", Some(id.as_str())), "{path}");
    }
    assert_eq!(routed[3], ("session", Some(other.as_str())));
    // Creation, restore (hashed on its header, not on the word "restore") and the operations
    // endpoints carry no id in the path.
    assert_eq!(routed[4], ("other", None));
    assert_eq!(routed[5], ("session-restore", None));
    for (path, answer) in paths.iter().zip(&routed).skip(6) {
        assert_eq!(*answer, ("other", None), "{path}");
    }
    let restore = list(routes)
        .iter()
        .find(|r| r["name"] == "session-restore")
        .unwrap();
    assert_eq!(
        restore["route"]["hash_policy"][0]["header"]["header_name"],
        "x-mcmot-session-id"
    );

    // The one cluster every route uses: consistent hashing over the pods of the headless
    // Service, health-checked on /readyz, with no panic routing to unhealthy replicas.
    assert!(answers.iter().all(|a| a.1 == "mcmot"), "{answers:?}");
    let clusters = list(&resources["clusters"]);
    assert_eq!(clusters.len(), 1);
    let cluster = &clusters[0];
    assert_eq!(cluster["name"], "mcmot");
    assert!(
        ["RING_HASH", "MAGLEV"].contains(&str_of(&cluster["lb_policy"])),
        "{:?}",
        cluster["lb_policy"]
    );
    assert_eq!(cluster["type"], "STRICT_DNS");
    assert_eq!(
        cluster["health_checks"][0]["http_health_check"]["path"],
        "/readyz"
    );
    assert_eq!(
        cluster["common_lb_config"]["healthy_panic_threshold"]["value"]
            .as_f64()
            .unwrap(),
        0.0
    );
    let upstream = &cluster["load_assignment"]["endpoints"][0]["lb_endpoints"][0]["endpoint"]
        ["address"]["socket_address"];
    let service = object(&all, "Service", str_of(&upstream["address"]));
    assert_eq!(
        service["spec"]["clusterIP"], "None",
        "a ClusterIP undoes the hashing"
    );
    assert_eq!(service["spec"]["ports"][0]["port"], upstream["port_value"]);
    let server = object(&all, "Deployment", "mcmot");
    let pod_labels = &server["spec"]["template"]["metadata"]["labels"];
    for (key, value) in service["spec"]["selector"].as_mapping().unwrap() {
        assert_eq!(&pod_labels[key.as_str().unwrap()], value);
    }

    // The router's Service reaches Envoy's listener.
    let router = object(&all, "Deployment", "mcmot-router");
    let listener_port = &resources["listeners"][0]["address"]["socket_address"]["port_value"];
    let envoy_port = list(&container(router, "envoy")["ports"])
        .iter()
        .find(|p| p["name"] == "http")
        .unwrap();
    assert_eq!(&envoy_port["containerPort"], listener_port);
    let router_service = object(&all, "Service", "mcmot-router");
    assert_eq!(router_service["spec"]["ports"][0]["targetPort"], "http");
}

#[test]
fn server_starts_with_the_deployment_environment_and_no_service_looks_like_config() {
    let all = objects();
    let server = container(object(&all, "Deployment", "mcmot"), "mcmot");
    let env = env_of(server);
    let mut links = Vec::new();
    for service in of_kind(&all, "Service") {
        let name = str_of(&service["metadata"]["name"]);
        let prefix = name.to_uppercase().replace('-', "_") + "_";
        assert!(
            !prefix.starts_with(mcmot::serve::config::ENV_PREFIX),
            "Service {name} would inject {prefix}* variables, read as serve config keys"
        );
        links.extend(service_link_variables(service));
    }
    // The Deployment's variables are real keys; so even with service links on, it starts.
    let config = serve_config(env.iter().cloned().chain(links).collect()).unwrap();
    let http = list(&server["ports"])
        .iter()
        .find(|p| p["name"] == "http")
        .unwrap();
    assert_eq!(
        u64::from(config.listen.port()),
        http["containerPort"].as_u64().unwrap()
    );
    assert!(config.listen.ip().is_unspecified(), "{}", config.listen);
    // A Service named `mcmot-serve` injects MCMOT_SERVE_SERVICE_HOST and friends: the server
    // skips variables that are no config key (with a warning), so it still starts.
    let named_like_the_server: Value = serde_yaml::from_str(
        "metadata: {name: mcmot-serve}\nspec: {ports: [{name: http, port: 80}]}",
    )
    .unwrap();
    let config = serve_config(service_link_variables(&named_like_the_server)).unwrap();
    assert_eq!(config, serve_config(Vec::new()).unwrap());
}

#[test]
fn pods_run_as_non_root_without_service_links() {
    let all = objects();
    let deployments: Vec<&Value> = of_kind(&all, "Deployment").collect();
    assert_eq!(deployments.len(), 2);
    for deployment in deployments {
        let name = str_of(&deployment["metadata"]["name"]);
        let pod = &deployment["spec"]["template"]["spec"];
        assert_eq!(pod["enableServiceLinks"], false, "{name}");
        assert_eq!(pod["securityContext"]["runAsNonRoot"], true, "{name}");
        assert_eq!(pod["securityContext"]["runAsUser"], 10001, "{name}");
        let empty_dirs: Vec<&str> = list(&pod["volumes"])
            .iter()
            .filter(|v| v["emptyDir"].is_mapping())
            .map(|v| str_of(&v["name"]))
            .collect();
        for c in list(&pod["containers"]) {
            let security = &c["securityContext"];
            assert_eq!(security["allowPrivilegeEscalation"], false, "{name}");
            assert_eq!(security["readOnlyRootFilesystem"], true, "{name}");
            assert!(
                list(&security["capabilities"]["drop"]).contains(&Value::from("ALL")),
                "{name}"
            );
            assert_ne!(security["runAsUser"], 0, "{name}");
            // With a read-only root, whatever is written goes to an emptyDir.
            for mount in list(&c["volumeMounts"]) {
                if mount["readOnly"] != true {
                    assert!(
                        empty_dirs.contains(&str_of(&mount["name"])),
                        "{name}: {mount:?}"
                    );
                }
            }
            let image = str_of(&c["image"]);
            let tag = image.rsplit_once(':').map(|(_, t)| t).unwrap_or("");
            assert!(
                !tag.is_empty() && tag != "latest" && !tag.contains('/'),
                "{name}: image {image} is not pinned"
            );
        }
    }
}

#[test]
fn server_probes_resources_and_shutdown_fit_together() {
    let all = objects();
    let deployment = object(&all, "Deployment", "mcmot");
    let pod = &deployment["spec"]["template"]["spec"];
    let server = container(deployment, "mcmot");
    assert_eq!(server["livenessProbe"]["httpGet"]["path"], "/healthz");
    assert_eq!(server["startupProbe"]["httpGet"]["path"], "/healthz");
    assert_eq!(server["readinessProbe"]["httpGet"]["path"], "/readyz");
    for probe in ["livenessProbe", "readinessProbe", "startupProbe"] {
        assert_eq!(server[probe]["httpGet"]["port"], "http", "{probe}");
    }

    // The kubelet's grace period covers the preStop sleep and then the server's own drain.
    let env = env_of(server);
    let config = serde_json::to_value(serve_config(env.clone()).unwrap()).unwrap();
    let deadline = config["shutdown_timeout_s"].as_u64().unwrap();
    let grace = pod["terminationGracePeriodSeconds"].as_u64().unwrap();
    let sleep = pre_stop_seconds(server);
    assert!(
        sleep >= 5,
        "the router's DNS refresh (5 s) must see the pod leave"
    );
    assert!(
        grace > sleep + deadline,
        "grace {grace} <= preStop {sleep} + shutdown {deadline}"
    );
    let router = object(&all, "Deployment", "mcmot-router");
    let router_grace = router["spec"]["template"]["spec"]["terminationGracePeriodSeconds"]
        .as_u64()
        .unwrap();
    assert!(router_grace > pre_stop_seconds(container(router, "envoy")));

    let resources = &server["resources"];
    assert_eq!(resources["requests"]["cpu"], "2");
    assert_eq!(resources["limits"]["cpu"], "2");
    assert_eq!(resources["limits"]["memory"], "3Gi");
    // torch uses as many threads as the pod has CPUs.
    let threads = env.iter().find(|(k, _)| k == "MCMOT_THREADS").unwrap();
    assert_eq!(Value::from(threads.1.as_str()), resources["limits"]["cpu"]);
}

/// The Dockerfile's final stage: everything after its last FROM.
fn final_stage(dockerfile: &str) -> &str {
    let at = dockerfile.rfind("\nFROM ").expect("a FROM line");
    &dockerfile[at..]
}

fn makefile_torch_version() -> String {
    let makefile = std::fs::read_to_string(root().join("Makefile")).unwrap();
    let line = makefile
        .lines()
        .find(|l| l.starts_with("TORCH_VERSION"))
        .unwrap();
    line.split(":=").nth(1).unwrap().trim().to_owned()
}

#[test]
fn dockerfiles_build_locked_and_run_non_root_with_a_healthcheck() {
    let torch = makefile_torch_version();
    for (file, cuda) in [("Dockerfile", false), ("Dockerfile.cuda", true)] {
        let dockerfile = std::fs::read_to_string(root().join(file)).unwrap();
        assert!(
            dockerfile.contains("cargo build --release --locked"),
            "{file}"
        );
        assert!(
            dockerfile.contains(&format!("ARG TORCH_VERSION={torch}\n")),
            "{file}: torch differs from the Makefile's {torch}"
        );
        for line in dockerfile.lines().filter(|l| l.starts_with("FROM ")) {
            let image = line.split_whitespace().nth(1).unwrap();
            let tag = image.split_once(':').map(|(_, t)| t).unwrap_or("");
            assert!(
                tag.chars().any(|c| c.is_ascii_digit()) && !tag.contains("latest"),
                "{file}: {line} is not pinned"
            );
        }
        let last = final_stage(&dockerfile);
        let user = last
            .lines()
            .filter_map(|l| l.strip_prefix("USER "))
            .next_back()
            .unwrap_or_else(|| panic!("{file}: no USER in the final stage"));
        let user = user.split(':').next().unwrap().trim();
        assert!(user != "root" && user != "0", "{file}: USER {user}");
        let healthcheck = last
            .find("HEALTHCHECK ")
            .map(|at| &last[at..])
            .unwrap_or_else(|| panic!("{file}: no HEALTHCHECK"));
        let listen = last
            .lines()
            .find_map(|l| l.split("MCMOT_SERVE_LISTEN=").nth(1))
            .unwrap();
        let port = listen
            .split(':')
            .nth(1)
            .unwrap()
            .split_whitespace()
            .next()
            .unwrap();
        assert!(
            healthcheck.contains(&format!("127.0.0.1:{port}/healthz")),
            "{file}: the HEALTHCHECK asks another port than {port}"
        );
        // The CPU image takes torch from the CPU index and ships no CUDA library; the CUDA
        // image ships the CUDA libraries torch's rpath looks for.
        assert_eq!(dockerfile.contains("site-packages/nvidia/"), cuda, "{file}");
        assert_eq!(
            dockerfile.contains("download.pytorch.org/whl/cpu"),
            !cuda,
            "{file}"
        );
    }
    let ignored = std::fs::read_to_string(root().join(".dockerignore")).unwrap();
    let ignored: Vec<&str> = ignored.lines().map(str::trim).collect();
    for path in [".git", "target", ".venv", "out"] {
        assert!(ignored.contains(&path), ".dockerignore lacks {path}");
    }
}

#[test]
fn dockerfiles_pass_hadolint() {
    let hadolint = venv_tool("hadolint");
    let mut command = Command::new(&hadolint);
    command
        .current_dir(root())
        .args(["Dockerfile", "Dockerfile.cuda"]);
    let output = run(command, "");
    assert!(output.status.success(), "{}", text(&output));
    // It does lint: an unpinned base image is a finding.
    let mut command = Command::new(&hadolint);
    command.arg("-");
    let output = run(command, "FROM debian:latest\nUSER 10001\n");
    assert!(!output.status.success());
    assert!(text(&output).contains("DL3007"), "{}", text(&output));
}
