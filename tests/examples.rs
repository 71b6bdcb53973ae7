//! The scripts of `examples/` run as their docstrings say, against `gta1 serve` on the tiny scripted
//! checkpoint (which always answers `(12,34)` in resized pixels) and a screenshot the server resizes: each
//! prints the point `/v1/ground` gives, in the screenshot's own pixels. Needs a Python with `openai` and
//! `pillow` (`GTA1_PYTHON`; CI's virtualenv); skipped without one unless `GTA1_REQUIRE_PYTHON` is set.

mod common;

use common::server::Server;
use std::path::PathBuf;
use std::process::Command;

fn python() -> Option<String> {
    match std::env::var("GTA1_PYTHON") {
        Ok(p) => Some(p),
        Err(_) => {
            assert!(
                std::env::var("GTA1_REQUIRE_PYTHON").is_err(),
                "GTA1_PYTHON is required but not set"
            );
            eprintln!("skipped: set GTA1_PYTHON to a python with `openai` and `pillow`");
            None
        }
    }
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

/// A 300×170 screenshot (the tiny model's context holds a few thousand tokens): resized to 308×168, so the
/// mapping back to native pixels is exercised.
fn screenshot(dir: &std::path::Path) -> PathBuf {
    let path = dir.join("screenshot.png");
    std::fs::write(&path, common::server::noise_png(300, 170, 5)).unwrap();
    path
}

/// Runs an example; its stdout (the run must succeed).
fn run(python: &str, script: &str, args: &[&str]) -> String {
    let o = Command::new(python)
        .arg(example(script))
        .args(args)
        .env_remove("GTA1_API_KEY")
        .env("GTA1", env!("CARGO_BIN_EXE_gta1"))
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    );
    assert!(o.status.success(), "{script}: {out}\n{err}");
    out
}

#[test]
fn the_examples_run_and_agree_with_v1_ground() {
    let Some(py) = python() else { return };
    let s = Server::start(&[]);
    let dir = std::env::temp_dir().join(format!("gta1-examples-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let shot = screenshot(&dir);
    let shot = shot.to_str().unwrap();
    // What /v1/ground answers for this screenshot: the reference every example must print.
    let bytes = std::fs::read(shot).unwrap();
    let (status, v) = s.post(
        "/v1/ground",
        &serde_json::json!({"image": common::server::data_url(&bytes, "image/png"), "instruction": "the Save button"}),
    );
    assert_eq!(status, 200, "{v}");
    let (x, y) = (
        v["results"][0]["x"].as_f64().unwrap(),
        v["results"][0]["y"].as_f64().unwrap(),
    );
    let (w, h) = (
        v["original"]["width"].clone(),
        v["original"]["height"].clone(),
    );
    let point = format!("({x:.0}, {y:.0})");
    assert_ne!(
        v["original"], v["resized"],
        "a screenshot the server resizes"
    );

    let out = run(
        &py,
        "ground.py",
        &[&s.base, shot, "the Save button", "the File menu"],
    );
    assert!(
        out.contains(&format!(
            "the Save button: {point} in the {w}x{h} screenshot"
        )),
        "{out}"
    );
    assert!(out.contains("the File menu: "), "{out}");

    let out = run(
        &py,
        "openai_client.py",
        &[&format!("{}/v1", s.base), shot, "the Save button"],
    );
    assert!(out.contains(&format!("the Save button: {point}")), "{out}");

    let out = run(
        &py,
        "agent_loop.py",
        &[
            &s.base,
            "--screenshot",
            shot,
            "the File menu",
            "the Save button",
        ],
    );
    assert!(
        out.contains(&format!("step 1: 'the File menu' -> click {point}")),
        "{out}"
    );
    assert!(out.contains("step 2: 'the Save button' -> click"), "{out}");

    // A CSV of two targets: a box around the model's point (a hit) and one far from it (a miss).
    std::fs::copy(shot, dir.join("shot.png")).unwrap();
    std::fs::write(
        dir.join("targets.csv"),
        format!(
            "image,instruction,x1,y1,x2,y2\nshot.png,the Save button,{},{},{},{}\nshot.png,the Help menu,0,0,2,2\n",
            x - 10.0,
            y - 10.0,
            x + 10.0,
            y + 10.0
        ),
    )
    .unwrap();
    let out_dir = dir.join("run");
    let out = run(
        &py,
        "bench_my_screenshots.py",
        &[
            dir.join("targets.csv").to_str().unwrap(),
            out_dir.to_str().unwrap(),
            "--",
            "--endpoint",
            &s.base,
            "--remote-api",
            "ground",
        ],
    );
    assert!(
        out.contains("1 correct (50.0%)") || out.contains("50.0"),
        "{out}"
    );
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(report.contains("50.0"), "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}
