//! Shared setup for the benchmarks: Qwen2.5-VL-7B-shaped modules with random weights, synthetic screenshots.
#![allow(dead_code)]

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use gta1::backend::Backend;
use gta1::model::config::ModelConfig;
use gta1::model::layers::Products;
use gta1::preprocess::RgbImage;

pub fn config_7b() -> ModelConfig {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/configs/qwen2.5-vl-7b/config.json"
    );
    ModelConfig::from_file(path).expect("the real Qwen2.5-VL-7B config in tests/data/configs")
}

/// Builds a module with N(0, 0.02) random weights. The names and shapes are discovered with a first load on a
/// `VarMap`; the real load then uses plain tensors, because `Var`s would make candle record a backprop graph
/// that keeps every intermediate alive.
pub fn with_random_weights<T>(
    load: impl Fn(VarBuilder<'static>, Products) -> candle_core::Result<T>,
) -> T {
    with_random_weights_on(Backend::Candle, DType::F32, load)
}

/// [`with_random_weights`] computing on `backend` in `dtype` (the discovery load always runs on candle), with
/// int8 weights under `GTA1_QUANTIZE=int8`.
pub fn with_random_weights_on<T>(
    backend: Backend,
    dtype: DType,
    load: impl Fn(VarBuilder<'static>, Products) -> candle_core::Result<T>,
) -> T {
    let map = VarMap::new();
    drop(
        load(
            VarBuilder::from_varmap(&map, DType::F32, &Device::Cpu),
            Products::new(Backend::Candle, DType::F32),
        )
        .unwrap(),
    );
    let tensors = map
        .data()
        .lock()
        .unwrap()
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                Tensor::randn(0f32, 0.02, v.shape(), &Device::Cpu).unwrap(),
            )
        })
        .collect();
    let mut products = Products::new(backend, dtype);
    // `GTA1_QUANTIZE`, parsed as the CLI parses it (`none` or `int8`).
    if let Ok(v) = std::env::var("GTA1_QUANTIZE") {
        products.quantize = <gta1::backend::int8::Quantize as clap::ValueEnum>::from_str(&v, false)
            .unwrap_or_else(|e| panic!("GTA1_QUANTIZE={v}: {e}"));
    }
    load(
        VarBuilder::from_tensors(tensors, dtype, &Device::Cpu),
        products,
    )
    .unwrap()
}

/// A screenshot-like image: flat panels, text-like stripes and noise.
pub fn screenshot(width: usize, height: usize) -> RgbImage {
    let mut data = vec![0u8; width * height * 3];
    let mut x: u32 = 0x1234_5678;
    for y in 0..height {
        for c in 0..width {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let panel = ((c / 240 + y / 135) % 3) as u8 * 60 + 40;
            let stripe = if (y / 6) % 4 == 0 && (c / 3) % 5 != 0 {
                120
            } else {
                0
            };
            let v = panel.wrapping_add(stripe).wrapping_add((x % 8) as u8);
            let i = (y * width + c) * 3;
            data[i] = v;
            data[i + 1] = v.wrapping_add(17);
            data[i + 2] = v.wrapping_mul(3);
        }
    }
    RgbImage {
        width,
        height,
        data,
    }
}

pub fn randn(shape: &[usize]) -> Tensor {
    Tensor::randn(0f32, 1.0, shape, &Device::Cpu).unwrap()
}
