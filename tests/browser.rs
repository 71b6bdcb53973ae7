//! The playground page (`/`) and the bench's `report.html` in a real Chromium through WebDriver
//! (`tests/browser/playground.py`, Python selenium and Debian's chromium + chromium-driver, which `.ci/run`
//! installs). Skipped with a note when the browser, its driver or selenium is missing, unless
//! `GTA1_REQUIRE_BROWSER=1` (CI), where that is a failure.

mod common;

use common::server::Server;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> String {
    std::env::var("GTA1_PYTHON").unwrap_or_else(|_| "python3".into())
}

fn required() -> bool {
    std::env::var("GTA1_REQUIRE_BROWSER").is_ok_and(|v| v == "1")
}

/// Why the browser tests cannot run here, if they cannot.
fn missing() -> Option<String> {
    for exe in ["/usr/bin/chromium", "/usr/bin/chromedriver"] {
        if !Path::new(exe).exists() {
            return Some(format!(
                "{exe} is missing (apt-get install chromium chromium-driver)"
            ));
        }
    }
    let ok = Command::new(python())
        .args(["-c", "import selenium, openai"])
        .status()
        .is_ok_and(|s| s.success());
    (!ok).then(|| {
        format!(
            "{} has no selenium/openai (pip install selenium openai)",
            python()
        )
    })
}

/// Whether the browser tests cannot run here and are skipped (a failure instead under
/// `GTA1_REQUIRE_BROWSER=1`).
fn skipped() -> bool {
    let Some(why) = missing() else {
        return false;
    };
    assert!(!required(), "GTA1_REQUIRE_BROWSER=1 but {why}");
    eprintln!("skipped: {why}");
    true
}

/// `python tests/browser/NAME`, for the caller's arguments.
fn script(name: &str) -> Command {
    let mut c = Command::new(python());
    c.arg(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/browser")
            .join(name),
    );
    c
}

/// The script succeeded and printed `done`; its whole output otherwise.
#[track_caller]
fn assert_passed(out: &std::process::Output, done: &str) {
    let log = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{log}");
    assert!(log.contains(done), "{log}");
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gta1-browser-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn playground_and_report_in_chromium() {
    if skipped() {
        return;
    }
    let work = scratch("run");
    // A bench run to open: every sample drawn, so report.html has thumbnails to load.
    let report = work.join("bench");
    let o = Command::new(env!("CARGO_BIN_EXE_gta1"))
        .arg("bench")
        .arg("--dataset")
        .arg(fixtures().join("bench/v2"))
        .arg("--images")
        .arg(test_data().join("screenspot-v2-sample/screenspotv2_image"))
        .arg("--out")
        .arg(&report)
        .args([
            "--max-pixels",
            "1003520",
            "--profile",
            "gta1-7b",
            "--gallery-all",
        ])
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let open = Server::start(&[]);
    let key = "browser-test-key";
    let keyed = Server::start(&["--api-key", key]);
    let not_image = work.join("not_an_image.png");
    std::fs::write(&not_image, b"\x89PNG\r\n\x1a\nthis is not really a png").unwrap();
    // A real ScreenSpot-v2 screenshot, halved to 1280x720 so that the tiny model's context holds it.
    let real = image::open(test_data().join(
        "screenspot-v2-sample/screenspotv2_image/web_6f93090a-81f6-489e-bb35-1a2838b18c01.png",
    ))
    .unwrap()
    .resize_exact(1280, 720, image::imageops::FilterType::Triangle);
    let screenshot = work.join("screenshot.png");
    real.save(&screenshot).unwrap();
    // The screenshot the README shows: written here, copied to docs/ when GTA1_UPDATE_SCREENSHOT=1.
    let shot = work.join("playground.png");
    let out = script("playground.py")
        .args([
            "--base",
            &open.base,
            "--keyed-base",
            &keyed.base,
            "--key",
            key,
        ])
        .arg("--image")
        .arg(&screenshot)
        .arg("--not-image")
        .arg(&not_image)
        .arg("--report")
        .arg(&report)
        .arg("--screenshot")
        .arg(&shot)
        .output()
        .unwrap();
    assert_passed(&out, "all browser checks passed");
    assert!(std::fs::metadata(&shot).unwrap().len() > 10_000);
    if std::env::var("GTA1_UPDATE_SCREENSHOT").is_ok_and(|v| v == "1") {
        std::fs::copy(
            &shot,
            Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/playground.png"),
        )
        .unwrap();
    }
    drop((open, keyed));
    let _ = std::fs::remove_dir_all(&work);
}

/// `--no-ui` (and `GTA1_UI=0`) leave `/` a JSON 404; the page is listed in /openapi.json.
#[test]
fn the_page_can_be_turned_off() {
    let on = Server::start(&[]);
    let r = ureq::get(&on.url("/")).call().unwrap();
    assert_eq!(r.header("content-type"), Some("text/html; charset=utf-8"));
    // The page keeps its own policy; nosniff comes from the router, as on every response.
    assert_eq!(r.header("x-content-type-options"), Some("nosniff"));
    let csp = r.header("content-security-policy").unwrap().to_string();
    assert!(
        csp.contains("default-src 'none'") && csp.contains("connect-src 'self'"),
        "{csp}"
    );
    assert!(r.into_string().unwrap().contains("gta1 playground"));
    let spec: serde_json::Value = serde_json::from_str(
        &ureq::get(&on.url("/openapi.json"))
            .call()
            .unwrap()
            .into_string()
            .unwrap(),
    )
    .unwrap();
    assert!(spec["paths"]["/"]["get"].is_object());
    assert!(spec["components"]["schemas"]["GroundResponse"].is_object());
    drop(on);
    for (flags, env) in [
        (&["--no-ui"][..], &[][..]),
        (&[][..], &[("GTA1_UI", "0")][..]),
    ] {
        let off = Server::start_with_env("tiny-scripted", flags, env);
        match ureq::get(&off.url("/")).call() {
            Err(ureq::Error::Status(404, r)) => {
                assert!(r.into_string().unwrap().contains("no such endpoint"))
            }
            other => panic!("{flags:?} {env:?}: {other:?}"),
        }
    }
}

/// DNS rebinding (`tests/browser/rebinding.py`): under a name that resolves to 127.0.0.1 the page is
/// refused with the 403 that names `--allowed-host`; with the guard off (`--allowed-host '*'`) the same page
/// reads an answer.
#[test]
fn a_rebinding_page_cannot_use_the_server() {
    if skipped() {
        return;
    }
    let guarded = Server::start(&[]);
    let open = Server::start(&["--allowed-host", "*"]);
    let out = script("rebinding.py")
        .args(["--guarded", &guarded.base, "--open", &open.base])
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .output()
        .unwrap();
    assert_passed(&out, "all rebinding checks passed");
}
