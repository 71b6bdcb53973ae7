//! `deploy/kubernetes`, rendered and validated offline: `kustomize build` of each overlay and of the gateway
//! objects, `kubernetes-validate --strict` for the Kubernetes kinds, the vendored CRD schemas for
//! `InferencePool` and `HTTPRoute` (`tests/deploy/validate_crds.py`), the invariants between the objects,
//! broken variants refused, and the rendered configuration started as a real `gta1 serve`.
//!
//! Tools: `kustomize` (`GTA1_KUSTOMIZE` or PATH), `kubernetes-validate` with its Python (the active
//! virtualenv or PATH) and `checkov` (`GTA1_CHECKOV` or PATH). Skipped when missing unless
//! `GTA1_REQUIRE_DEPLOY=1` (CI).

mod common;

use common::server::Server;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Tools {
    kustomize: PathBuf,
    validate: PathBuf,
    python: PathBuf,
}

fn tools() -> Option<Tools> {
    let t = (
        common::find_tool("GTA1_KUSTOMIZE", "kustomize"),
        common::find_tool("GTA1_KUBERNETES_VALIDATE", "kubernetes-validate"),
    );
    match t {
        (Some(kustomize), Some(validate)) => {
            // The Python that kubernetes-validate runs on has PyYAML and jsonschema (its dependencies).
            let python = validate.with_file_name("python");
            let python = if python.is_file() {
                python
            } else {
                "python3".into()
            };
            Some(Tools {
                kustomize,
                validate,
                python,
            })
        }
        _ => {
            assert!(
                std::env::var("GTA1_REQUIRE_DEPLOY").as_deref() != Ok("1"),
                "kustomize or kubernetes-validate not found and GTA1_REQUIRE_DEPLOY=1 (found: {t:?})"
            );
            eprintln!("skipped: kustomize or kubernetes-validate not found ({t:?})");
            None
        }
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gta1-deploy-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `kustomize build deploy/kubernetes/DIR` as YAML text.
fn build(t: &Tools, dir: &str) -> String {
    let o = Command::new(&t.kustomize)
        .arg("build")
        .arg(repo().join("deploy/kubernetes").join(dir))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "kustomize build {dir}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// `kustomize build` of each DIR, written together to `file` (the validators read files), and the documents.
fn render(t: &Tools, dirs: &[&str], file: &Path) -> Vec<Value> {
    let yaml: Vec<String> = dirs.iter().map(|d| build(t, d)).collect();
    std::fs::write(file, yaml.join("---\n")).unwrap();
    documents(t, file)
}

/// The documents of a YAML file, as JSON (through the validators' own PyYAML).
fn documents(t: &Tools, yaml: &Path) -> Vec<Value> {
    let o = Command::new(&t.python)
        .args([
            "-c",
            "import json, sys, yaml; json.dump([d for d in yaml.safe_load_all(open(sys.argv[1])) if d], sys.stdout)",
        ])
        .arg(yaml)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Writes documents as one multi-document YAML file (JSON is YAML).
fn write_docs(path: &Path, docs: &[Value]) {
    let text: Vec<String> = docs.iter().map(|d| d.to_string()).collect();
    std::fs::write(path, text.join("\n---\n")).unwrap();
}

/// Runs both validators on `file`: (success, their output).
fn validate(t: &Tools, file: &Path) -> (bool, String) {
    let k = Command::new(&t.validate)
        .arg("--strict")
        .arg(file)
        .output()
        .unwrap();
    let crds = repo().join("deploy/kubernetes/crds");
    let c = Command::new(&t.python)
        .arg(repo().join("tests/deploy/validate_crds.py"))
        .arg("--crd")
        .arg(crds.join("inference.networking.k8s.io_inferencepools.yaml"))
        .arg("--crd")
        .arg(crds.join("gateway.networking.k8s.io_httproutes.yaml"))
        .arg(file)
        .output()
        .unwrap();
    let text = |o: &std::process::Output| {
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    };
    (
        k.status.success() && c.status.success(),
        format!("{}{}", text(&k), text(&c)),
    )
}

fn kind<'a>(docs: &'a [Value], kind: &str) -> &'a Value {
    docs.iter()
        .find(|d| d["kind"] == kind)
        .unwrap_or_else(|| panic!("no {kind}"))
}

fn kind_mut<'a>(docs: &'a mut [Value], kind: &str) -> &'a mut Value {
    docs.iter_mut()
        .find(|d| d["kind"] == kind)
        .unwrap_or_else(|| panic!("no {kind}"))
}

