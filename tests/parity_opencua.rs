//! The OpenCUA family (the GTA1 paper's GTA1-32B, Salesforce's GTA1-7B) against its references, on the two
//! layout fixtures of `tests/fixtures/generate_opencua_fixtures.py`: `tiny-opencua` (model_type opencua,
//! vision_tower.* names) and `tiny-salesforce` (qwen2_5_vl without mrope_section, Qwen-style names), both with
//! a tiktoken tokenizer (Qwen2.5-VL's ranks, Kimi's split pattern read from the Python file).
//!
//! Equal to the references: input ids of Python `tiktoken` (a set of strings and the rendered prompts), the
//! prompt text, pixel_values, the 1-D position ids, and the greedy tokens of transformers' Qwen2.5-VL run with
//! explicit 1-D positions; logits (a sampled set of vocabulary columns) within 1e-4 in f32.

mod common;

use candle_core::{DType, Device, Tensor};
use common::*;
use gta1::backend::Backend;
use gta1::generate::{generate, SamplingParams};
use gta1::model::config::{CheckpointFiles, Family, Positions};
use gta1::model::{Compute, Qwen25VL};
use gta1::preprocess::ImageProcessor;
use gta1::prompt::PromptBuilder;

const FIXTURES: [(&str, Family); 2] = [
    ("tiny-opencua", Family::OpenCua),
    ("tiny-salesforce", Family::Qwen25VL),
];

#[test]
fn the_tiktoken_tokenizer_gives_pythons_ids() {
    for (name, _) in FIXTURES {
        let dir = fixtures().join(name);
        let files = CheckpointFiles::open(&dir).unwrap();
        let prompts = PromptBuilder::from_dir(&dir, files.config.image_token_id).unwrap();
        let meta = read_json(&dir.join("reference_prompts.json"));
        let cases = meta["tokenizer"].as_array().unwrap();
        assert!(cases.len() >= 10);
        for c in cases {
            let text = c["text"].as_str().unwrap();
            let want: Vec<u32> = c["ids"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap() as u32)
                .collect();
            let got = prompts.tokenizer().encode(text, false).unwrap();
            assert_eq!(got.get_ids(), want.as_slice(), "{name}: {text:?}");
            // And back: special tokens kept, the text comes back whole.
            let back = prompts.tokenizer().decode(&want, false).unwrap();
            assert_eq!(back, text, "{name}: decode");
        }
    }
}

#[test]
fn config_family_positions_and_weight_names_are_read_from_the_checkpoint() {
    for (name, family) in FIXTURES {
        let files = CheckpointFiles::open(fixtures().join(name)).unwrap();
        assert_eq!(files.config.family, family, "{name}");
        assert_eq!(files.config.text.positions, Positions::Linear, "{name}");
        assert_eq!(files.config.image_token_id, 151_664, "{name}");
        assert_eq!(files.generation.eos_token_ids, vec![151_644], "{name}");
    }
    // The Qwen2.5-VL fixtures keep M-RoPE.
    let qwen = CheckpointFiles::open(fixtures().join("tiny-f32")).unwrap();
    assert_eq!(qwen.config.text.positions, Positions::MRope);
}

