//! The one inference pipeline: the prefix KV cache changes no answer, a checkpoint of another architecture is
//! refused by its profile, and a hit reports the time it spent, not the time of the work it skipped.

mod common;

use candle_core::DType;
use common::*;
use gta1::backend::Backend;
use gta1::grounding::profile::Profile;
use gta1::grounding::{GroundOptions, Grounder};
use gta1::model::Compute;
use gta1::pipeline::CacheConfig;

fn grounder(model: &str, backend: Backend, caches: CacheConfig) -> Grounder {
    let compute = Compute {
        device: candle_core::Device::Cpu,
        dtype: DType::F32,
        backend,
        weights: Default::default(),
        quantize: Default::default(),
    };
    Grounder::load(
        &fixtures().join(model),
        Profile::load("gta1-7b").unwrap(),
        &compute,
        caches,
    )
    .unwrap()
}

const NO_CACHE: CacheConfig = CacheConfig {
    image_entries: 0,
    prefix_bytes: 0,
};

#[test]
fn answers_with_the_prefix_cache_equal_answers_without_it() {
    let a = std::fs::read(fixtures().join("image_a.png")).unwrap();
    let b = std::fs::read(fixtures().join("image_b.png")).unwrap();
    // Several instructions per screenshot, two screenshots interleaved, a repeat.
    let calls: [(&[u8], &str); 6] = [
        (&a, "the Save button"),
        (&a, "the search box"),
        (&b, "the Save button"),
        (&a, "the language menu"),
        (&b, "open the File menu"),
        (&a, "the Save button"),
    ];
    let opts = GroundOptions {
        max_new_tokens: Some(10),
        ..Default::default()
    };
    for model in ["tiny-f32", "tiny-tied-v5"] {
        for backend in Backend::available() {
            let cold = grounder(model, backend, NO_CACHE);
            let warm = grounder(model, backend, CacheConfig::default());
            for (k, (img, instruction)) in calls.iter().enumerate() {
                let ci = cold.pipeline.inspect(img, cold.budget(&opts)).unwrap();
                let wi = warm.pipeline.inspect(img, warm.budget(&opts)).unwrap();
                let want = cold
                    .ground_one(&ci, img, instruction, &opts, &|| false)
                    .unwrap();
                let got = warm
                    .ground_one(&wi, img, instruction, &opts, &|| false)
                    .unwrap();
                let tag = format!("{model} on {} call {k}", backend.name());
                assert_eq!(got.raw, want.raw, "{tag}");
                assert_eq!(got.generated_tokens, want.generated_tokens, "{tag}");
                assert_eq!(got.input_ids, want.input_ids, "{tag}");
                assert_eq!(want.timings.cache.prefix_tokens, 0, "{tag}");
                if k > 0 {
                    // Every later call shares at least the system prompt with an earlier one.
                    assert!(
                        got.timings.cache.prefix_tokens > 10,
                        "{tag}: {:?}",
                        got.timings
                    );
                }
                if k == 1 || k == 5 {
                    // Same screenshot as the call before (k = 5 repeats call 0 exactly): the image tokens lie
                    // in the reused prefix, so neither preprocessing nor the vision tower ran.
                    assert_eq!(got.timings.cache.images_encoded, 0, "{tag}");
                    assert_eq!(got.timings.vision, 0.0, "{tag}");
                    assert_eq!(got.timings.preprocess, 0.0, "{tag}");
                }
            }
        }
    }
}

