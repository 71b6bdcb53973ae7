//! int8 weights (`--quantize int8`): every product weight `[out, in]` is kept as int8 with one scale per output
//! channel (symmetric: `w ≈ q · s[n]`, `s[n] = max|w[n, :]| / 127`); the checkpoint's tensor is dropped once
//! quantized, so memory holds one byte per weight.
//!
//! On oneDNN the products are integer (W8A8): each activation row is quantized on the fly with its own scale
//! (symmetric, per token), shifted to `u8` by a zero point, multiplied by the `s8` weights into exact `s32`
//! sums, and turned back into real numbers (`(Σ - zp·Σq) · s_row · s[n] + b`, GELU where the layer has it)
//! in the activations' dtype, by the product's own post-ops where oneDNN applies them inside its kernel
//! ([`Int8Epilogue`]), else by one pass of gta1's own ([`Dequantize`]). Where the CPU has no VNNI (AVX2,
//! AVX-512 without VNNI), oneDNN sums `u8 × s8` pairs in 16 bits (`vpmaddubsw`), which saturates for `u8`
//! above 127: activations are then held to 7 bits (|q| ≤ 63, `u8` ≤ 127), which can never saturate. On candle
//! (any CPU, the portable path) the weights are int8 and the products of many rows f32 (weight-only, widened a
//! tile at a time). Decode's few rows run on either backend as 8-bit `i8 · i8` dots ([`dot_i8`]), summed in
//! 32 bits.
//!
//! Input channels far larger than the rest are computed in f32 beside the integer product: those known at load
//! from the gain of the RMSNorm before the product ([`ExactInputs`], f32 weight columns) and those found in
//! each call's activations ([`outlier_channels`], against the int8 weights).

use super::onednn::{Int8Epilogue, Int8Products, Int8Scales, OneDnn};
use super::widening::{rows_from_channels, DOT_MAX_ROWS, TILE_ELEMENTS};
use super::Backend;
use crate::kernels::{pick_kernel, vector_builds, with_cpu_slice, Elem};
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
        products: Box<Int8Products>,
        act_max: i32,
        /// `(act_max + 1) · Σ_k q[n, k]`: the zero point's share of each integer sum.
        zero_sums: Vec<i32>,
        /// `-zero_sums[n] · s[n]`: the same share after the weight scale, for the epilogue in oneDNN.
        zero_share: Vec<f32>,
    },
    /// Weight-only on candle: the int8 rows widened for f32 products.
    Candle,
}

/// Where oneDNN's integer sums become numbers ([`Int8Linear::forward_with`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dequantize {
    /// In the product's post-ops where oneDNN applies them inside its kernel (brgemm, as each block of sums
    /// is made), else in gta1's pass: oneDNN 3.2's gemm-based int8 kernel (AVX2, AVX-512 without VNNI)
    /// applies them in a pass of its own, which measured slower than gta1's (docs/performance.md, int8).
    Auto,
    /// In the product's post-ops wherever oneDNN has a kernel for them.
    InProduct,
    /// In gta1's own pass after the product.
    OwnPass,
}

/// `y = act(x · (q·s)ᵀ + b)` with int8 `q`.
pub struct Int8Linear {
    products: Products,
    /// `[out, in]` row-major: the one copy of the weight.
    q: Vec<i8>,
    /// Per output channel.
    scales: Vec<f32>,
    /// Input channels kept out of the int8 weight (their `q` is 0) and multiplied in f32 ([`ExactInputs`]).
    exact: Vec<usize>,
    /// Their weight columns, f32 `[exact, out]` (each column contiguous over the output channels).
    exact_w: Vec<f32>,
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

/// 1.5·2²³: for |x| < 2²², `x + MAGIC` is rounded to an integer, to nearest with ties to even (the float's last
/// mantissa bit is then the units bit), and its bits are `MAGIC`'s plus that integer.
const MAGIC: f32 = 12_582_912.0;

/// `x` rounded to the nearest integer, ties to even, for |x| < 2²², read off the bits of `x + MAGIC`: integer
/// arithmetic only after one add, so that it vectorises (`f32::round` is a library call per element on
/// baseline x86-64, and a saturating float-to-int cast does not vectorise either).
#[inline(always)]
fn round_even_i32(x: f32) -> i32 {
    (x + MAGIC).to_bits() as i32 - MAGIC.to_bits() as i32
}

/// The largest `|row[i]|·keep[i]`, in 16 lanes (a single running maximum is a chain the compiler may not
/// reorder, so it would not vectorise); the same value in any order, since the maximum is exact.
#[inline(always)]
fn kept_amax<E: Elem>(row: &[E], keep: &[f32]) -> f32 {
    let mut lanes = [0f32; 16];
    let (rows, keeps) = (row.chunks_exact(16), keep.chunks_exact(16));
    let tail = rows
        .remainder()
        .iter()
        .zip(keeps.remainder())
        .fold(0f32, |a, (v, w)| a.max(v.f().abs() * w));
    for (r, k) in rows.zip(keeps) {
        for ((l, v), w) in lanes.iter_mut().zip(r).zip(k) {
            *l = l.max(v.f().abs() * w);
        }
    }
    lanes.iter().fold(tail, |a, &l| a.max(l))
}

/// Quantizes one activation row to |q| ≤ `max` (its channels where `keep` is 0 set to 0), shifted by `zero`
/// into `out`'s integer type (u8 for oneDNN's `u8·s8`, i8 with zero 0 for [`dot_i8`]); returns the row's scale.
/// Branch-free, so that it vectorises.
#[inline(always)]
fn quantize_row<E: Elem, Q: QuantizedActivation>(
    row: &[E],
    keep: &[f32],
    max: f32,
    zero: i32,
    out: &mut [Q],
) -> f32 {
    let amax = kept_amax(row, keep);
    let s = if amax > 0.0 { amax / max } else { 1.0 };
    let inv = 1.0 / s;
    for ((o, &v), &w) in out.iter_mut().zip(row).zip(keep) {
        // |v·inv| ≤ max by the scale's choice; the clamp only guards rounding.
        *o = Q::from_i32(round_even_i32((v.f() * inv * w).clamp(-max, max)) + zero);
    }
    s
}

/// [`quantize_row`] into u8.
type QuantizeRow<E> = fn(&[E], &[f32], f32, i32, &mut [u8]) -> f32;

vector_builds!(quantize_row => quantize_row_avx2, quantize_row_avx512;
    <E: Elem>(r: &[E], keep: &[f32], max: f32, zero: i32, o: &mut [u8]) -> f32);

/// Every row of `x` (`[rows, k]`) quantized by [`quantize_row`] to |q| ≤ `act_max`, shifted by `act_max + 1`
/// into u8 (oneDNN's `u8·s8`), in parallel; with each row's scale. Built again for AVX2 and AVX-512: the
/// portable (SSE2) build converts and packs one element at a time, and was this pass's whole cost.
fn quantize_rows<E: Elem>(x: &[E], k: usize, keep: &[f32], act_max: i32) -> (Vec<u8>, Vec<f32>) {
    let rows = x.len() / k.max(1);
    let mut xq = vec![0u8; rows * k];
    let mut row_scale = vec![0f32; rows];
    let m = act_max as f32;
    // SAFETY (the AVX2 and AVX-512 builds): chosen only where the CPU has the features they were compiled for.
    let row = pick_kernel!(QuantizeRow<E>; quantize_row::<E, u8>,
        |r, w, m, z, o| unsafe { quantize_row_avx2(r, w, m, z, o) },
        |r, w, m, z, o| unsafe { quantize_row_avx512(r, w, m, z, o) });
    xq.par_chunks_mut(k.max(1))
        .zip(row_scale.par_iter_mut())
        .zip(x.par_chunks(k.max(1)))
        .for_each(|((qr, s), r)| *s = row(r, keep, m, act_max + 1, qr));
    (xq, row_scale)
}

/// One output row of gta1's own pass back to numbers: `(Σ - zp·Σq) · s_row · s[n] + b + extra` in `E`.
#[inline(always)]
fn dequantize_row<E: Elem>(
    o: &mut [std::mem::MaybeUninit<E>],
    sums: &[i32],
    a: DequantizeArgs,
    rs: f32,
) {
    for (((((o, &v), &z), &sc), &b), &e) in o
        .iter_mut()
        .zip(sums)
        .zip(a.zero_sums)
        .zip(a.scales)
        .zip(a.bias)
        .zip(a.extra)
    {
        o.write(E::from_f((v - z) as f32 * rs * sc + b + e));
    }
}

/// The per-channel operands of [`dequantize_row`] and the row's outside share (`extra`).
#[derive(Clone, Copy)]
struct DequantizeArgs<'a> {
    zero_sums: &'a [i32],
    scales: &'a [f32],
    bias: &'a [f32],
    extra: &'a [f32],
}

