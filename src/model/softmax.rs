//! Row softmax over the last dimension for f32 attention scores, with the division left to the caller.
//!
//! candle's `softmax_last_dim` calls the scalar `expf` once per score and allocates an f32 output; a
//! full-attention vision block on a 1080p screenshot computes 16 × 10,764² ≈ 1.9 G of them. This version uses a
//! branch-free exponential that the compiler vectorises (Cody–Waite range reduction and the Cephes `expf`
//! polynomial, within 2 ulp of `expf`) and writes the weights straight in the value dtype.

use super::fused::Elem;
use candle_core::{CpuStorage, DType, Result, Tensor};
use rayon::prelude::*;

/// `exp(x)`, for the `x ≤ 0` softmax feeds it (any finite x below 88 works); 0 below −87.3 and for −∞.
#[inline(always)]
fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2^23: adding it rounds to an integer held in the low mantissa bits
    let xc = x.max(-87.0);
    let t = xc * LOG2E + ROUND;
    let n = t - ROUND;
    let r = xc - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4_f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 0.166_666_65;
    p = p * r + 0.5;
    let y = p * r * r + r + 1.0;
    let pow2 = f32::from_bits(((t.to_bits() as i32 - 0x4B40_0000 + 127) << 23) as u32);
    if x < -87.0 {
        0.0
    } else {
        y * pow2
    }
}

/// `exp(x)` for `x ≤ 0` (0 below −87.3), vectorisable: for kernels elsewhere (SiLU's sigmoid).
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    exp_f32(x)
}

