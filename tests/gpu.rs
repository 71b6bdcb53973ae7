//! The GPU against the CPU on the tiny checkpoints: vision embeddings, prompt logits and greedy answers agree,
//! the image and prefix caches (in device memory) change no answer, and the memory check counts the device.
//!
//! Every test here runs on each CUDA device the build and driver offer ([`test_gpus`]); on a CPU-only build or
//! machine they have nothing to compare and pass, unless `GTA1_REQUIRE_CUDA=1` (benches/gpu_check.sh), which
//! makes a missing GPU a failure. The grounding test also runs the GPU's code path on the CPU. The parity tests
//! (`tests/parity_model.rs`) run on the GPU too, and the GPU's code path on the CPU.

mod common;

use candle_core::{DType, Device, Tensor};
use common::*;
use gta1::backend::device::{test_gpus, DeviceInfo};
use gta1::backend::Backend;
use gta1::grounding::profile::Profile;
use gta1::grounding::{GroundOptions, Grounder};
use gta1::model::config::CheckpointFiles;
use gta1::model::{Compute, Qwen25VL};
use gta1::pipeline::CacheConfig;
use gta1::preprocess::ImageProcessor;

fn compute(device: &Device, dtype: DType) -> Compute {
    Compute {
        device: device.clone(),
        dtype,
        backend: Backend::Candle,
        weights: Default::default(),
        quantize: Default::default(),
    }
}

/// Vision embeddings, the logits of a whole prompt and 12 greedy steps on `device` against the CPU, both in
/// f32: the same arithmetic in other kernels (cuBLAS sums in another order), so equal within f32 rounding.
#[test]
fn vision_logits_and_greedy_tokens_agree_with_the_cpu() {
    for gpu in test_gpus() {
        let dir = fixtures().join("tiny-f32");
        let files = CheckpointFiles::open(&dir).unwrap();
        let cpu_model = Qwen25VL::load(&dir, &files.config, &Compute::cpu(DType::F32)).unwrap();
        let gpu_model = Qwen25VL::load(&dir, &files.config, &compute(&gpu, DType::F32)).unwrap();
        assert!(!gpu_model.device().is_cpu());
        let processor = ImageProcessor::new(files.preprocessor.clone());
        let bytes = std::fs::read(fixtures().join("image_a.png")).unwrap();
        let img = processor
            .process_bytes(&bytes, processor.default_budget())
            .unwrap();
        let grids = [img.grid_thw];
        let rows = img.pixel_values.len() / 1176;
        let pv = Tensor::from_vec(img.pixel_values.clone(), (rows, 1176), &Device::Cpu).unwrap();
        let vis_cpu = cpu_model.encode_images(&pv, &grids).unwrap();
        let vis_gpu = gpu_model.encode_images(&pv, &grids).unwrap();
        let dv = max_abs_diff(&vis_cpu, &vis_gpu);
        assert!(dv <= 1e-5, "vision embeddings max|Δ| = {dv}");
        let n = img.num_tokens(2);
        let mut ids = vec![1u32, 5, 9, files.config.vision_start_token_id];
        ids.extend(std::iter::repeat_n(files.config.image_token_id, n));
        ids.extend([17u32, 4, 33, 2]);
        let run = |m: &Qwen25VL, vis: &Tensor| {
            let pre = m.prefill(&ids, Some(vis), &grids, ids.len() + 12).unwrap();
            let all = m.logits(&pre.hidden).unwrap();
            let mut logits = m.last_logits(&pre).unwrap();
            let mut state = pre.state;
            let mut tokens = Vec::new();
            for _ in 0..12 {
                let t = logits.argmax(0).unwrap().to_scalar::<u32>().unwrap();
                tokens.push(t);
                logits = m.decode_step(t, &mut state).unwrap();
            }
            (all, tokens)
        };
        let (lc, tc) = run(&cpu_model, &vis_cpu);
        let (lg, tg) = run(&gpu_model, &vis_gpu);
        let dl = max_abs_diff(&lc, &lg);
        assert!(dl <= 1e-4, "prompt logits max|Δ| = {dl}");
        assert_eq!(tc, tg, "greedy tokens");
    }
}

/// The whole grounding call on the GPU, f32 and bf16, gives the CPU's f32 answer; a second instruction on the
/// same screenshot reuses the vision encoding and the prompt prefix kept in device memory and still answers as
/// a cold call does.
#[test]
fn grounding_answers_agree_with_the_cpu_and_the_caches_change_none() {
    // The GPU's code path on the CPU first (candle ops only), then each GPU.
    gta1::backend::device::with_device_path(|| answers_agree_on(&Device::Cpu));
    for gpu in test_gpus() {
        answers_agree_on(&gpu);
    }
}

fn answers_agree_on(gpu: &Device) {
    {
        let load = |c: &Compute, caches| {
            Grounder::load(
                &fixtures().join("tiny-scripted"),
                Profile::load("gta1-7b").unwrap(),
                c,
                caches,
            )
            .unwrap()
        };
        let none = CacheConfig {
            image_entries: 0,
            prefix_bytes: 0,
        };
        let cpu = load(&Compute::cpu(DType::F32), none);
        let img = std::fs::read(fixtures().join("image_a.png")).unwrap();
        let opts = GroundOptions::default();
        let ask = |g: &Grounder, instruction: &str| {
            let i = g.pipeline.inspect(&img, g.budget(&opts)).unwrap();
            g.ground_one(&i, &img, instruction, &opts, &|| false)
                .unwrap()
        };
        for dtype in [DType::F32, DType::BF16] {
            let warm = load(&compute(gpu, dtype), CacheConfig::default());
            for (k, instruction) in ["the Save button", "the search box"].iter().enumerate() {
                let want = ask(&cpu, instruction);
                let got = ask(&warm, instruction);
                assert_eq!(got.raw, want.raw, "{dtype:?} call {k}");
                assert_eq!(got.point, want.point, "{dtype:?} call {k}");
                if k == 1 {
                    assert!(got.timings.cache.prefix_tokens > 10, "{:?}", got.timings);
                }
            }
        }
    }
}

/// On a GPU the memory check reads the device's free memory, and the health line names the GPU.
#[test]
fn the_gpu_names_itself_and_its_memory() {
    for gpu in test_gpus() {
        let info = DeviceInfo::of(&gpu);
        assert!(info.device.starts_with("cuda:"), "{info:?}");
        assert!(info.name.as_deref().is_some_and(|n| !n.is_empty()));
        let (free, total) = (info.memory_free.unwrap(), info.memory_total.unwrap());
        assert!(free > 0 && free <= total, "{info:?}");
        let a = gta1::model::footprint::available_on(&gpu, 1 << 30).unwrap();
        assert!(a.bytes < free && a.source.contains("cuda:"), "{a:?}");
    }
}
