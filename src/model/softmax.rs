//! Row softmax over the last dimension for f32 attention scores, with the division left to the caller.
//!
//! candle's `softmax_last_dim` calls the scalar `expf` once per score and allocates an f32 output; a
//! full-attention vision block on a 1080p screenshot computes 16 × 10,764² ≈ 1.9 G of them. This version uses a
//! branch-free exponential that the compiler vectorises (Cody–Waite range reduction and the Cephes `expf`
//! polynomial, within 2 ulp of `expf`) and writes the weights straight in the value dtype.

#[cfg(test)]
use crate::kernels::exp::Separate;
use crate::kernels::exp::{exp_f32, Baseline, Fused, MulAdd};
use crate::kernels::{pick_kernel, Elem};
use candle_core::{CpuStorage, DType, Result, Tensor};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// The row's maximum (−∞ for an empty or all −∞ row).
#[inline(always)]
fn row_max(row: &[f32]) -> f32 {
    // Sixteen running maxima, so the loop vectorises (one serial `max` chain did not: it took half the time of
    // the whole softmax).
    let mut maxes = [f32::NEG_INFINITY; 16];
    let mut rc = row.chunks_exact(16);
    for r in &mut rc {
        for i in 0..16 {
            maxes[i] = if r[i] > maxes[i] { r[i] } else { maxes[i] };
        }
    }
    let tail = rc.remainder().iter();
    maxes
        .iter()
        .chain(tail)
        .fold(f32::NEG_INFINITY, |m, &v| if v > m { v } else { m })
}

/// `exp(scale · (x − max))` written to `out` (as `T`) while summing; returns the row sum. Portable version,
/// compiled again with FMA for AVX2 ([`exp_row_avx2`]). Every element of `out` is written.
#[inline(always)]
fn exp_row_impl<T: Elem, M: MulAdd>(row: &[f32], out: &mut [MaybeUninit<T>], scale: f32) -> f32 {
    let max = row_max(row);
    if max == f32::NEG_INFINITY {
        out.iter_mut().for_each(|o| {
            o.write(T::from_f(0.0));
        });
        return 0.0;
    }
    let mut lanes = [0f32; 16];
    let mut rc = row.chunks_exact(16);
    let mut oc = out.chunks_exact_mut(16);
    for (r, o) in (&mut rc).zip(&mut oc) {
        for i in 0..16 {
            // The sum is of the values as stored.
            let e = T::from_f(exp_f32::<M>((r[i] - max) * scale));
            o[i].write(e);
            lanes[i] += e.f();
        }
    }
    let mut sum: f32 = lanes.iter().sum();
    for (r, o) in rc.remainder().iter().zip(oc.into_remainder()) {
        let e = T::from_f(exp_f32::<M>((*r - max) * scale));
        o.write(e);
        sum += e.f();
    }
    sum
}

/// The same steps as [`exp_row_impl`] written with AVX-512 intrinsics: fused multiply-adds (the compiler may
/// not contract `a * b + c` itself) and a bf16 rounding without the NaN case exponentials cannot produce. This
/// loop runs 16 × 10,764² times per full-attention vision block.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    use crate::kernels::exp::avx512::{exp16, Lanes};
    use crate::kernels::exp::{exp_f32, Fused};
    use crate::kernels::Elem;

    /// # Safety
    /// The CPU has AVX-512F; `out` has `row.len()` elements.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn exp_row<T: Lanes + Elem>(
        row: &[f32],
        out: &mut [MaybeUninit<T>],
        scale: f32,
    ) -> f32 {
        let max = super::row_max(row);
        if max == f32::NEG_INFINITY {
            out.iter_mut().for_each(|o| {
                o.write(T::from_f(0.0));
            });
            return 0.0;
        }
        let (vmax, vscale) = (_mm512_set1_ps(max), _mm512_set1_ps(scale));
        let mut acc = _mm512_setzero_ps();
        let full = row.len() / 16 * 16;
        let (src, dst) = (row.as_ptr(), out.as_mut_ptr() as *mut T);
        let mut i = 0;
        while i < full {
            let x = _mm512_mul_ps(_mm512_sub_ps(_mm512_loadu_ps(src.add(i)), vmax), vscale);
            acc = _mm512_add_ps(acc, T::store(exp16(x), dst.add(i)));
            i += 16;
        }
        let mut sum = _mm512_reduce_add_ps(acc);
        for (r, o) in row[full..].iter().zip(&mut out[full..]) {
            let e = T::from_f(exp_f32::<Fused>((*r - max) * scale));
            o.write(e);
            sum += e.f();
        }
        sum
    }
}