/// Row max, then `exp(x − max)` written to `out` (as `T`) while summing; returns the row sum.
#[inline(always)]
fn exp_row_impl<T: Elem>(row: &[f32], out: &mut [T]) -> f32 {
    let mut max = f32::NEG_INFINITY;
    for &v in row.iter() {
        max = if v > max { v } else { max };
    }
    if max == f32::NEG_INFINITY {
        out.iter_mut().for_each(|o| *o = T::from_f(0.0));
        return 0.0;
    }
    let mut lanes = [0f32; 16];
    let mut rc = row.chunks_exact(16);
    let mut oc = out.chunks_exact_mut(16);
    for (r, o) in (&mut rc).zip(&mut oc) {
        for i in 0..16 {
            // The sum is of the values as stored.
            let e = T::from_f(exp_f32(r[i] - max));
            o[i] = e;
            lanes[i] += e.f();
        }
    }
    let mut sum: f32 = lanes.iter().sum();
    for (r, o) in rc.remainder().iter().zip(oc.into_remainder()) {
        let e = T::from_f(exp_f32(*r - max));
        *o = e;
        sum += e.f();
    }
    sum
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn exp_row_avx512<T: Elem>(row: &[f32], out: &mut [T]) -> f32 {
    exp_row_impl(row, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_row_avx2<T: Elem>(row: &[f32], out: &mut [T]) -> f32 {
    exp_row_impl(row, out)
}

fn exp_row<T: Elem>(row: &[f32], out: &mut [T]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports the features the function was compiled for.
            return unsafe { exp_row_avx512(row, out) };
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: as above.
            return unsafe { exp_row_avx2(row, out) };
        }
    }
    exp_row_impl(row, out)
}

/// A causal mask applied while exponentiating: the rows are `groups × queries` (any leading dimensions), row
/// `r` is query `r % queries` at absolute position `first + r % queries`, which sees the keys up to it.
#[derive(Debug, Clone, Copy)]
pub struct Causal {
    pub queries: usize,
    pub first: usize,
}

fn exp_rows_typed<T: Elem>(
    data: &[f32],
    n: usize,
    shape: &[usize],
    causal: Option<Causal>,
) -> Result<(Tensor, Tensor)> {
    let rows = data.len() / n.max(1);
    let mut out: Vec<T> = vec![T::from_f(0.0); data.len()];
    let mut inv = vec![0f32; rows];
    data.par_chunks(n.max(1))
        .zip(out.par_chunks_mut(n.max(1)))
        .zip(inv.par_iter_mut())
        .enumerate()
        .for_each(|(row, ((r, o), s))| {
            // Masked keys keep the zeros the output starts with.
            let visible = match causal {
                Some(c) => (c.first + row % c.queries.max(1) + 1).min(n),
                None => n,
            };
            let sum = exp_row(&r[..visible], &mut o[..visible]);
            *s = if sum > 0.0 { 1.0 / sum } else { 0.0 };
        });
    let mut inv_shape = shape.to_vec();
    *inv_shape.last_mut().expect("rank ≥ 1") = 1;
    Ok((
        Tensor::from_vec(out, shape, &candle_core::Device::Cpu)?,
        Tensor::from_vec(inv, inv_shape, &candle_core::Device::Cpu)?,
    ))
}

/// Softmax with the division left to the caller: `(exp(x − rowmax)` in `out_dtype`, `1 / rowsum` f32 `[.., 1]`).
///
/// Attention multiplies the unnormalised weights by V and scales the `[rows, head_dim]` result instead of the
/// `[rows, keys]` weights: one pass over the scores fewer, and no f32 copy of the weights (the sum is of the
/// values as stored, so the weights still sum to one). A fully masked row gives zeros.
pub fn exp_rows(scores: &Tensor, out_dtype: DType) -> Result<(Tensor, Tensor)> {
    exp_rows_causal(scores, out_dtype, None)
}

/// [`exp_rows`] with an optional causal mask (masked keys get weight 0, as an additive −∞ would give).
pub fn exp_rows_causal(
    scores: &Tensor,
    out_dtype: DType,
    causal: Option<Causal>,
) -> Result<(Tensor, Tensor)> {
    let s = if scores.dtype() == DType::F32 && scores.is_contiguous() {
        scores.clone()
    } else {
        scores.to_dtype(DType::F32)?.contiguous()?
    };
    let shape = s.dims().to_vec();
    let n = *shape.last().unwrap_or(&1);
    let (storage, layout) = s.storage_and_layout();
    let candle_core::Storage::Cpu(CpuStorage::F32(all)) = &*storage else {
        candle_core::bail!(
            "the attention softmax kernel runs on the CPU only (f32 scores in host memory)"
        );
    };
    let Some((a, b)) = layout.contiguous_offsets() else {
        candle_core::bail!("exp_rows expects contiguous scores");
    };
    let data = &all[a..b];
    match out_dtype {
        DType::F32 => exp_rows_typed::<f32>(data, n, &shape, causal),
        DType::BF16 => exp_rows_typed::<half::bf16>(data, n, &shape, causal),
        DType::F16 => exp_rows_typed::<half::f16>(data, n, &shape, causal),
        other => candle_core::bail!("attention weights in {other:?} are not supported"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let mut x = -87.0f32;
        let mut worst = 0u32;
        while x <= 0.0 {
            let (a, b) = (exp_f32(x), x.exp());
            worst = worst.max((a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs() as u32);
            x += 0.000_731;
        }
        assert!(worst <= 2, "{worst} ulp");
        assert_eq!(exp_f32(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp_f32(-100.0), 0.0);
        assert_eq!(exp_f32(0.0), 1.0);
    }

    #[test]
    fn exp_rows_times_inverse_sum_is_softmax() {
        let v: Vec<f32> = (0..5 * 37)
            .map(|i| ((i * 7919) % 1000) as f32 / 37.0 - 13.0)
            .collect();
        let mut v2 = v.clone();
        v2[37..74].fill(f32::NEG_INFINITY); // a fully masked row
        let t = Tensor::from_vec(v2, (5, 37), &Device::Cpu).unwrap();
        // candle's softmax of the unmasked rows; the fully masked row must come out as zeros (candle: NaN).
        let full =
            candle_nn::ops::softmax_last_dim(&Tensor::from_vec(v, (5, 37), &Device::Cpu).unwrap())
                .unwrap();
        let want = Tensor::cat(
            &[
                full.narrow(0, 0, 1).unwrap(),
                Tensor::zeros((1, 37), DType::F32, &Device::Cpu).unwrap(),
                full.narrow(0, 2, 3).unwrap(),
            ],
            0,
        )
        .unwrap();
        for dt in [DType::F32, DType::BF16] {
            let (e, inv) = exp_rows(&t, dt).unwrap();
            let got = e.to_dtype(DType::F32).unwrap().broadcast_mul(&inv).unwrap();
            let d = crate::test_util::max_diff(&want, &got);
            let tol = if dt == DType::F32 { 1e-7 } else { 4e-3 };
            assert!(d < tol, "{dt:?}: {d}");
            // Rows sum to one (zero for the masked row).
            let sums = got.sum(1).unwrap().to_vec1::<f32>().unwrap();
            for (i, s) in sums.iter().enumerate() {
                let want = if i == 1 { 0.0 } else { 1.0 };
                assert!((s - want).abs() < 1e-5, "{dt:?} row {i}: {s}");
            }
        }
        // bf16 rounding is round-to-nearest-even, as half's.
        for x in [0.1f32, 0.333_333_3, 0.999_99, 1.0, 3.0e-5, 0.0] {
            assert_eq!(
                <half::bf16 as Elem>::from_f(x),
                half::bf16::from_f32(x),
                "{x}"
            );
        }
    }
}
