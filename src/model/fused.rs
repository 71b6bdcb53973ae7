//! Element-wise steps fused into one pass over the data, with the reference's rounding (spec §3.5, §4.2, §7.1).
//!
//! candle runs each element-wise op as its own pass with a fresh output; on the vision tower's 10,764 × 1,280
//! activations (and 10,764 × 6,840 for the MLP) those passes and allocations cost as much as a third of a
//! window block in bf16. These kernels read and write each element once.

use crate::kernels::exp::exp_nonpositive;
use crate::kernels::{pick_kernel, vector_builds, Elem};
use candle_core::{DType, Device, Result, Tensor};
use rayon::prelude::*;

/// The contiguous CPU data of `t` as `T`, or None (other devices and layouts, and the device path, use the
/// unfused path).
fn with_slice<T: Elem, R>(t: &Tensor, f: impl FnOnce(&[T]) -> Result<R>) -> Option<Result<R>> {
    if crate::backend::device::device_path(t.device()) {
        return None;
    }
    crate::kernels::try_with_cpu_slice(t, f)
}

/// One row of RMSNorm in transformers' order: normalise in f32, cast to the input dtype, then multiply by the
/// weight in that dtype.
#[inline(always)]
fn rms_row<T: Elem>(r: &[T], w: &[T], o: &mut [T], eps: f32) {
    let mut lanes = [0f32; 16];
    let mut chunks = r.chunks_exact(16);
    for c in &mut chunks {
        for (l, v) in lanes.iter_mut().zip(c) {
            let v = v.f();
            *l += v * v;
        }
    }
    let mut sum: f32 = lanes.iter().sum();
    for v in chunks.remainder() {
        sum += v.f() * v.f();
    }
    let inv = 1.0 / (sum / r.len() as f32 + eps).sqrt();
    for ((o, v), g) in o.iter_mut().zip(r).zip(w) {
        let normed = T::from_f(v.f() * inv);
        *o = T::from_f(normed.f() * g.f());
    }
}

vector_builds!(rms_row => rms_row_avx2, rms_row_avx512;
    <T: Elem>(r: &[T], w: &[T], o: &mut [T], eps: f32));

fn rms_rows<T: Elem>(x: &[T], w: &[T], n: usize, eps: f32, dims: &[usize]) -> Result<Tensor> {
    let mut out: Vec<T> = vec![T::from_f(0.0); x.len()];
    // SAFETY (the AVX2 and AVX-512 builds): chosen only where the CPU has the features they were compiled for.
    let row = pick_kernel!(fn(&[T], &[T], &mut [T], f32); rms_row::<T>,
        |r, w, o, eps| unsafe { rms_row_avx2(r, w, o, eps) },
        |r, w, o, eps| unsafe { rms_row_avx512(r, w, o, eps) });
    out.par_chunks_mut(n)
        .zip(x.par_chunks(n))
        .for_each(|(o, r)| row(r, w, o, eps));
    Tensor::from_vec(out, dims, &Device::Cpu)
}

#[inline(always)]
fn add_slices<T: Elem>(a: &[T], b: &[T], o: &mut [T]) {
    for ((o, a), b) in o.iter_mut().zip(a).zip(b) {
        *o = T::from_f(a.f() + b.f());
    }
}

vector_builds!(add_slices => add_slices_avx2, add_slices_avx512; <T: Elem>(a: &[T], b: &[T], o: &mut [T]));

