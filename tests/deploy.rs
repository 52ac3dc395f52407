//! The deploy files are valid and run what the CLI accepts:
//!
//! - `deploy/systemd/striker-actor@.service`: `ExecStart` with `%i`, `%d`
//!   and the `Environment=` defaults expanded is a `striker actor` command
//!   line the real binary accepts (`--dry-run` prints the effective
//!   configuration, checked key by key); `systemd-analyze verify` passes
//!   on an instance without a single warning about the unit (it only warns
//!   on unknown keys and bad values, so warnings count as failures).
//! - `deploy/k8s/actors.yaml`: every document parses (python3 + PyYAML);
//!   the StatefulSet is `apps/v1`, its selector matches the pod labels and
//!   the headless Service; the container's command and args, with `$(VAR)`
//!   taken from the env entries (ConfigMap values from the same file, the
//!   pod index as 3), are accepted by the real binary.
//!
//! `STRIKER_SKIP_PYTHON=1` skips the manifest check (as the other Python
//! checks). Credential paths are redirected to a temporary folder holding stand-in
//! files, so the binary's checks that they exist run too.

use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The actor id the tests instantiate.
const ID: &str = "3";

/// `striker <args> --dry-run`: the effective configuration as TOML.
fn dry_run(args: &[String]) -> toml::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_striker"))
        .args(args)
        .arg("--dry-run")
        .output()
        .expect("run striker");
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "striker {args:?} --dry-run: {e}\n{o}");
    toml::from_str(&o).unwrap_or_else(|err| panic!("not TOML ({err}): {o}"))
}

/// Stand-in credential files in `dir`.
fn stand_ins(dir: &Path, names: &[&str]) {
    for n in names {
        std::fs::write(dir.join(n), "stand-in\n").unwrap();
    }
}

/// What every actor command line of the deploy files must amount to.
fn check_actor(cfg: &toml::Value, learner: &str, creds: &Path, password: &str) {
    let a = &cfg["actor"];
    assert_eq!(a["actor_id"].as_integer(), Some(3), "{cfg}");
    assert_eq!(a["envs"].as_integer(), Some(8));
    assert_eq!(a["task"].as_str(), Some("cartpole"));
    assert_eq!(cfg["transport_used"].as_str(), Some("zenoh"));
    let z = &cfg["transport"]["zenoh"];
    assert_eq!(z["connect"].as_array().unwrap()[0].as_str(), Some(learner));
    assert_eq!(z["user"].as_str(), Some("actor-3"));
    let path = |v: &toml::Value| PathBuf::from(v.as_str().unwrap());
    assert_eq!(path(&z["password_file"]), creds.join(password));
    assert_eq!(path(&z["tls"]["root_ca"]), creds.join("ca.pem"));
    assert_eq!(z["tls"]["mtls"].as_bool(), Some(false));
}