type DequantizeRow<E> = fn(&mut [std::mem::MaybeUninit<E>], &[i32], DequantizeArgs, f32);

vector_builds!(dequantize_row => dequantize_row_avx2, dequantize_row_avx512;
    <E: Elem>(o: &mut [std::mem::MaybeUninit<E>], sums: &[i32], a: DequantizeArgs, rs: f32));

/// Each channel's largest magnitude so far (`m`) raised by one row `r`.
#[inline(always)]
fn column_max<E: Elem>(m: &mut [f32], r: &[E]) {
    for (m, v) in m.iter_mut().zip(r) {
        *m = m.max(v.f().abs());
    }
}

vector_builds!(column_max => column_max_avx2, column_max_avx512; <E: Elem>(m: &mut [f32], r: &[E]));

/// The integer types activations are quantized to.
trait QuantizedActivation: Copy + Send {
    fn from_i32(v: i32) -> Self;
}

impl QuantizedActivation for u8 {
    #[inline(always)]
    fn from_i32(v: i32) -> Self {
        v as u8
    }
}

impl QuantizedActivation for i8 {
    #[inline(always)]
    fn from_i32(v: i32) -> Self {
        v as i8
    }
}

/// `Σ a[i]·b[i]` exactly in i32 (|a|, |b| ≤ 127, so 16-bit products summed in 32 bits: `pmaddwd`); written to
/// vectorise, and compiled again for AVX2 and AVX-512BW ([`dot_i8_kernel`]).
#[inline(always)]
fn dot_i8(a: &[i8], b: &[i8]) -> i32 {
    const LANES: usize = 32;
    let mut acc = [0i32; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: i32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(&x, &y)| x as i32 * y as i32)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..LANES {
            acc[i] += (x[i] as i16 * y[i] as i16) as i32;
        }
    }
    acc.iter().sum::<i32>() + tail
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn dot_i8_avx2(a: &[i8], b: &[i8]) -> i32 {
    dot_i8(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx2")]
unsafe fn dot_i8_avx512(a: &[i8], b: &[i8]) -> i32 {
    dot_i8(a, b)
}

/// The widest build of [`dot_i8`] this CPU runs (the portable one is SSE2).
fn dot_i8_kernel() -> fn(&[i8], &[i8]) -> i32 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512bw") {
            // SAFETY: chosen only where the CPU has the features the function was compiled for.
            return |a, b| unsafe { dot_i8_avx512(a, b) };
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: as above.
            return |a, b| unsafe { dot_i8_avx2(a, b) };
        }
    }
    dot_i8
}

