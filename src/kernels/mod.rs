//! The CPU kernels' shared pieces, below both `model` and `backend`: the element types they compute in
//! ([`Elem`]), the run-time choice between portable, AVX2 and AVX-512 builds ([`pick_kernel!`], [`has_avx512`]), the
//! exponential ([`exp`]), and widening half-precision tensors to f32 ([`widen`]). Device and kernel choices
//! live here and in `backend`; the model files only call them.

pub mod exp;

use candle_core::{DType, Device, Result, Storage, Tensor};
use rayon::prelude::*;

/// Values the kernels compute in f32 and store in their own type, rounding as a cast from f32 does.
pub(crate) trait Elem: Copy + Send + Sync + candle_core::WithDType {
    fn f(self) -> f32;
    fn from_f(v: f32) -> Self;
}

impl Elem for f32 {
    #[inline(always)]
    fn f(self) -> f32 {
        self
    }
    #[inline(always)]
    fn from_f(v: f32) -> Self {
        v
    }
}

impl Elem for half::bf16 {
    #[inline(always)]
    fn f(self) -> f32 {
        f32::from_bits((self.to_bits() as u32) << 16)
    }
    /// Round to nearest even (NaN stays NaN: its payload is made quiet).
    #[inline(always)]
    fn from_f(v: f32) -> Self {
        let b = v.to_bits();
        if v.is_nan() {
            return half::bf16::from_bits(((b >> 16) as u16) | 0x40);
        }
        half::bf16::from_bits(((b + 0x7FFF + ((b >> 16) & 1)) >> 16) as u16)
    }
}

impl Elem for half::f16 {
    #[inline(always)]
    fn f(self) -> f32 {
        self.to_f32()
    }
    #[inline(always)]
    fn from_f(v: f32) -> Self {
        half::f16::from_f32(v)
    }
}

/// Whether the element-wise kernels take their AVX-512 builds (the portable builds are SSE2 only).
pub(crate) fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has AVX2 and FMA (every x86-64 CPU gta1 is measured on but the oldest).
pub(crate) fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `$avx512` where the CPU has AVX-512F, else `$avx2` (when given) where it has AVX2 and FMA, else
/// `$portable`, as a `$kernel` fn pointer: the run-time choice of every element-wise kernel, made once per
/// call. Off x86-64 only `$portable` is compiled.
macro_rules! pick_kernel {
    ($kernel:ty; $portable:expr, $avx512:expr) => {
        $crate::kernels::pick_kernel!($kernel; $portable, $portable, $avx512)
    };
    ($kernel:ty; $portable:expr, $avx2:expr, $avx512:expr) => {{
        #[cfg(target_arch = "x86_64")]
        let kernel: $kernel = if $crate::kernels::has_avx512() {
            $avx512
        } else if $crate::kernels::has_avx2_fma() {
            $avx2
        } else {
            $portable
        };
        #[cfg(not(target_arch = "x86_64"))]
        let kernel: $kernel = $portable;
        kernel
    }};
}
pub(crate) use pick_kernel;

/// `$avx2` and `$avx512`: the `#[inline(always)]` loop `$portable` compiled again for AVX2 with FMA and for
/// AVX-512F (x86-64 only), for [`pick_kernel!`] to choose from. Unsafe to call where the CPU lacks those
/// features.
macro_rules! vector_builds {
    ($portable:ident => $avx2:ident, $avx512:ident;
     <$($g:ident: $bound:path),*>($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        unsafe fn $avx2<$($g: $bound),*>($($arg: $ty),*) $(-> $ret)? {
            $portable($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx2,fma")]
        unsafe fn $avx512<$($g: $bound),*>($($arg: $ty),*) $(-> $ret)? {
            $portable($($arg),*)
        }
    };
}
pub(crate) use vector_builds;

/// Runs `f` on the contiguous CPU data of `t` as `T` (the storage stays locked for reading meanwhile); None
/// where `t` is not contiguous, not on the CPU or not of type `T`, for callers that then take another path.
pub(crate) fn try_with_cpu_slice<T: candle_core::WithDType, R>(
    t: &Tensor,
    f: impl FnOnce(&[T]) -> Result<R>,
) -> Option<Result<R>> {
    let (storage, layout) = t.storage_and_layout();
    let (a, b) = layout.contiguous_offsets()?;
    let Storage::Cpu(cpu) = &*storage else {
        return None;
    };
    let slice: &[T] = T::cpu_storage_as_slice(cpu).ok()?;
    Some(f(&slice[a..b]))
}

/// [`try_with_cpu_slice`] for callers that have no other path: anything else is an error.
pub(crate) fn with_cpu_slice<T: candle_core::WithDType, R>(
    t: &Tensor,
    f: impl FnOnce(&[T]) -> Result<R>,
) -> Result<R> {
    try_with_cpu_slice(t, f).unwrap_or_else(|| {
        candle_core::bail!(
            "this kernel reads contiguous {:?} data on the CPU, not a {:?} tensor on {:?} (contiguous: {})",
            T::DTYPE,
            t.dtype(),
            t.device().location(),
            t.is_contiguous()
        )
    })
}

/// A bf16 or f16 tensor widened to a contiguous f32 one, in parallel (exact: every half value is an f32).
pub fn widen(t: &Tensor) -> Result<Tensor> {
    let t = t.contiguous()?;
    fn run<T: Elem>(src: &[T], dims: &[usize]) -> Result<Tensor> {
        // Written once, not zeroed first.
        let mut out: Vec<f32> = Vec::with_capacity(src.len());
        const CHUNK: usize = 1 << 16;
        out.spare_capacity_mut()[..src.len()]
            .par_chunks_mut(CHUNK)
            .zip(src.par_chunks(CHUNK))
            .for_each(|(o, s)| {
                for (o, s) in o.iter_mut().zip(s) {
                    o.write(s.f());
                }
            });
        // SAFETY: every element up to src.len() was written above.
        unsafe { out.set_len(src.len()) };
        Tensor::from_vec(out, dims, &Device::Cpu)
    }
    match t.dtype() {
        DType::BF16 => with_cpu_slice::<half::bf16, _>(&t, |s| run(s, t.dims())),
        DType::F16 => with_cpu_slice::<half::f16, _>(&t, |s| run(s, t.dims())),
        DType::F32 => Ok(t),
        other => candle_core::bail!("cannot widen {other:?}"),
    }
}
