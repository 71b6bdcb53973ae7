//! Row softmax over the last dimension, in place, for f32 attention scores.
//!
//! candle's `softmax_last_dim` calls the scalar `expf` once per score and allocates its output; a full-attention
//! vision block on a 1080p screenshot computes 16 × 10,764² ≈ 1.9 G of them, which made softmax a third of
//! that block's time. This version reuses the score buffer and uses a branch-free exponential that the
//! compiler vectorises (Cody–Waite range reduction and the Cephes `expf` polynomial, within 2 ulp of `expf`).

use candle_core::{CpuStorage, DType, InplaceOp1, Layout, Result, Tensor};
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

#[inline(always)]
fn softmax_row_impl(row: &mut [f32]) {
    let mut max = f32::NEG_INFINITY;
    for &v in row.iter() {
        max = if v > max { v } else { max };
    }
    if max == f32::NEG_INFINITY {
        // A fully masked row: the reference gives NaN; nothing here produces one, keep zeros.
        row.fill(0.0);
        return;
    }
    // Eight partial sums so the reduction vectorises under strict IEEE semantics.
    let mut lanes = [0f32; 8];
    let mut chunks = row.chunks_exact_mut(8);
    for c in &mut chunks {
        for (l, v) in lanes.iter_mut().zip(c.iter_mut()) {
            *v = exp_f32(*v - max);
            *l += *v;
        }
    }
    let mut sum: f32 = lanes.iter().sum();
    for v in chunks.into_remainder() {
        *v = exp_f32(*v - max);
        sum += *v;
    }
    for v in row.iter_mut() {
        *v /= sum;
    }
}

/// The same code compiled for AVX2+FMA, where the exponential vectorises 8-wide; chosen at run time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn softmax_row_avx2(row: &mut [f32]) {
    softmax_row_impl(row)
}

fn softmax_row(row: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports the features the function was compiled for.
            return unsafe { softmax_row_avx2(row) };
        }
    }
    softmax_row_impl(row)
}

struct SoftmaxInPlace;

impl InplaceOp1 for SoftmaxInPlace {
    fn name(&self) -> &'static str {
        "gta1-softmax-in-place"
    }

    fn cpu_fwd(&self, storage: &mut CpuStorage, layout: &Layout) -> Result<()> {
        let CpuStorage::F32(data) = storage else {
            candle_core::bail!("in-place softmax expects f32 scores");
        };
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("in-place softmax expects contiguous scores");
        };
        let n = *layout.dims().last().unwrap_or(&1);
        data[start..end]
            .par_chunks_mut(n.max(1))
            .for_each(softmax_row);
        Ok(())
    }
}

/// Softmax over the last dimension of `scores`, computed in f32 and returned in `out_dtype`. The f32 buffer is
/// overwritten: pass a tensor nobody else reads.
pub fn softmax_last_dim(scores: &Tensor, out_dtype: DType) -> Result<Tensor> {
    let s = if scores.dtype() == DType::F32 && scores.is_contiguous() {
        scores.clone()
    } else {
        scores.to_dtype(DType::F32)?.contiguous()?
    };
    s.inplace_op1(&SoftmaxInPlace)?;
    s.to_dtype(out_dtype)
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
    fn matches_candle_softmax() {
        let mut v: Vec<f32> = (0..7 * 133)
            .map(|i| ((i * 7919) % 1000) as f32 / 37.0 - 13.0)
            .collect();
        v[5] = f32::NEG_INFINITY;
        v[140] = f32::NEG_INFINITY;
        let t = Tensor::from_vec(v, (7, 133), &Device::Cpu).unwrap();
        let want = candle_nn::ops::softmax_last_dim(&t).unwrap();
        let got = softmax_last_dim(&t.copy().unwrap(), DType::F32).unwrap();
        let d: f32 = (want - got)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar()
            .unwrap();
        assert!(d < 1e-7, "{d}");
    }
}