/// `a + b` for two contiguous CPU tensors of one shape and dtype, computed in f32 and rounded once to their
/// dtype (what candle's and torch's bf16 add give), in one vectorised pass: the residual adds of every block.
/// None for other devices, layouts and dtypes (the caller falls back to candle's add).
pub fn add(a: &Tensor, b: &Tensor) -> Option<Result<Tensor>> {
    if a.dims() != b.dims() || a.dtype() != b.dtype() {
        return None;
    }
    fn go<T: Elem>(a: &Tensor, b: &Tensor) -> Option<Result<Tensor>> {
        with_slice::<T, _>(a, |xa| {
            with_slice::<T, _>(b, |xb| {
                let mut out: Vec<T> = vec![T::from_f(0.0); xa.len()];
                // SAFETY (the AVX2 and AVX-512 builds): chosen only where the CPU has the features they
                // were compiled for.
                let add = pick_kernel!(fn(&[T], &[T], &mut [T]); add_slices::<T>,
                    |x, y, o| unsafe { add_slices_avx2(x, y, o) },
                    |x, y, o| unsafe { add_slices_avx512(x, y, o) });
                const BLOCK: usize = 1 << 16;
                out.par_chunks_mut(BLOCK)
                    .zip(xa.par_chunks(BLOCK).zip(xb.par_chunks(BLOCK)))
                    .for_each(|(o, (x, y))| add(x, y, o));
                Tensor::from_vec(out, a.dims(), &Device::Cpu)
            })
            .unwrap_or_else(|| {
                candle_core::bail!("add: both tensors must be contiguous on the CPU")
            })
        })
    }
    match a.dtype() {
        DType::F32 => go::<f32>(a, b),
        DType::BF16 => go::<half::bf16>(a, b),
        DType::F16 => go::<half::f16>(a, b),
        _ => None,
    }
}

/// `a + b` through [`add`], or candle's add where the fused pass does not apply.
pub fn residual_add(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    add(a, b).unwrap_or_else(|| a + b)
}

/// RMSNorm over the last dimension in transformers' order, in one pass per row; None when `x` is not a
/// contiguous CPU tensor of f32/bf16/f16 with a weight of its dtype.
pub fn rms_norm(x: &Tensor, weight: &Tensor, eps: f64) -> Option<Result<Tensor>> {
    let dims = x.dims().to_vec();
    let n = *dims.last()?;
    if weight.dtype() != x.dtype() || weight.dims() != [n] || n == 0 {
        return None;
    }
    let eps = eps as f32;
    fn go<T: Elem>(
        x: &Tensor,
        weight: &Tensor,
        n: usize,
        eps: f32,
        dims: &[usize],
    ) -> Option<Result<Tensor>> {
        with_slice::<T, _>(x, |xs| {
            with_slice::<T, _>(weight, |ws| rms_rows(xs, ws, n, eps, dims)).unwrap_or_else(|| {
                candle_core::bail!("RMSNorm weight must be contiguous on the CPU")
            })
        })
    }
    match x.dtype() {
        DType::F32 => go::<f32>(x, weight, n, eps, &dims),
        DType::BF16 => go::<half::bf16>(x, weight, n, eps, &dims),
        DType::F16 => go::<half::f16>(x, weight, n, eps, &dims),
        _ => None,
    }
}

/// `x·sigmoid(x)` in f32 with the exponential of a non-positive argument only (no overflow for any x).
#[inline(always)]
fn silu(x: f32) -> f32 {
    let e = exp_nonpositive(-x.abs());
    let sig = if x >= 0.0 {
        1.0 / (1.0 + e)
    } else {
        e / (1.0 + e)
    };
    x * sig
}

#[inline(always)]
fn silu_mul_rows<T: Elem>(gu: &[T], out: &mut [T], inter: usize) {
    for (o, r) in out.chunks_mut(inter).zip(gu.chunks(2 * inter)) {
        let (g, u) = r.split_at(inter);
        for ((o, g), u) in o.iter_mut().zip(g).zip(u) {
            // The reference rounds the activation to the model dtype before the product.
            let a = T::from_f(silu(g.f()));
            *o = T::from_f(a.f() * u.f());
        }
    }
}

/// The portable [`silu_mul_rows`] compiled for AVX2 with FMA (the same results: no fused operation is written).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn silu_mul_rows_avx2<T: Elem>(gu: &[T], out: &mut [T], inter: usize) {
    silu_mul_rows(gu, out, inter)
}

