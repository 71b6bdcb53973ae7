//! The exponential the softmax and SiLU kernels share: one set of constants, a portable version generic over
//! how `a·b + c` is computed, and the AVX-512 lanes (16 f32, with loads and stores in each model dtype).

/// How `a·b + c` is computed inside the exponential: with two roundings on baseline x86-64 (where
/// `f32::mul_add` is a library call per element), as one fused instruction in a kernel compiled with FMA.
pub(crate) trait MulAdd {
    fn mul_add(a: f32, b: f32, c: f32) -> f32;
}

/// `a·b + c` rounded twice: vectorises on any target.
#[cfg_attr(target_arch = "aarch64", allow(dead_code))]
pub(crate) struct Separate;

/// `a·b + c` rounded once: for kernels compiled with the `fma` target feature, where it is `vfmadd`.
pub(crate) struct Fused;

/// `a·b + c` as the target's baseline computes it fastest: one instruction on aarch64 (FMA is part of its base
/// ISA), two on x86-64 (where FMA needs a kernel compiled for it).
#[cfg(target_arch = "aarch64")]
pub(crate) type Baseline = Fused;
#[cfg(not(target_arch = "aarch64"))]
pub(crate) type Baseline = Separate;

impl MulAdd for Separate {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

/// The exponential's constants, shared by the scalar and the vector kernels: the argument is clamped at
/// `LOWEST`, `n = round(x·log2 e)` (adding `ROUND`, 1.5·2²³, leaves the integer in the low mantissa bits), then
/// `r = x − n·ln 2` in two parts (Cody–Waite) and the Cephes polynomial `P` in `r`.
pub(crate) const LOWEST: f32 = -87.0;
pub(crate) const LOG2E: f32 = std::f32::consts::LOG2_E;
pub(crate) const LN2_HI: f32 = 0.693_359_4;
pub(crate) const LN2_LO: f32 = -2.121_944_4e-4;
pub(crate) const ROUND: f32 = 12_582_912.0;
pub(crate) const P: [f32; 6] = [
    1.987_569_1e-4,
    1.398_199_9e-3,
    8.333_452e-3,
    4.166_579_6e-2,
    0.166_666_65,
    0.5,
];

/// `exp(x)`, for the `x ≤ 0` softmax feeds it (any finite x below 88 works); 0 below −87 and for −∞.
#[inline(always)]
pub(crate) fn exp_f32<M: MulAdd>(x: f32) -> f32 {
    let xc = x.max(LOWEST);
    let t = M::mul_add(xc, LOG2E, ROUND);
    let n = t - ROUND;
    let r = M::mul_add(-n, LN2_LO, M::mul_add(-n, LN2_HI, xc));
    let mut p = M::mul_add(P[0], r, P[1]);
    for c in &P[2..] {
        p = M::mul_add(p, r, *c);
    }
    let y = M::mul_add(p, r * r, r) + 1.0;
    let pow2 = f32::from_bits(((t.to_bits() as i32 - 0x4B40_0000 + 127) << 23) as u32);
    if x < LOWEST {
        0.0
    } else {
        y * pow2
    }
}

/// `exp(x)` for `x ≤ 0` (0 below −87.3), vectorisable: for kernels elsewhere (SiLU's sigmoid).
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    exp_f32::<Baseline>(x)
}

/// 16-lane AVX-512 building blocks: loads and stores of each model dtype as f32 lanes, and [`exp16`].
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use std::arch::x86_64::*;

    /// 16 lanes of a model dtype as f32: f32 as it is, or bf16 (rounded to nearest even on the way out). The
    /// rounding has no NaN case: these kernels only round values computed from finite inputs or quiet NaNs.
    pub(crate) trait Lanes: Copy {
        /// 16 values from `src`, widened to f32.
        unsafe fn load(src: *const Self) -> __m512;
        /// `e` rounded to this type's precision, still as f32 lanes.
        unsafe fn round(e: __m512) -> __m512;
        /// Stores `e` rounded at `out` and returns the values as stored, widened to f32.
        unsafe fn store(e: __m512, out: *mut Self) -> __m512;
    }

    impl Lanes for f32 {
        #[inline(always)]
        unsafe fn load(src: *const f32) -> __m512 {
            _mm512_loadu_ps(src)
        }
        #[inline(always)]
        unsafe fn round(e: __m512) -> __m512 {
            e
        }
        #[inline(always)]
        unsafe fn store(e: __m512, out: *mut f32) -> __m512 {
            _mm512_storeu_ps(out, e);
            e
        }
    }

    impl Lanes for half::bf16 {
        #[inline(always)]
        unsafe fn load(src: *const half::bf16) -> __m512 {
            let halves = _mm256_loadu_si256(src as *const __m256i);
            _mm512_castsi512_ps(_mm512_slli_epi32::<16>(_mm512_cvtepu16_epi32(halves)))
        }
        #[inline(always)]
        unsafe fn round(e: __m512) -> __m512 {
            // Round to nearest even on the bits: add 0x7FFF plus the lowest kept bit, keep the top half.
            let b = _mm512_castps_si512(e);
            let lsb = _mm512_and_si512(_mm512_srli_epi32::<16>(b), _mm512_set1_epi32(1));
            let r = _mm512_add_epi32(_mm512_add_epi32(b, _mm512_set1_epi32(0x7FFF)), lsb);
            _mm512_castsi512_ps(_mm512_and_si512(
                r,
                _mm512_set1_epi32(0xFFFF_0000u32 as i32),
            ))
        }
        #[inline(always)]
        unsafe fn store(e: __m512, out: *mut half::bf16) -> __m512 {
            let kept = Self::round(e);
            let halves = _mm512_cvtepi32_epi16(_mm512_srli_epi32::<16>(_mm512_castps_si512(kept)));
            _mm256_storeu_si256(out as *mut __m256i, halves);
            kept
        }
    }

    /// `exp(x)` on 16 lanes, the steps of [`super::exp_f32`] with fused multiply-adds; 0 below −87.
    #[inline(always)]
    pub(crate) unsafe fn exp16(x: __m512) -> __m512 {
        use super::{LN2_HI, LN2_LO, LOG2E, LOWEST, P, ROUND};
        let c = _mm512_set1_ps;
        let xc = _mm512_max_ps(x, c(LOWEST));
        let t = _mm512_fmadd_ps(xc, c(LOG2E), c(ROUND));
        let n = _mm512_sub_ps(t, c(ROUND));
        let r = _mm512_fnmadd_ps(n, c(LN2_HI), xc);
        let r = _mm512_fnmadd_ps(n, c(LN2_LO), r);
        let mut p = _mm512_fmadd_ps(c(P[0]), r, c(P[1]));
        for k in &P[2..] {
            p = _mm512_fmadd_ps(p, r, c(*k));
        }
        let y = _mm512_add_ps(_mm512_fmadd_ps(p, _mm512_mul_ps(r, r), r), c(1.0));
        let bits = _mm512_add_epi32(_mm512_castps_si512(t), _mm512_set1_epi32(127 - 0x4B40_0000));
        let e = _mm512_mul_ps(y, _mm512_castsi512_ps(_mm512_slli_epi32::<23>(bits)));
        let below = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, c(LOWEST));
        _mm512_mask_mov_ps(e, below, _mm512_setzero_ps())
    }
}