fn config_value(docs: &[Value], key: &str) -> String {
    kind(docs, "ConfigMap")["data"][key]
        .as_str()
        .unwrap_or_else(|| panic!("ConfigMap has no {key}"))
        .to_string()
}

/// Every overlay renders, every object passes its schema, and the objects agree with each other: probes on
/// the endpoints gta1 serves them on, a grace period that covers preStop + drain + request timeout, the key
/// from a Secret, the InferencePool selecting the Deployment's pods on their port.
#[test]
fn manifests_render_and_validate() {
    let Some(t) = tools() else { return };
    let dir = out_dir("render");
    let mut pods_labels = None;
    for overlay in ["overlays/cpu", "overlays/gpu", "gateway"] {
        let file = dir.join(format!("{}.yaml", overlay.replace('/', "-")));
        let docs = render(&t, &[overlay], &file);
        let (ok, out) = validate(&t, &file);
        assert!(ok, "{overlay}:\n{out}");
        if overlay == "gateway" {
            assert!(
                out.contains("ok ") && out.contains("InferencePool/gta1"),
                "{out}"
            );
            assert!(out.contains("HTTPRoute/gta1"), "{out}");
            let pool = kind(&docs, "InferencePool");
            assert_eq!(
                Some(&pool["spec"]["selector"]["matchLabels"]),
                pods_labels.as_ref()
            );
            assert_eq!(pool["spec"]["targetPorts"], json!([{"number": 8000}]));
            let route = kind(&docs, "HTTPRoute");
            assert_eq!(route["spec"]["rules"][0]["backendRefs"][0]["name"], "gta1");
            continue;
        }
        for k in ["ConfigMap", "Service", "Deployment", "NetworkPolicy"] {
            assert!(
                out.contains(&format!("passed for resource {}", k.to_lowercase())),
                "{overlay}: {k} not validated:\n{out}"
            );
        }
        let deploy = kind(&docs, "Deployment");
        let pod = &deploy["spec"]["template"]["spec"];
        let c = &pod["containers"][0];
        assert_eq!(c["readinessProbe"]["httpGet"]["path"], "/health");
        assert_eq!(c["startupProbe"]["httpGet"]["path"], "/health");
        assert_eq!(c["livenessProbe"]["httpGet"]["path"], "/live");
        assert_eq!(c["ports"][0]["containerPort"], 8000);
        assert_eq!(
            c["env"][0],
            json!({"name": "GTA1_API_KEY", "valueFrom": {"secretKeyRef": {"name": "gta1-api-key", "key": "key"}}})
        );
        let pre_stop = c["lifecycle"]["preStop"]["sleep"]["seconds"]
            .as_f64()
            .unwrap();
        let drain: f64 = config_value(&docs, "GTA1_DRAIN_DELAY").parse().unwrap();
        let timeout: f64 = config_value(&docs, "GTA1_REQUEST_TIMEOUT").parse().unwrap();
        let grace = pod["terminationGracePeriodSeconds"].as_f64().unwrap();
        assert!(
            grace >= pre_stop + drain + timeout,
            "{overlay}: a grace period of {grace} s cuts the drain ({pre_stop} + {drain} + {timeout} s)"
        );
        // The Service and (below) the InferencePool select exactly the Deployment's pods.
        let labels = deploy["spec"]["template"]["metadata"]["labels"].clone();
        assert_eq!(deploy["spec"]["selector"]["matchLabels"], labels);
        assert_eq!(kind(&docs, "Service")["spec"]["selector"], labels);
        // No service-account token in the pod; only labelled clients reach its port (S15 of round 5).
        assert_eq!(
            pod["automountServiceAccountToken"],
            json!(false),
            "{overlay}"
        );
        let policy = kind(&docs, "NetworkPolicy");
        assert_eq!(
            policy["spec"]["podSelector"]["matchLabels"], labels,
            "{overlay}"
        );
        assert_eq!(policy["spec"]["policyTypes"], json!(["Ingress"]));
        let from = &policy["spec"]["ingress"][0]["from"][0]["podSelector"];
        assert_eq!(
            from,
            &json!({"matchExpressions": [{"key": "gta1.io/access", "operator": "In", "values": ["true"]}]}),
            "{overlay}: kustomize's labels must not reach the allowed clients' selector"
        );
        assert_eq!(
            policy["spec"]["ingress"][0]["ports"],
            json!([{"port": 8000, "protocol": "TCP"}])
        );
        assert_eq!(config_value(&docs, "GTA1_HOST"), "0.0.0.0");
        pods_labels = Some(labels);
        let gpus = &c["resources"]["limits"]["nvidia.com/gpu"];
        assert_eq!(
            gpus.is_null(),
            overlay == "overlays/cpu",
            "{overlay}: {gpus}"
        );
        let device = config_value(&docs, "GTA1_DEVICE");
        assert_eq!(device, if gpus.is_null() { "cpu" } else { "cuda" });
    }
    // The llm-d router's values select the same pods and port; its plugin config is YAML.
    let values = documents(&t, &repo().join("deploy/llm-d/values.yaml"));
    let servers = &values[0]["router"]["modelServers"];
    assert_eq!(Some(&servers["matchLabels"]), pods_labels.as_ref());
    assert_eq!(servers["targetPorts"], json!([{"number": 8000}]));
    let epp = &values[0]["router"]["epp"];
    let name = epp["pluginsConfigFile"].as_str().unwrap();
    let plugins = dir.join("plugins.yaml");
    std::fs::write(&plugins, epp["pluginsCustomConfig"][name].as_str().unwrap()).unwrap();
    let plugins = documents(&t, &plugins);
    assert_eq!(plugins[0]["kind"], "EndpointPickerConfig");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The check can fail: each broken variant of the rendered objects is refused, naming what is wrong.
#[test]
fn broken_manifests_are_refused() {
    let Some(t) = tools() else { return };
    let dir = out_dir("broken");
    let good = dir.join("good.yaml");
    let docs = render(&t, &["overlays/cpu", "gateway"], &good);
    let (ok, out) = validate(&t, &good);
    assert!(ok, "{out}");
    type Break = fn(&mut Vec<Value>);
    let cases: [(&str, Break, &str); 5] = [
        (
            "a misspelt probe field",
            |d| {
                let c = &mut kind_mut(d, "Deployment")["spec"]["template"]["spec"]["containers"][0];
                c["readinesProbe"] = c["readinessProbe"].take();
            },
            "readinesProbe",
        ),
        (
            "a port as a string",
            |d| {
                kind_mut(d, "Service")["spec"]["ports"][0]["port"] = json!("eight thousand");
            },
            "eight thousand",
        ),
        (
            "an InferencePool port out of range",
            |d| {
                kind_mut(d, "InferencePool")["spec"]["targetPorts"][0]["number"] = json!(80_000);
            },
            "80000",
        ),
        (
            "an InferencePool without a selector",
            |d| {
                let pool = kind_mut(d, "InferencePool");
                pool["spec"].as_object_mut().unwrap().remove("selector");
            },
            "selector",
        ),
        (
            "an HTTPRoute with an unknown field",
            |d| {
                kind_mut(d, "HTTPRoute")["spec"]["rules"][0]["backendRef"] = json!([]);
            },
            "backendRef",
        ),
    ];
    for (name, breaks, needle) in cases {
        let mut broken = docs.clone();
        breaks(&mut broken);
        let file = dir.join("broken.yaml");
        write_docs(&file, &broken);
        let (ok, out) = validate(&t, &file);
        assert!(!ok, "{name}: accepted:\n{out}");
        assert!(
            out.contains(needle),
            "{name}: the refusal does not name {needle:?}:\n{out}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The configuration the manifests give the pods is one gta1 accepts and means what they say: started with
/// the rendered ConfigMap's variables (the tiny checkpoint in place of the hub id) and an API key, `/metrics`
/// is open to the picker, the API needs the key, a gateway's host name is answered.
#[test]
fn the_rendered_configuration_starts_gta1_as_intended() {
    let Some(t) = tools() else { return };
    let dir = out_dir("config");
    let file = dir.join("cpu.yaml");
    let docs = render(&t, &["overlays/cpu"], &file);
    let data = kind(&docs, "ConfigMap")["data"]
        .as_object()
        .unwrap()
        .clone();
    let mut env: Vec<(String, String)> = data
        .iter()
        .map(|(k, v)| (k.clone(), v.as_str().unwrap().to_string()))
        .collect();
    env.push(("GTA1_API_KEY".into(), "k8s-secret".into()));
    let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    // --model and --profile (given by the test harness) take precedence over GTA1_MODEL and GTA1_PROFILE.
    let s = Server::start_with_env("tiny-scripted", &[], &env);
    assert_eq!(ureq::get(&s.url("/metrics")).call().unwrap().status(), 200);
    match ureq::get(&s.url("/v1/models")).call() {
        Err(ureq::Error::Status(401, _)) => {}
        other => panic!("the API answered without the key: {other:?}"),
    }
    let r = ureq::get(&s.url("/v1/models"))
        .set("authorization", "Bearer k8s-secret")
        .set("host", "gta1.example.com")
        .call()
        .unwrap();
    assert_eq!(r.status(), 200);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// checkov (`GTA1_CHECKOV`, or on PATH; CI installs it in a virtualenv of its own) on everything deploy/
/// ships: both overlays and the gateway objects as rendered, and both Dockerfiles. No check fails; each one
/// skipped says why in the manifest (`checkov.io/skipN` annotations, `checkov:skip` comments). The check can
/// fail: the same Deployment with its skips and its service-account setting removed fails.
#[test]
fn checkov_passes_or_every_skip_says_why() {
    let Some(t) = tools() else { return };
    let Some(checkov) = common::find_tool("GTA1_CHECKOV", "checkov") else {
        assert!(
            std::env::var("GTA1_REQUIRE_DEPLOY").as_deref() != Ok("1"),
            "checkov not found and GTA1_REQUIRE_DEPLOY=1: pip install checkov (in a virtualenv of its own) \
             or set GTA1_CHECKOV"
        );
        eprintln!("skipped: checkov not found");
        return;
    };
    let dir = out_dir("checkov");
    let mut files = Vec::new();
    for overlay in ["overlays/cpu", "overlays/gpu", "gateway"] {
        let file = dir.join(format!("{}.yaml", overlay.replace('/', "-")));
        render(&t, &[overlay], &file);
        files.push(file);
    }
    files.push(repo().join("Dockerfile"));
    files.push(repo().join("deploy/Dockerfile.cuda"));
    let run = |files: &[PathBuf]| -> Vec<Value> {
        let mut cmd = Command::new(&checkov);
        for f in files {
            cmd.arg("-f").arg(f);
        }
        let o = cmd
            .args(["--skip-download", "--quiet", "-o", "json"])
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&o.stdout)
            .unwrap_or_else(|e| panic!("checkov: {e}: {}", String::from_utf8_lossy(&o.stderr)));
        match v {
            Value::Array(reports) => reports,
            one => vec![one],
        }
    };
    let reports = run(&files);
    let kinds: Vec<&str> = reports
        .iter()
        .filter_map(|r| r["check_type"].as_str())
        .collect();
    assert!(
        kinds.contains(&"kubernetes") && kinds.contains(&"dockerfile"),
        "{kinds:?}"
    );
    for r in &reports {
        let failed: Vec<String> = r["results"]["failed_checks"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|c| format!("{} {} ({})", c["check_id"], c["check_name"], c["resource"]))
            .collect();
        assert!(failed.is_empty(), "{}: {failed:#?}", r["check_type"]);
        for s in r["results"]["skipped_checks"]
            .as_array()
            .into_iter()
            .flatten()
        {
            let why = s["check_result"]["suppress_comment"].as_str().unwrap_or("");
            assert!(
                why.len() > 20,
                "{} skipped without a reason: {s}",
                s["check_id"]
            );
        }
        eprintln!("checkov {}: {}", r["check_type"], r["summary"]);
    }
    // A Deployment without the skips and with the token mounted fails, naming the checks.
    let mut docs = documents(&t, &files[0]);
    let deploy = kind_mut(&mut docs, "Deployment");
    deploy["metadata"]["annotations"] = json!({});
    deploy["spec"]["template"]["spec"]["automountServiceAccountToken"] = json!(true);
    let broken = dir.join("broken.yaml");
    write_docs(&broken, &docs);
    let reports = run(&[broken]);
    let ids: Vec<String> = reports
        .iter()
        .flat_map(|r| {
            r["results"]["failed_checks"]
                .as_array()
                .cloned()
                .unwrap_or_default()
        })
        .map(|c| c["check_id"].as_str().unwrap_or("").to_string())
        .collect();
    assert!(ids.len() >= 4, "{ids:?}");
    for id in ["CKV_K8S_43", "CKV_K8S_38"] {
        assert!(ids.iter().any(|i| i == id), "{id} not failed: {ids:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
