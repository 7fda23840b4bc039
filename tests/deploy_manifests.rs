//! deploy/ (Kubernetes manifests, the HAProxy router's config, the Redis store), the Dockerfiles
//! and .dockerignore, checked offline: kubernetes-validate (its bundled schemas, strict), the
//! router's config by `haproxy -c`, hadolint, and the invariants the server relies on. The
//! Python tools come from scripts/requirements-deploy.txt, which `make test` installs in .venv;
//! haproxy is Debian's (`make test` installs it too).
use mcmot::serve::config::ServeConfig;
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

/// The router's HAProxy config as the ConfigMap mounts it.
fn router_config(all: &[Value]) -> &str {
    str_of(&object(all, "ConfigMap", "mcmot-router")["data"]["haproxy.cfg"])
}

/// A container's variable by name, literal value only.
fn env_value(container: &Value, name: &str) -> String {
    env_of(container)
        .into_iter()
        .find(|(k, _)| k == name)
        .unwrap_or_else(|| panic!("no {name} in the container's env"))
        .1
}

/// The lines of `section` (e.g. `backend mcmot`) in an HAProxy config, trimmed, comments out.
fn haproxy_section<'a>(config: &'a str, section: &str) -> Vec<&'a str> {
    config
        .lines()
        .skip_while(|l| l.trim() != section)
        .skip(1)
        .take_while(|l| l.starts_with(' ') || l.starts_with('.') || l.trim().is_empty())
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect()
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

/// `haproxy -c` on `config` with the router Deployment's variables.
fn haproxy_check(all: &[Value], config: &str) -> Output {
    let router = container(object(all, "Deployment", "mcmot-router"), "haproxy");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("haproxy.cfg");
    std::fs::write(&file, config).unwrap();
    // The kubelet expands $(POD_NAMESPACE) from the downward API.
    let dns = env_value(router, "MCMOT_REPLICAS_DNS").replace("$(POD_NAMESPACE)", "mcmot");
    let mut command = Command::new("haproxy");
    command
        .args(["-c", "-f"])
        .arg(&file)
        .env(
            "MCMOT_PROXY_LISTEN",
            env_value(router, "MCMOT_PROXY_LISTEN"),
        )
        .env("MCMOT_REPLICAS_DNS", dns);
    command
        .output()
        .expect("haproxy: `make test` installs Debian's haproxy")
}

#[test]
fn router_config_is_deploy_haproxy_cfg_and_haproxy_accepts_it() {
    let all = objects();
    let config = router_config(&all);
    let file = std::fs::read_to_string(root().join("deploy/haproxy.cfg")).unwrap();
    assert_eq!(
        config, file,
        "the ConfigMap mcmot-router must hold deploy/haproxy.cfg verbatim (cluster.sh runs it)"
    );
    let output = haproxy_check(&all, config);
    assert!(output.status.success(), "{}", text(&output));
    // It does check: a misspelt keyword is refused.
    let typo = config.replace("hash-type consistent", "hash-typ consistent");
    assert_ne!(typo, config);
    let output = haproxy_check(&all, &typo);
    assert!(!output.status.success());
    assert!(text(&output).contains("hash-typ"), "{}", text(&output));
}

#[test]
fn router_hashes_on_the_session_id_over_the_headless_service() {
    let all = objects();
    let config = router_config(&all);
    let backend = haproxy_section(config, "backend mcmot");
    for line in [
        "balance hash var(txn.session_id)",
        "hash-type consistent",
        "http-check send meth GET uri /readyz",
    ] {
        assert!(
            backend.contains(&line),
            "backend lacks {line:?}: {backend:?}"
        );
    }
    let defaults = haproxy_section(config, "defaults");
    // Only a refused connection is retried: a POST that reached a replica may have been run.
    assert!(defaults.contains(&"retry-on conn-failure"), "{defaults:?}");
    assert!(defaults.contains(&"option redispatch 1"), "{defaults:?}");
    let frontend = haproxy_section(config, "frontend mcmot");
    assert!(
        frontend
            .iter()
            .any(|l| l.starts_with("http-request set-var(txn.session_id) path,field(4,/)")),
        "{frontend:?}"
    );

    // The slots fill from the headless Service's DNS: one address per ready pod.
    let router = object(&all, "Deployment", "mcmot-router");
    let dns = env_value(container(router, "haproxy"), "MCMOT_REPLICAS_DNS");
    let (host, port) = dns.rsplit_once(':').unwrap();
    let service_name = host.split('.').next().unwrap();
    assert_eq!(
        host,
        format!("{service_name}.$(POD_NAMESPACE).svc.cluster.local")
    );
    let service = object(&all, "Service", service_name);
    assert_eq!(
        service["spec"]["clusterIP"], "None",
        "a ClusterIP hides the pods from the ring"
    );
    assert_eq!(
        service["spec"]["ports"][0]["port"]
            .as_u64()
            .unwrap()
            .to_string(),
        port
    );
    let server = object(&all, "Deployment", "mcmot");
    let pod_labels = &server["spec"]["template"]["metadata"]["labels"];
    for (key, value) in service["spec"]["selector"].as_mapping().unwrap() {
        assert_eq!(&pod_labels[key.as_str().unwrap()], value);
    }

    // The router's Service reaches HAProxy's listener.
    let haproxy = container(router, "haproxy");
    let listen = env_value(haproxy, "MCMOT_PROXY_LISTEN");
    let http = list(&haproxy["ports"])
        .iter()
        .find(|p| p["name"] == "http")
        .unwrap();
    assert_eq!(
        listen.rsplit_once(':').unwrap().1,
        http["containerPort"].as_u64().unwrap().to_string()
    );
    let router_service = object(&all, "Service", "mcmot-router");
    assert_eq!(router_service["spec"]["ports"][0]["targetPort"], "http");
}

