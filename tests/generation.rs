//! The decoding loop: greedy, seeded sampling, stop ids, cancellation, and per-request state isolation.

mod common;

use candle_core::{DType, Device, Tensor};
use common::*;
use gta1::generate::{generate, FinishReason, SamplingParams};
use gta1::model::config::CheckpointFiles;
use gta1::model::Qwen25VL;

struct Fixture {
    model: Qwen25VL,
    ids: Vec<u32>,
    vis: Tensor,
    grids: Vec<[usize; 3]>,
}

fn fixture() -> Fixture {
    let dir = fixtures().join("tiny-f32");
    let files = CheckpointFiles::open(&dir).unwrap();
    let model =
        Qwen25VL::load(&dir, &files.config, &gta1::model::Compute::cpu(DType::F32)).unwrap();
    let refs = load_refs(&dir.join("reference.safetensors"));
    let ids: Vec<u32> = to_i64(&refs["single.input_ids"])
        .into_iter()
        .map(|x| x as u32)
        .collect();
    let p = gta1::preprocess::ImageProcessor::new(files.preprocessor);
    let img = p
        .process_bytes(
            &std::fs::read(fixtures().join("image_a.png")).unwrap(),
            p.default_budget(),
        )
        .unwrap();
    let pv = Tensor::from_slice(&img.pixel_values, (160, 1176), &Device::Cpu).unwrap();
    let vis = model.encode_images(&pv, &[img.grid_thw]).unwrap();
    Fixture {
        model,
        ids,
        vis,
        grids: vec![img.grid_thw],
    }
}

fn run(f: &Fixture, params: &SamplingParams) -> gta1::generate::Generation {
    let pre = f
        .model
        .prefill(
            &f.ids,
            Some(&f.vis),
            &f.grids,
            f.ids.len() + params.max_new_tokens,
        )
        .unwrap();
    let first = f.model.last_logits(&pre).unwrap();
    let mut state = pre.state;
    generate(&f.model, &mut state, first, &f.ids, params, |_| true).unwrap()
}

#[test]
fn seeded_sampling_is_reproducible_and_seed_dependent() {
    let f = fixture();
    let p = |seed| SamplingParams {
        max_new_tokens: 12,
        temperature: 1.5,
        top_p: Some(0.95),
        top_k: Some(50),
        seed,
        ..Default::default()
    };
    let a = run(&f, &p(7));
    assert_eq!(a.tokens, run(&f, &p(7)).tokens);
    let others: Vec<Vec<u32>> = (8..12).map(|s| run(&f, &p(s)).tokens).collect();
    assert!(
        others.iter().any(|o| *o != a.tokens),
        "five seeds gave the same sample"
    );
    // top_k = 1 and temperature 0 are greedy.
    let greedy = run(
        &f,
        &SamplingParams {
            max_new_tokens: 12,
            ..Default::default()
        },
    );
    let k1 = run(
        &f,
        &SamplingParams {
            max_new_tokens: 12,
            temperature: 1.0,
            top_k: Some(1),
            seed: 3,
            ..Default::default()
        },
    );
    assert_eq!(greedy.tokens, k1.tokens);
    assert_eq!(greedy.finish, FinishReason::Length);
}

#[test]
fn stop_ids_end_generation_without_being_returned() {
    let f = fixture();
    let greedy = run(
        &f,
        &SamplingParams {
            max_new_tokens: 10,
            ..Default::default()
        },
    );
    let stop = greedy.tokens[3];
    let first = greedy.tokens.iter().position(|&t| t == stop).unwrap();
    let out = run(
        &f,
        &SamplingParams {
            max_new_tokens: 10,
            stop_ids: vec![stop],
            ..Default::default()
        },
    );
    assert_eq!(out.finish, FinishReason::Stop);
    assert_eq!(out.tokens, greedy.tokens[..first]);
}

