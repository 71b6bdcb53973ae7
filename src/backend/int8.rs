//! int8 weights (`--quantize int8`): every product weight `[out, in]` is kept as int8 with one scale per output
//! channel (symmetric: `w ≈ q · s[n]`, `s[n] = max|w[n, :]| / 127`); the checkpoint's tensor is dropped once
//! quantized, so memory holds one byte per weight.
//!
//! On oneDNN the products are integer (W8A8): each activation row is quantized on the fly with its own scale
//! (symmetric, per token), shifted to `u8` by a zero point, multiplied by the `s8` weights into exact `s32`
//! sums, and turned back into real numbers in one pass (`(Σ - zp·Σq) · s_row · s[n] + b`), before the next
//! element-wise step in the compute dtype. Where the CPU has no VNNI (AVX2, AVX-512 without VNNI), oneDNN sums
//! `u8 × s8` pairs in 16 bits (`vpmaddubsw`), which saturates for `u8` above 127: activations are then held to
//! 7 bits (|q| ≤ 63, `u8` ≤ 127), which can never saturate. On candle (any CPU, the portable path) the weights
//! are int8 but the products f32 (weight-only): widened a tile at a time for many rows, in registers for few.

use super::onednn::{Int8Products, OneDnn};
use super::widening::{DOT_MAX_ROWS, TILE_ELEMENTS};
use super::Backend;
use crate::model::fused::Elem;
use candle_core::{DType, Device, Result, Storage, Tensor, WithDType};
use rayon::prelude::*;

/// `--quantize`: how product weights are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Quantize {
    /// As the checkpoint or the compute dtype says (`--weights-dtype`).
    #[default]
    None,
    /// int8 with a scale per output channel; integer products on oneDNN.
    Int8,
}

impl Quantize {
    pub fn name(self) -> &'static str {
        match self {
            Quantize::None => "none",
            Quantize::Int8 => "int8",
        }
    }
}

enum Products {
    /// W8A8 on oneDNN; activations quantized to |q| ≤ `act_max`, shifted by `act_max + 1` into u8.
    OneDnn {
        products: Int8Products,
        act_max: i32,
        /// `(act_max + 1) · Σ_k q[n, k]`: the zero point's share of each integer sum.
        zero_sums: Vec<i32>,
    },
    /// Weight-only on candle: the int8 rows widened for f32 products.
    Candle,
}

/// `y = act(x · (q·s)ᵀ + b)` with int8 `q`.
pub struct Int8Linear {
    products: Products,
    /// `[out, in]` row-major: the one copy of the weight.
    q: Vec<i8>,
    /// Per output channel.
    scales: Vec<f32>,
    bias: Option<Vec<f32>>,
    gelu: bool,
    in_dim: usize,
    out_dim: usize,
}

impl std::fmt::Debug for Int8Linear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Int8Linear")
            .field("in", &self.in_dim)
            .field("out", &self.out_dim)
            .finish()
    }
}

/// The largest activation magnitude whose integer products cannot saturate on the ISA oneDNN runs (see the
/// module doc): 127 with VNNI, else 63 (so that the `u8` operand stays ≤ 127).
fn activation_max(lib: &OneDnn) -> i32 {
    if lib.int8_sums_in_32_bits() {
        127
    } else {
        63
    }
}

/// Round to nearest, ties to even, for |x| < 2²²: adding and taking away 1.5·2²³ leaves the rounded value
/// (the float's last mantissa bit is then the units bit). Unlike `f32::round`, which is a library call per
/// element on baseline x86-64 (SSE2, no `roundps`), this vectorises.
#[inline(always)]
fn round_even(x: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0;
    (x + MAGIC) - MAGIC
}