/// [`silu_mul_rows`] with AVX-512 intrinsics: the exponential with fused multiply-adds, one division for the
/// sigmoid of either sign, the activation rounded to the model dtype before the product as the reference does.
///
/// # Safety
/// The CPU has AVX-512F; `gu` holds whole `[gate | up]` rows of `2·inter`, `out` the matching `inter` rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn silu_mul_rows_avx512<T: Elem + crate::kernels::exp::avx512::Lanes>(
    gu: &[T],
    out: &mut [T],
    inter: usize,
) {
    use crate::kernels::exp::avx512::exp16;
    use std::arch::x86_64::*;
    let full = inter / 16 * 16;
    for (o, r) in out.chunks_mut(inter).zip(gu.chunks(2 * inter)) {
        let (g, u) = r.split_at(inter);
        let mut i = 0;
        while i < full {
            let x = T::load(g.as_ptr().add(i));
            let magnitude = _mm512_castsi512_ps(_mm512_and_si512(
                _mm512_castps_si512(x),
                _mm512_set1_epi32(0x7FFF_FFFF),
            ));
            let e = exp16(_mm512_sub_ps(_mm512_setzero_ps(), magnitude));
            // sigmoid(x) = 1 / (1 + e) for x ≥ 0, e / (1 + e) below, with e = exp(−|x|) (no overflow).
            let non_negative = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(x, _mm512_setzero_ps());
            let numerator = _mm512_mask_mov_ps(e, non_negative, _mm512_set1_ps(1.0));
            let sig = _mm512_div_ps(numerator, _mm512_add_ps(_mm512_set1_ps(1.0), e));
            let a = T::round(_mm512_mul_ps(x, sig));
            T::store(
                _mm512_mul_ps(a, T::load(u.as_ptr().add(i))),
                o.as_mut_ptr().add(i),
            );
            i += 16;
        }
        for ((o, g), u) in o[full..].iter_mut().zip(&g[full..]).zip(&u[full..]) {
            let a = T::from_f(silu(g.f()));
            *o = T::from_f(a.f() * u.f());
        }
    }
}

/// `(fused [gate | up] rows, output rows, inter)`: a block of whole rows of [`silu_mul`].
type SiluRows<T> = fn(&[T], &mut [T], usize);

/// `silu(gate) · up` from the fused `[rows, gate | up]` product (each half `inter` wide) in one pass; None when
/// `gu` is not a contiguous CPU tensor of f32/bf16/f16.
pub fn silu_mul(gu: &Tensor, inter: usize) -> Option<Result<Tensor>> {
    let mut dims = gu.dims().to_vec();
    if *dims.last()? != 2 * inter || inter == 0 {
        return None;
    }
    *dims.last_mut()? = inter;
    /// `rows(src, out, inter)` runs a block of whole rows.
    fn go<T: Elem>(
        gu: &Tensor,
        inter: usize,
        dims: &[usize],
        rows: SiluRows<T>,
    ) -> Option<Result<Tensor>> {
        with_slice::<T, _>(gu, |src| {
            let mut out: Vec<T> = vec![T::from_f(0.0); src.len() / 2];
            // Rows in parallel blocks of 16.
            out.par_chunks_mut(inter * 16)
                .zip(src.par_chunks(2 * inter * 16))
                .for_each(|(o, s)| rows(s, o, inter));
            Tensor::from_vec(out, dims, &Device::Cpu)
        })
    }
    // SAFETY (the AVX2 and AVX-512 kernels): chosen only where the CPU has AVX2 and FMA, AVX-512F; `go`
    // passes whole rows of the fused product and of the output.
    match gu.dtype() {
        DType::F32 => go::<f32>(
            gu,
            inter,
            &dims,
            pick_kernel!(SiluRows<f32>; silu_mul_rows::<f32>,
                |s, o, n| unsafe { silu_mul_rows_avx2(s, o, n) },
                |s, o, n| unsafe { silu_mul_rows_avx512(s, o, n) }),
        ),
        DType::BF16 => go::<half::bf16>(
            gu,
            inter,
            &dims,
            pick_kernel!(SiluRows<half::bf16>; silu_mul_rows::<half::bf16>,
                |s, o, n| unsafe { silu_mul_rows_avx2(s, o, n) },
                |s, o, n| unsafe { silu_mul_rows_avx512(s, o, n) }),
        ),
        DType::F16 => go::<half::f16>(gu, inter, &dims, silu_mul_rows::<half::f16>),
        _ => None,
    }
}