/// Rows of `w` (`[out, in]`, any float dtype, contiguous on the CPU) as int8 with a scale per row; the columns
/// in `skip` are left out (0, and not counted in the scale).
fn quantize_weight(w: &Tensor, skip: &[usize]) -> Result<(Vec<i8>, Vec<f32>)> {
    fn go<T: Elem>(v: &[T], k: usize, keep: &[f32]) -> (Vec<i8>, Vec<f32>) {
        let n = v.len() / k.max(1);
        let mut q = vec![0i8; v.len()];
        let mut scales = vec![0f32; n];
        q.par_chunks_mut(k)
            .zip(scales.par_iter_mut())
            .zip(v.par_chunks(k))
            .for_each(|((qr, s), row)| {
                let amax = row
                    .iter()
                    .zip(keep)
                    .fold(0f32, |m, (x, w)| m.max(x.f().abs() * w));
                *s = if amax > 0.0 { amax / 127.0 } else { 1.0 };
                let inv = 1.0 / *s;
                for ((o, x), w) in qr.iter_mut().zip(row).zip(keep) {
                    *o = (x.f() * inv * w).round().clamp(-127.0, 127.0) as i8;
                }
            });
        (q, scales)
    }
    let (_, k) = w.dims2()?;
    let keep = keep_mask(k, skip);
    let keep = keep.as_slice();
    let w = w.contiguous()?;
    let (storage, layout) = w.storage_and_layout();
    let Storage::Cpu(cpu) = &*storage else {
        candle_core::bail!("int8 weights are quantized on the CPU");
    };
    let (a, b) = layout
        .contiguous_offsets()
        .expect("a contiguous tensor has offsets");
    Ok(match w.dtype() {
        DType::F32 => go(&f32::cpu_storage_as_slice(cpu)?[a..b], k, keep),
        DType::BF16 => go(&half::bf16::cpu_storage_as_slice(cpu)?[a..b], k, keep),
        DType::F16 => go(&half::f16::cpu_storage_as_slice(cpu)?[a..b], k, keep),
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
        Self::with_exact_inputs(weight, bias, gelu, backend, ExactInputs::default())
    }

    /// [`Self::new`] with the weight columns of `exact`'s input channels kept in f32.
    pub fn with_exact_inputs(
        weight: &Tensor,
        bias: Option<Tensor>,
        gelu: bool,
        backend: Backend,
        exact: ExactInputs,
    ) -> Result<Self> {
        let (out_dim, in_dim) = weight.dims2()?;
        let exact: Vec<usize> = exact.channels().filter(|&c| c < in_dim).collect();
        let exact_w = if exact.is_empty() {
            vec![]
        } else {
            let cols = Tensor::new(
                exact.iter().map(|&c| c as u32).collect::<Vec<_>>(),
                weight.device(),
            )?;
            weight
                .index_select(&cols, 1)?
                .t()?
                .to_dtype(DType::F32)?
                .flatten_all()?
                .to_vec1::<f32>()?
        };
        let (q, scales) = quantize_weight(weight, &exact)?;
        let bias = bias
            .map(|b| b.to_dtype(DType::F32)?.to_vec1::<f32>())
            .transpose()?;
        let products = match backend {
            Backend::OneDnn(lib) => {
                let act_max = activation_max(lib);
                let zero_sums: Vec<i32> = q
                    .par_chunks(in_dim.max(1))
                    .map(|r| (act_max + 1) * r.iter().map(|&x| x as i32).sum::<i32>())
                    .collect();
                let zero_share = zero_sums
                    .iter()
                    .zip(&scales)
                    .map(|(&z, &s)| -(z as f32) * s)
                    .collect();
                Products::OneDnn {
                    products: Box::new(Int8Products::new(lib, out_dim, in_dim)),
                    act_max,
                    zero_sums,
                    zero_share,
                }
            }
            Backend::Candle => Products::Candle,
        };
        Ok(Self {
            products,
            q,
            scales,
            exact,
            exact_w,
            bias,
            gelu,
            in_dim,
            out_dim,
        })
    }

    /// Bytes the weight takes (int8 plus a scale and a sum per channel, and the exact columns).
    pub fn bytes(&self) -> usize {
        self.out_dim * (self.in_dim + 8) + self.exact_w.len() * 4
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
            Products::OneDnn { products, .. } => {
                let epi = self.epilogue_with(DType::F32, false);
                if rows > DOT_MAX_ROWS && products.epilogue_in_kernel() && products.supports(epi) {
                    products
                        .scaled_implementation(rows, epi)
                        .map(|i| format!("{i}, epilogue in the product"))
                } else {
                    products
                        .implementation(rows)
                        .map(|i| format!("{i}, gta1's epilogue"))
                }
                .unwrap_or_else(|e| format!("error: {e}"))
            }
            Products::Candle => "candle (int8 weights widened)".into(),
        }
    }

    /// `x: [rows, in]` → `[rows, out]` in x's dtype.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_with(x, Dequantize::Auto)
    }

    /// [`Self::forward`] with the integer sums turned into numbers as `how` says rather than as this CPU's
    /// kernels make fastest (`benches/int8_speed.rs` times the ways side by side; tests compare them).
    pub fn forward_with(&self, x: &Tensor, how: Dequantize) -> Result<Tensor> {
        let (rows, k) = x.dims2()?;
        if k != self.in_dim {
            candle_core::bail!("linear expects {} input features, got {k}", self.in_dim);
        }
        if let (Products::OneDnn { products, .. }, true) = (&self.products, rows > DOT_MAX_ROWS) {
            let x = x.contiguous()?;
            let fused = match how {
                Dequantize::InProduct => true,
                Dequantize::OwnPass => false,
                Dequantize::Auto => products.epilogue_in_kernel(),
            };
            return match x.dtype() {
                DType::F32 => with_cpu_slice::<f32, _>(&x, |v| self.many_rows(v, fused)),
                DType::BF16 => with_cpu_slice::<half::bf16, _>(&x, |v| self.many_rows(v, fused)),
                DType::F16 => with_cpu_slice::<half::f16, _>(&x, |v| self.many_rows(v, fused)),
                other => candle_core::bail!("int8 products take f32, bf16 or f16, not {other:?}"),
            };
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
            // Decode's few rows on every backend: oneDNN's int8 matmul would repack the whole weight at each
            // call, and a dot per channel reads it once.
            Products::OneDnn { .. } => self.few_rows(xv, rows),
            Products::Candle if rows <= DOT_MAX_ROWS => self.few_rows(xv, rows),
            Products::Candle => self.widened(&self.q, &xf, xv, rows)?,
        };
        drop(storage);
        let y = Tensor::from_vec(y, (rows, self.out_dim), &Device::Cpu)?;
        let y = if self.gelu { y.gelu_erf()? } else { y };
        y.to_dtype(out_dtype)
    }

    /// oneDNN's W8A8 for many rows, in and out in the activations' dtype: the activations prepared once
    /// ([`Self::prepare`]), then the epilogue inside the product where `fused` and oneDNN has a kernel for it
    /// ([`Self::scaled`]), else [`Self::integer`].
    fn many_rows<E: Elem>(&self, x: &[E], fused: bool) -> Result<Tensor> {
        let Products::OneDnn {
            products,
            act_max,
            zero_sums,
            zero_share,
        } = &self.products
        else {
            candle_core::bail!("W8A8 products run on oneDNN");
        };
        let a = self.prepare(x, *act_max);
        let epi = self.epilogue::<E>(&a);
        if fused && products.supports(epi) {
            return self.scaled(products, zero_share, x, &a, epi);
        }
        let rows = a.row_scale.len();
        let y = self.integer(products, zero_sums, x, a)?;
        let y = Tensor::from_vec(y, (rows, self.out_dim), &Device::Cpu)?;
        if self.gelu {
            y.gelu_erf()
        } else {
            Ok(y)
        }
    }

    /// One call's activations `x` made ready for the integer product: the columns [`Self::outside`] names
    /// are left out of it and added in f32, so that a handful of channels 20-100x the others does not flatten
    /// every other channel of their rows into a few levels; the others are quantized per row.
    fn prepare<E: Elem>(&self, x: &[E], act_max: i32) -> Prepared<'_> {
        let k = self.in_dim;
        let outside = self.outside(x, x.len() / k.max(1));
        let keep = keep_mask(k, &outside.channels());
        let (xq, row_scale) = quantize_rows(x, k, &keep, act_max);
        Prepared {
            outside,
            xq,
            row_scale,
        }
    }

    /// What oneDNN's epilogue does for this layer on activations of type `E` prepared as `a`.
    fn epilogue<E: Elem>(&self, a: &Prepared) -> Int8Epilogue {
        self.epilogue_with(E::DTYPE, !a.outside.is_empty())
    }

    /// This layer's epilogue writing `dst`, with the f32 channels' share `prefilled` in the output or not.
    fn epilogue_with(&self, dst: DType, prefilled: bool) -> Int8Epilogue {
        Int8Epilogue {
            dst,
            bias: self.bias.is_some(),
            prefilled,
            gelu: self.gelu,
        }
    }

    /// W8A8: the integer product of the prepared activations, then one pass of gta1's own back to numbers
    /// (with the bias and the outside columns' share), written in the activations' dtype.
    fn integer<E: Elem>(
        &self,
        p: &Int8Products,
        zero_sums: &[i32],
        x: &[E],
        a: Prepared,
    ) -> Result<Vec<E>> {
        let k = self.in_dim;
        let Prepared {
            outside,
            xq,
            row_scale,
        } = a;
        let rows = row_scale.len();
        let sums = p.forward(&xq, &self.q, rows)?;
        drop(xq);
        let n = self.out_dim;
        // `(Σ - zp·Σq) · s_row · s[n] + b`, plus the outside columns' f32 share.
        let zeros;
        let bias = match &self.bias {
            Some(b) => b.as_slice(),
            None => {
                zeros = vec![0f32; n];
                zeros.as_slice()
            }
        };
        // SAFETY (the AVX2 and AVX-512 builds): chosen only where the CPU has the features they were compiled
        // for.
        let row = pick_kernel!(DequantizeRow<E>; dequantize_row::<E>,
            |o, s, a, rs| unsafe { dequantize_row_avx2(o, s, a, rs) },
            |o, s, a, rs| unsafe { dequantize_row_avx512(o, s, a, rs) });
        let mut y: Vec<E> = Vec::with_capacity(rows * n);
        y.spare_capacity_mut()[..rows * n]
            .par_chunks_mut(n.max(1))
            .zip(sums.par_chunks(n.max(1)))
            .zip(x.par_chunks(k.max(1)))
            .zip(row_scale.par_iter())
            .for_each_init(
                || vec![0f32; n],
                |extra, (((yr, sr), xr), &rs)| {
                    outside.row(xr, extra);
                    let args = DequantizeArgs {
                        zero_sums,
                        scales: &self.scales,
                        bias,
                        extra,
                    };
                    row(yr, sr, args, rs);
                },
            );
        // SAFETY: every row of `y` was written above.
        unsafe { y.set_len(rows * n) };
        Ok(y)
    }

    /// W8A8 with the sums turned into numbers inside oneDNN's call (`epi`, [`Self::epilogue`]: weight scales,
    /// zero point, row scales, bias and GELU as its post-ops; the caller has checked that oneDNN has a kernel
    /// for it): the output written in the activations' dtype, with no pass of gta1's own over it unless
    /// channels are left to f32 (their share is written first and the product adds to it).
    fn scaled<E: Elem>(
        &self,
        p: &Int8Products,
        zero_share: &[f32],
        x: &[E],
        a: &Prepared,
        epi: Int8Epilogue,
    ) -> Result<Tensor> {
        let (k, n) = (self.in_dim, self.out_dim);
        let Prepared {
            outside,
            xq,
            row_scale,
        } = a;
        let rows = row_scale.len();
        let mut y: Vec<E> = Vec::with_capacity(rows * n);
        let out = &mut y.spare_capacity_mut()[..rows * n];
        if epi.prefilled {
            // The share is scaled back by the row's scale in the product (see `Int8Epilogue`).
            out.par_chunks_mut(n.max(1))
                .zip(x.par_chunks(k.max(1)))
                .zip(row_scale.par_iter())
                .for_each_init(
                    || vec![0f32; n],
                    |extra, ((yr, xr), &rs)| {
                        outside.row(xr, extra);
                        let inv = 1.0 / rs;
                        for (o, e) in yr.iter_mut().zip(extra.iter()) {
                            o.write(E::from_f(e * inv));
                        }
                    },
                );
        }
        let scales = Int8Scales {
            weight: &self.scales,
            zero_share,
            row: row_scale,
            bias: self.bias.as_deref(),
        };
        p.forward_scaled(xq, &self.q, rows, epi, &scales, out)?;
        // SAFETY: the product wrote every element of `out` (it returned without error).
        unsafe { y.set_len(rows * n) };
        Tensor::from_vec(y, (rows, n), &Device::Cpu)
    }

    /// The input channels an int8 product leaves to f32, with their weight columns: the exact inputs (against
    /// their f32 columns) and the activations' outlier channels ([`outlier_channels`], against their int8
    /// weights `q·s`).
    fn outside<E: Elem>(&self, x: &[E], rows: usize) -> Outside<'_> {
        let (k, n) = (self.in_dim, self.out_dim);
        let channels = outlier_channels(x, rows, k, &self.exact);
        let columns = channels
            .iter()
            .flat_map(|&c| (0..n).map(move |j| self.q[j * k + c] as f32 * self.scales[j]))
            .collect();
        Outside {
            exact: (&self.exact, &self.exact_w),
            outliers: (channels, columns),
            n,
        }
    }

    /// The exact inputs alone (weight-only products need no outlier channels).
    fn exact_only(&self) -> Outside<'_> {
        Outside {
            exact: (&self.exact, &self.exact_w),
            outliers: (vec![], vec![]),
            n: self.out_dim,
        }
    }

    /// W8A8 for a few rows (decode): each row quantized to 8 bits (|q| ≤ 127, the full range: [`dot_i8`] sums
    /// in 32 bits and cannot saturate), one integer dot per output channel and row, read off each weight row
    /// once for all rows; the outlier channels and exact inputs in f32 as in [`Self::integer`].
    fn few_rows(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let (k, n) = (self.in_dim, self.out_dim);
        // The outlier channels' share is read off each weight row as it passes (gathering their columns
        // would cost more than the few rows' products).
        let outliers = outlier_channels(x, rows, k, &self.exact);
        let exact = self.exact_only();
        let keep = keep_mask(k, &[&outliers[..], &self.exact[..]].concat());
        let mut xq = vec![0i8; rows * k];
        let mut row_scale = vec![0f32; rows];
        for ((qr, s), row) in xq
            .chunks_mut(k.max(1))
            .zip(&mut row_scale)
            .zip(x.chunks(k.max(1)))
        {
            *s = quantize_row(row, &keep, 127.0, 0, qr);
        }
        let dot = dot_i8_kernel();
        // Output channels in blocks of 64: enough blocks for every thread, each weight block 64 rows long.
        const BLOCK: usize = 64;
        let mut by_channel = vec![0f32; n * rows];
        by_channel
            .par_chunks_mut(BLOCK * rows)
            .zip(self.q.par_chunks(BLOCK * k.max(1)))
            .enumerate()
            .for_each(|(b, (o, wb))| {
                for (i, (o, wr)) in o.chunks_exact_mut(rows).zip(wb.chunks_exact(k)).enumerate() {
                    let j = b * BLOCK + i;
                    let (sc, bias) = (self.scales[j], self.bias.as_ref().map_or(0.0, |b| b[j]));
                    for (r, o) in o.iter_mut().enumerate() {
                        let xr = &x[r * k..(r + 1) * k];
                        let sum = dot(&xq[r * k..(r + 1) * k], wr);
                        let outlying: f32 = outliers.iter().map(|&c| xr[c] * wr[c] as f32).sum();
                        *o = (sum as f32 * row_scale[r] + outlying) * sc + bias + exact.at(xr, j);
                    }
                }
            });
        rows_from_channels(by_channel, rows, n)
    }

    /// Weight-only for many rows: `x · (q·s)ᵀ + b` in f32, the int8 rows widened a tile at a time, plus the
    /// exact inputs' f32 columns.
    fn widened(&self, q: &[i8], xf: &Tensor, x: &[f32], rows: usize) -> Result<Vec<f32>> {
        let (k, n) = (self.in_dim, self.out_dim);
        let mut y = vec![0f32; rows * n];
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
        let exact = self.exact_only();
        if exact.is_empty() && self.bias.is_none() {
            return Ok(y);
        }
        let no_bias = vec![0f32; n];
        let bias = self.bias.as_deref().unwrap_or(&no_bias);
        y.par_chunks_mut(n).zip(x.par_chunks(k)).for_each_init(
            || vec![0f32; n],
            |extra, (yr, xr)| {
                exact.row(xr, extra);
                for ((v, bb), e) in yr.iter_mut().zip(bias).zip(extra.iter()) {
                    *v += bb + e;
                }
            },
        );
        Ok(y)
    }
}