/// Rows of `w` (`[out, in]`, any float dtype, contiguous on the CPU) as int8 with a scale per row.
fn quantize_weight(w: &Tensor) -> Result<(Vec<i8>, Vec<f32>)> {
    fn go<T: Elem>(v: &[T], k: usize) -> (Vec<i8>, Vec<f32>) {
        let n = v.len() / k.max(1);
        let mut q = vec![0i8; v.len()];
        let mut scales = vec![0f32; n];
        q.par_chunks_mut(k)
            .zip(scales.par_iter_mut())
            .zip(v.par_chunks(k))
            .for_each(|((qr, s), row)| {
                let amax = row.iter().fold(0f32, |m, x| m.max(x.f().abs()));
                *s = if amax > 0.0 { amax / 127.0 } else { 1.0 };
                let inv = 1.0 / *s;
                for (o, x) in qr.iter_mut().zip(row) {
                    *o = (x.f() * inv).round().clamp(-127.0, 127.0) as i8;
                }
            });
        (q, scales)
    }
    let (_, k) = w.dims2()?;
    let w = w.contiguous()?;
    let (storage, layout) = w.storage_and_layout();
    let Storage::Cpu(cpu) = &*storage else {
        candle_core::bail!("int8 weights are quantized on the CPU");
    };
    let (a, b) = layout
        .contiguous_offsets()
        .expect("a contiguous tensor has offsets");
    Ok(match w.dtype() {
        DType::F32 => go(&f32::cpu_storage_as_slice(cpu)?[a..b], k),
        DType::BF16 => go(&half::bf16::cpu_storage_as_slice(cpu)?[a..b], k),
        DType::F16 => go(&half::f16::cpu_storage_as_slice(cpu)?[a..b], k),
        other => candle_core::bail!("cannot quantize a {other:?} weight"),
    })
}

impl Int8Linear {
    /// Quantizes `weight` `[out, in]` (dropped by the caller afterwards) for `backend`'s products.
    pub fn new(
        weight: &Tensor,
        bias: Option<Tensor>,
        gelu: bool,
        backend: Backend,
    ) -> Result<Self> {
        let (out_dim, in_dim) = weight.dims2()?;
        let (q, scales) = quantize_weight(weight)?;
        let bias = bias
            .map(|b| b.to_dtype(DType::F32)?.to_vec1::<f32>())
            .transpose()?;
        let products = match backend {
            Backend::OneDnn(lib) => {
                let act_max = activation_max(lib);
                let zero_sums = q
                    .par_chunks(in_dim.max(1))
                    .map(|r| (act_max + 1) * r.iter().map(|&x| x as i32).sum::<i32>())
                    .collect();
                Products::OneDnn {
                    products: Int8Products::new(lib, out_dim, in_dim),
                    act_max,
                    zero_sums,
                }
            }
            Backend::Candle => Products::Candle,
        };
        Ok(Self {
            products,
            q,
            scales,
            bias,
            gelu,
            in_dim,
            out_dim,
        })
    }

    /// Bytes the weight takes (int8 plus a scale and a sum per channel).
    pub fn bytes(&self) -> usize {
        self.out_dim * (self.in_dim + 8)
    }

    /// Rows `ids` of the weight, dequantized (`q[id] · s[id]`) as f32 `[ids, in]`: the lookup of an int8
    /// token-embedding table (one scale per token), which may be the tied LM head's weight.
    pub fn rows(&self, ids: &[u32]) -> Result<Tensor> {
        let k = self.in_dim;
        let mut out = vec![0f32; ids.len() * k];
        for (o, &id) in out.chunks_mut(k.max(1)).zip(ids) {
            let id = id as usize;
            if id >= self.out_dim {
                candle_core::bail!(
                    "token id {id} is outside the table of {} rows",
                    self.out_dim
                );
            }
            let s = self.scales[id];
            for (v, &q) in o.iter_mut().zip(&self.q[id * k..(id + 1) * k]) {
                *v = q as f32 * s;
            }
        }
        Tensor::from_vec(out, (ids.len(), k), &Device::Cpu)
    }

