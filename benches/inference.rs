//! Criterion benchmarks of the per-request hot paths at Qwen2.5-VL-7B shapes (random weights, real config):
//! preprocessing of 1080p and 4K screenshots, one windowed and one full-attention vision block on a 1920×1080
//! screenshot (10,764 patches), and one 7B decoder layer decode step over a 2,800-token cache.
//! The multi-second whole-model passes are timed by `benches/model_shapes.rs`.
//!
//! Run: `cargo bench --bench inference`. Compare with `python benches/torch_reference.py`.

mod common;

use candle_core::{Device, Tensor};
use common::*;
use criterion::{criterion_group, criterion_main, Criterion};
use gta1::model::config::PreprocessorConfig;
use gta1::model::text::TextModel;
use gta1::model::vision::{VisionBlock, WindowLayout};
use gta1::preprocess::{ImageProcessor, PixelBudget};

fn preprocess(c: &mut Criterion) {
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
    let cfg = config_7b();
    let block = with_random_weights(|vb, be| VisionBlock::load(vb.pp("blocks.0"), &cfg.vision, be));
    let grids = [[1, 78, 138]]; // 1920×1080 → 1932×1092 → 78×138 patches
    let n = 78 * 138;
    let layout = WindowLayout::new(&grids, 2, cfg.vision.window_merged());
    let x = randn(&[n, cfg.vision.hidden_size]);
    let half = cfg.vision.head_dim() / 2;
    let ang = Tensor::randn(0f32, 1.0, (n, half), &Device::Cpu).unwrap();
    let (cos, sin) = (ang.cos().unwrap(), ang.sin().unwrap());
    let mut g = c.benchmark_group("vision_block_7b_10764_patches");
    g.sample_size(10);
    g.bench_function("window", |b| {
        b.iter(|| {
            block
                .forward(&x, &cos, &sin, &layout.cu_window_seqlens)
                .unwrap()
        })
    });
    g.bench_function("full", |b| {
        b.iter(|| block.forward(&x, &cos, &sin, &layout.cu_seqlens).unwrap())
    });
    g.finish();
}

fn decode_step(c: &mut Criterion) {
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

criterion_group!(benches, preprocess, vision_block, decode_step);
criterion_main!(benches);