/// `(row, cos, sin, q out, k out, heads)`: one token of [`rotary_qk`].
type RotaryToken<T> = fn(&[T], &[f32], &[f32], &mut [T], &mut [T], usize);

/// One token of [`rotary_qk`]: `row` is its `[3, H, D]` qkv, `ct`/`st` its `[D/2]` tables.
#[inline(always)]
fn rotary_token<T: Elem>(row: &[T], ct: &[f32], st: &[f32], qo: &mut [T], ko: &mut [T], h: usize) {
    let d = 2 * ct.len();
    let half = ct.len();
    for (part, out) in [(0usize, qo), (1, ko)] {
        let x = &row[part * h * d..(part + 1) * h * d];
        for head in 0..h {
            let xs = &x[head * d..(head + 1) * d];
            let os = &mut out[head * d..(head + 1) * d];
            for i in 0..half {
                let (x1, x2) = (xs[i].f(), xs[i + half].f());
                os[i] = T::from_f(x1 * ct[i] - x2 * st[i]);
                os[i + half] = T::from_f(x1 * st[i] + x2 * ct[i]);
            }
        }
    }
}

vector_builds!(rotary_token => rotary_token_avx2, rotary_token_avx512;
    <T: Elem>(row: &[T], ct: &[f32], st: &[f32], qo: &mut [T], ko: &mut [T], h: usize));

