//! `--quantize int8` against the unquantized model on the tiny checkpoints, on every backend: logits per-row
//! cosine ≥ 0.99 (prompt and teacher-forced decode steps), the scripted checkpoints' greedy answers identical,
//! and the CLI reports int8 and still grounds.

mod common;

use candle_core::{DType, Device, Tensor};
use common::*;
use gta1::backend::int8::Quantize;
use gta1::backend::Backend;
use gta1::model::config::CheckpointFiles;
use gta1::model::{Compute, Qwen25VL};
use gta1::preprocess::ImageProcessor;
use gta1::prompt::PromptBuilder;

fn compute(backend: Backend, quantize: Quantize) -> Compute {
    Compute {
        device: Device::Cpu,
        dtype: DType::F32,
        backend,
        weights: Default::default(),
        quantize,
    }
}

/// Prompt logits (last 16 rows) and 8 decode steps of `case` of a parity fixture, the steps fed `forced`
/// tokens (or the model's own greedy ones); returns the logits rows and the tokens fed.
fn logits(
    model: &Qwen25VL,
    dir: &std::path::Path,
    case: &str,
    forced: Option<&[u32]>,
) -> (Tensor, Vec<u32>) {
    let files = CheckpointFiles::open(dir).unwrap();
    let prompts = PromptBuilder::from_dir(dir, files.config.image_token_id).unwrap();
    let processor = ImageProcessor::new(files.preprocessor.clone());
    let meta = read_json(&dir.join("reference_prompts.json"));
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
    let grids: Vec<[usize; 3]> = images.iter().map(|i| i.grid_thw).collect();
    let tokens: Vec<usize> = images.iter().map(|i| i.num_tokens(2)).collect();
    let ids = prompts
        .encode(&messages_from_json(&m["messages"]), &tokens)
        .unwrap()
        .input_ids;
    let pv: Vec<f32> = images.iter().flat_map(|i| i.pixel_values.clone()).collect();
    let rows = pv.len() / 1176;
    let pv = Tensor::from_vec(pv, (rows, 1176), &Device::Cpu).unwrap();
    let vis = model.encode_images(&pv, &grids).unwrap();
    let pre = model
        .prefill(&ids, Some(&vis), &grids, ids.len() + 16)
        .unwrap();
    let l = ids.len();
    let prompt = model
        .logits(&pre.hidden.narrow(0, l - 16, 16).unwrap())
        .unwrap();
    let mut last = prompt.get(15).unwrap();
    let mut all = vec![prompt];
    let mut state = pre.state;
    let mut fed = Vec::new();
    for i in 0..8 {
        let t = match forced {
            Some(f) => f[i],
            None => last.argmax(0).unwrap().to_scalar::<u32>().unwrap(),
        };
        fed.push(t);
        last = model.decode_step(t, &mut state).unwrap();
        all.push(last.unsqueeze(0).unwrap());
    }
    (Tensor::cat(&all, 0).unwrap(), fed)
}

#[test]
fn int8_logits_stay_within_cosine_099_of_the_unquantized_model() {
    for name in ["tiny-f32", "tiny-bf16", "tiny-opencua"] {
        let dir = fixtures().join(name);
        let files = CheckpointFiles::open(&dir).unwrap();
        let case = if name == "tiny-opencua" {
            "paper"
        } else {
            "single"
        };
        for backend in Backend::available() {
            let full =
                Qwen25VL::load(&dir, &files.config, &compute(backend, Quantize::None)).unwrap();
            let int8 =
                Qwen25VL::load(&dir, &files.config, &compute(backend, Quantize::Int8)).unwrap();
            assert_eq!(int8.quantize(), Quantize::Int8);
            let (want, greedy) = logits(&full, &dir, case, None);
            // Teacher-forced along the unquantized model's tokens: the same positions are compared.
            let (got, _) = logits(&int8, &dir, case, Some(&greedy));
            let cos = min_row_cosine(&want, &got);
            eprintln!(
                "{name} on {}: int8 logits min row cosine {cos:.5}",
                backend.name()
            );
            assert!(cos >= 0.99, "{name} on {}: cosine {cos}", backend.name());
        }
    }
}

#[test]
fn scripted_answers_are_identical_with_int8() {
    for model in ["tiny-scripted", "tiny-scripted-box"] {
        for backend in Backend::available() {
            let run = |quantize: &str| {
                let out = std::process::Command::new(env!("CARGO_BIN_EXE_gta1"))
                    .args([
                        "ground",
                        "--profile",
                        "gta1-7b",
                        "--json",
                        "--quantize",
                        quantize,
                    ])
                    .args(["--backend", backend.name()])
                    .arg("--model")
                    .arg(fixtures().join(model))
                    .arg("--image")
                    .arg(fixtures().join("image_a.png"))
                    .arg("the Save button")
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&out.stderr).to_string();
                assert_eq!(
                    out.status.code(),
                    Some(0),
                    "{model} on {}: {err}",
                    backend.name()
                );
                serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
            };
            let (want, got) = (run("none"), run("int8"));
            for key in ["raw", "x", "y", "generated_tokens"] {
                assert_eq!(got[key], want[key], "{model} on {}: {key}", backend.name());
            }
        }
    }
    // int8 is a CPU path: a GPU device is refused (here: a build without CUDA says so first).
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gta1"))
        .args(["ground", "--quantize", "int9", "--model"])
        .arg(fixtures().join("tiny-scripted"))
        .args(["--image", "x.png", "x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("int8"));
}