/// One call's activations ready for oneDNN's integer product ([`Int8Linear::prepare`]).
struct Prepared<'a> {
    /// The channels left to f32.
    outside: Outside<'a>,
    /// The others, quantized: `[rows, in]` u8.
    xq: Vec<u8>,
    /// Each row's scale.
    row_scale: Vec<f32>,
}

/// Input channels computed in f32 beside an int8 product, each with its weight column over the `n` outputs:
/// the exact inputs' (borrowed from the weight) and this call's outlier channels'.
struct Outside<'a> {
    exact: (&'a [usize], &'a [f32]),
    outliers: (Vec<usize>, Vec<f32>),
    n: usize,
}

impl Outside<'_> {
    fn parts(&self) -> impl Iterator<Item = (usize, &[f32])> + '_ {
        let n = self.n.max(1);
        let (ec, ew) = self.exact;
        let (oc, ow) = (&self.outliers.0, &self.outliers.1);
        ec.iter()
            .zip(ew.chunks_exact(n))
            .chain(oc.iter().zip(ow.chunks_exact(n)))
            .map(|(&c, w)| (c, w))
    }

    /// Every channel left out of the integer product.
    fn channels(&self) -> Vec<usize> {
        self.parts().map(|(c, _)| c).collect()
    }

    fn is_empty(&self) -> bool {
        self.exact.0.is_empty() && self.outliers.0.is_empty()
    }

    /// `out[j] = Σ_c x[c] · column_c[j]` for one row `x` (one pass over `out` per channel); `out` is left
    /// alone when there are no channels (it starts, and stays, zero).
    fn row<E: Elem>(&self, x: &[E], out: &mut [f32]) {
        if self.is_empty() {
            return;
        }
        out.fill(0.0);
        for (c, col) in self.parts() {
            let v = x[c].f();
            for (o, w) in out.iter_mut().zip(col) {
                *o += v * w;
            }
        }
    }

    /// The share of output channel `j` for one row `x`.
    #[inline]
    fn at(&self, x: &[f32], j: usize) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        self.parts().map(|(c, w)| x[c] * w[j]).sum()
    }
}

