//! The model against transformers (f32, eager) on the tiny random checkpoints: integer stages exact, vision
//! embeddings ≤ 1e-5, prefill and 8 decode-step logits ≤ 1e-4, 16 greedy tokens identical (spec §7.4).
//! Fixtures: tiny-f32 (flat hub config, legacy names, untied), tiny-tied-v5 (v5 config, new names, sharded,
//! tied), tiny-bf16 (4.5x nested config, bf16 on disk).

mod common;

use candle_core::{DType, Device, Tensor};
use common::*;
use gta1::backend::Backend;
use gta1::generate::{generate, SamplingParams};
use gta1::model::config::CheckpointFiles;
use gta1::model::vision::WindowLayout;
use gta1::model::{Compute, Qwen25VL};
use gta1::preprocess::ImageProcessor;
use gta1::prompt::PromptBuilder;

const CASES: [&str; 3] = ["single", "even", "multi"];

struct Report {
    vision: f32,
    prefill: f32,
    decode: f32,
}

/// Runs [`check_checkpoint_on`] on every available backend (candle, and oneDNN when its library loads) that has
/// products in `dtype` on this CPU (oneDNN has no bf16 products on AVX2-only CPUs), and on a GPU when this
/// build has CUDA and one is present (`GTA1_REQUIRE_CUDA=1`: must be), with the same criteria.
fn check_checkpoint(name: &str, dtype: DType) {
    for backend in Backend::available()
        .into_iter()
        .filter(|b| b.computes(dtype))
    {
        check_checkpoint_on(name, dtype, backend, &Device::Cpu);
    }
    for gpu in gta1::backend::device::test_gpus() {
        check_checkpoint_on(name, dtype, Backend::Candle, &gpu);
    }
}

