//! `gta1 bench` end to end with the scripted tiny checkpoint (answers "(12,34)" = native (23.34, 67.25) on the
//! 2560×1440 screenshots at --max-pixels 1003520). Expected scores are computed by hand from
//! tests/fixtures/bench/*.

mod common;

use common::*;
use gta1::bench::dataset::{self, Format};
use gta1::bench::score::Target;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bench_dir() -> PathBuf {
    fixtures().join("bench")
}

fn images() -> PathBuf {
    test_data().join("screenspot-v2-sample/screenspotv2_image")
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gta1-bench-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `gta1 bench` on `dataset` with the settings every test here uses.
fn bench_command(dataset: &Path, images: &Path, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gta1"));
    c.arg("bench")
        .arg("--dataset")
        .arg(dataset)
        .arg("--images")
        .arg(images)
        .arg("--out")
        .arg(out)
        .args(["--max-pixels", "1003520", "--profile", "gta1-7b"]);
    c
}

fn gta1_bench(dataset: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    bench_command(dataset, &images(), out)
        .args(extra)
        .output()
        .unwrap()
}

fn local(dataset: &Path, out: &Path, extra: &[&str]) -> Value {
    local_with("tiny-scripted", dataset, out, extra)
}

fn local_with(model: &str, dataset: &Path, out: &Path, extra: &[&str]) -> Value {
    let model = fixtures().join(model).display().to_string();
    let mut args = vec!["--model", model.as_str()];
    args.extend_from_slice(extra);
    let o = gta1_bench(dataset, out, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    read_json(&out.join("report.json"))
}

#[test]
fn formats_are_detected_and_loaded() {
    let d = bench_dir();
    assert_eq!(
        dataset::detect(&d.join("v2")).unwrap(),
        Format::ScreenspotV2
    );
    assert_eq!(
        dataset::detect(&d.join("v1/screenspot_web.json")).unwrap(),
        Format::Screenspot
    );
    assert_eq!(
        dataset::detect(&d.join("pro")).unwrap(),
        Format::ScreenspotPro
    );
    assert_eq!(
        dataset::detect(&d.join("pro/annotations/vscode_macos.json")).unwrap(),
        Format::ScreenspotPro
    );
    assert_eq!(
        dataset::detect(&d.join("osworld")).unwrap(),
        Format::OsworldG
    );
    assert_eq!(
        dataset::detect(&test_data().join("screenspot-v2-sample/screenspot_web_v2.json")).unwrap(),
        Format::ScreenspotV2
    );
    let e = dataset::detect(&d.join("unknown_format.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("match no known format"), "{e}");
    // [x, y, w, h] → corners; split from the file name.
    let v2 = dataset::load(&d.join("v2"), None, Some(&images())).unwrap();
    assert_eq!(v2.samples.len(), 5);
    let first = v2
        .samples
        .iter()
        .find(|s| s.labels["split"] == "mobile")
        .unwrap();
    assert_eq!(
        first.target,
        Target::Box {
            x1: 10.0,
            y1: 50.0,
            x2: 30.0,
            y2: 70.0
        }
    );
    // [x1, y1, x2, y2] for Pro, with groups.
    let pro = dataset::load(&d.join("pro"), None, Some(&images())).unwrap();
    let s = pro.samples.iter().find(|s| s.id == "vscode_1").unwrap();
    assert_eq!(
        s.target,
        Target::Box {
            x1: 20.0,
            y1: 60.0,
            x2: 30.0,
            y2: 70.0
        }
    );
    assert_eq!(s.labels["group"], "Dev");
    // OSWorld-G: polygon, refusal, categories from classification_result.json.
    let os = dataset::load(&d.join("osworld"), None, Some(&images())).unwrap();
    let bbox = os.samples.iter().find(|s| s.id == "bbox_hit").unwrap();
    assert_eq!(
        bbox.categories,
        vec![
            "layout_understanding".to_string(),
            "text_matching".to_string()
        ]
    );
    assert!(matches!(
        os.samples
            .iter()
            .find(|s| s.id == "polygon_hit")
            .unwrap()
            .target,
        Target::Polygon { .. }
    ));
    assert_eq!(
        os.samples
            .iter()
            .find(|s| s.id == "refusal_1")
            .unwrap()
            .target,
        Target::Refusal
    );
}

#[test]
fn screenspot_v2_report_with_a_missing_image() {
    let out = out_dir("v2");
    let rep = local(&bench_dir().join("v2"), &out, &["--gallery"]);
    assert_eq!(rep["overall"]["total"], 5);
    assert_eq!(rep["overall"]["correct"], 2);
    assert_eq!(
        rep["overall"]["errors"], 1,
        "the missing image is reported per sample"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let want = "## ScreenSpot-v2\n\n| Mobile Text | Mobile Icon | Desktop Text | Desktop Icon | Avg (sample-weighted) | Avg (cell mean) |\n|---|---|---|---|---|---|\n| 100.0 | 50.0 | 0.0 | – | 40.0 | 50.0 |\n\n5 samples, 2 correct (40.0%), 0 wrong format, 1 errors.\n\nPublished for gta1-7b: 92.4 (GTA1 paper (Yang et al., 2025), Tables: ScreenSpot-Pro, ScreenSpot-V2, OSWorld-G); measured here: 40.0 (-52.4).\n";
    assert_eq!(md, want);
    // The published figure of the profile, next to the measured overall (ScreenSpot-v2 column of the paper).
    assert_eq!(rep["paper"]["published"], 92.4);
    assert_eq!(rep["paper"]["difference"], -52.4);
    let lines: Vec<Value> = std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5);
    let hit = lines.iter().find(|l| l["correct"] == true).unwrap();
    assert_eq!(hit["prediction_resized"], serde_json::json!([12.0, 34.0]));
    assert!((hit["prediction"][0].as_f64().unwrap() - 12.0 * 2560.0 / 1316.0).abs() < 1e-9);
    assert!(lines.iter().any(|l| l["error"]
        .as_str()
        .is_some_and(|e| e.contains("missing_screenshot.png"))));
    // Gallery: one image per miss that has a screenshot (2 misses; the missing image cannot be drawn).
    assert_eq!(std::fs::read_dir(out.join("gallery")).unwrap().count(), 2);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn screenspot_pro_table() {
    let out = out_dir("pro");
    local(&bench_dir().join("pro"), &out, &[]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let want = "## ScreenSpot-Pro\n\n| Group | Text | Icon | Avg |\n|---|---|---|---|\n| Dev | 100.0 | 0.0 | 50.0 |\n| CAD | 0.0 | 100.0 | 33.3 |\n| **Overall** | 33.3 | 50.0 | 40.0 |\n\n5 samples, 2 correct (40.0%), 0 wrong format, 0 errors.\n\nPublished for gta1-7b: 50.1 (GTA1 paper (Yang et al., 2025), Tables: ScreenSpot-Pro, ScreenSpot-V2, OSWorld-G); measured here: 40.0 (-10.1).\n";
    assert_eq!(md, want);
    let rep = read_json(&out.join("report.json"));
    assert_eq!(rep["slices"]["application"]["vscode"]["correct"], 1);
    assert_eq!(rep["slices"]["platform"]["windows"]["total"], 3);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn osworld_g_categories_polygon_and_refusal() {
    let out = out_dir("osworld");
    let rep = local(&bench_dir().join("osworld"), &out, &[]);
    assert_eq!(rep["overall"]["correct"], 2);
    assert_eq!(rep["overall"]["total"], 4);
    assert_eq!(rep["overall_without_refusal"]["total"], 3);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for row in [
        "| text_matching | 2 | 1 | 50.0 |",
        "| element_recognition | 1 | 1 | 100.0 |",
        "| layout_understanding | 1 | 1 | 100.0 |",
        "| refusal | 1 | 0 | 0.0 |",
        "| **Overall** | 4 | 2 | 50.0 |",
        "| Overall without refusal items | 3 | 2 | 66.7 |",
    ] {
        assert!(md.contains(row), "missing {row:?} in\n{md}");
    }
    // Filters and limits.
    let out2 = out_dir("osworld-filter");
    let rep = local(
        &bench_dir().join("osworld"),
        &out2,
        &["--filter", "category=text_matching"],
    );
    assert_eq!(rep["overall"]["total"], 2);
    let rep = local(&bench_dir().join("osworld"), &out2, &["--limit", "1"]);
    assert_eq!(rep["overall"]["total"], 1);
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&out2).unwrap();
}

/// A dataset of `n` distinct screenshot files (copies of the real ones) so the run takes a while.
fn many_images(n: usize) -> PathBuf {
    let dir = out_dir("many-images");
    std::fs::create_dir_all(dir.join("img")).unwrap();
    let src = [
        "web_6f93090a-81f6-489e-bb35-1a2838b18c01.png",
        "web_dfacd48d-d2c2-492f-b94c-41e6a34ea99f.png",
    ];
    let mut recs = Vec::new();
    for i in 0..n {
        let name = format!("shot_{i}.png");
        std::fs::copy(images().join(src[i % 2]), dir.join("img").join(&name)).unwrap();
        let bbox = if i % 3 == 0 {
            [0, 0, 100, 100]
        } else {
            [500, 500, 10, 10]
        };
        recs.push(serde_json::json!({"img_filename": name, "bbox": bbox, "instruction": format!("item {i}"), "data_type": if i % 2 == 0 { "text" } else { "icon" }, "data_source": "x"}));
    }
    std::fs::write(
        dir.join("screenspot_web_v2.json"),
        serde_json::to_string(&recs).unwrap(),
    )
    .unwrap();
    dir
}

#[test]
fn resume_after_a_kill_gives_the_same_report() {
    let data = many_images(8);
    let file = data.join("screenspot_web_v2.json");
    let model = fixtures().join("tiny-scripted");
    let full = out_dir("full");
    let run = |out: &Path| {
        let mut c = bench_command(&file, &data.join("img"), out);
        c.arg("--model").arg(&model);
        c
    };
    let o = run(&full).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Start again, kill it once a few results are on disk, then resume.
    let part = out_dir("part");
    let mut child = run(&part)
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    loop {
        let n = std::fs::read_to_string(part.join("results.jsonl"))
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if n >= 2 {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = std::fs::read_to_string(part.join("results.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert!(
        before < 8,
        "the run finished before it could be killed ({before} results)"
    );
    let o = run(&part).arg("--resume").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read_json(&part.join("report.json")),
        read_json(&full.join("report.json"))
    );
    assert_eq!(
        std::fs::read_to_string(part.join("report.md")).unwrap(),
        std::fs::read_to_string(full.join("report.md")).unwrap()
    );
    let lines = std::fs::read_to_string(part.join("results.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(lines, 8, "no sample run twice or lost");
    for d in [data, full, part] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// (id, prediction, prediction_resized) of every sample of a run, in id order.
fn predictions(out: &Path) -> Vec<(String, Value, Value)> {
    let mut v: Vec<(String, Value, Value)> = std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let r: Value = serde_json::from_str(l).unwrap();
            (
                r["id"].as_str().unwrap().to_string(),
                r["prediction"].clone(),
                r["prediction_resized"].clone(),
            )
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// The same model scores the same whichever way it is reached: in process, through `/v1/chat/completions`
/// (whose text has the special tokens removed, as vLLM's) and through `/v1/ground`. `tiny-scripted-box`
/// answers `<|box_start|>(10,20),(30,40)<|box_end|>`: the box centre (20, 30) on every path.
#[test]
fn remote_mode_against_our_server_matches_local_mode() {
    for model in ["tiny-scripted", "tiny-scripted-box"] {
        let server = common::server::Server::start_model(model, &[]);
        let base = server.base.clone();
        let local_out = out_dir(&format!("remote-local-{model}"));
        let want = local_with(model, &bench_dir().join("pro"), &local_out, &[]);
        let want_points = predictions(&local_out);
        if model == "tiny-scripted-box" {
            for (id, _, resized) in &want_points {
                assert_eq!(resized, &serde_json::json!([20.0, 30.0]), "{id}");
            }
        }
        for api in ["chat", "ground"] {
            let out = out_dir(&format!("remote-{api}-{model}"));
            // Two endpoint entries (the same server) exercise the round-robin.
            let o = gta1_bench(
                &bench_dir().join("pro"),
                &out,
                &[
                    "--endpoint",
                    &base,
                    "--endpoint",
                    &format!("{base}/v1"),
                    "--concurrency",
                    "2",
                    "--remote-api",
                    api,
                ],
            );
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let got = read_json(&out.join("report.json"));
            assert_eq!(got["overall"], want["overall"], "{model} {api}");
            assert_eq!(got["slices"], want["slices"], "{model} {api}");
            assert_eq!(predictions(&out), want_points, "{model} {api}");
            std::fs::remove_dir_all(&out).unwrap();
        }
        drop(server);
        std::fs::remove_dir_all(&local_out).unwrap();
    }
}

/// With several `--endpoint`s every request of one screenshot goes to one server (the one its hash picks,
/// with `x-session-id`): 8 screenshots × 3 instructions over two servers encode each screenshot once in all,
/// and the other 16 requests are image-cache hits. Round-robin would encode most screenshots on both.
#[test]
fn several_endpoints_keep_each_screenshot_on_one_server() {
    use common::server::{metric, noise_png, Server};
    let dir = out_dir("affinity-data");
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    let mut items = Vec::new();
    for shot in 0..8u32 {
        let name = format!("shot_{shot}.png");
        std::fs::write(images.join(&name), noise_png(224, 140, 100 + shot)).unwrap();
        for k in 0..3 {
            items.push(serde_json::json!({"img_filename": name, "bbox": [0, 0, 10, 10],
                "instruction": format!("element {k}"), "data_type": "text", "data_source": "macos"}));
        }
    }
    let dataset = dir.join("screenspot_desktop_v2.json");
    std::fs::write(&dataset, serde_json::to_string(&items).unwrap()).unwrap();
    let (a, b) = (Server::start(&[]), Server::start(&[]));
    let out = out_dir("affinity");
    let o = bench_command(&dataset, &images, &out)
        .args(["--endpoint", &a.base, "--endpoint", &b.base])
        .args(["--concurrency", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read_json(&out.join("report.json"))["overall"]["total"], 24);
    let (ma, mb) = (
        metric(&a, "gta1_image_cache_misses_total"),
        metric(&b, "gta1_image_cache_misses_total"),
    );
    let hits =
        metric(&a, "gta1_image_cache_hits_total") + metric(&b, "gta1_image_cache_hits_total");
    assert!(
        ma >= 1.0 && mb >= 1.0,
        "one server got every screenshot: {ma} {mb}"
    );
    assert_eq!(ma + mb, 8.0, "a screenshot was encoded on both servers");
    assert_eq!(hits, 16.0);
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}

/// `classification_result.json` as released: lists of objects with an `id` (a repeated id counted once), and
/// items in no category reported as `unclassified`.
#[test]
fn osworld_g_categories_in_the_released_shape() {
    let out = out_dir("osworld-official");
    let rep = local(&bench_dir().join("osworld-official"), &out, &[]);
    assert_eq!(rep["overall"]["total"], 3);
    assert_eq!(rep["overall"]["correct"], 1);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for row in [
        "| text_matching | 1 | 1 | 100.0 |",
        "| layout_understanding | 1 | 1 | 100.0 |",
        "| refusal | 1 | 0 | 0.0 |",
        "| unclassified | 1 | 0 | 0.0 |",
    ] {
        assert!(md.contains(row), "missing {row:?} in\n{md}");
    }
    // The same counts in report.json; the repeated id counted once, the empty category absent.
    let cats = &rep["slices"]["category"];
    for (cat, total, correct) in [
        ("text_matching", 1, 1),
        ("layout_understanding", 1, 1),
        ("refusal", 1, 0),
        ("unclassified", 1, 0),
    ] {
        assert_eq!(cats[cat]["total"], total, "{cat}");
        assert_eq!(cats[cat]["correct"], correct, "{cat}");
    }
    assert!(cats.get("fine_grained_manipulation").is_none());
    // Per-item verdicts.
    let verdicts: std::collections::BTreeMap<String, Value> =
        std::fs::read_to_string(out.join("results.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<Value>(l).unwrap())
            .map(|r| (r["id"].as_str().unwrap().to_string(), r["verdict"].clone()))
            .collect();
    assert_eq!(verdicts["bbox_hit"], "correct");
    assert_eq!(verdicts["polygon_miss"], "wrong");
    assert_eq!(verdicts["refusal_1"], "wrong");
    std::fs::remove_dir_all(&out).unwrap();
}

/// A folder with ScreenSpot v1 and v2 files of the same split: `auto` refuses and names both, each format loads
/// only its own files, and sample ids stay unique across files (the file stem is in the id).
#[test]
fn a_folder_with_v1_and_v2_files() {
    let d = out_dir("mixed-v1-v2");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(
        bench_dir().join("v1/screenspot_web.json"),
        d.join("screenspot_web.json"),
    )
    .unwrap();
    std::fs::copy(
        test_data().join("screenspot-v2-sample/screenspot_web_v2.json"),
        d.join("screenspot_web_v2.json"),
    )
    .unwrap();
    let e = dataset::detect(&d).unwrap_err().to_string();
    for part in [
        "screenspot_web.json",
        "screenspot_web_v2.json",
        "--format screenspot",
        "--format screenspot-v2",
    ] {
        assert!(e.contains(part), "{part} missing in {e}");
    }
    let v1 = dataset::load(&d, Some(Format::Screenspot), Some(&images())).unwrap();
    let v2 = dataset::load(&d, Some(Format::ScreenspotV2), Some(&images())).unwrap();
    let n1 = serde_json::from_str::<Vec<Value>>(
        &std::fs::read_to_string(d.join("screenspot_web.json")).unwrap(),
    )
    .unwrap()
    .len();
    assert_eq!(v1.samples.len(), n1);
    assert_eq!(v2.samples.len(), 4);
    assert!(v1
        .samples
        .iter()
        .all(|s| s.id.starts_with("screenspot_web/")));
    assert!(v2
        .samples
        .iter()
        .all(|s| s.id.starts_with("screenspot_web_v2/")));
    // Both splits are "web": the split label comes from the file, the id from its stem.
    assert!(v2.samples.iter().all(|s| s.labels["split"] == "web"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--resume` into the results of another run (here another dataset) is refused with exit 2 and says what
/// differs; resuming the same run is accepted.
#[test]
fn resume_into_a_foreign_run_is_refused() {
    let out = out_dir("resume-foreign");
    let first = local(&bench_dir().join("v2"), &out, &[]);
    assert!(out.join("run.json").exists());
    let model = fixtures().join("tiny-scripted").display().to_string();
    let o = gta1_bench(
        &bench_dir().join("pro"),
        &out,
        &["--model", &model, "--resume"],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("another run") && err.contains("format") && err.contains("new --out"),
        "{err}"
    );
    // The same run resumes (nothing left to do) and reports the same numbers.
    let again = local(&bench_dir().join("v2"), &out, &["--resume"]);
    assert_eq!(again["overall"], first["overall"]);
    std::fs::remove_dir_all(&out).unwrap();
}

/// The published figures the profiles carry (the GTA1 paper's tables), empty where no source gives one.
#[test]
fn profiles_carry_the_published_figures() {
    use gta1::grounding::profile::Profile;
    let p = |n: &str| Profile::load(n).unwrap().paper;
    let g = p("gta1-7b");
    assert_eq!(
        (
            g.screenspot_pro,
            g.screenspot_v2,
            g.osworld_g,
            g.osworld_g_refined
        ),
        (Some(50.1), Some(92.4), Some(55.1), Some(67.7))
    );
    let q = p("qwen2.5-vl-72b");
    assert_eq!(
        (q.screenspot_v2, q.osworld_g, q.osworld_g_refined),
        (Some(94.0), None, Some(62.2))
    );
    assert_eq!(p("ui-tars-1.5-7b").screenspot_pro, Some(42.0));
    // The paper's GTA1-32B is the OpenCUA-based checkpoint: its figures are on gta1-32b, none are borrowed
    // by the Qwen2.5-VL-based July release or by the OpenCUA-based 7B.
    let g = p("gta1-32b");
    assert_eq!(
        (
            g.screenspot_pro,
            g.screenspot_v2,
            g.osworld_g,
            g.osworld_g_refined
        ),
        (Some(63.6), Some(95.2), Some(65.2), Some(72.2))
    );
    assert_eq!(p("gta1-32b-2507"), Default::default());
    assert_eq!(p("gta1-7b-2510"), Default::default());
}

/// ScreenSpot-Pro on a mirror whose image files are half the `img_size` of the records: the point (native
/// (23.34, 67.25) in the 2560×1440 file) is normalised by the file's size, the box by `img_size`: in the
/// 5120×2880 frame the point is (46.7, 134.5), inside [40, 120, 60, 140] and outside [20, 60, 30, 70].
#[test]
fn screenspot_pro_boxes_are_read_in_their_img_size() {
    let out = out_dir("pro-resized");
    let rep = local(&bench_dir().join("pro-resized"), &out, &[]);
    assert_eq!(rep["overall"]["total"], 2);
    assert_eq!(rep["overall"]["correct"], 1);
    let text = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    for l in text.lines() {
        let r: Value = serde_json::from_str(l).unwrap();
        let want = r["id"] == "resized_hit";
        assert_eq!(r["correct"], want, "{}", r["id"]);
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// A mistyped endpoint fails the run at once with exit 2 and a message naming it, instead of every sample
/// failing after its retries; dropped connections during a run are retried like 429/5xx.
#[test]
fn an_unreachable_endpoint_is_refused_before_the_run() {
    // A port that was just free: nothing listens there.
    let port = free_port();
    let out = out_dir("unreachable");
    let t = std::time::Instant::now();
    let o = gta1_bench(
        &bench_dir().join("pro"),
        &out,
        &["--endpoint", &format!("http://127.0.0.1:{port}/v1")],
    );
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("cannot reach the endpoint"), "{err}");
    assert!(
        t.elapsed() < std::time::Duration::from_secs(10),
        "{:?}",
        t.elapsed()
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// An endpoint that answers `GET /v1/models` and treats every POST with `hostile`.
fn hostile_endpoint(hostile: fn(&mut std::net::TcpStream)) -> u16 {
    use std::io::{Read, Write};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(mut c) = conn else { continue };
            std::thread::spawn(move || {
                let mut head = Vec::new();
                let mut b = [0u8; 1];
                while !head.ends_with(b"\r\n\r\n") {
                    if c.read(&mut b).unwrap_or(0) == 0 {
                        return;
                    }
                    head.push(b[0]);
                }
                // The body is read before answering (closing with it unread resets the connection).
                let head_text = String::from_utf8_lossy(&head).to_ascii_lowercase();
                let length = head_text
                    .lines()
                    .find_map(|l| l.strip_prefix("content-length:"))
                    .and_then(|v| v.trim().parse::<usize>().ok())
                    .unwrap_or(0);
                let mut body = vec![0u8; length];
                if c.read_exact(&mut body).is_err() {
                    return;
                }
                if head.starts_with(b"GET") {
                    let _ = c.write_all(
                        b"HTTP/1.1 200 OK\r\ncontent-length: 11\r\nconnection: close\r\n\r\n{\"data\":[]}",
                    );
                } else {
                    hostile(&mut c);
                }
            });
        }
    });
    port
}

/// Against hostile endpoints `gta1 bench` always finishes with its report: a redirect to a URL without a
/// host (`file:///etc/passwd`; it panicked) is that sample's error and is never followed; a silent endpoint
/// costs a sample two tries of `--request-timeout`, not 600 s per try; the endpoint's password appears in no
/// output.
#[test]
fn hostile_endpoints_cost_bounded_time_and_leave_a_report_without_secrets() {
    let redirecting = hostile_endpoint(|c| {
        use std::io::Write;
        let _ = c.write_all(
            b"HTTP/1.1 302 Found\r\nlocation: file:///etc/passwd\r\ncontent-length: 0\r\nconnection: close\r\n\r\n",
        );
    });
    let silent = hostile_endpoint(|_| std::thread::sleep(std::time::Duration::from_secs(60)));
    for (what, port, bound, needle) in [
        ("redirect", redirecting, 20, "redirects are not followed"),
        ("silent", silent, 20, "did not answer within"),
    ] {
        let out = out_dir(&format!("hostile-{what}"));
        let t = std::time::Instant::now();
        let o = gta1_bench(
            &bench_dir().join("pro"),
            &out,
            &[
                "--endpoint",
                &format!("http://bench-user:hunter2-secret@127.0.0.1:{port}/v1"),
                "--limit",
                "2",
                "--request-timeout",
                "1.5",
            ],
        );
        let took = t.elapsed();
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(0), "{what}: {stderr}");
        assert!(
            took < std::time::Duration::from_secs(bound),
            "{what}: {took:?}"
        );
        let results = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
        assert_eq!(results.lines().count(), 2, "{what}: {results}");
        assert!(results.contains(needle), "{what}: {results}");
        for file in ["results.jsonl", "report.md", "report.html", "report.json"] {
            let text = std::fs::read_to_string(out.join(file)).unwrap();
            assert!(
                !text.contains("hunter2"),
                "{what}: {file} holds the password"
            );
        }
        assert!(!stderr.contains("hunter2"), "{what}: {stderr}");
        eprintln!("{what}: report after {took:.1?}");
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// `--zoom 2`: every depth from 0 to 2 judged from the one walk per sample, each depth's verdict equal to
/// judging that depth's point against the box by hand, the report's depth table the mean of those, and the
/// run's own verdict the last depth's.
#[test]
fn zoom_scores_every_depth_from_one_run() {
    let data = many_images(4);
    let file = data.join("screenspot_web_v2.json");
    let out = out_dir("zoom");
    let o = bench_command(&file, &data.join("img"), &out)
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .args(["--zoom", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = read_json(&out.join("report.json"));
    let depths = report["zoom"].as_array().expect("a zoom table");
    assert_eq!(depths.len(), 3);
    let results = gta1::bench::read_results(&out.join("results.jsonl"));
    assert_eq!(results.len(), 4);
    let boxes: Vec<Value> = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    for (k, d) in depths.iter().enumerate() {
        let mut correct = 0;
        for r in &results {
            let z = r.zoom.as_ref().expect("each sample has its walk");
            assert_eq!(z.depths.len(), 3);
            assert_eq!(z.steps[0].crop, [0, 0, 2560, 1440]);
            let step = &z.steps[k.min(z.steps.len() - 1)];
            let rec = boxes
                .iter()
                .find(|b| {
                    b["img_filename"].as_str().unwrap()
                        == Path::new(&r.image).file_name().unwrap().to_str().unwrap()
                })
                .unwrap();
            let bb: Vec<f64> = rec["bbox"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let [x, y] = step.point;
            let hit = x >= bb[0] && x <= bb[0] + bb[2] && y >= bb[1] && y <= bb[1] + bb[3];
            assert_eq!(
                z.depths[k].correct, hit,
                "{} depth {k}: ({x}, {y}) in {bb:?}",
                r.id
            );
            correct += hit as usize;
            if k == 2 {
                assert_eq!(r.correct, hit, "the run's verdict is the last depth's");
                assert_eq!(r.prediction, Some(step.point));
            }
        }
        assert_eq!(d["depth"], k);
        assert_eq!(d["correct"], correct, "{d}");
        assert!(d["mean_time_ms"].as_f64().unwrap() > 0.0);
    }
    // Depth 0 is the run without zoom.
    let plain_out = out_dir("zoom-plain");
    let o = bench_command(&file, &data.join("img"), &plain_out)
        .arg("--model")
        .arg(fixtures().join("tiny-scripted"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plain = read_json(&plain_out.join("report.json"));
    assert_eq!(depths[0]["correct"], plain["overall"]["correct"]);
    assert!(plain.get("zoom").is_none());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Zoom-in") && md.contains("| 2 |"), "{md}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("Zoom-in") && html.contains("step 1: box"),
        "report.html shows the steps"
    );
    // Against a gta1 endpoint (--remote-api ground) the same walks and the same table.
    let server = common::server::Server::start(&[]);
    let remote_out = out_dir("zoom-remote-ground");
    let o = bench_command(&file, &data.join("img"), &remote_out)
        .args([
            "--endpoint",
            &server.base,
            "--remote-api",
            "ground",
            "--zoom",
            "2",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let remote = read_json(&remote_out.join("report.json"));
    for k in 0..3 {
        assert_eq!(
            remote["zoom"][k]["correct"], depths[k]["correct"],
            "depth {k}"
        );
        assert_eq!(
            remote["zoom"][k]["mean_calls"], depths[k]["mean_calls"],
            "depth {k}"
        );
    }
    let remote_results = gta1::bench::read_results(&remote_out.join("results.jsonl"));
    for r in &remote_results {
        let here = results.iter().find(|l| l.id == r.id).unwrap();
        let boxes = |x: &gta1::bench::report::SampleResult| -> Vec<[usize; 4]> {
            x.zoom
                .as_ref()
                .unwrap()
                .steps
                .iter()
                .map(|s| s.crop)
                .collect()
        };
        assert_eq!(boxes(r), boxes(here), "{}", r.id);
        assert_eq!(r.prediction, here.prediction, "{}", r.id);
    }
    // Chat completions have no zoom: refused by name.
    let o = bench_command(&file, &data.join("img"), &out_dir("zoom-remote"))
        .args(["--endpoint", "http://127.0.0.1:9", "--zoom", "1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--model") && err.contains("--remote-api ground"),
        "{err}"
    );
}