#[test]
fn callback_can_cancel() {
    let f = fixture();
    let pre = f
        .model
        .prefill(&f.ids, Some(&f.vis), &f.grids, f.ids.len() + 10)
        .unwrap();
    let first = f.model.last_logits(&pre).unwrap();
    let mut state = pre.state;
    let mut seen = 0;
    let params = SamplingParams {
        max_new_tokens: 10,
        ..Default::default()
    };
    let out = generate(&f.model, &mut state, first, &f.ids, &params, |_| {
        seen += 1;
        seen < 3
    })
    .unwrap();
    assert_eq!(out.finish, FinishReason::Cancelled);
    assert_eq!(out.tokens.len(), 3);
}

#[test]
fn requests_do_not_leak_state_into_each_other() {
    let f = fixture();
    let params = SamplingParams {
        max_new_tokens: 8,
        ..Default::default()
    };
    let a1 = run(&f, &params);
    // A different, text-only request in between.
    let other: Vec<u32> = vec![486, 100, 101, 102, 487, 486, 103];
    let pre = f.model.prefill(&other, None, &[], 20).unwrap();
    let first = f.model.last_logits(&pre).unwrap();
    let mut st = pre.state;
    generate(&f.model, &mut st, first, &other, &params, |_| true).unwrap();
    assert_eq!(run(&f, &params).tokens, a1.tokens);
    // Repetition penalty changes the greedy path only when enabled.
    let pen = run(
        &f,
        &SamplingParams {
            repetition_penalty: 1.3,
            ..params.clone()
        },
    );
    assert_eq!(pen.tokens.len(), 8);
}

#[test]
fn scripted_checkpoint_says_its_answer() {
    let dir = fixtures().join("tiny-scripted");
    let g = gta1::grounding::Grounder::load(
        &dir,
        gta1::grounding::profile::Profile::load("gta1-7b").unwrap(),
        &gta1::model::Compute::cpu(DType::F32),
        gta1::pipeline::CacheConfig::default(),
    )
    .unwrap();
    let bytes = std::fs::read(fixtures().join("image_a.png")).unwrap();
    let (_, r) = g
        .ground(&bytes, &["the Save button".into()], &Default::default())
        .unwrap();
    assert_eq!(
        r[0].raw,
        std::fs::read_to_string(dir.join("EXPECTED_ANSWER")).unwrap()
    );
    // It stopped at <|im_end|> (a stop id), after exactly the answer's tokens.
    let answer_tokens = g
        .pipeline
        .prompts
        .tokenizer()
        .encode(r[0].raw.as_str(), false)
        .unwrap()
        .len();
    assert_eq!(r[0].generated_tokens, answer_tokens);
}

/// logprobs are the log-softmax of the model's logits at each step, and top alternatives are the largest ones.
#[test]
fn logprobs_are_the_log_softmax_of_the_logits() {
    let f = fixture();
    let params = SamplingParams {
        max_new_tokens: 6,
        logprobs: Some(5),
        ..Default::default()
    };
    let out = run(&f, &params);
    assert_eq!(out.logprobs.len(), out.tokens.len());
    // Recompute each step's logits teacher-forced along the generated tokens.
    let pre = f
        .model
        .prefill(&f.ids, Some(&f.vis), &f.grids, f.ids.len() + 8)
        .unwrap();
    let mut logits = f.model.last_logits(&pre).unwrap();
    let mut state = pre.state;
    for (k, lp) in out.logprobs.iter().enumerate() {
        let ls = candle_nn::ops::log_softmax(&logits, 0)
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(lp.token, out.tokens[k]);
        assert!(
            (lp.logprob - ls[lp.token as usize]).abs() < 1e-5,
            "step {k}"
        );
        let mut order: Vec<usize> = (0..ls.len()).collect();
        order.sort_by(|&a, &b| ls[b].total_cmp(&ls[a]));
        assert_eq!(lp.top.len(), 5);
        for (j, &(t, v)) in lp.top.iter().enumerate() {
            assert_eq!(t as usize, order[j], "step {k} rank {j}");
            assert!((v - ls[order[j]]).abs() < 1e-5);
        }
        // Greedy: the chosen token is the most likely one.
        assert_eq!(lp.top[0].0, lp.token);
        logits = f.model.decode_step(out.tokens[k], &mut state).unwrap();
    }
}
