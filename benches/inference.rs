//! Criterion benchmarks of the per-request hot paths at Qwen2.5-VL-7B shapes (random weights, real config):
//! preprocessing of 1080p and 4K screenshots, one windowed and one full-attention vision block on a 1920×1080
//! screenshot (10,764 patches), and one 7B decoder layer decode step over a 2,800-token cache; and the two seams
//! on their own on every available backend × dtype: `linear/*` and `attention/*` (oneDNN when its library loads,
//! see docs/performance.md).
//! The multi-second whole-model passes are timed by `benches/model_shapes.rs`.
//!
//! Run: `cargo bench --bench inference`. Compare with `python benches/torch_reference.py`.

mod common;

use candle_core::{DType, Device, Module, Tensor};
use common::*;
use criterion::{criterion_group, criterion_main, Criterion};
use gta1::backend::Backend;
use gta1::model::attention::{attention, Mask};
use gta1::model::config::PreprocessorConfig;
use gta1::model::layers::{Epilogue, Linear, Products};
use gta1::model::text::TextModel;
use gta1::model::vision::{VisionBlock, WindowLayout};
use gta1::preprocess::{ImageProcessor, PixelBudget};

fn preprocess(c: &mut Criterion) {
    setup();
    let p = ImageProcessor::new(PreprocessorConfig {
        min_pixels: 3136,
        max_pixels: 12_845_056,
        ..Default::default()
    });
    let budget = PixelBudget {
        min_pixels: 3136,
        max_pixels: 12_845_056,
    };
    let mut g = c.benchmark_group("preprocess");
    g.sample_size(20);
    for (w, h) in [(1920, 1080), (3840, 2160)] {
        let img = screenshot(w, h);
        g.bench_function(format!("{w}x{h}"), |b| {
            b.iter(|| p.process(&img, budget).unwrap())
        });
    }
    g.finish();
}

fn vision_block(c: &mut Criterion) {
    setup();
    let cfg = config_7b();
    let grids = [[1, 78, 138]]; // 1920×1080 → 1932×1092 → 78×138 patches
    let n = 78 * 138;
    let layout = WindowLayout::new(&grids, 2, cfg.vision.window_merged());
    let half = cfg.vision.head_dim() / 2;
    let ang = Tensor::randn(0f32, 1.0, (n, half), &Device::Cpu).unwrap();
    let (cos, sin) = (ang.cos().unwrap(), ang.sin().unwrap());
    let mut g = c.benchmark_group("vision_block_7b_10764_patches");
    g.sample_size(10);
    // candle f32 (the portable path) and oneDNN bf16 (the default where the library loads).
    for (name, backend, dtype) in configs()
        .into_iter()
        .filter(|(_, b, d)| (b.name() == "candle") == (*d == DType::F32))
    {
        let block = with_random_weights_on(backend, dtype, |vb, be| {
            VisionBlock::load(vb.pp("blocks.0"), &cfg.vision, be)
        });
        let x = randn(&[n, cfg.vision.hidden_size]).to_dtype(dtype).unwrap();
        g.bench_function(format!("window/{name}"), |b| {
            b.iter(|| {
                block
                    .forward(&x, &cos, &sin, &layout.cu_window_seqlens)
                    .unwrap()
            })
        });
        g.bench_function(format!("full/{name}"), |b| {
            b.iter(|| block.forward(&x, &cos, &sin, &layout.cu_seqlens).unwrap())
        });
    }
    g.finish();
}

fn decode_step(c: &mut Criterion) {
    setup();
    let mut cfg = config_7b().text;
    cfg.num_hidden_layers = 1;
    cfg.vocab_size = 1024; // the LM head is timed separately in model_shapes.rs
    let model = with_random_weights(|vb, be| TextModel::load(vb, &cfg, be));
    let ctx = 2800;
    let prompt = randn(&[ctx, cfg.hidden_size]);
    let pos: Vec<i64> = (0..ctx as i64).collect();
    let mut cache = model.new_cache(ctx + 64);
    model
        .forward(&prompt, &pos, &pos, &pos, &mut cache)
        .unwrap();
    let x = randn(&[1, cfg.hidden_size]);
    let mut g = c.benchmark_group("decoder_layer_7b");
    g.sample_size(20);
    g.bench_function("decode_step_ctx2800", |b| {
        b.iter_batched(
            || {
                // Fresh copy of the 2,800-token cache so every step sees the same context length.
                let mut c2 = model.new_cache(ctx + 64);
                for (dst, src) in c2
                    .layers_mut()
                    .iter_mut()
                    .zip(cache.layers_mut().iter_mut())
                {
                    let k = src.k().unwrap().unwrap();
                    let v = src.v().unwrap().unwrap();
                    dst.append(&k, &v).unwrap();
                }
                c2
            },
            |mut c2| {
                model
                    .forward(&x, &[ctx as i64], &[ctx as i64], &[ctx as i64], &mut c2)
                    .unwrap()
            },
            criterion::BatchSize::PerIteration,
        )
    });
    g.finish();
}