#[test]
fn three_replicas_share_the_redis_store_and_one_may_be_down() {
    let all = objects();
    let server = object(&all, "Deployment", "mcmot");
    assert_eq!(server["spec"]["replicas"], 3);
    let pod_labels = &server["spec"]["template"]["metadata"]["labels"];
    let budget = object(&all, "PodDisruptionBudget", "mcmot");
    assert_eq!(budget["spec"]["maxUnavailable"], 1);
    for (key, value) in budget["spec"]["selector"]["matchLabels"]
        .as_mapping()
        .unwrap()
    {
        assert_eq!(&pod_labels[key.as_str().unwrap()], value);
    }

    // MCMOT_SERVE_STATE_STORE names the Redis Service and its port.
    let store = env_value(container(server, "mcmot"), "MCMOT_SERVE_STATE_STORE");
    let address = store
        .strip_prefix("redis://")
        .and_then(|a| a.strip_suffix('/'))
        .unwrap_or_else(|| panic!("not redis://HOST:PORT/: {store}"));
    let (host, port) = address.rsplit_once(':').unwrap();
    let service = object(&all, "Service", host);
    let service_port = &list(&service["spec"]["ports"])[0];
    assert_eq!(service_port["port"].as_u64().unwrap().to_string(), port);
    let redis = object(&all, "StatefulSet", "mcmot-redis");
    assert_eq!(redis["spec"]["replicas"], 1, "one writer");
    let redis_labels = &redis["spec"]["template"]["metadata"]["labels"];
    for (key, value) in service["spec"]["selector"].as_mapping().unwrap() {
        assert_eq!(&redis_labels[key.as_str().unwrap()], value);
    }
    let redis_port = list(&container(redis, "redis")["ports"])
        .iter()
        .find(|p| p["name"] == service_port["targetPort"])
        .expect("the Service's targetPort is a port of the Redis container");
    assert_eq!(redis_port["containerPort"], service_port["port"]);
    // The store's NetworkPolicy lets the server pods in.
    let policy = object(&all, "NetworkPolicy", "mcmot-redis");
    let allowed = &policy["spec"]["ingress"][0]["from"][0]["podSelector"]["matchLabels"];
    for (key, value) in allowed.as_mapping().unwrap() {
        assert_eq!(&pod_labels[key.as_str().unwrap()], value);
    }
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
    let workloads: Vec<&Value> = of_kind(&all, "Deployment")
        .chain(of_kind(&all, "StatefulSet"))
        .collect();
    assert_eq!(workloads.len(), 3, "server, router, store");
    for workload in workloads {
        let name = str_of(&workload["metadata"]["name"]);
        let pod = &workload["spec"]["template"]["spec"];
        assert_eq!(pod["enableServiceLinks"], false, "{name}");
        assert_eq!(pod["securityContext"]["runAsNonRoot"], true, "{name}");
        assert_eq!(pod["securityContext"]["runAsUser"], 10001, "{name}");
        // Writable: emptyDirs and a StatefulSet's own volumes (the store's data).
        let claims = list(&workload["spec"]["volumeClaimTemplates"]);
        let empty_dirs: Vec<&str> = list(&pod["volumes"])
            .iter()
            .filter(|v| v["emptyDir"].is_mapping())
            .chain(claims.iter().map(|c| &c["metadata"]))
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
            // With a read-only root, whatever is written goes to an emptyDir or a claim.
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
        "the router's DNS (answers held 5 s) must see the pod leave"
    );
    assert!(
        grace > sleep + deadline,
        "grace {grace} <= preStop {sleep} + shutdown {deadline}"
    );
    let router = object(&all, "Deployment", "mcmot-router");
    let router_grace = router["spec"]["template"]["spec"]["terminationGracePeriodSeconds"]
        .as_u64()
        .unwrap();
    assert!(router_grace > pre_stop_seconds(container(router, "haproxy")));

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