fn check(name: &str, device: &Device) {
    let dir = fixtures().join(name);
    let files = CheckpointFiles::open(&dir).unwrap();
    let compute = Compute {
        device: device.clone(),
        dtype: DType::F32,
        backend: Backend::Candle,
        weights: Default::default(),
        quantize: Default::default(),
    };
    let model = Qwen25VL::load(&dir, &files.config, &compute).unwrap();
    let prompts = PromptBuilder::from_dir(&dir, files.config.image_token_id).unwrap();
    let processor = ImageProcessor::new(files.preprocessor.clone());
    let refs = load_refs(&dir.join("reference.safetensors"));
    let meta = read_json(&dir.join("reference_prompts.json"));
    let (mut worst_prompt, mut worst_decode) = (0f32, 0f32);
    for case in ["paper", "multi"] {
        let tag = format!("{name}/{case} on {}", gta1::backend::device::label(device));
        let r = |k: &str| refs[&format!("{case}.{k}")].clone();
        let m = &meta[case];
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
            "{tag}: pixel_values"
        );
        let grids: Vec<[usize; 3]> = images.iter().map(|i| i.grid_thw).collect();
        let tokens: Vec<usize> = images.iter().map(|i| i.num_tokens(2)).collect();
        let enc = prompts
            .encode(&messages_from_json(&m["messages"]), &tokens)
            .unwrap();
        assert_eq!(enc.text, m["text"].as_str().unwrap(), "{tag}: prompt text");
        let ids: Vec<u32> = to_i64(&r("input_ids"))
            .into_iter()
            .map(|x| x as u32)
            .collect();
        assert_eq!(enc.input_ids, ids, "{tag}: input_ids");
        let pos = model.positions(&ids, &grids).unwrap();
        let want_pos = r("position_ids").to_vec2::<i64>().unwrap();
        assert_eq!(
            vec![pos.t.clone(), pos.h.clone(), pos.w.clone()],
            want_pos,
            "{tag}: position ids"
        );
        assert_eq!(pos.rope_delta, 0);
        let rows = pv.len() / 1176;
        let pixel_values = Tensor::from_vec(pv, (rows, 1176), &Device::Cpu).unwrap();
        let vis = model.encode_images(&pixel_values, &grids).unwrap();
        let index = r("logits_index").to_dtype(DType::U32).unwrap();
        let sampled = |t: &Tensor| {
            t.to_device(&Device::Cpu)
                .unwrap()
                .index_select(&index, 1)
                .unwrap()
        };
        let pre = model
            .prefill(&ids, Some(&vis), &grids, ids.len() + 16)
            .unwrap();
        let l = ids.len();
        let tail = model
            .logits(&pre.hidden.narrow(0, l - 4, 4).unwrap())
            .unwrap();
        let dp = max_abs_diff(&sampled(&tail), &r("logits_tail"));
        assert!(dp <= 1e-4, "{tag}: prompt logits max|Δ| = {dp}");
        worst_prompt = worst_prompt.max(dp);
        let greedy: Vec<u32> = to_i64(&r("greedy_tokens"))
            .into_iter()
            .map(|x| x as u32)
            .collect();
        let want_steps = r("decode_logits");
        let mut state = pre.state;
        for (i, &tok) in greedy.iter().enumerate() {
            let lg = model
                .decode_step(tok, &mut state)
                .unwrap()
                .unsqueeze(0)
                .unwrap();
            let d = max_abs_diff(&sampled(&lg), &want_steps.narrow(0, i, 1).unwrap());
            assert!(d <= 1e-4, "{tag}: decode step {i} logits max|Δ| = {d}");
            worst_decode = worst_decode.max(d);
        }
        // Greedy decoding through the real loop.
        let pre = model
            .prefill(&ids, Some(&vis), &grids, ids.len() + 16)
            .unwrap();
        let first = model.last_logits(&pre).unwrap();
        let mut state = pre.state;
        let params = SamplingParams {
            max_new_tokens: greedy.len(),
            ..Default::default()
        };
        let out = generate(&model, &mut state, first, &ids, &params, |_| true).unwrap();
        assert_eq!(out.tokens, greedy, "{tag}: greedy tokens");
        let answer = prompts.decode(&out.tokens).unwrap();
        if !greedy.contains(&151_644) {
            assert_eq!(answer, m["answer"].as_str().unwrap(), "{tag}: answer text");
        }
    }
    eprintln!(
        "{name} on {}: prompt logits max|Δ| {worst_prompt:.2e}, decode logits {worst_decode:.2e}",
        gta1::backend::device::label(device)
    );
}

#[test]
fn both_layouts_answer_as_transformers_with_1d_positions() {
    for (name, _) in FIXTURES {
        check(name, &Device::Cpu);
        for gpu in gta1::backend::device::test_gpus() {
            check(name, &gpu);
        }
    }
    // The GPU's code path on the CPU, too.
    gta1::backend::device::with_device_path(|| check("tiny-opencua", &Device::Cpu));
}

#[test]
fn what_cannot_be_understood_is_refused_naming_the_file() {
    let src = fixtures().join("tiny-opencua");
    let tmp = std::env::temp_dir().join(format!("gta1-opencua-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    for f in ["tiktoken.model", "tokenizer_config.json", "config.json"] {
        std::fs::copy(src.join(f), tmp.join(f)).unwrap();
    }
    let load = || {
        PromptBuilder::from_dir(&tmp, 151_664)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    // No Python file: where the pattern should be.
    let e = load();
    assert!(
        e.contains("tokenization_*.py") && e.contains("pat_str"),
        "{e}"
    );
    // A Python file without a readable pattern.
    std::fs::write(tmp.join("tokenization_opencua.py"), "pat_str = build()\n").unwrap();
    let e = load();
    assert!(
        e.contains("tokenization_opencua.py") && e.contains("pat_str"),
        "{e}"
    );
    // A pattern that does not compile.
    std::fs::write(
        tmp.join("tokenization_opencua.py"),
        "pat_str = r\"(unclosed\"\n",
    )
    .unwrap();
    let e = load();
    assert!(
        e.contains("tokenization_opencua.py") && e.contains("does not compile"),
        "{e}"
    );
    // A broken ranks file.
    std::fs::copy(
        src.join("tokenization_opencua.py"),
        tmp.join("tokenization_opencua.py"),
    )
    .unwrap();
    std::fs::write(tmp.join("tiktoken.model"), "IQ== 0\nnot-base64! 1\n").unwrap();
    let e = load();
    assert!(e.contains("tiktoken.model line 2"), "{e}");
    // No tokenizer at all.
    std::fs::remove_file(tmp.join("tiktoken.model")).unwrap();
    let e = load();
    assert!(
        e.contains("no tokenizer") && e.contains("tiktoken.model"),
        "{e}"
    );
    // An unknown model family.
    let cfg = std::fs::read_to_string(src.join("config.json"))
        .unwrap()
        .replace("\"opencua\"", "\"llava\"");
    std::fs::write(tmp.join("config.json"), cfg).unwrap();
    let e = CheckpointFiles::open(&tmp).err().unwrap().to_string();
    assert!(
        e.contains("config.json") && e.contains("llava") && e.contains("opencua"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