/// Every available backend × dtype, named for the report.
/// Thread pools as `gta1` itself sets them (`--threads`), before oneDNN loads: without it OpenMP's idle
/// threads spin (OMP_WAIT_POLICY active) against the rayon threads of the element-wise passes, which made the
/// attention cases here about 1.8× slower than in the real binary.
fn setup() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        gta1::memory::one_heap_for_all_threads();
        gta1::backend::configure_threads(None);
        gta1::memory::keep_freed_memory_for_reuse();
    });
}

fn configs() -> Vec<(String, Backend, DType)> {
    Backend::available()
        .into_iter()
        .flat_map(|b| {
            [DType::F32, DType::BF16]
                .into_iter()
                .map(move |d| (format!("{}_{d:?}", b.name()).to_lowercase(), b, d))
        })
        .collect()
}

/// The `Linear` configurations: each backend in f32 and bf16, and f32 products on bf16 weights (widened).
fn linear_configs() -> Vec<(String, Products)> {
    let mut v: Vec<(String, Products)> = configs()
        .into_iter()
        .map(|(name, b, d)| (name, Products::new(b, d)))
        .collect();
    for b in Backend::available() {
        let p = Products {
            storage: DType::BF16,
            ..Products::new(b, DType::F32)
        };
        v.push((format!("{}_f32_on_bf16_weights", b.name()), p));
    }
    v
}

/// One product through the `Linear` seam: the vision MLP shape (10,764 × 1,280 → 3,420) and a decode step of
/// the 7B MLP (1 × 3,584 → 18,944), on each backend and dtype.
fn linear(c: &mut Criterion) {
    setup();
    let mut g = c.benchmark_group("linear");
    g.sample_size(10);
    for (m, k, n) in [(10764usize, 1280usize, 3420usize), (1, 3584, 18944)] {
        for (name, products) in linear_configs() {
            let w = randn(&[n, k]).to_dtype(products.storage).unwrap();
            let lin = Linear::new(w, None, Epilogue::None, products).unwrap();
            let x = randn(&[m, k]).to_dtype(products.compute).unwrap();
            g.bench_function(format!("{m}x{k}x{n}/{name}"), |b| {
                b.iter(|| lin.forward(&x).unwrap())
            });
        }
    }
    g.finish();
}

/// Full attention of a 1080p screenshot's vision block (16 heads × 10,764 × 80) and a 2,800-token causal
/// prefill of the 7B decoder (28 query heads over 4 KV heads × 128), on each backend and dtype.
fn attention_ops(c: &mut Criterion) {
    setup();
    let mut g = c.benchmark_group("attention");
    g.sample_size(10);
    // GTA1_SCORE_BUDGET (elements) tries other score-block sizes than the default.
    if let Some(n) = std::env::var("GTA1_SCORE_BUDGET")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        gta1::model::attention::set_score_budget(n);
    }
    for (name, backend, dtype) in configs() {
        let r = |s: &[usize]| randn(s).to_dtype(dtype).unwrap();
        let (q, k, v) = (
            r(&[10764, 16, 80]),
            r(&[10764, 16, 80]),
            r(&[10764, 16, 80]),
        );
        g.bench_function(format!("vision_full_10764/{name}"), |b| {
            b.iter(|| attention(&q, &k, &v, Mask::Segments(&[0, 10764]), 0.11, backend).unwrap())
        });
        let (q, k, v) = (r(&[2800, 28, 128]), r(&[2800, 4, 128]), r(&[2800, 4, 128]));
        g.bench_function(format!("text_prefill_2800/{name}"), |b| {
            b.iter(|| attention(&q, &k, &v, Mask::Causal { offset: 0 }, 0.088, backend).unwrap())
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    preprocess,
    linear,
    attention_ops,
    vision_block,
    decode_step
);
criterion_main!(benches);
