//! Whole-pass timings at Qwen2.5-VL-7B shapes (random weights, real config), too slow for criterion's
//! ten-sample minimum on a 2-core machine: the whole vision tower on a 1920×1080 screenshot (10,764 patches),
//! one decoder layer prefill over 2,800 tokens, the LM head, and the peak resident memory of the vision pass.
//!
//! Run: `cargo bench --bench model_shapes` (prints a table). `GTA1_BENCH_RUNS` sets the repetitions (default 2);
//! `GTA1_QUANTIZE=int8` builds the modules with int8 weights.

mod common;

use common::*;
use gta1::model::text::TextModel;
use gta1::model::vision::VisionTower;
use std::time::Instant;

fn peak_rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        let t = Instant::now();
        std::hint::black_box(f());
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let runs: usize = std::env::var("GTA1_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    gta1::memory::one_heap_for_all_threads();
    let threads = gta1::backend::configure_threads(None);
    gta1::memory::keep_freed_memory_for_reuse();
    let backend = gta1::backend::Backend::from_env().unwrap();
    let dtype = match std::env::var("GTA1_DTYPE").as_deref() {
        Ok("f32") => candle_core::DType::F32,
        Ok("bf16") => candle_core::DType::BF16,
        _ => backend.dtype(gta1::backend::DTypeChoice::Auto),
    };
    let cfg = config_7b();
    println!(
        "gta1 model_shapes: {} {dtype:?}, {threads} threads, best of {runs}",
        backend.describe()
    );
    let randn = |shape: &[usize]| randn(shape).to_dtype(dtype).unwrap();

    // Vision tower.
    let tower = with_random_weights_on(backend, dtype, |vb, be| {
        VisionTower::load(vb, &cfg.vision, be)
    });
    let grids = [[1usize, 78, 138]];
    {
        // Full attention alone (16 heads × 10,764 × 80) at several score-block budgets.
        use gta1::model::attention::{attention, set_score_budget, Mask};
        let (q, k, v) = (
            randn(&[10764, 16, 80]),
            randn(&[10764, 16, 80]),
            randn(&[10764, 16, 80]),
        );
        let budgets: &[usize] = if std::env::var("GTA1_BENCH_SKIP_SWEEP").is_ok() {
            &[]
        } else {
            &[1 << 20, 4 << 20, 32 << 20]
        };
        for &budget in budgets {
            set_score_budget(budget);
            let t = Instant::now();
            attention(&q, &k, &v, Mask::Segments(&[0, 10764]), 0.1, backend).unwrap();
            println!(
                "  full attention, score budget {budget}: {:.2} s",
                t.elapsed().as_secs_f64()
            );
        }
        set_score_budget(0);
    }
    {
        use gta1::model::vision::WindowLayout;
        let layout = WindowLayout::new(&grids, 2, cfg.vision.window_merged());
        let x = randn(&[78 * 138, 1280]);
        let ang = common::randn(&[78 * 138, 40]);
        let (c, s) = (ang.cos().unwrap(), ang.sin().unwrap());
        let b = &tower.blocks()[0];
        let t = Instant::now();
        b.forward(&x, &c, &s, &layout.cu_window_seqlens).unwrap();
        let reps: usize = std::env::var("GTA1_BENCH_WINDOW_REPS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0);
        for _ in 0..reps {
            b.forward(&x, &c, &s, &layout.cu_window_seqlens).unwrap();
        }
        println!(
            "  one window block {:.2} s, peak RSS {:.0} MiB",
            t.elapsed().as_secs_f64(),
            peak_rss_mib()
        );
        let t = Instant::now();
        b.forward(&x, &c, &s, &layout.cu_seqlens).unwrap();
        println!(
            "  one full block {:.2} s, peak RSS {:.0} MiB",
            t.elapsed().as_secs_f64(),
            peak_rss_mib()
        );
    }
    let pixels = randn(&[78 * 138, cfg.vision.patch_dim()]);
    if std::env::var("GTA1_BENCH_BLOCKS_ONLY").is_ok() {
        return;
    }
    let before = peak_rss_mib();
    let t = time(runs, || tower.forward(&pixels, &grids).unwrap());
    let after = peak_rss_mib();
    println!("vision tower (32 blocks + merger), 10764 patches: {t:.2} s; peak RSS {before:.0} → {after:.0} MiB");
    drop(tower);

    // One decoder layer prefill over 2,800 tokens.
    let mut text_cfg = cfg.text.clone();
    text_cfg.num_hidden_layers = 1;
    text_cfg.vocab_size = 1024;
    let layer = with_random_weights_on(backend, dtype, |vb, be| TextModel::load(vb, &text_cfg, be));
    let x = randn(&[2800, text_cfg.hidden_size]);
    let pos: Vec<i64> = (0..2800).collect();
    let t = time(runs, || {
        let mut cache = layer.new_cache(2800);
        layer.forward(&x, &pos, &pos, &pos, &mut cache).unwrap()
    });
    println!("decoder layer prefill, 2800 tokens: {t:.2} s");
    drop(layer);

    // LM head for one token.
    let head = gta1::model::layers::Linear::new(
        randn(&[cfg.text.vocab_size, cfg.text.hidden_size]),
        None,
        gta1::model::layers::Epilogue::None,
        gta1::model::layers::Products::new(gta1::backend::Backend::Candle, dtype),
    )
    .unwrap();
    let h = randn(&[1, cfg.text.hidden_size]);
    let t = time(runs.max(3), || {
        candle_core::Module::forward(&head, &h).unwrap()
    });
    println!("LM head (152064 x 3584), one token: {:.1} ms", t * 1e3);
}