/// 1 for the channels kept, 0 for those in `skip`: multiplied in, so that the passes stay branch-free.
fn keep_mask(k: usize, skip: &[usize]) -> Vec<f32> {
    let mut keep = vec![1f32; k];
    for &c in skip {
        keep[c] = 0.0;
    }
    keep
}

/// Input channels whose weight columns an int8 product keeps in f32, known at load: the largest channels of
/// the RMSNorm gain its input comes from (over 6x the median |gain|, the largest first, at most [`Self::MAX`]).
/// LLM activations' outlier channels come largely from such gains; these are exact whatever the activations,
/// where [`outlier_channels`] finds the others at run time (and multiplies them by the int8 weights).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExactInputs {
    len: usize,
    channels: [u32; ExactInputs::MAX],
}

impl ExactInputs {
    pub const MAX: usize = 16;

    /// From a norm's gain; `repeat` concatenated copies of its channels (the vision merger's input is four
    /// normed patches side by side), the largest gains first, up to [`Self::MAX`].
    pub fn from_gain(gain: &[f32], repeat: usize) -> Self {
        let mut out = Self::default();
        if gain.len() < 16 {
            return out;
        }
        let mags: Vec<f32> = gain.iter().map(|g| g.abs()).collect();
        for c in far_over_the_median(&mags) {
            for copy in 0..repeat {
                if out.len < Self::MAX {
                    out.channels[out.len] = (copy * gain.len() + c) as u32;
                    out.len += 1;
                }
            }
        }
        out
    }