/// One row: `exp(scale · (x − rowmax))` into every element of `out`, returning the sum of the values as stored.
type RowKernel<T> = fn(&[f32], &mut [MaybeUninit<T>], f32) -> f32;

/// The portable loop with fused multiply-adds (`mul_add` is `vfmadd` in a function compiled with FMA; the
/// loop without them ran the full-attention softmax at 60 % of this speed on Zen 3).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_row_avx2<T: Elem>(row: &[f32], out: &mut [MaybeUninit<T>], scale: f32) -> f32 {
    exp_row_impl::<T, Fused>(row, out, scale)
}

/// The portable loop, compiled for AVX2 with FMA where the CPU has them.
fn portable_kernel<T: Elem>() -> RowKernel<T> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports the features the function was compiled for.
        return |r, o, s| unsafe { exp_row_avx2(r, o, s) };
    }
    exp_row_impl::<T, Baseline>
}

/// The AVX-512 kernel where the CPU has AVX-512F, else the portable loop.
#[cfg(target_arch = "x86_64")]
fn fast_kernel<T: Elem + crate::kernels::exp::avx512::Lanes>() -> RowKernel<T> {
    pick_kernel!(RowKernel<T>; portable_kernel::<T>(), |r, o, s| {
        assert_eq!(r.len(), o.len());
        // SAFETY: chosen only where the CPU has AVX-512F; one row and its output row, of equal lengths.
        unsafe { avx512::exp_row(r, o, s) }
    })
}

#[cfg(not(target_arch = "x86_64"))]
fn fast_kernel<T: Elem>() -> RowKernel<T> {
    portable_kernel()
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
    scale: f32,
    causal: Option<Causal>,
    exp_row: RowKernel<T>,
) -> Result<(Tensor, Tensor)> {
    let rows = data.len() / n.max(1);
    // Not zeroed first: every element is written below (a full-attention block's weights are 16 MiB a chunk,
    // and zeroing them was a pass of its own).
    let mut out: Vec<T> = Vec::with_capacity(data.len());
    let mut inv = vec![0f32; rows];
    data.par_chunks(n.max(1))
        .zip(out.spare_capacity_mut()[..data.len()].par_chunks_mut(n.max(1)))
        .zip(inv.par_iter_mut())
        .enumerate()
        .for_each(|(row, ((r, o), s))| {
            let visible = match causal {
                Some(c) => (c.first + row % c.queries.max(1) + 1).min(n),
                None => n,
            };
            let (seen, masked) = o.split_at_mut(visible);
            masked.iter_mut().for_each(|o| {
                o.write(T::from_f(0.0));
            });
            let sum = exp_row(&r[..visible], seen, scale);
            *s = if sum > 0.0 { 1.0 / sum } else { 0.0 };
        });
    // SAFETY: every row's elements were written above (the visible keys by the kernel, the masked ones as 0).
    unsafe { out.set_len(data.len()) };
    let mut inv_shape = shape.to_vec();
    *inv_shape.last_mut().expect("rank ≥ 1") = 1;
    Ok((
        Tensor::from_vec(out, shape, &candle_core::Device::Cpu)?,
        Tensor::from_vec(inv, inv_shape, &candle_core::Device::Cpu)?,
    ))
}

/// Softmax of `scale · scores` with the division left to the caller: `(exp(scale · (x − rowmax))` in
/// `out_dtype`, `1 / rowsum` f32 `[.., 1]`).
///
/// Attention multiplies the unnormalised weights by V and scales the `[rows, head_dim]` result instead of the
/// `[rows, keys]` weights: one pass over the scores fewer, and no f32 copy of the weights (the sum is of the
/// values as stored, so the weights still sum to one). The `1/√d` scale is applied here, to the f32 scores as
/// the reference does (spec §3.5), instead of in a pass of its own. A fully masked row gives zeros.
pub fn exp_rows(scores: &Tensor, scale: f32, out_dtype: DType) -> Result<(Tensor, Tensor)> {
    exp_rows_causal(scores, scale, out_dtype, None)
}