/// Rotate-half rotary (spec §3.2) of the q and k parts of a vision `qkv` product `[N, 3, H, D]`, computed in f32
/// from `cos`/`sin` `[N, D/2]` (f32) and written once in `qkv`'s dtype as two `[N, H, D]` tensors: the reference
/// casts to f32, rotates and casts back, which is this single rounding. None when the inputs are not contiguous
/// CPU tensors of a supported dtype.
pub fn rotary_qk(qkv: &Tensor, cos: &Tensor, sin: &Tensor) -> Option<Result<(Tensor, Tensor)>> {
    let (n, three, h, d) = qkv.dims4().ok()?;
    if three != 3 || d % 2 != 0 || cos.dims() != [n, d / 2] || sin.dims() != [n, d / 2] {
        return None;
    }
    if cos.dtype() != DType::F32 || sin.dtype() != DType::F32 {
        return None;
    }
    fn go<T: Elem>(
        qkv: &Tensor,
        cos: &Tensor,
        sin: &Tensor,
        n: usize,
        h: usize,
        d: usize,
    ) -> Option<Result<(Tensor, Tensor)>> {
        with_slice::<T, _>(qkv, |src| {
            with_slice::<f32, _>(cos, |c| {
                with_slice::<f32, _>(sin, |s| {
                    let half = d / 2;
                    let mut q: Vec<T> = vec![T::from_f(0.0); n * h * d];
                    let mut k: Vec<T> = vec![T::from_f(0.0); n * h * d];
                    // SAFETY (the AVX2 and AVX-512 builds): chosen only where the CPU has the features
                    // they were compiled for.
                    let token: RotaryToken<T> = pick_kernel!(RotaryToken<T>; rotary_token::<T>,
                        |x, c, s, q, k, h| unsafe { rotary_token_avx2(x, c, s, q, k, h) },
                        |x, c, s, q, k, h| unsafe { rotary_token_avx512(x, c, s, q, k, h) });
                    q.par_chunks_mut(h * d)
                        .zip(k.par_chunks_mut(h * d))
                        .enumerate()
                        .for_each(|(t, (qo, ko))| {
                            let row = &src[t * 3 * h * d..(t + 1) * 3 * h * d];
                            let (ct, st) =
                                (&c[t * half..(t + 1) * half], &s[t * half..(t + 1) * half]);
                            token(row, ct, st, qo, ko, h)
                        });
                    Ok((
                        Tensor::from_vec(q, (n, h, d), &Device::Cpu)?,
                        Tensor::from_vec(k, (n, h, d), &Device::Cpu)?,
                    ))
                })
                .unwrap_or_else(|| {
                    candle_core::bail!("rotary tables must be contiguous on the CPU")
                })
            })
            .unwrap_or_else(|| candle_core::bail!("rotary tables must be contiguous on the CPU"))
        })
    }
    match qkv.dtype() {
        DType::F32 => go::<f32>(qkv, cos, sin, n, h, d),
        DType::BF16 => go::<half::bf16>(qkv, cos, sin, n, h, d),
        DType::F16 => go::<half::f16>(qkv, cos, sin, n, h, d),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::has_avx512;
    use crate::test_util::{max_abs, max_diff};

    fn rand(shape: &[usize], seed: u64) -> Tensor {
        crate::test_util::rand(shape, seed, 10)
    }

    /// The unfused reference: normalise in f32, cast, multiply by the weight in the input dtype.
    fn rms_reference(x: &Tensor, w: &Tensor, eps: f64) -> Tensor {
        let xf = x.to_dtype(DType::F32).unwrap();
        let var = xf
            .sqr()
            .unwrap()
            .mean_keepdim(candle_core::D::Minus1)
            .unwrap();
        let inv = (var + eps).unwrap().sqrt().unwrap().recip().unwrap();
        xf.broadcast_mul(&inv)
            .unwrap()
            .to_dtype(x.dtype())
            .unwrap()
            .broadcast_mul(w)
            .unwrap()
    }

    #[test]
    fn rms_norm_matches_the_unfused_ops() {
        let x = rand(&[37, 70], 1);
        let w = rand(&[70], 2);
        for dt in [DType::F32, DType::BF16, DType::F16] {
            let (x, w) = (x.to_dtype(dt).unwrap(), w.to_dtype(dt).unwrap());
            let got = rms_norm(&x, &w, 1e-6).unwrap().unwrap();
            let want = rms_reference(&x, &w, 1e-6);
            assert_eq!(got.dtype(), dt);
            // bf16/f16: the same roundings in the same order; at most a last-bit difference where the
            // reciprocal square root rounds differently.
            let tol = if dt == DType::F32 { 1e-5 } else { 0.07 };
            let d = max_diff(&got, &want);
            assert!(d <= tol, "{dt:?}: {d}");
        }
        // A non-contiguous input falls back to the unfused path.
        assert!(rms_norm(&x.t().unwrap(), &rand(&[37], 3), 1e-6).is_none());
    }

    #[test]
    fn rotary_qk_matches_candle_rope() {
        let (n, h, d) = (11, 3, 8);
        let qkv = rand(&[n, 3, h, d], 5);
        let ang = rand(&[n, d / 2], 6);
        let (cos, sin) = (ang.cos().unwrap(), ang.sin().unwrap());
        for dt in [DType::F32, DType::BF16] {
            let x = qkv.to_dtype(dt).unwrap();
            let (q, k) = rotary_qk(&x, &cos, &sin).unwrap().unwrap();
            for (i, got) in [(0, q), (1, k)] {
                let part = x
                    .narrow(1, i, 1)
                    .unwrap()
                    .squeeze(1)
                    .unwrap()
                    .to_dtype(DType::F32)
                    .unwrap();
                let want = candle_nn::rotary_emb::rope_thd(
                    &part.unsqueeze(0).unwrap().contiguous().unwrap(),
                    &cos,
                    &sin,
                )
                .unwrap()
                .squeeze(0)
                .unwrap()
                .to_dtype(dt)
                .unwrap();
                assert_eq!(got.dtype(), dt);
                let tol = if dt == DType::F32 { 1e-5 } else { 0.07 };
                let dd = max_diff(&got, &want);
                assert!(dd <= tol, "{dt:?} part {i}: {dd}");
            }
        }
    }

    #[test]
    fn silu_mul_matches_the_unfused_ops() {
        let gu = rand(&[19, 2 * 33], 4);
        for dt in [DType::F32, DType::BF16] {
            let gu = gu.to_dtype(dt).unwrap();
            let got = silu_mul(&gu, 33).unwrap().unwrap();
            let g = gu.narrow(1, 0, 33).unwrap().silu().unwrap();
            let u = gu.narrow(1, 33, 33).unwrap();
            let want = (g * u).unwrap();
            // Relative to the largest value: bf16 keeps 8 bits, and candle's bf16 SiLU rounds differently.
            let scale = max_abs(&want);
            let d = max_diff(&got, &want) / scale;
            let tol = if dt == DType::F32 { 1e-6 } else { 1.0 / 128.0 };
            assert!(d <= tol, "{dt:?}: {d}");
        }
        // Large magnitudes neither overflow nor give NaN.
        let v = Tensor::new(&[[-200f32, 200.0, 1.0, 1.0]], &Device::Cpu).unwrap();
        let got = silu_mul(&v, 2).unwrap().unwrap().to_vec2::<f32>().unwrap();
        assert_eq!(got[0][0], 0.0);
        assert_eq!(got[0][1], 200.0);
    }

    #[test]
    fn fused_add_is_bit_identical_to_candles() {
        // Longer than one parallel block, not a multiple of 16: every path and the tails.
        let (a, b) = (rand(&[3, 70_001], 5), rand(&[3, 70_001], 6));
        for dt in [DType::F32, DType::BF16, DType::F16] {
            let (a, b) = (a.to_dtype(dt).unwrap(), b.to_dtype(dt).unwrap());
            let got = add(&a, &b).unwrap().unwrap();
            let want = (&a + &b).unwrap();
            assert_eq!(got.dtype(), dt);
            let bits = |t: &Tensor| -> Vec<u32> {
                let v = t.to_dtype(DType::F32).unwrap().flatten_all().unwrap();
                v.to_vec1::<f32>()
                    .unwrap()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect()
            };
            assert!(bits(&got) == bits(&want), "{dt:?}");
        }
        // Shapes that differ, or a strided operand, are left to candle.
        assert!(add(&a, &a.narrow(1, 0, 5).unwrap()).is_none());
        let t = rand(&[4, 6], 7);
        assert!(add(&t.t().unwrap(), &rand(&[6, 4], 8)).is_none());
        assert_eq!(
            residual_add(&t.t().unwrap(), &rand(&[6, 4], 8))
                .unwrap()
                .dims(),
            &[6, 4]
        );
    }

    /// The portable builds of the row kernels give the same bits as the AVX2 and AVX-512 builds the public
    /// functions take on this CPU (the compiler never contracts into fused multiply-adds, so vectorising
    /// changes nothing); the SiLU·up kernel's AVX2 build too (its AVX-512 one is hand-written: below).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn portable_and_vector_builds_agree_bit_for_bit() {
        let bits = |v: &[half::bf16]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let vals = |n: usize, seed: u64| -> Vec<half::bf16> {
            rand(&[n], seed)
                .to_dtype(DType::BF16)
                .unwrap()
                .to_vec1()
                .unwrap()
        };
        type Rms = unsafe fn(&[half::bf16], &[half::bf16], &mut [half::bf16], f32);
        type Add = unsafe fn(&[half::bf16], &[half::bf16], &mut [half::bf16]);
        type Rot =
            unsafe fn(&[half::bf16], &[f32], &[f32], &mut [half::bf16], &mut [half::bf16], usize);
        let mut builds: Vec<(&str, Rms, Add, Rot)> = vec![];
        if crate::kernels::has_avx2_fma() {
            builds.push(("AVX2", rms_row_avx2, add_slices_avx2, rotary_token_avx2));
            let gu = vals(2 * 1283, 5);
            let z = half::bf16::ZERO;
            let (mut a, mut b) = (vec![z; 1283], vec![z; 1283]);
            silu_mul_rows(&gu, &mut a, 1283);
            unsafe { silu_mul_rows_avx2(&gu, &mut b, 1283) };
            assert_eq!(bits(&a), bits(&b), "SiLU·up, AVX2");
        }
        if has_avx512() {
            builds.push((
                "AVX-512",
                rms_row_avx512,
                add_slices_avx512,
                rotary_token_avx512,
            ));
        }
        for (name, rms, add, rot) in builds {
            let (x, w) = (vals(1283, 1), vals(1283, 2));
            let (mut a, mut b) = (x.clone(), x.clone());
            rms_row(&x, &w, &mut a, 1e-6);
            unsafe { rms(&x, &w, &mut b, 1e-6) };
            assert_eq!(bits(&a), bits(&b), "{name}");
            let y = vals(1283, 3);
            add_slices(&x, &y, &mut a);
            unsafe { add(&x, &y, &mut b) };
            assert_eq!(bits(&a), bits(&b), "{name}");
            let (h, d) = (3, 10);
            let row = vals(3 * h * d, 4);
            let ang: Vec<f32> = (0..d / 2).map(|i| i as f32 * 0.37).collect();
            let (c, s): (Vec<f32>, Vec<f32>) = ang.iter().map(|a| (a.cos(), a.sin())).unzip();
            let z = half::bf16::ZERO;
            let (mut q1, mut k1, mut q2, mut k2) = (
                vec![z; h * d],
                vec![z; h * d],
                vec![z; h * d],
                vec![z; h * d],
            );
            rotary_token(&row, &c, &s, &mut q1, &mut k1, h);
            unsafe { rot(&row, &c, &s, &mut q2, &mut k2, h) };
            assert_eq!((bits(&q1), bits(&k1)), (bits(&q2), bits(&k2)), "{name}");
        }
    }

    /// The AVX-512 SiLU·up kernel against the portable loop, over magnitudes from 0 to 100 of both signs: f32
    /// within a few ulp (its exponential has fused multiply-adds), bf16 at most one unit of the last place apart.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn silu_kernels_agree() {
        if !has_avx512() {
            return;
        }
        let inter = 1000;
        let gu: Vec<f32> = (0..2 * inter)
            .map(|i| {
                let x = (i % inter) as f32 / 10.0 - 50.0;
                if i < inter {
                    x * 2.0
                } else {
                    0.5 + x / 100.0
                }
            })
            .collect();
        let (mut a, mut b) = (vec![0f32; inter], vec![0f32; inter]);
        silu_mul_rows(&gu, &mut a, inter);
        unsafe { silu_mul_rows_avx512(&gu, &mut b, inter) };
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= 4.0 * f32::EPSILON * x.abs().max(1e-30),
                "{x} vs {y}"
            );
        }
        let gb: Vec<half::bf16> = gu.iter().map(|&x| half::bf16::from_f32(x)).collect();
        let z = half::bf16::ZERO;
        let (mut a, mut b) = (vec![z; inter], vec![z; inter]);
        silu_mul_rows(&gb, &mut a, inter);
        unsafe { silu_mul_rows_avx512(&gb, &mut b, inter) };
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x.to_bits() as i32 - y.to_bits() as i32).abs() <= 1,
                "{x} vs {y}"
            );
        }
    }
}
