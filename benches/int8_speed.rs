//! One product at the vision tower's MLP shape (10,764 rows × 1,280 → 3,420: a 1080p screenshot's patches), and
//! at a decoder prefill shape (2,783 × 3,584 → 18,944), through [`Linear`] as the model runs it: the default
//! weights of this CPU (bf16 widened for f32 products where bf16 is not native), f32 weights, and
//! `--quantize int8`; and the integer product alone (oneDNN `u8·s8 → s32`), to tell the kernel from the
//! quantization passes around it; on candle also candle's own quantized matmul (`QMatMul`, Q8_0: blocks of 32
//! weights with an f16 scale, activations quantized alike), the portable int8 path gta1 did not take. Prints
//! GFLOP/s, best of `GTA1_BENCH_RUNS` (default 3).
//!
//! Run: `cargo bench --bench int8_speed` (`-- --rows R --in K --out N` for another shape).

use candle_core::{DType, Device, Tensor};
use gta1::backend::int8::Quantize;
use gta1::backend::onednn::{Int8Products, OneDnn};
use gta1::backend::Backend;
use gta1::model::layers::{Epilogue, Linear, Products};
use std::time::Instant;

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        let t = Instant::now();
        std::hint::black_box(f());
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn arg(name: &str) -> Option<usize> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let runs: usize = std::env::var("GTA1_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    gta1::memory::one_heap_for_all_threads();
    let threads = gta1::backend::configure_threads(None);
    gta1::memory::keep_freed_memory_for_reuse();
    let shapes = match (arg("--rows"), arg("--in"), arg("--out")) {
        (Some(m), Some(k), Some(n)) => vec![(m, k, n)],
        _ => vec![
            (10_764, 1_280, 3_420),
            (2_783, 3_584, 18_944),
            (1, 3_584, 18_944),
        ],
    };
    println!("gta1 int8_speed: {threads} threads, best of {runs}");
    for be in Backend::available() {
        let default_storage = match be.dtype(gta1::backend::DTypeChoice::Auto) {
            DType::F32 => DType::BF16,
            d => d,
        };
        let compute = be.dtype(gta1::backend::DTypeChoice::Auto);
        for &(m, k, n) in &shapes {
            let flop = 2.0 * (m * k * n) as f64;
            let x = Tensor::randn(0f32, 1.0, (m, k), &Device::Cpu)
                .unwrap()
                .to_dtype(compute)
                .unwrap();
            let w = (Tensor::randn(0f32, 1.0, (n, k), &Device::Cpu).unwrap() * 0.02).unwrap();
            let row = |label: &str, products: Products| {
                let l = Linear::new(w.clone(), None, Epilogue::None, products).unwrap();
                let s = best(runs, || candle_core::Module::forward(&l, &x).unwrap());
                println!(
                    "{:<10} {m:>6}×{k}→{n:<6} {label:<34} {:>8.1} ms {:>7.1} GFLOP/s  ({})",
                    be.name(),
                    s * 1e3,
                    flop / s / 1e9,
                    l.implementation(m).unwrap_or_default()
                );
            };
            let mut default = Products::new(be, compute);
            default.storage = default_storage;
            row(&format!("default ({default_storage:?} weights)"), default);
            if default_storage != compute {
                row(&format!("{compute:?} weights"), Products::new(be, compute));
            }
            let mut int8 = Products::new(be, compute);
            int8.quantize = Quantize::Int8;
            row("--quantize int8", int8);
            match be {
                Backend::OneDnn(lib) => {
                    epilogues(be, &w, &x, runs, flop);
                    integer_only(lib, m, k, n, runs, flop)
                }
                Backend::Candle => candle_q8_0(&w, &x, runs, flop),
            }
        }
    }
}

/// candle's quantized matmul with Q8_0 weights, on the f32 activations (it quantizes them itself).
fn candle_q8_0(w: &Tensor, x: &Tensor, runs: usize, flop: f64) {
    use candle_core::quantized::{GgmlDType, QMatMul, QTensor};
    let (m, k) = x.dims2().unwrap();
    let n = w.dim(0).unwrap();
    let q = QMatMul::from_qtensor(QTensor::quantize(w, GgmlDType::Q8_0).unwrap()).unwrap();
    let x = x.to_dtype(DType::F32).unwrap();
    let s = best(runs, || candle_core::Module::forward(&q, &x).unwrap());
    println!(
        "{:<10} {m:>6}×{k}→{n:<6} {:<34} {:>8.1} ms {:>7.1} GFLOP/s",
        "candle",
        "candle QMatMul, Q8_0 weights",
        s * 1e3,
        flop / s / 1e9,
    );
}

/// `--quantize int8` with the integer sums turned into numbers inside oneDNN's product (its post-ops) and by
/// gta1's own pass after it, side by side (`Int8Linear::forward` takes the first where oneDNN applies
/// post-ops inside its kernel, brgemm); and the same with four
/// outlier channels (×20–100) in the activations, which oneDNN's epilogue adds from a prefilled output.
fn epilogues(be: Backend, w: &Tensor, x: &Tensor, runs: usize, flop: f64) {
    use gta1::backend::int8::{Dequantize, Int8Linear};
    let (m, k) = x.dims2().unwrap();
    let n = w.dim(0).unwrap();
    // With a bias, as the vision tower's products have.
    let bias = (Tensor::randn(0f32, 1.0, n, &Device::Cpu).unwrap() * 0.1).unwrap();
    let l = Int8Linear::new(w, Some(bias), false, be).unwrap();
    let mut spiky = x.to_dtype(DType::F32).unwrap().to_vec2::<f32>().unwrap();
    for r in spiky.iter_mut() {
        for (c, f) in [(7usize, 20f32), (300, 50.0), (901, 100.0), (1100, 60.0)] {
            if c < k {
                r[c] *= f;
            }
        }
    }
    let spiky = Tensor::new(spiky, &Device::Cpu)
        .unwrap()
        .to_dtype(x.dtype())
        .unwrap();
    for (label, x) in [("", x), (", outlier channels", &spiky)] {
        for (how, d) in [
            ("epilogue in oneDNN", Dequantize::InProduct),
            ("gta1's own pass", Dequantize::OwnPass),
        ] {
            let s = best(runs, || l.forward_with(x, d).unwrap());
            println!(
                "{:<10} {m:>6}×{k}→{n:<6} {:<34} {:>8.1} ms {:>7.1} GFLOP/s",
                "onednn",
                format!("int8, {how}{label}"),
                s * 1e3,
                flop / s / 1e9,
            );
        }
    }
}

/// The integer product alone, on operands already quantized.
fn integer_only(lib: &'static OneDnn, m: usize, k: usize, n: usize, runs: usize, flop: f64) {
    let p = Int8Products::new(lib, n, k);
    let xq: Vec<u8> = (0..m * k).map(|i| (i * 7 % 127) as u8).collect();
    let q: Vec<i8> = (0..n * k)
        .map(|i| ((i * 13 % 255) as i32 - 127) as i8)
        .collect();
    let s = best(runs, || p.forward(&xq, &q, m).unwrap());
    println!(
        "{:<10} {m:>6}×{k}→{n:<6} {:<34} {:>8.1} ms {:>7.1} GFLOP/s  ({})",
        "onednn",
        "u8·s8→s32 product alone",
        s * 1e3,
        flop / s / 1e9,
        p.implementation(m).unwrap_or_default()
    );
}