#[test]
fn a_profile_for_another_architecture_is_refused() {
    let src = fixtures().join("tiny-scripted");
    let tmp = std::env::temp_dir().join(format!("gta1-arch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    for f in std::fs::read_dir(&src).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, tmp.join(f.file_name().unwrap())).unwrap();
    }
    let mut cfg: serde_json::Value = read_json(&tmp.join("config.json"));
    cfg["architectures"] = serde_json::json!(["LlavaForConditionalGeneration"]);
    std::fs::write(tmp.join("config.json"), cfg.to_string()).unwrap();
    let e = Grounder::load(
        &tmp,
        Profile::load("gta1-7b").unwrap(),
        &Compute::cpu(DType::F32),
        CacheConfig::default(),
    )
    .err()
    .expect("a mismatch is an error")
    .to_string();
    for part in [
        "gta1-7b",
        "Qwen2_5_VLForConditionalGeneration",
        "LlavaForConditionalGeneration",
        "--profile",
    ] {
        assert!(e.contains(part), "{part} missing in: {e}");
    }
    // The CLI says the same and exits 2 (a setup error, not a crash).
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gta1"))
        .args(["ground", "--profile", "gta1-7b", "--backend", "candle"])
        .arg("--model")
        .arg(&tmp)
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .arg("the Save button")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("LlavaForConditionalGeneration"));
    // A model family gta1 does not load is refused by its config, naming the file and what it loads.
    cfg["model_type"] = serde_json::json!("llava");
    std::fs::write(tmp.join("config.json"), cfg.to_string()).unwrap();
    let e = Grounder::load(
        &tmp,
        Profile::load("gta1-7b").unwrap(),
        &Compute::cpu(DType::F32),
        CacheConfig::default(),
    )
    .err()
    .expect("an unknown model_type is an error")
    .to_string();
    for part in ["config.json", "llava", "qwen2_5_vl", "opencua"] {
        assert!(e.contains(part), "{part} missing in: {e}");
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn a_prompt_longer_than_the_context_is_refused_before_the_vision_tower() {
    let g = grounder("tiny-scripted", Backend::Candle, CacheConfig::default());
    let bytes = std::fs::read(fixtures().join("image_a.png")).unwrap();
    let opts = GroundOptions::default();
    let image = g.pipeline.inspect(&bytes, g.budget(&opts)).unwrap();
    let long = "the Save button ".repeat(2000);
    let e = g
        .ground_one(&image, &bytes, &long, &opts, &|| false)
        .expect_err("too long")
        .to_string();
    assert!(e.contains("context length"), "{e}");
    let stats = &g.pipeline.stats;
    use std::sync::atomic::Ordering::Relaxed;
    assert_eq!(stats.image_misses.load(Relaxed), 0, "no image was encoded");
}

/// A cancelled or timed-out request frees the worker within one layer: the pipeline asks its `cancelled`
/// check before every vision block and every decoder layer, and stops with `Error::Cancelled` at the first
/// yes, wherever in the prefill that falls.
#[test]
fn a_cancelled_prefill_stops_within_one_layer() {
    use std::cell::Cell;
    let g = grounder("tiny-f32", Backend::Candle, NO_CACHE);
    let cfg = &g.pipeline.model.config;
    let (blocks, layers) = (cfg.vision.depth, cfg.text.num_hidden_layers);
    let img = std::fs::read(fixtures().join("image_a.png")).unwrap();
    let opts = GroundOptions {
        max_new_tokens: Some(2),
        ..Default::default()
    };
    let image = g.pipeline.inspect(&img, g.budget(&opts)).unwrap();
    // How often an uncancelled call asks: at least once per block and per layer.
    let asked = Cell::new(0usize);
    g.ground_one(&image, &img, "Save", &opts, &|| {
        asked.set(asked.get() + 1);
        false
    })
    .unwrap();
    assert!(
        asked.get() >= blocks + layers,
        "asked {} times",
        asked.get()
    );
    // Saying yes at any one of those points stops the call there (one more look on the way out at most).
    for stop_at in 1..=asked.get() {
        let n = Cell::new(0usize);
        let r = g.ground_one(&image, &img, "Save", &opts, &|| {
            n.set(n.get() + 1);
            n.get() >= stop_at
        });
        assert!(
            matches!(r, Err(gta1::error::Error::Cancelled)),
            "stop at {stop_at}: {r:?}"
        );
        assert!(
            n.get() <= stop_at + 1,
            "went on after a yes at {stop_at}: asked {}",
            n.get()
        );
    }
}