/// [`exp_rows`] with an optional causal mask (masked keys get weight 0, as an additive −∞ would give).
pub fn exp_rows_causal(
    scores: &Tensor,
    scale: f32,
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
        DType::F32 => exp_rows_typed(data, n, &shape, scale, causal, fast_kernel::<f32>()),
        DType::BF16 => exp_rows_typed(data, n, &shape, scale, causal, fast_kernel::<half::bf16>()),
        DType::F16 => exp_rows_typed(
            data,
            n,
            &shape,
            scale,
            causal,
            portable_kernel::<half::f16>(),
        ),
        other => candle_core::bail!("attention weights in {other:?} are not supported"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    /// Runs one row kernel into a fresh output.
    fn run<T: Elem>(kernel: RowKernel<T>, row: &[f32], scale: f32) -> (Vec<T>, f32) {
        let mut out = Vec::with_capacity(row.len());
        let sum = kernel(row, &mut out.spare_capacity_mut()[..row.len()], scale);
        // SAFETY: a row kernel writes every element of its output.
        unsafe { out.set_len(row.len()) };
        (out, sum)
    }

    fn exp_within_two_ulp_of_libm<M: MulAdd>() {
        let mut x = -87.0f32;
        let mut worst = 0u32;
        while x <= 0.0 {
            let (a, b) = (exp_f32::<M>(x), x.exp());
            worst = worst.max((a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs() as u32);
            x += 0.000_731;
        }
        assert!(worst <= 2, "{worst} ulp");
        assert_eq!(exp_f32::<M>(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp_f32::<M>(-100.0), 0.0);
        assert_eq!(exp_f32::<M>(0.0), 1.0);
    }

    #[test]
    fn exp_is_within_two_ulp_of_libm_with_and_without_fused_multiply_adds() {
        exp_within_two_ulp_of_libm::<Separate>();
        exp_within_two_ulp_of_libm::<Fused>();
    }

    #[test]
    fn the_kernel_this_cpu_runs_matches_libm_and_rounds_as_half_does() {
        // 0 down to −88.9, not a multiple of 16 long: the vector loop, its tail and the underflow to 0.
        let row: Vec<f32> = (0..4099).map(|i| -(i as f32) * 0.0217).collect();
        let (f, sum) = run(fast_kernel::<f32>(), &row, 1.0);
        for (x, e) in row.iter().zip(&f) {
            if *x < -87.0 {
                assert_eq!(*e, 0.0, "exp({x})");
            } else {
                let ulp = (e.to_bits() as i64 - x.exp().to_bits() as i64).unsigned_abs();
                assert!(ulp <= 2, "exp({x}) = {e}, libm {}: {ulp} ulp", x.exp());
            }
        }
        let want: f64 = f.iter().map(|&e| e as f64).sum();
        assert!((sum as f64 - want).abs() < 1e-5 * want, "{sum} vs {want}");
        // bf16 output: the f32 values rounded to nearest even, and the sum is of the rounded values.
        let (b, bsum) = run(fast_kernel::<half::bf16>(), &row, 1.0);
        for (e, b) in f.iter().zip(&b) {
            assert_eq!(*b, half::bf16::from_f32(*e));
        }
        let want: f64 = b.iter().map(|&e| e.to_f64()).sum();
        assert!((bsum as f64 - want).abs() < 1e-5 * want);
        // The baseline loop (no fused multiply-adds) agrees with the kernel this CPU runs.
        let (p, psum) = run(exp_row_impl::<f32, Separate>, &row, 1.0);
        for (a, b) in f.iter().zip(&p) {
            assert!(
                (a.to_bits() as i64 - b.to_bits() as i64).abs() <= 2,
                "{a} vs {b}"
            );
        }
        assert!((psum - sum).abs() <= 1e-5 * sum);
        // The scale multiplies the distance to the row maximum.
        let shifted: Vec<f32> = row.iter().map(|x| x + 3.0).collect();
        let (g, _) = run(fast_kernel::<f32>(), &shifted, 0.5);
        for (x, e) in row.iter().zip(&g) {
            let want = (x * 0.5).exp();
            assert!(
                (e - want).abs() <= 4.0 * f32::EPSILON * want,
                "{x}: {e} vs {want}"
            );
        }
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
            let (e, inv) = exp_rows(&t, 1.0, dt).unwrap();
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