/// `[Service]` key/value lines of a unit file, in order.
fn service_entries(unit: &str) -> Vec<(String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in unit.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        if line.starts_with('[') {
            section = line.to_string();
            continue;
        }
        if section == "[Service]" {
            let (k, v) = line.split_once('=').expect("key=value");
            out.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    out
}

/// systemd's `%i`, `%d`, `%%` specifiers.
fn specifiers(s: &str, instance: &str, creds: &Path) -> String {
    s.replace("%%", "\u{0}")
        .replace("%i", instance)
        .replace("%d", creds.to_str().unwrap())
        .replace('\u{0}', "%")
}

/// `${VAR}` (one word) from `env`; the unit uses no other form.
fn env_vars(s: &str, env: &HashMap<String, String>) -> String {
    let mut out = s.to_string();
    for (k, v) in env {
        out = out.replace(&format!("${{{k}}}"), v);
    }
    assert!(!out.contains('$'), "an unexpanded variable in {out}");
    out
}

#[test]
fn systemd_unit_runs_a_valid_actor_command_and_verifies() {
    let path = repo("deploy/systemd/striker-actor@.service");
    let unit = std::fs::read_to_string(&path).unwrap();
    let entries = service_entries(&unit);
    let mut env = HashMap::new();
    for (_, v) in entries.iter().filter(|(k, _)| k == "Environment") {
        let (name, value) = v
            .split_once('=')
            .unwrap_or_else(|| panic!("Environment={v}"));
        env.insert(name.to_string(), value.to_string());
    }
    assert!(env.contains_key("STRIKER_LEARNER"), "{env:?}");
    let creds = tempfile::tempdir().unwrap();
    // LoadCredential=NAME:SOURCE makes %d/NAME; the sources are the paths
    // deploy/README.md tells operators to create.
    let mut loaded = Vec::new();
    for (_, v) in entries.iter().filter(|(k, _)| k == "LoadCredential") {
        let (name, source) = v.split_once(':').unwrap();
        loaded.push(name.to_string());
        assert!(
            specifiers(source, ID, creds.path()).starts_with("/etc/striker/"),
            "{v}"
        );
    }
    assert_eq!(loaded, ["password", "ca.pem"]);
    stand_ins(creds.path(), &["password", "ca.pem"]);
    let exec: Vec<&String> = entries
        .iter()
        .filter(|(k, _)| k == "ExecStart")
        .map(|(_, v)| v)
        .collect();
    assert_eq!(exec.len(), 1);
    let line = env_vars(&specifiers(exec[0], ID, creds.path()), &env);
    let argv: Vec<String> = line.split_whitespace().map(String::from).collect();
    assert_eq!(argv[0], "/usr/local/bin/striker");
    assert_eq!(argv[1], "actor");
    let cfg = dry_run(&argv[1..]);
    check_actor(&cfg, &env["STRIKER_LEARNER"], creds.path(), "password");

    // systemd's own check, on an instance whose binary exists.
    let verify = Command::new("systemd-analyze").arg("--version").output();
    if !verify.is_ok_and(|o| o.status.success()) {
        println!("systemd-analyze not found: unit verification skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let instance = dir.path().join(format!("striker-actor@{ID}.service"));
    let text = unit.replace("/usr/local/bin/striker", env!("CARGO_BIN_EXE_striker"));
    std::fs::write(&instance, text).unwrap();
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(&instance)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "systemd-analyze verify: {err}");
    let about_unit: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("striker-actor@"))
        .collect();
    assert!(
        about_unit.is_empty(),
        "systemd-analyze warnings: {about_unit:?}"
    );
}

/// Every YAML document of `path` as JSON (python3 + PyYAML).
fn yaml_documents(path: &Path) -> Vec<Value> {
    let script = "import json, sys, yaml\n\
                  print(json.dumps(list(yaml.safe_load_all(open(sys.argv[1])))))";
    let out = Command::new("python3")
        .args(["-c", script])
        .arg(path)
        .output()
        .expect("python3 (scripts/test installs PyYAML)");
    assert!(
        out.status.success(),
        "parsing {} with PyYAML (pip install pyyaml): {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn kubernetes_statefulset_runs_a_valid_actor_command() {
    // scripts/test installs PyYAML; locally, `STRIKER_SKIP_PYTHON=1` skips this.
    if std::env::var("STRIKER_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("STRIKER_SKIP_PYTHON=1: skipping the Kubernetes manifest check");
        return;
    }
    let docs = yaml_documents(&repo("deploy/k8s/actors.yaml"));
    let kind = |k: &str| {
        docs.iter()
            .find(|d| d["kind"] == k)
            .unwrap_or_else(|| panic!("no {k} in {docs:?}"))
    };
    for d in &docs {
        assert!(
            d["apiVersion"].is_string() && d["metadata"]["name"].is_string(),
            "{d}"
        );
    }
    let (cm, svc, sts) = (kind("ConfigMap"), kind("Service"), kind("StatefulSet"));
    assert_eq!(sts["apiVersion"], "apps/v1");
    let spec = &sts["spec"];
    assert!(spec["replicas"].as_u64().is_some_and(|r| r >= 1), "{spec}");
    let pod_labels = spec["template"]["metadata"]["labels"].as_object().unwrap();
    let matches = |selector: &Value| {
        selector
            .as_object()
            .unwrap()
            .iter()
            .all(|(k, v)| pod_labels.get(k) == Some(v))
    };
    assert!(matches(&spec["selector"]["matchLabels"]), "{spec}");
    assert!(matches(&svc["spec"]["selector"]), "{svc}");
    assert_eq!(spec["serviceName"], svc["metadata"]["name"]);
    assert_eq!(svc["spec"]["clusterIP"], "None", "headless");

    let pod = &spec["template"]["spec"];
    let containers = pod["containers"].as_array().unwrap();
    assert_eq!(containers.len(), 1);
    let c = &containers[0];
    // $(VAR) values: literal, from the ConfigMap above, or the pod index.
    let mut env = HashMap::new();
    for e in c["env"].as_array().unwrap() {
        let name = e["name"].as_str().unwrap().to_string();
        let value = if let Some(v) = e["value"].as_str() {
            v.to_string()
        } else if let Some(r) = e["valueFrom"].get("configMapKeyRef") {
            assert_eq!(r["name"], cm["metadata"]["name"], "{e}");
            let key = r["key"].as_str().unwrap();
            cm["data"][key]
                .as_str()
                .unwrap_or_else(|| panic!("ConfigMap has no {key}"))
                .to_string()
        } else if let Some(f) = e["valueFrom"].get("fieldRef") {
            assert_eq!(
                f["fieldPath"], "metadata.labels['apps.kubernetes.io/pod-index']",
                "{e}"
            );
            ID.to_string()
        } else {
            panic!("env entry without a value: {e}")
        };
        env.insert(name, value);
    }
    // The credentials volume, redirected to stand-ins.
    let mount = &c["volumeMounts"][0];
    let volume = pod["volumes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == mount["name"])
        .expect("the mounted volume");
    assert!(volume["secret"]["secretName"].is_string(), "{volume}");
    let mount_path = mount["mountPath"].as_str().unwrap();
    let creds = tempfile::tempdir().unwrap();
    stand_ins(creds.path(), &[&format!("actor-{ID}.password"), "ca.pem"]);
    let expand = |s: &str| {
        let mut out = s.to_string();
        for (k, v) in &env {
            out = out.replace(&format!("$({k})"), v);
        }
        assert!(!out.contains("$("), "unexpanded in {out}");
        out.replace(mount_path, creds.path().to_str().unwrap())
    };
    let command: Vec<String> = c["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| expand(v.as_str().unwrap()))
        .collect();
    assert_eq!(command, ["/usr/local/bin/striker"]);
    let args: Vec<String> = c["args"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| expand(v.as_str().unwrap()))
        .collect();
    assert_eq!(args[0], "actor");
    let cfg = dry_run(&args);
    check_actor(
        &cfg,
        cm["data"]["learner"].as_str().unwrap(),
        creds.path(),
        &format!("actor-{ID}.password"),
    );
    // SIGTERM gets time for the final heartbeat (actor.final_heartbeat_ms).
    assert!(pod["terminationGracePeriodSeconds"].as_u64().unwrap() >= 5);
}