fn check_checkpoint_on(name: &str, dtype: DType, backend: Backend, device: &Device) -> Report {
    let dir = fixtures().join(name);
    let files = CheckpointFiles::open(&dir).unwrap();
    let compute = Compute {
        device: device.clone(),
        dtype,
        backend,
        weights: Default::default(),
        quantize: Default::default(),
    };
    let model = Qwen25VL::load(&dir, &files.config, &compute).unwrap();
    let name = &format!(
        "{name} on {} ({})",
        backend.name(),
        gta1::backend::device::label(device)
    );
    let prompts = PromptBuilder::from_dir(&dir, files.config.image_token_id).unwrap();
    let processor = ImageProcessor::new(files.preprocessor.clone());
    let refs = load_refs(&dir.join("reference.safetensors"));
    let meta = read_json(&dir.join("reference_prompts.json"));
    let mut worst = Report {
        vision: 0.0,
        prefill: 0.0,
        decode: 0.0,
    };
    for case in CASES {
        let r = |k: &str| refs[&format!("{case}.{k}")].clone();
        let m = &meta[case];
        // Images → pixel_values (bit-exact with the reference processor).
        let images: Vec<_> = m["images"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                let bytes = std::fs::read(fixtures().join(f.as_str().unwrap())).unwrap();
                processor
                    .process_bytes(&bytes, processor.default_budget())
                    .unwrap()
            })
            .collect();
        let mut pv: Vec<f32> = Vec::new();
        for im in &images {
            pv.extend_from_slice(&im.pixel_values);
        }
        assert_eq!(
            sha256_f32(&pv),
            m["pixel_values_sha256"].as_str().unwrap(),
            "{name}/{case}: pixel_values"
        );
        let grids: Vec<[usize; 3]> = images.iter().map(|i| i.grid_thw).collect();
        assert_eq!(
            grids.iter().flatten().copied().collect::<Vec<_>>(),
            to_usize(&r("image_grid_thw"))
        );
        // Prompt → input_ids.
        let messages = messages_from_json(&m["messages"]);
        let tokens: Vec<usize> = images.iter().map(|i| i.num_tokens(2)).collect();
        let enc = prompts.encode(&messages, &tokens).unwrap();
        assert_eq!(
            enc.text,
            m["text"].as_str().unwrap(),
            "{name}/{case}: prompt text"
        );
        let ids: Vec<u32> = to_i64(&r("input_ids"))
            .into_iter()
            .map(|x| x as u32)
            .collect();
        assert_eq!(enc.input_ids, ids, "{name}/{case}: input_ids");
        // Integer stages: window layout, positions, rope delta.
        let layout = WindowLayout::new(&grids, 2, files.config.vision.window_merged());
        assert_eq!(
            layout.window_index,
            to_usize(&r("window_index")),
            "{name}/{case}: window_index"
        );
        assert_eq!(
            layout.cu_window_seqlens,
            to_usize(&r("cu_window_seqlens")),
            "{name}/{case}: cu_window_seqlens"
        );
        assert_eq!(
            layout.cu_seqlens,
            to_usize(&r("cu_seqlens")),
            "{name}/{case}: cu_seqlens"
        );
        let pos = model.positions(&ids, &grids).unwrap();
        let want_pos = r("position_ids").to_vec2::<i64>().unwrap();
        assert_eq!(
            [pos.t.clone(), pos.h.clone(), pos.w.clone()].to_vec(),
            want_pos,
            "{name}/{case}: position ids"
        );
        assert_eq!(
            pos.rope_delta,
            to_i64(&r("rope_deltas"))[0],
            "{name}/{case}: rope_deltas"
        );
        // Vision tower.
        let rows: usize = grids.iter().map(|g| g[0] * g[1] * g[2]).sum();
        let pixel_values = Tensor::from_vec(pv, (rows, 1176), &Device::Cpu)
            .unwrap()
            .reshape(((), 1176))
            .unwrap();
        let vis = model.encode_images(&pixel_values, &grids).unwrap();
        let dv = max_abs_diff(&vis, &r("vision_embeds"));
        // Prefill.
        let pre = model
            .prefill(&ids, Some(&vis), &grids, ids.len() + 32)
            .unwrap();
        let l = ids.len();
        let logits = model
            .logits(&pre.hidden.narrow(0, l - 16, 16).unwrap())
            .unwrap();
        let dp = max_abs_diff(&logits, &r("logits_tail"));
        // 8 teacher-forced decode steps along the reference's greedy tokens.
        let greedy: Vec<u32> = to_i64(&r("greedy_tokens"))
            .into_iter()
            .map(|x| x as u32)
            .collect();
        let want_steps = r("decode_logits");
        let mut state = pre.state;
        let mut dd: f32 = 0.0;
        let mut step_logits = Vec::new();
        for (i, &tok) in greedy.iter().take(8).enumerate() {
            let lg = model.decode_step(tok, &mut state).unwrap();
            step_logits.push(lg.clone());
            dd = dd.max(max_abs_diff(&lg, &want_steps.get(i).unwrap()));
        }
        if dtype == DType::F32 {
            assert!(dv <= 1e-5, "{name}/{case}: vision max|Δ| = {dv}");
            assert!(dp <= 1e-4, "{name}/{case}: prefill logits max|Δ| = {dp}");
            assert!(dd <= 1e-4, "{name}/{case}: decode logits max|Δ| = {dd}");
            // Greedy decoding through the real loop: 16 identical tokens.
            let pre = model
                .prefill(&ids, Some(&vis), &grids, ids.len() + 16)
                .unwrap();
            let first = model.last_logits(&pre).unwrap();
            let mut state = pre.state;
            let params = SamplingParams {
                max_new_tokens: 16,
                ..Default::default()
            };
            let out = generate(&model, &mut state, first, &ids, &params, |_| true).unwrap();
            assert_eq!(out.tokens, greedy, "{name}/{case}: greedy tokens");
        } else {
            // bf16 compute against the f32 reference: the criteria of spec §7.4.
            let cos = min_row_cosine(&logits, &r("logits_tail"));
            let steps = Tensor::stack(&step_logits, 0).unwrap();
            let cos_d = min_row_cosine(&steps, &want_steps);
            assert!(
                cos >= 0.999 && cos_d >= 0.999,
                "{name}/{case}: bf16 cosine {cos} / {cos_d}"
            );
            let vcos = min_row_cosine(&vis, &r("vision_embeds"));
            assert!(vcos >= 0.999, "{name}/{case}: bf16 vision cosine {vcos}");
            // Greedy decoding in bf16 gives the f32 reference's tokens.
            let pre = model
                .prefill(&ids, Some(&vis), &grids, ids.len() + 16)
                .unwrap();
            let first = model.last_logits(&pre).unwrap();
            let mut state = pre.state;
            let params = SamplingParams {
                max_new_tokens: 16,
                ..Default::default()
            };
            let out = generate(&model, &mut state, first, &ids, &params, |_| true).unwrap();
            // Greedy bf16 tokens equal the reference's up to the first step where the f32 logits themselves
            // are a near tie (top-2 gap below bf16's own logit error, measured above): no bf16 path can be
            // expected to break such a tie the same way. Random tiny models have some.
            if let Some(d) = out.tokens.iter().zip(&greedy).position(|(a, b)| a != b) {
                let gap = f32_top2_gap(&dir, &files, backend, &ids, &vis, &grids, &greedy, d);
                assert!(
                    gap < 2.0 * dp.max(dd),
                    "{name}/{case}: bf16 greedy tokens diverge at step {d} where the f32 top-2 gap is {gap}: {:?} vs {:?}",
                    out.tokens,
                    greedy
                );
                eprintln!("{name}/{case}: bf16 greedy tokens equal for {d} steps, then an f32 near tie (gap {gap:.4})");
            }
        }
        worst.vision = worst.vision.max(dv);
        worst.prefill = worst.prefill.max(dp);
        worst.decode = worst.decode.max(dd);
    }
    eprintln!(
        "{name} {dtype:?}: vision max|Δ| {:.2e}, prefill logits {:.2e}, decode logits {:.2e}",
        worst.vision, worst.prefill, worst.decode
    );
    worst
}

