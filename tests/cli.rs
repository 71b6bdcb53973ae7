//! End-to-end tests of `gta1 ground` and `gta1 models` on the tiny fixture checkpoint.

mod common;

use common::*;
use std::process::Command;

/// The binary built beside these tests, or `GTA1_BIN` (benches/gpu_check.sh runs these tests elsewhere).
fn gta1() -> Command {
    Command::new(std::env::var_os("GTA1_BIN").unwrap_or_else(|| env!("CARGO_BIN_EXE_gta1").into()))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gta1-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn json_output_dump_and_draw() {
    let dir = tmp("dump");
    let model = fixtures().join("tiny-f32");
    let image = fixtures().join("image_a.png");
    let out = gta1()
        .args([
            "ground",
            "--profile",
            "gta1-7b",
            "--json",
            "--max-new-tokens",
            "8",
        ])
        .arg("--model")
        .arg(&model)
        .arg("--image")
        .arg(&image)
        .arg("--dump")
        .arg(dir.join("dump"))
        .arg("--draw")
        .arg(dir.join("draw.png"))
        .arg("click the blue Save button")
        .output()
        .unwrap();
    let code = out.status.code().unwrap();
    assert!(
        code == 0 || code == 3,
        "exit {code}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "x",
        "y",
        "point_resized",
        "resized",
        "original",
        "raw",
        "profile",
        "timings_ms",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(
        v["resized"],
        serde_json::json!({"width": 224, "height": 140})
    );
    assert_eq!(
        v["original"],
        serde_json::json!({"width": 230, "height": 150})
    );
    assert_eq!(v["profile"], "gta1-7b");
    for t in ["preprocess", "vision", "prefill", "decode", "total"] {
        assert!(v["timings_ms"][t].as_f64().unwrap() >= 0.0);
    }
    assert!(v["generated_tokens"].as_u64().unwrap() <= 8);
    // Exit 3 exactly when there is no point, and then `error` says so.
    assert_eq!(code == 3, v["x"].is_null());
    if code == 3 {
        assert!(v["error"].is_string());
    }
    // The dump is what transformers computed for the same request ("single" case of the fixture).
    let refs = load_refs(&model.join("reference.safetensors"));
    let meta = read_json(&model.join("reference_prompts.json"));
    let dump = load_refs(&dir.join("dump/inputs.safetensors"));
    assert_eq!(
        to_i64(&dump["input_ids"]),
        to_i64(&refs["single.input_ids"])
    );
    assert_eq!(
        v["prompt_tokens"].as_u64().unwrap() as usize,
        to_i64(&dump["input_ids"]).len()
    );
    assert_eq!(
        to_i64(&dump["position_ids"]),
        to_i64(&refs["single.position_ids"])
    );
    assert_eq!(to_i64(&dump["image_grid_thw"]), vec![1, 10, 16]);
    let pv = dump["pixel_values"]
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    assert_eq!(
        sha256_f32(&pv),
        meta["single"]["pixel_values_sha256"].as_str().unwrap()
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("dump/prompt.txt")).unwrap(),
        meta["single"]["text"].as_str().unwrap()
    );
    let resized = image::open(dir.join("dump/resized.png")).unwrap();
    assert_eq!((resized.width(), resized.height()), (224, 140));
    if code == 0 {
        let drawn = image::open(dir.join("draw.png")).unwrap().to_rgb8();
        let orig = image::open(&image).unwrap().to_rgb8();
        assert_ne!(drawn.as_raw(), orig.as_raw());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `tiny-scripted` always answers "(12,34)" (see generate_fixtures.py), so the point-found path runs for real.
#[test]
fn point_found_maps_to_native_pixels_and_draws() {
    let dir = tmp("found");
    let image = fixtures().join("image_a.png");
    let out = gta1()
        .args(["ground", "--json"])
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .arg("--profile")
        .arg("gta1-7b")
        .arg("--image")
        .arg(&image)
        .arg("--draw")
        .arg(dir.join("draw.png"))
        .arg("the Save button")
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["raw"], "(12,34)");
    assert_eq!(
        v["point_resized"],
        serde_json::json!({"x": 12.0, "y": 34.0})
    );
    // Resized 224×140 → native 230×150.
    assert!((v["x"].as_f64().unwrap() - 12.0 * 230.0 / 224.0).abs() < 1e-9);
    assert!((v["y"].as_f64().unwrap() - 34.0 * 150.0 / 140.0).abs() < 1e-9);
    assert!(v.get("error").unwrap().is_null());
    let drawn = image::open(dir.join("draw.png")).unwrap().to_rgb8();
    let orig = image::open(&image).unwrap().to_rgb8();
    assert_eq!(drawn.dimensions(), orig.dimensions());
    assert_ne!(drawn.as_raw(), orig.as_raw());
    // Human output, image from standard input.
    let mut child = gta1()
        .args(["ground", "--image", "-", "--profile", "gta1-7b"])
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .arg("the Save button")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(&std::fs::read(&image).unwrap())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("(12, 36)") && text.contains("resized 224x140"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn several_instructions_against_one_screenshot() {
    let dir = tmp("multi");
    std::fs::write(
        dir.join("list.txt"),
        "the search box\n\nthe language menu\n",
    )
    .unwrap();
    let out = gta1()
        .args([
            "ground",
            "--profile",
            "gta1-7b",
            "--json",
            "--max-new-tokens",
            "4",
            "--instruction",
            "first",
        ])
        .arg("--model")
        .arg(fixtures().join("tiny-f32"))
        .arg("--image")
        .arg(fixtures().join("image_b.png"))
        .arg("--instructions-file")
        .arg(dir.join("list.txt"))
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let list = v.as_array().unwrap();
    let names: Vec<&str> = list
        .iter()
        .map(|r| r["instruction"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["first", "the search box", "the language menu"]);
    // The image was encoded once, by the first instruction; the others report the vision time they spent
    // (none), say the encoding came from the cache, and reuse the prompt prefix (system prompt + image).
    let t = |i: usize| &list[i]["timings_ms"];
    assert!(t(0)["vision"].as_f64().unwrap() > 0.0);
    assert_eq!(t(0)["cache"]["images_encoded"], 1);
    assert_eq!(t(0)["cache"]["prefix_tokens"], 0);
    for i in 1..3 {
        assert_eq!(t(i)["vision"].as_f64().unwrap(), 0.0, "{}", t(i));
        assert_eq!(t(i)["preprocess"].as_f64().unwrap(), 0.0, "{}", t(i));
        assert_eq!(t(i)["cache"]["images_encoded"], 0, "{}", t(i));
        assert!(
            t(i)["cache"]["prefix_tokens"].as_u64().unwrap() > 40,
            "{}",
            t(i)
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn real_screenshot_from_screenspot_v2() {
    let image = test_data().join(
        "screenspot-v2-sample/screenspotv2_image/web_dfacd48d-d2c2-492f-b94c-41e6a34ea99f.png",
    );
    let out = gta1()
        .args([
            "ground",
            "--profile",
            "gta1-7b",
            "--json",
            "--max-new-tokens",
            "2",
            "--max-pixels",
            "200704",
        ])
        .arg("--model")
        .arg(fixtures().join("tiny-tied-v5"))
        .arg("--image")
        .arg(&image)
        .arg("enter the wikipedia page of champions league")
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["original"],
        serde_json::json!({"width": 2560, "height": 1440})
    );
    // smart_resize(1440, 2560, max 200704) = 336×588.
    assert_eq!(
        v["resized"],
        serde_json::json!({"width": 588, "height": 336})
    );
}

#[test]
fn usage_and_input_errors_exit_2_with_a_message() {
    let model = fixtures().join("tiny-f32");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--image".into(), "/no/such.png".into(), "x".into()],
            "cannot read image",
        ),
        (
            vec![
                "--image".into(),
                fixtures()
                    .join("tiny-f32/config.json")
                    .display()
                    .to_string(),
                "x".into(),
            ],
            "image",
        ),
        (
            vec![
                "--profile".into(),
                "nope".into(),
                "--image".into(),
                fixtures().join("image_a.png").display().to_string(),
                "x".into(),
            ],
            "unknown profile",
        ),
        (
            vec![
                "--image".into(),
                fixtures().join("image_a.png").display().to_string(),
            ],
            "no instruction",
        ),
    ];
    for (args, needle) in cases {
        let out = gta1()
            .arg("ground")
            .arg("--model")
            .arg(&model)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// `--device`: an unknown name, a GPU asked of a build without CUDA (how to build with it), a GPU where the
/// driver shows none ("no CUDA device", as on a machine with the stub driver library), oneDNN named for a GPU:
/// each exits 2 with what to do. `--device cpu` and the default (auto) ground on the CPU in every other test.
#[test]
fn device_requests_that_cannot_be_met_say_what_to_do() {
    let model = fixtures().join("tiny-scripted");
    let image = fixtures().join("image_a.png");
    let run = |extra: &[&str]| {
        let out = gta1()
            .args(["ground", "--model"])
            .arg(&model)
            .arg("--image")
            .arg(&image)
            .args(extra)
            .arg("x")
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (code, err) = run(&["--device", "tpu"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--device tpu") && err.contains("cuda:N"),
        "{err}"
    );
    let gpus = gta1::backend::device::test_gpus();
    let (code, err) = run(&["--device", "cuda"]);
    if !gta1::backend::device::CUDA_BUILT {
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("--features cuda") && err.contains("--device cpu"),
            "{err}"
        );
    } else if gpus.is_empty() {
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("no CUDA device"), "{err}");
        let (code, err) = run(&["--device", "cpu", "--json"]);
        assert_eq!(code, Some(0), "{err}");
    } else {
        assert_eq!(code, Some(0), "{err}");
        let (code, err) = run(&["--device", "cuda", "--backend", "onednn"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("oneDNN computes on the CPU only"), "{err}");
    }
}

#[test]
fn models_lists_every_profile() {
    let out = gta1().arg("models").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for name in [
        "gta1-7b",
        "gta1-32b",
        "gta1-32b-2507",
        "gta1-7b-2510",
        "gta1-72b",
        "ui-tars-1.5-7b",
        "qwen2.5-vl-3b",
        "qwen2.5-vl-7b",
        "qwen2.5-vl-32b",
        "qwen2.5-vl-72b",
    ] {
        assert!(text.contains(name), "{name} missing from:\n{text}");
    }
}

/// The oneDNN backend when its library loads (with `GTA1_REQUIRE_ONEDNN=1` its absence is a failure).
fn onednn() -> Option<gta1::backend::Backend> {
    gta1::backend::Backend::available()
        .into_iter()
        .find(|b| matches!(b, gta1::backend::Backend::OneDnn(_)))
}

/// The scripted checkpoint on each backend and dtype gives its answer; the choice is logged.
#[test]
fn every_backend_and_dtype_grounds_the_scripted_answer() {
    let model = fixtures().join("tiny-scripted");
    let expected = std::fs::read_to_string(model.join("EXPECTED_ANSWER")).unwrap();
    let mut configs = vec![("candle", "f32"), ("candle", "bf16")];
    if let Some(onednn) = onednn() {
        configs.extend([("onednn", "f32"), ("auto", "auto")]);
        if onednn.computes(candle_core::DType::BF16) {
            configs.push(("onednn", "bf16"));
        }
    }
    for (backend, dtype) in configs {
        let out = gta1()
            .args(["ground", "--profile", "gta1-7b", "--json", "--threads", "2"])
            .args(["--backend", backend, "--dtype", dtype])
            .arg("--model")
            .arg(&model)
            .arg("--image")
            .arg(fixtures().join("image_a.png"))
            .arg("the Save button")
            .env("RUST_LOG", "info")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{backend}/{dtype}: {err}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["raw"], expected.as_str(), "{backend}/{dtype}");
        // The probability of the point's tokens.
        let c = v["confidence"].as_f64().unwrap();
        assert!(c > 0.0 && c <= 1.0, "{backend}/{dtype}: {c}");
        let logged = if backend == "candle" {
            "candle"
        } else {
            "oneDNN 3."
        };
        assert!(err.contains(logged), "{backend}/{dtype}: {err}");
    }
}

#[test]
fn a_missing_onednn_is_an_error_for_onednn_and_a_warning_for_auto() {
    let run = |backend: &str| {
        gta1()
            .args([
                "ground",
                "--profile",
                "gta1-7b",
                "--json",
                "--backend",
                backend,
            ])
            .arg("--model")
            .arg(fixtures().join("tiny-scripted"))
            .arg("--image")
            .arg(fixtures().join("image_a.png"))
            .arg("the Save button")
            .env("GTA1_ONEDNN_LIBRARY", "/nonexistent/libdnnl.so.3")
            .output()
            .unwrap()
    };
    let out = run("onednn");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/nonexistent/libdnnl.so.3")
            && err.contains("onednn-cpu-gomp")
            && err.contains("--backend candle"),
        "{err}"
    );
    let out = run("auto");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("oneDNN library not found") && err.contains("candle"),
        "{err}"
    );
    // A device this build cannot use is a usage error that says which one works.
    let out = gta1()
        .args(["ground", "--profile", "gta1-7b", "--device", "cuda:0"])
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .arg("the Save button")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--device cpu"));
}

/// Where oneDNN has no bf16 products, `--dtype bf16` says so and what works here instead of failing in
/// oneDNN's words.
#[test]
fn bf16_compute_without_the_instructions_is_refused_with_what_works() {
    let Some(onednn) = onednn() else {
        return;
    };
    if onednn.computes(candle_core::DType::BF16) {
        return; // this CPU has bf16 products: covered by every_backend_and_dtype_grounds_the_scripted_answer
    }
    let out = gta1()
        .args([
            "ground",
            "--profile",
            "gta1-7b",
            "--backend",
            "onednn",
            "--dtype",
            "bf16",
        ])
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .arg("the Save button")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("AVX-512 BF16 or AMX") && err.contains("--dtype auto"),
        "{err}"
    );
}

/// A bf16 checkpoint computed in f32 keeps its weights in bf16 (logged), answers as with f32 weights, and a
/// model that cannot fit the memory available is refused before loading with what to try.
#[test]
fn bf16_weights_stay_bf16_for_f32_products_and_memory_is_checked() {
    let model = fixtures().join("tiny-bf16");
    let run = |extra: &[&str], env: Option<(&str, &str)>| {
        let mut c = gta1();
        c.args([
            "ground",
            "--profile",
            "gta1-7b",
            "--json",
            "--max-new-tokens",
            "6",
        ])
        .args(["--backend", "candle", "--dtype", "f32"])
        .args(extra)
        .arg("--model")
        .arg(&model)
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .arg("the Save button")
        .env("RUST_LOG", "info");
        if let Some((k, v)) = env {
            c.env(k, v);
        }
        c.output().unwrap()
    };
    let kept = run(&[], None);
    let err = String::from_utf8_lossy(&kept.stderr);
    assert!(matches!(kept.status.code(), Some(0 | 3)), "{err}");
    assert!(
        err.contains("weights=BF16") && err.contains("compute=F32"),
        "{err}"
    );
    let widened: serde_json::Value = serde_json::from_slice(&kept.stdout).unwrap();
    let f32_weights = run(&["--weights-dtype", "f32"], None);
    let err = String::from_utf8_lossy(&f32_weights.stderr);
    assert!(err.contains("weights=F32"), "{err}");
    let full: serde_json::Value = serde_json::from_slice(&f32_weights.stdout).unwrap();
    assert_eq!(widened["raw"], full["raw"]);
    // 1 MiB is too little for anything: refused before loading, saying how much is needed and what to try.
    let out = run(&[], Some(("GTA1_MEMORY_AVAILABLE", "1M")));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("not enough memory")
            && err.contains("1 MiB is available (GTA1_MEMORY_AVAILABLE)")
            && err.contains("smaller model"),
        "{err}"
    );
}
