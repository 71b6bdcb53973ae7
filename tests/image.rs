//! The CPU container image, run for real with podman: the image `GTA1_IMAGE` names (built by
//! `deploy/build-image.sh`, as CI does before the tests) runs with a read-only root and the tiny checkpoint
//! mounted read-only, answers /health on oneDNN and one /v1/ground with the expected point, passes its own
//! HEALTHCHECK, runs as uid 10001, and stops with exit 0 within the drain delay + 10 s.
//!
//! Skipped without `GTA1_IMAGE`, unless `GTA1_REQUIRE_IMAGE=1` (CI), which makes that a failure. podman reads
//! `CONTAINERS_CONF` as usual (build-image.sh prints the one it wrote).

mod common;

use common::server::data_url;
use common::{fixtures, free_port};
use serde_json::{json, Value};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn image() -> Option<String> {
    match std::env::var("GTA1_IMAGE") {
        Ok(tag) if !tag.is_empty() => Some(tag),
        _ => {
            assert!(
                std::env::var("GTA1_REQUIRE_IMAGE").as_deref() != Ok("1"),
                "GTA1_REQUIRE_IMAGE=1 but GTA1_IMAGE is unset: build it (deploy/build-image.sh -t gta1:ci) and \
                 set GTA1_IMAGE=gta1:ci"
            );
            eprintln!("skipped: set GTA1_IMAGE to an image built by deploy/build-image.sh");
            None
        }
    }
}

fn podman(args: &[&str]) -> Output {
    Command::new("podman")
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("podman {args:?}: {e} (is podman installed?)"))
}

fn ok(args: &[&str]) -> String {
    let o = podman(args);
    assert!(
        o.status.success(),
        "podman {args:?}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).trim().to_string()
}

/// Removes the container however the test ends, with its log on the way out when the test failed.
struct Container(String);

impl Drop for Container {
    fn drop(&mut self) {
        if std::thread::panicking() {
            let o = podman(&["logs", &self.0]);
            eprintln!(
                "container log:\n{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        let _ = podman(&["rm", "--force", "--volumes", &self.0]);
    }
}

#[test]
fn the_image_declares_its_user_health_check_and_entrypoint() {
    let Some(tag) = image() else { return };
    let v: Value = serde_json::from_str(&ok(&["image", "inspect", &tag])).unwrap();
    let config = &v[0]["Config"];
    assert_eq!(config["User"], "10001:10001", "{config}");
    assert_eq!(config["Entrypoint"], json!(["gta1", "serve"]), "{config}");
    let env: Vec<&str> = config["Env"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(env.contains(&"GTA1_HOST=0.0.0.0"), "{env:?}");
    assert!(env.contains(&"HF_HOME=/data/hf"), "{env:?}");
    // Kept only in the docker image format (build-image.sh builds with --format docker).
    let health = v[0]["Healthcheck"]
        .as_object()
        .or_else(|| config["Healthcheck"].as_object())
        .unwrap_or_else(|| panic!("no health check in the image: {}", v[0]));
    assert!(health["Test"].to_string().contains("/health"), "{health:?}");
    // Stripped: the release binary with debug info is several times larger.
    let size = v[0]["Size"].as_u64().unwrap();
    assert!(size < 400_000_000, "image of {size} bytes");
}

#[test]
fn the_image_serves_read_only_as_10001_and_stops_cleanly() {
    let Some(tag) = image() else { return };
    let port = free_port();
    let name = format!("gta1-image-test-{}", std::process::id());
    let model = fixtures().join("tiny-scripted");
    let drain = 1.0;
    let _ = podman(&["rm", "--force", &name]);
    // Host networking: no port mapping needed on hosts without a container network. The image's
    // HEALTHCHECK follows GTA1_PORT.
    ok(&[
        "run",
        "--detach",
        "--name",
        &name,
        "--read-only",
        "--network",
        "host",
        "--env",
        &format!("GTA1_PORT={port}"),
        "--env",
        "RUST_LOG=info",
        "--volume",
        &format!("{}:/model:ro", model.display()),
        &tag,
        "--model",
        "/model",
        "--profile",
        "gta1-7b",
        "--drain-delay",
        &drain.to_string(),
    ]);
    let container = Container(name.clone());
    let base = format!("http://127.0.0.1:{port}");

    let t = Instant::now();
    let health: Value = loop {
        match ureq::get(&format!("{base}/health")).call() {
            Ok(r) => break r.into_json().unwrap(),
            Err(_) if t.elapsed() < Duration::from_secs(120) => {
                std::thread::sleep(Duration::from_millis(200))
            }
            Err(e) => panic!("no healthy answer in 120 s: {e}"),
        }
    };
    assert_eq!(health["status"], "ok", "{health}");
    assert!(
        health["compute"]
            .to_string()
            .to_lowercase()
            .contains("onednn"),
        "the image computes without oneDNN: {health}"
    );

    // The same point `gta1 ground` gives on the host: tiny-scripted answers (12,34) in the 224×140 resized
    // image, the screenshot is 230×150.
    let shot = std::fs::read(fixtures().join("image_a.png")).unwrap();
    let v: Value = ureq::post(&format!("{base}/v1/ground"))
        .send_json(json!({"image": data_url(&shot, "image/png"), "instruction": "the Save button"}))
        .unwrap_or_else(|e| panic!("/v1/ground: {e}"))
        .into_json()
        .unwrap();
    let r = &v["results"][0];
    assert!(
        (r["x"].as_f64().unwrap() - 12.0 * 230.0 / 224.0).abs() < 1e-9,
        "{v}"
    );
    assert!(
        (r["y"].as_f64().unwrap() - 34.0 * 150.0 / 140.0).abs() < 1e-9,
        "{v}"
    );

    ok(&["healthcheck", "run", &name]);
    assert_eq!(ok(&["exec", &name, "id", "-u"]), "10001");
    // The root is read-only; /tmp and the checkpoint volume are the places it may write.
    let o = podman(&["exec", &name, "touch", "/usr/local/bin/x"]);
    assert!(!o.status.success(), "the root file system is writable");
    ok(&["exec", &name, "touch", "/tmp/x", "/data/hf/x"]);

    let t = Instant::now();
    ok(&["stop", "--time", &(drain as u64 + 10).to_string(), &name]);
    let took = t.elapsed();
    assert!(
        took < Duration::from_secs_f64(drain + 10.0),
        "stop took {took:?}"
    );
    let code = ok(&["inspect", "--format", "{{.State.ExitCode}}", &name]);
    assert_eq!(code, "0", "exit status after podman stop");
    drop(container);
}