    pub fn channels(&self) -> impl Iterator<Item = usize> + '_ {
        self.channels[..self.len].iter().map(|&c| c as usize)
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Input channels of `x` (`[rows, k]`) whose largest magnitude is over 6x the median channel's (at most 1 in
/// 16 of them, the largest first), other than those in `skip`: what LLM activations' outlier channels look
/// like. They are computed in f32.
fn outlier_channels<E: Elem>(x: &[E], rows: usize, k: usize, skip: &[usize]) -> Vec<usize> {
    if k < 16 || rows == 0 {
        return vec![];
    }
    // SAFETY (the AVX2 and AVX-512 builds): chosen only where the CPU has the features they were compiled for.
    let raise = pick_kernel!(fn(&mut [f32], &[E]); column_max::<E>,
        |m, r| unsafe { column_max_avx2(m, r) },
        |m, r| unsafe { column_max_avx512(m, r) });
    let colmax = x
        .par_chunks(k)
        .fold(
            || vec![0f32; k],
            |mut m, r| {
                raise(&mut m, r);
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
    let mut colmax = colmax;
    for &c in skip {
        colmax[c] = 0.0;
    }
    let mut out = far_over_the_median(&colmax);
    out.truncate(k / 16);
    out
}

/// The channels whose magnitude (`mags`, one per channel) is over 6x the median's, the largest first: the rule
/// for outlier channels, whether read off the activations or off a norm's gain.
fn far_over_the_median(mags: &[f32]) -> Vec<usize> {
    let mut sorted = mags.to_vec();
    let mid = sorted.len() / 2;
    let (_, median, _) = sorted.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let limit = 6.0 * *median;
    let mut out: Vec<usize> = (0..mags.len())
        .filter(|&c| mags[c] > limit && limit > 0.0)
        .collect();
    out.sort_by(|&a, &b| mags[b].total_cmp(&mags[a]));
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
    use crate::test_util::{rand, Values};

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
            let want = want.values();
            for be in Backend::available() {
                let l = Int8Linear::new(&w, Some(b.clone()), true, be).unwrap();
                let got = l.forward(&x).unwrap();
                assert_eq!(got.dims(), &[rows, n]);
                let got = got.values();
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
                let c = cosine(&want_big.values(), &got_big.values());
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
        let want = x.matmul(&w.t().unwrap()).unwrap().values();
        for be in Backend::available() {
            let l = Int8Linear::new(&w, None, false, be).unwrap();
            let got = l.forward(&x).unwrap().values();
            let c = cosine(&want, &got);
            eprintln!("outlier channels, {be:?}: cosine {c}");
            assert!(c > 0.9995, "{be:?}: {c}");
        }
        assert_eq!(
            outlier_channels(&x.values(), rows, k, &[]),
            vec![901, 1100, 300, 7]
        );
    }

    /// A norm gain's large channels become exact inputs, the largest first, tiled for side-by-side copies and
    /// capped; a flat gain has none.
    #[test]
    fn exact_inputs_are_the_largest_gains() {
        let mut gain = vec![1f32; 64];
        gain[9] = 20.0;
        gain[40] = -90.0;
        gain[3] = 5.0; // under 6x the median
        let e = ExactInputs::from_gain(&gain, 1);
        assert_eq!(e.channels().collect::<Vec<_>>(), vec![40, 9]);
        let e = ExactInputs::from_gain(&gain, 4);
        assert_eq!(
            e.channels().collect::<Vec<_>>(),
            vec![40, 104, 168, 232, 9, 73, 137, 201]
        );
        assert!(ExactInputs::from_gain(&[1.0; 64], 1).is_empty());
        let mut many = vec![1f32; 256];
        for g in many.iter_mut().take(40) {
            *g = 50.0;
        }
        assert_eq!(
            ExactInputs::from_gain(&many, 1).channels().count(),
            ExactInputs::MAX
        );
    }

    /// The exact inputs' columns stay f32: an input living only on those channels, however large, gives the
    /// f32 product; with the other channels too, the large channels cost no accuracy (on every backend, for
    /// decode's few rows and for many).
    #[test]
    fn exact_input_columns_are_multiplied_in_f32() {
        let (k, n) = (128usize, 48usize);
        let w = rand(&[n, k], 31, 1);
        let b = rand(&[n], 32, 1);
        let mut gain = vec![1f32; k];
        gain[5] = 80.0;
        gain[70] = 30.0;
        let exact = ExactInputs::from_gain(&gain, 1);
        for rows in [1usize, 3, 40] {
            let mut only = vec![0f32; rows * k];
            let mut mixed = rand(&[rows, k], 33, 1).values();
            for r in 0..rows {
                only[r * k + 5] = 80.0 + r as f32;
                only[r * k + 70] = -30.0;
                mixed[r * k + 5] *= 80.0;
                mixed[r * k + 70] *= 30.0;
            }
            for be in Backend::available() {
                let l =
                    Int8Linear::with_exact_inputs(&w, Some(b.clone()), false, be, exact).unwrap();
                for (x, tolerance) in [(&only, 1e-6f32), (&mixed, 1e-2)] {
                    let x = Tensor::from_vec(x.clone(), (rows, k), &Device::Cpu).unwrap();
                    let want = x
                        .matmul(&w.t().unwrap())
                        .unwrap()
                        .broadcast_add(&b)
                        .unwrap();
                    let got = l.forward(&x).unwrap();
                    let d =
                        crate::test_util::max_diff(&got, &want) / crate::test_util::max_abs(&want);
                    assert!(d < tolerance, "{be:?} rows {rows}: {d}");
                }
            }
        }
        let plain = Int8Linear::new(&w, None, false, Backend::Candle).unwrap();
        let l = Int8Linear::with_exact_inputs(&w, None, false, Backend::Candle, exact).unwrap();
        assert_eq!(l.bytes(), plain.bytes() + 2 * n * 4);
    }

    /// Activations with the outlier channels a norm's gain makes (×20-100 on four channels): the error of
    /// the int8 product with those channels' weight columns exact against that with them found at run time
    /// (against int8 weights), measured (printed) and ordered.
    #[test]
    fn exact_inputs_cut_the_error_of_gain_outliers() {
        let (rows, k, n) = (64usize, 1280usize, 256usize);
        let mut gain = vec![1f32; k];
        for (c, f) in [(7usize, 20f32), (300, 50.0), (901, 100.0), (1100, 60.0)] {
            gain[c] = f;
        }
        let g = Tensor::new(gain.as_slice(), &Device::Cpu).unwrap();
        let x = rand(&[rows, k], 41, 1).broadcast_mul(&g).unwrap();
        let w = rand(&[n, k], 42, 1);
        let want = x.matmul(&w.t().unwrap()).unwrap();
        for be in Backend::available() {
            for rows in [2usize, rows] {
                let x = x.narrow(0, 0, rows).unwrap();
                let want_rows = want.narrow(0, 0, rows).unwrap();
                let err = |l: &Int8Linear| {
                    let got = l.forward(&x).unwrap();
                    let d = (got - &want_rows)
                        .unwrap()
                        .sqr()
                        .unwrap()
                        .sum_all()
                        .unwrap();
                    let e = want_rows.sqr().unwrap().sum_all().unwrap();
                    (d.to_scalar::<f32>().unwrap() / e.to_scalar::<f32>().unwrap()).sqrt()
                };
                let found = err(&Int8Linear::new(&w, None, false, be).unwrap());
                let exact = ExactInputs::from_gain(&gain, 1);
                let known =
                    err(&Int8Linear::with_exact_inputs(&w, None, false, be, exact).unwrap());
                eprintln!("gain outliers, {be:?}, {rows} rows: relative error {found:.2e} found at run time, {known:.2e} exact");
                assert!(known < found, "{be:?} rows {rows}: {known} vs {found}");
            }
        }
    }

    /// The sums turned into numbers inside oneDNN's call ([`Int8Linear::scaled`]: weight scales, zero point,
    /// row scales, bias, GELU as post-ops) against gta1's own pass over the same integer sums
    /// ([`Int8Linear::integer`]): with and without bias and GELU, exact inputs and run-time outlier channels
    /// (the prefilled output), f32 and bf16 activations. Where oneDNN runs AVX2 (its gemm-based int8 kernel),
    /// the f32 epilogues must run on a fast kernel (not its reference one, and not fall back).
    #[test]
    fn the_epilogue_in_onednn_equals_the_pass_of_our_own() {
        let (rows, k, n) = (67usize, 256usize, 72usize);
        let mut gain = vec![1f32; k];
        gain[5] = 40.0;
        let g = Tensor::new(gain.as_slice(), &Device::Cpu).unwrap();
        let mut x = rand(&[rows, k], 51, 1).broadcast_mul(&g).unwrap();
        // A run-time outlier channel besides the gain's.
        let spike = Tensor::zeros((rows, k), DType::F32, &Device::Cpu)
            .unwrap()
            .slice_assign(
                &[0..rows, 77..78],
                &(rand(&[rows, 1], 52, 1) * 30.0).unwrap(),
            )
            .unwrap();
        x = (x + spike).unwrap();
        let w = rand(&[n, k], 53, 1);
        let b = rand(&[n], 54, 1);
        let mut ran = 0;
        for be in Backend::available() {
            let Backend::OneDnn(lib) = be else { continue };
            for (bias, gelu, exact) in [
                (false, false, false),
                (true, false, false),
                (true, true, false),
                (false, true, true),
                (true, false, true),
            ] {
                let exact = if exact {
                    ExactInputs::from_gain(&gain, 1)
                } else {
                    ExactInputs::default()
                };
                let l = Int8Linear::with_exact_inputs(&w, bias.then(|| b.clone()), gelu, be, exact)
                    .unwrap();
                let Products::OneDnn {
                    products,
                    act_max,
                    zero_sums,
                    zero_share,
                } = &l.products
                else {
                    unreachable!()
                };
                for dtype in [DType::F32, DType::BF16] {
                    let xd = x.to_dtype(dtype).unwrap();
                    let xf = xd.to_dtype(DType::F32).unwrap().flatten_all().unwrap();
                    let xv = xf.to_vec1::<f32>().unwrap();
                    let own = l
                        .integer(products, zero_sums, &xv, l.prepare(&xv, *act_max))
                        .unwrap();
                    let own = Tensor::from_vec(own, (rows, n), &Device::Cpu).unwrap();
                    let own = if gelu { own.gelu_erf().unwrap() } else { own };
                    // The epilogue in oneDNN, where it has a kernel for it.
                    fn in_product<E: Elem>(
                        l: &Int8Linear,
                        p: &Int8Products,
                        act_max: i32,
                        zero_share: &[f32],
                        x: &[E],
                    ) -> Result<Option<Tensor>> {
                        let a = l.prepare(x, act_max);
                        let epi = l.epilogue::<E>(&a);
                        if !p.supports(epi) {
                            return Ok(None);
                        }
                        l.scaled(p, zero_share, x, &a, epi).map(Some)
                    }
                    let scaled = match dtype {
                        DType::F32 => with_cpu_slice::<f32, _>(&xd, |v| {
                            in_product(&l, products, *act_max, zero_share, v)
                        }),
                        _ => with_cpu_slice::<half::bf16, _>(&xd, |v| {
                            in_product(&l, products, *act_max, zero_share, v)
                        }),
                    }
                    .unwrap();
                    // gta1's own pass in the activations' dtype against the same in f32.
                    let tol = if dtype == DType::F32 { 2e-5 } else { 8e-3 };
                    let close = |got: &Tensor, what: &str| {
                        assert_eq!(got.dtype(), dtype, "{what}");
                        let (got, want) = (got.values(), own.values());
                        let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
                        for (i, (a, e)) in got.iter().zip(&want).enumerate() {
                            assert!(
                                (a - e).abs() <= tol * (scale + e.abs()),
                                "{what}, {dtype:?} bias {bias} gelu {gelu}: element {i}: {a} vs {e}"
                            );
                        }
                    };
                    close(
                        &l.forward_with(&xd, Dequantize::OwnPass).unwrap(),
                        "own pass",
                    );
                    close(&l.forward(&xd).unwrap(), "forward");
                    let Some(got) = scaled else {
                        assert!(
                            // Known on AVX2 (oneDNN 3.2's gemm:jit); elsewhere gta1's pass stands in.
                            dtype != DType::F32 || lib.isa_name() != "avx2",
                            "bias {bias} gelu {gelu}: no fast oneDNN kernel for the f32 epilogue on {}",
                            lib.isa_name()
                        );
                        continue;
                    };
                    // The same integer sums: f32 rounding (or the bf16 output's) apart.
                    close(&got, "epilogue in oneDNN");
                    // And through `forward_with`, which takes this path when told to.
                    let through = l.forward_with(&xd, Dequantize::InProduct).unwrap();
                    assert_eq!(through.values(), got.values());
                    ran += 1;
                }
            }
        }
        eprintln!("{ran} epilogues compared");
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
                let got = l.forward(&x).unwrap().values();
                for v in got {
                    assert!((v - sign * k as f32).abs() < 1e-3 * k as f32, "{be:?}: {v}");
                }
            }
        }
    }

    /// Every build of the integer dot this CPU runs gives the exact sum, at the extremes and with tails.
    #[test]
    fn every_integer_dot_build_is_exact() {
        for len in [0usize, 1, 31, 32, 33, 100, 3584] {
            let a: Vec<i8> = (0..len)
                .map(|i| ((i * 37 % 255) as i32 - 127) as i8)
                .collect();
            let b: Vec<i8> = (0..len)
                .map(|i| ((i * 91 % 255) as i32 - 127) as i8)
                .collect();
            let want: i32 = a.iter().zip(&b).map(|(&x, &y)| x as i32 * y as i32).sum();
            assert_eq!(dot_i8(&a, &b), want, "len {len}");
            assert_eq!(dot_i8_kernel()(&a, &b), want, "len {len}");
            let top = vec![127i8; len];
            let bottom = vec![-127i8; len];
            assert_eq!(dot_i8_kernel()(&top, &bottom), -16129 * len as i32);
            assert_eq!(dot_i8_kernel()(&bottom, &bottom), 16129 * len as i32);
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has the features the function was compiled for.
                    assert_eq!(unsafe { dot_i8_avx2(&a, &b) }, want);
                }
                if std::is_x86_feature_detected!("avx512bw") {
                    // SAFETY: as above.
                    assert_eq!(unsafe { dot_i8_avx512(&a, &b) }, want);
                }
            }
        }
    }

    /// The AVX2 and AVX-512 builds of the activation passes (quantization, column maxima, gta1's pass back
    /// to numbers) give the portable build's results bit for bit, in f32 and bf16, over row lengths that
    /// leave every vector tail, with ties, zeros and channels left out.
    #[test]
    fn every_build_of_the_activation_passes_is_the_portable_one() {
        fn check<E: Elem + std::fmt::Debug + PartialEq>() {
            for len in [1usize, 7, 16, 33, 100, 1280] {
                let x: Vec<E> = (0..len)
                    .map(|i| {
                        let v = ((i * 37 % 101) as f32 - 50.0) * 0.0625; // multiples of 1/16: ties
                        E::from_f(if i % 13 == 0 { 0.0 } else { v })
                    })
                    .collect();
                let keep: Vec<f32> = (0..len)
                    .map(|i| if i % 11 == 3 { 0.0 } else { 1.0 })
                    .collect();
                let sums: Vec<i32> = (0..len)
                    .map(|i| (i as i32 * 7919) % 40_000 - 20_000)
                    .collect();
                let zero_sums: Vec<i32> = (0..len).map(|i| (i as i32 * 31) % 500).collect();
                let scales: Vec<f32> = (0..len).map(|i| 1e-3 * (1 + i % 5) as f32).collect();
                let bias: Vec<f32> = (0..len).map(|i| (i % 3) as f32 - 1.0).collect();
                let extra: Vec<f32> = (0..len).map(|i| (i % 7) as f32 * 0.25).collect();
                let args = DequantizeArgs {
                    zero_sums: &zero_sums,
                    scales: &scales,
                    bias: &bias,
                    extra: &extra,
                };
                let quantized = |f: &dyn Fn(&mut [u8]) -> f32| {
                    let mut q = vec![0u8; len];
                    let s = f(&mut q);
                    (q, s)
                };
                let numbers = |f: &dyn Fn(&mut [std::mem::MaybeUninit<E>])| {
                    let mut o = vec![std::mem::MaybeUninit::new(E::from_f(0.0)); len];
                    f(&mut o);
                    // SAFETY: every element was initialised above.
                    o.iter()
                        .map(|v| unsafe { v.assume_init() })
                        .collect::<Vec<E>>()
                };
                let maxima = |f: &dyn Fn(&mut [f32])| {
                    let mut m = vec![0.5f32; len];
                    f(&mut m);
                    m
                };
                let want = (
                    quantized(&|q| quantize_row(&x, &keep, 63.0, 64, q)),
                    numbers(&|o| dequantize_row(o, &sums, args, 0.37)),
                    maxima(&|m| column_max(m, &x)),
                );
                #[cfg(target_arch = "x86_64")]
                {
                    // SAFETY: each build runs only where the CPU has the features it was compiled for.
                    if crate::kernels::has_avx2_fma() {
                        let got = unsafe {
                            (
                                quantized(&|q| quantize_row_avx2(&x, &keep, 63.0, 64, q)),
                                numbers(&|o| dequantize_row_avx2(o, &sums, args, 0.37)),
                                maxima(&|m| column_max_avx2(m, &x)),
                            )
                        };
                        assert_eq!(got, want, "AVX2, {len}");
                    }
                    if crate::kernels::has_avx512() {
                        let got = unsafe {
                            (
                                quantized(&|q| quantize_row_avx512(&x, &keep, 63.0, 64, q)),
                                numbers(&|o| dequantize_row_avx512(o, &sums, args, 0.37)),
                                maxima(&|m| column_max_avx512(m, &x)),
                            )
                        };
                        assert_eq!(got, want, "AVX-512, {len}");
                    }
                }
                let _ = want;
            }
        }
        check::<f32>();
        check::<half::bf16>();
    }

    #[test]
    fn rounding_is_to_nearest_even_over_the_activation_range() {
        let mut x = -130.0f32;
        while x <= 130.0 {
            assert_eq!(round_even_i32(x), x.round_ties_even() as i32, "{x}");
            x += 0.125;
        }
        assert_eq!(round_even_i32(2.5), 2);
        assert_eq!(round_even_i32(-0.5), 0);
        assert_eq!(round_even_i32(-2.5), -2);
        assert_eq!(round_even_i32(63.4999), 63);
        assert_eq!(round_even_i32(-127.0), -127);
        // The largest row magnitude in any order of its channels.
        let row: Vec<f32> = (0..37)
            .map(|i| ((i * 17 % 37) as f32 - 18.0) * 0.5)
            .collect();
        let keep: Vec<f32> = (0..37).map(|i| if i == 36 { 0.0 } else { 1.0 }).collect();
        assert_eq!(kept_amax(&row, &keep), 9.0);
        assert_eq!(kept_amax(&row[..36], &keep[..36]), 9.0);
        assert_eq!(
            kept_amax(&row[..5], &keep[..5]),
            9.0f32.min(row[..5].iter().fold(0f32, |a, v| a.max(v.abs())))
        );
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
        let (q, s) = quantize_weight(&w.to_dtype(DType::BF16).unwrap(), &[]).unwrap();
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