    /// The oneDNN implementation for `rows` rows, or what runs on candle.
    pub fn implementation(&self, rows: usize) -> String {
        match &self.products {
            Products::OneDnn { products, .. } => products
                .implementation(rows)
                .unwrap_or_else(|e| format!("error: {e}")),
            Products::Candle => "candle (int8 weights widened)".into(),
        }
    }

    /// `x: [rows, in]` → `[rows, out]` in x's dtype.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (rows, k) = x.dims2()?;
        if k != self.in_dim {
            candle_core::bail!("linear expects {} input features, got {k}", self.in_dim);
        }
        let out_dtype = x.dtype();
        let xf = x.to_dtype(DType::F32)?.contiguous()?;
        // The rows where they lie: no copy of the activations.
        let (storage, layout) = xf.storage_and_layout();
        let Storage::Cpu(cpu) = &*storage else {
            candle_core::bail!("int8 products run on the CPU");
        };
        let (a, b) = layout
            .contiguous_offsets()
            .expect("a contiguous tensor has offsets");
        let xv = &f32::cpu_storage_as_slice(cpu)?[a..b];
        let y = match &self.products {
            Products::OneDnn {
                products,
                act_max,
                zero_sums,
            } => self.integer(products, *act_max, zero_sums, xv, rows)?,
            Products::Candle => self.widened(&self.q, &xf, xv, rows)?,
        };
        drop(storage);
        let y = Tensor::from_vec(y, (rows, self.out_dim), &Device::Cpu)?;
        let y = if self.gelu { y.gelu_erf()? } else { y };
        y.to_dtype(out_dtype)
    }

    /// W8A8: per-row activation scales, integer products, one pass back to f32 (with the bias). Outlier input
    /// channels ([`outlier_channels`]) are left out of the integer product and added in f32 (their few
    /// columns of `x` times the same int8 weights), so that a handful of channels 20-100x the others does
    /// not flatten every other channel of their rows into a few quantization levels.
    fn integer(
        &self,
        p: &Int8Products,
        act_max: i32,
        zero_sums: &[i32],
        x: &[f32],
        rows: usize,
    ) -> Result<Vec<f32>> {
        let k = self.in_dim;
        let zero = act_max + 1;
        let outliers = outlier_channels(x, rows, k);
        // 1 for the channels quantized, 0 for the outliers: one branch-free pass over each row.
        let mut keep = vec![1f32; k];
        for &c in &outliers {
            keep[c] = 0.0;
        }
        let mut xq = vec![0u8; rows * k];
        let mut row_scale = vec![0f32; rows];
        let m = act_max as f32;
        xq.par_chunks_mut(k)
            .zip(row_scale.par_iter_mut())
            .zip(x.par_chunks(k))
            .for_each(|((qr, s), row)| {
                let amax = row
                    .iter()
                    .zip(&keep)
                    .fold(0f32, |a, (v, w)| a.max(v.abs() * w));
                *s = if amax > 0.0 { amax / m } else { 1.0 };
                let inv = 1.0 / *s;
                for ((o, &v), &w) in qr.iter_mut().zip(row).zip(&keep) {
                    // |v·inv| ≤ act_max by the scale's choice; the clamp only guards rounding.
                    *o = (round_even((v * inv * w).clamp(-m, m)) as i32 + zero) as u8;
                }
            });
        let mut sums = p.forward(&xq, &self.q, rows)?;
        drop(xq);
        let n = self.out_dim;
        // The outlier columns in f32: x[:, outliers] · q[:, outliers]ᵀ (scaled per channel below).
        let extra = if outliers.is_empty() {
            None
        } else {
            let m = outliers.len();
            let xo: Vec<f32> = (0..rows)
                .flat_map(|r| outliers.iter().map(move |&c| x[r * k + c]))
                .collect();
            let wo: Vec<f32> = (0..n)
                .flat_map(|j| outliers.iter().map(move |&c| self.q[j * k + c] as f32))
                .collect();
            let xo = Tensor::from_vec(xo, (rows, m), &Device::Cpu)?;
            let wo = Tensor::from_vec(wo, (n, m), &Device::Cpu)?;
            Some(xo.matmul(&wo.t()?)?.flatten_all()?.to_vec1::<f32>()?)
        };
        // Back to real numbers in place of the sums (same size): `(Σ - zp·Σq) · s_row · s[n] + b`.
        let zeros;
        let bias = match &self.bias {
            Some(b) => b.as_slice(),
            None => {
                zeros = vec![0f32; n];
                zeros.as_slice()
            }
        };
        let no_extra = vec![0f32; n];
        sums.par_chunks_mut(n)
            .enumerate()
            .zip(row_scale.par_iter())
            .for_each(|((r, sr), &rs)| {
                let er = extra
                    .as_ref()
                    .map_or(&no_extra[..], |e| &e[r * n..(r + 1) * n]);
                for ((((v, &z), &sc), &b), &e) in sr
                    .iter_mut()
                    .zip(zero_sums)
                    .zip(&self.scales)
                    .zip(bias)
                    .zip(er)
                {
                    *v = (((*v - z) as f32 * rs + e) * sc + b).to_bits() as i32;
                }
            });
        Ok(sums.into_iter().map(|b| f32::from_bits(b as u32)).collect())
    }

    /// Weight-only: `x · (q·s)ᵀ + b` in f32, the int8 rows widened a tile at a time (many rows) or in registers
    /// (few rows, as decode has).
    fn widened(&self, q: &[i8], xf: &Tensor, x: &[f32], rows: usize) -> Result<Vec<f32>> {
        let (k, n) = (self.in_dim, self.out_dim);
        let mut y = vec![0f32; rows * n];
        if rows <= DOT_MAX_ROWS {
            let cols: Vec<Vec<f32>> = (0..n)
                .into_par_iter()
                .map(|j| {
                    let w = &q[j * k..(j + 1) * k];
                    (0..rows)
                        .map(|r| {
                            let xr = &x[r * k..(r + 1) * k];
                            let dot: f32 = xr.iter().zip(w).map(|(a, &b)| a * b as f32).sum();
                            dot * self.scales[j]
                        })
                        .collect()
                })
                .collect();
            for (j, col) in cols.iter().enumerate() {
                for r in 0..rows {
                    y[r * n + j] = col[r];
                }
            }
        } else {
            let tile = (TILE_ELEMENTS / k.max(1)).clamp(1, n);
            let mut j0 = 0;
            while j0 < n {
                let nb = tile.min(n - j0);
                let mut w = vec![0f32; nb * k];
                w.par_chunks_mut(k).enumerate().for_each(|(i, wr)| {
                    let s = self.scales[j0 + i];
                    for (o, &v) in wr.iter_mut().zip(&q[(j0 + i) * k..(j0 + i + 1) * k]) {
                        *o = v as f32 * s;
                    }
                });
                let wt = Tensor::from_vec(w, (nb, k), &Device::Cpu)?;
                let part = xf.matmul(&wt.t()?)?.flatten_all()?.to_vec1::<f32>()?;
                for r in 0..rows {
                    y[r * n + j0..r * n + j0 + nb].copy_from_slice(&part[r * nb..(r + 1) * nb]);
                }
                j0 += nb;
            }
        }
        if let Some(b) = &self.bias {
            y.par_chunks_mut(n).for_each(|yr| {
                for (v, bb) in yr.iter_mut().zip(b) {
                    *v += bb;
                }
            });
        }
        Ok(y)
    }
}