/// The gap between the two largest f32 logits before greedy token `step`, teacher-forced along `greedy`.
#[allow(clippy::too_many_arguments)]
fn f32_top2_gap(
    dir: &std::path::Path,
    files: &CheckpointFiles,
    backend: Backend,
    ids: &[u32],
    vis: &Tensor,
    grids: &[[usize; 3]],
    greedy: &[u32],
    step: usize,
) -> f32 {
    let compute = Compute {
        device: Device::Cpu,
        dtype: DType::F32,
        backend,
        weights: Default::default(),
        quantize: Default::default(),
    };
    let model = Qwen25VL::load(dir, &files.config, &compute).unwrap();
    let vis = vis.to_dtype(DType::F32).unwrap();
    let pre = model
        .prefill(ids, Some(&vis), grids, ids.len() + 16)
        .unwrap();
    let mut logits = model.last_logits(&pre).unwrap();
    let mut state = pre.state;
    for &tok in &greedy[..step] {
        logits = model.decode_step(tok, &mut state).unwrap();
    }
    let mut v = logits.to_vec1::<f32>().unwrap();
    v.sort_by(|a, b| b.total_cmp(a));
    v[0] - v[1]
}

/// The GPU's code path — candle ops for attention and every element-wise pass, greedy sampling where the
/// logits lie — here on the CPU (no GPU is needed to check every line a GPU runs but its CUDA kernels): the
/// f32 and bf16 criteria as above.
#[test]
fn the_gpu_code_path_meets_the_same_criteria_on_the_cpu() {
    gta1::backend::device::with_device_path(|| {
        check_checkpoint_on("tiny-f32", DType::F32, Backend::Candle, &Device::Cpu);
        check_checkpoint_on("tiny-tied-v5", DType::F32, Backend::Candle, &Device::Cpu);
        check_checkpoint_on("tiny-bf16", DType::BF16, Backend::Candle, &Device::Cpu);
    });
}

#[test]
fn f32_checkpoint_computed_in_bf16_is_close() {
    check_checkpoint("tiny-f32", DType::BF16);
}

#[test]
fn f32_untied_legacy_names_flat_config() {
    check_checkpoint("tiny-f32", DType::F32);
}

#[test]
fn f32_tied_new_names_sharded_v5_config() {
    let dir = fixtures().join("tiny-tied-v5");
    assert!(dir.join("model.safetensors.index.json").exists());
    check_checkpoint("tiny-tied-v5", DType::F32);
}

#[test]
fn bf16_checkpoint_computed_in_f32_is_exact() {
    check_checkpoint("tiny-bf16", DType::F32);
}

#[test]
fn bf16_checkpoint_computed_in_bf16_is_close() {
    check_checkpoint("tiny-bf16", DType::BF16);
}

#[test]
fn missing_and_misshaped_tensors_name_the_tensor() {
    let src = fixtures().join("tiny-f32");
    let tmp = std::env::temp_dir().join(format!("gta1-bad-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    std::fs::copy(src.join("config.json"), tmp.join("config.json")).unwrap();
    let mut tensors =
        candle_core::safetensors::load(src.join("model.safetensors"), &Device::Cpu).unwrap();
    tensors.remove("model.norm.weight");
    candle_core::safetensors::save(&tensors, tmp.join("model.safetensors")).unwrap();
    let files = CheckpointFiles::open(&tmp).unwrap();
    let e = Qwen25VL::load(&tmp, &files.config, &Compute::cpu(DType::F32))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("model.norm.weight"), "{e}");
    tensors.insert(
        "model.norm.weight".into(),
        Tensor::zeros(63, DType::F32, &Device::Cpu).unwrap(),
    );
    candle_core::safetensors::save(&tensors, tmp.join("model.safetensors")).unwrap();
    let e = Qwen25VL::load(&tmp, &files.config, &Compute::cpu(DType::F32))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("model.norm.weight") && e.contains("64"), "{e}");
    std::fs::remove_dir_all(&tmp).unwrap();
}