/// Input channels of `x` (`[rows, k]`) whose largest magnitude is over 6x the median channel's (at most 1 in
/// 16 of them, the largest first): what LLM activations' outlier channels look like. They are computed in f32.
fn outlier_channels(x: &[f32], rows: usize, k: usize) -> Vec<usize> {
    if k < 16 || rows == 0 {
        return vec![];
    }
    let colmax = x
        .par_chunks(k)
        .fold(
            || vec![0f32; k],
            |mut m, r| {
                for (m, v) in m.iter_mut().zip(r) {
                    *m = m.max(v.abs());
                }
                m
            },
        )
        .reduce(
            || vec![0f32; k],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x = x.max(y);
                }
                a
            },
        );
    let mut sorted = colmax.clone();
    let mid = k / 2;
    let (_, median, _) = sorted.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let limit = 6.0 * *median;
    let mut out: Vec<usize> = (0..k)
        .filter(|&c| colmax[c] > limit && limit > 0.0)
        .collect();
    out.sort_by(|&a, &b| colmax[b].total_cmp(&colmax[a]));
    out.truncate(k / 16);
    out
}

/// Whether oneDNN runs int8 products here (its int8 matmul exists on every x86 ISA it supports).
pub fn onednn_int8(lib: &'static OneDnn) -> bool {
    let q = vec![1i8; 64 * 64];
    Int8Products::new(lib, 64, 64)
        .forward(&vec![1u8; 64 * 64], &q, 64)
        .is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::rand;

    fn cosine(a: &[f32], b: &[f32]) -> f32 {
        let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
        let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
        dot / (na * nb)
    }

    /// int8 products against the f32 product of the same weights, on every backend, for decode-sized and
    /// prefill-sized inputs, with bias and GELU: close (int8 has ~0.4% error per weight), never saturated.
    #[test]
    fn int8_products_are_close_to_f32_on_every_backend() {
        for rows in [1usize, 3, 5, 67] {
            let (k, n) = (96usize, 40usize);
            let x = rand(&[rows, k], 1 + rows as u64, 3);
            let w = rand(&[n, k], 2, 1);
            let b = rand(&[n], 3, 1);
            let want = x
                .matmul(&w.t().unwrap())
                .unwrap()
                .broadcast_add(&b)
                .unwrap()
                .gelu_erf()
                .unwrap();
            let want = want.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            for be in Backend::available() {
                let l = Int8Linear::new(&w, Some(b.clone()), true, be).unwrap();
                let got = l.forward(&x).unwrap();
                assert_eq!(got.dims(), &[rows, n]);
                let got = got.flatten_all().unwrap().to_vec1::<f32>().unwrap();
                let c = cosine(&want, &got);
                assert!(c > 0.999, "{be:?} rows {rows}: cosine {c}");
                // Large activations (|x| up to 300) must not saturate the integer sums.
                let big = (x.clone() * 100.0).unwrap();
                let want_big = big
                    .matmul(&w.t().unwrap())
                    .unwrap()
                    .broadcast_add(&b)
                    .unwrap();
                let l = Int8Linear::new(&w, Some(b.clone()), false, be).unwrap();
                let got_big = l.forward(&big).unwrap();
                let c = cosine(
                    &want_big.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
                    &got_big.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
                );
                assert!(c > 0.999, "{be:?} rows {rows}, large inputs: cosine {c}");
            }
        }
    }

    /// Activations with a few outlier channels 20-100x the rest (as real LLM activations have): the error of
    /// per-token int8, measured (printed) and bounded.
    #[test]
    fn outlier_channels_are_measured() {
        let (rows, k, n) = (64usize, 1280usize, 256usize);
        let mut x = rand(&[rows, k], 11, 1).to_vec2::<f32>().unwrap();
        for r in x.iter_mut() {
            for (c, f) in [(7usize, 20f32), (300, 50.0), (901, 100.0), (1100, 60.0)] {
                r[c] *= f;
            }
        }
        let x = Tensor::new(x, &Device::Cpu).unwrap();
        let w = rand(&[n, k], 12, 1);
        let want = x
            .matmul(&w.t().unwrap())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        for be in Backend::available() {
            let l = Int8Linear::new(&w, None, false, be).unwrap();
            let got = l
                .forward(&x)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let c = cosine(&want, &got);
            eprintln!("outlier channels, {be:?}: cosine {c}");
            assert!(c > 0.9995, "{be:?}: {c}");
        }
        assert_eq!(
            outlier_channels(&x.flatten_all().unwrap().to_vec1::<f32>().unwrap(), rows, k),
            vec![901, 1100, 300, 7]
        );
    }

    /// The worst case for 16-bit pair sums: every activation and weight at its largest magnitude, same sign.
    #[test]
    fn the_largest_products_do_not_saturate() {
        let k = 256;
        for sign in [1f32, -1.0] {
            let x = Tensor::full(2.0f32 * sign, (3, k), &Device::Cpu).unwrap();
            let w = Tensor::full(0.5f32, (8, k), &Device::Cpu).unwrap();
            for be in Backend::available() {
                let l = Int8Linear::new(&w, None, false, be).unwrap();
                let got = l
                    .forward(&x)
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap();
                for v in got {
                    assert!((v - sign * k as f32).abs() < 1e-3 * k as f32, "{be:?}: {v}");
                }
            }
        }
    }

    #[test]
    fn rounding_is_to_nearest_even_over_the_activation_range() {
        let mut x = -130.0f32;
        while x <= 130.0 {
            assert_eq!(round_even(x), x.round_ties_even(), "{x}");
            x += 0.125;
        }
        assert_eq!(round_even(2.5), 2.0);
        assert_eq!(round_even(-0.5), 0.0);
        assert_eq!(round_even(63.4999), 63.0);
    }

    /// The lookup of an int8 embedding table: each row within half a step of its own scale, ids checked.
    #[test]
    fn table_rows_are_dequantized_with_their_own_scale() {
        let w = rand(&[50, 24], 21, 1);
        let l = Int8Linear::new(&w, None, false, Backend::Candle).unwrap();
        let got = l.rows(&[3, 0, 49, 3]).unwrap().to_vec2::<f32>().unwrap();
        let want = w.to_vec2::<f32>().unwrap();
        for (g, id) in got.iter().zip([3usize, 0, 49, 3]) {
            let amax = want[id].iter().fold(0f32, |m, v| m.max(v.abs()));
            for (a, b) in g.iter().zip(&want[id]) {
                assert!(
                    (a - b).abs() <= amax / 127.0 / 2.0 + 1e-6,
                    "row {id}: {a} vs {b}"
                );
            }
        }
        assert!(l.rows(&[50]).is_err());
    }

    #[test]
    fn weights_are_one_byte_and_rows_keep_their_own_scale() {
        let w = Tensor::new(&[[1f32, -2.0, 0.5], [100.0, 50.0, -25.0]], &Device::Cpu).unwrap();
        let (q, s) = quantize_weight(&w.to_dtype(DType::BF16).unwrap()).unwrap();
        assert_eq!(q, vec![64, -127, 32, 127, 64, -32]);
        assert!((s[0] - 2.0 / 127.0).abs() < 1e-7 && (s[1] - 100.0 / 127.0).abs() < 1e-6);
        let l = Int8Linear::new(&w, None, false, Backend::Candle).unwrap();
        assert_eq!(l.bytes(), 2 * (3 + 8));
    }

    /// The integer products run on oneDNN's optimised kernels, not its reference implementation.
    #[test]
    fn integer_products_run_on_optimised_kernels() {
        for be in Backend::available() {
            if let Backend::OneDnn(lib) = be {
                assert!(onednn_int8(lib));
                let w = rand(&[256, 512], 5, 1);
                let l = Int8Linear::new(&w, None, false, be).unwrap();
                for rows in [1, 2000] {
                    let name = l.implementation(rows);
                    assert!(!name.contains("ref"), "rows {rows}: {name}");
                    eprintln!(
                        "int8 products, {rows} rows: {name} (activations |q| <= {})",
                        activation_max(lib)
                    );
                }
            }
        }
    }
}
