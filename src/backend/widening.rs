//! Half-precision weights, f32 compute: bf16 (or f16) weights kept as the checkpoint stores them and widened
//! to f32 at each product (docs/performance.md, "bf16 storage, f32 compute").
//!
//! On a CPU without native bf16 the products run in f32, and f32 copies of a bf16 checkpoint double its
//! memory (GTA1-7B: 33 GB instead of 16.6 GB). Widening bf16 → f32 is exact, so computing on widened weights
//! gives the f32 results:
//! - many rows (prefill, vision tower): the weight is widened a tile of output channels at a time into a
//!   short-lived f32 buffer and the same f32 product runs on it (oneDNN writes each tile straight into its
//!   columns of the output; candle's tiles are joined);
//! - a few rows (decode): a dot-product kernel widens the weight in registers, reading half the bytes f32
//!   weights would.

use super::onednn::TileProducts;
use super::Backend;
use crate::kernels::{widen, with_cpu_slice, Elem};
use candle_core::{DType, Device, Result, Tensor};
use rayon::prelude::*;

/// f32 elements of one widened tile (64 MiB): large enough that every product of the 7B vision tower and
/// most decoder ones are one tile, small enough to stay a fraction of the working set.
pub const TILE_ELEMENTS: usize = 16 << 20;

/// Row counts up to this run on the in-register kernel instead of widened tiles.
pub const DOT_MAX_ROWS: usize = 4;

thread_local! {
    static TILE_OVERRIDE: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Overrides [`TILE_ELEMENTS`] on the calling thread (tests exercise several tiles on small weights); 0
/// restores it.
pub fn set_tile_elements(elements: usize) {
    TILE_OVERRIDE.with(|t| t.set(elements));
}

fn tile_elements() -> usize {
    match TILE_OVERRIDE.with(|t| t.get()) {
        0 => TILE_ELEMENTS,
        n => n,
    }
}

/// `y = act(x Wᵀ + b)` in f32 for a bf16 or f16 `W` `[out, in]`.
pub struct WideningLinear {
    weight: Tensor,
    bias: Option<Tensor>,
    gelu: bool,
    in_dim: usize,
    out_dim: usize,
    /// The oneDNN products of the tiles, or None for candle's.
    onednn: Option<TileProducts>,
}

impl std::fmt::Debug for WideningLinear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WideningLinear")
            .field("in", &self.in_dim)
            .field("out", &self.out_dim)
            .field("storage", &self.weight.dtype())
            .field("gelu", &self.gelu)
            .finish()
    }
}

impl WideningLinear {
    /// Keeps `weight` (`[out, in]`, bf16 or f16) as it is; `bias` is kept in f32.
    pub fn new(weight: Tensor, bias: Option<Tensor>, gelu: bool, backend: Backend) -> Result<Self> {
        let (out_dim, in_dim) = weight.dims2()?;
        if !matches!(weight.dtype(), DType::BF16 | DType::F16) {
            candle_core::bail!(
                "widened weights are stored in bf16 or f16, not {:?}",
                weight.dtype()
            );
        }
        let onednn = match backend {
            Backend::OneDnn(lib) if weight.device().is_cpu() => {
                Some(TileProducts::new(lib, in_dim, bias.is_some(), gelu))
            }
            _ => None,
        };
        Ok(Self {
            weight: weight.contiguous()?,
            bias: bias
                .map(|b| b.to_dtype(DType::F32)?.contiguous())
                .transpose()?,
            gelu,
            in_dim,
            out_dim,
            onednn,
        })
    }

    pub fn storage_dtype(&self) -> DType {
        self.weight.dtype()
    }

    /// What serves `rows` rows, for logs and tests.
    pub fn implementation(&self, rows: usize) -> String {
        let product = if self.onednn.is_some() {
            "onednn"
        } else {
            "candle"
        };
        if rows <= DOT_MAX_ROWS {
            format!("widen-in-registers ({:?} weights)", self.weight.dtype())
        } else {
            format!(
                "widened tiles on {product} ({:?} weights)",
                self.weight.dtype()
            )
        }
    }

    /// `x: [rows, in]` (converted to f32 when it is not) → `[rows, out]` f32.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (rows, k) = x.dims2()?;
        if k != self.in_dim {
            candle_core::bail!("linear expects {} input features, got {k}", self.in_dim);
        }
        let x = x.to_dtype(DType::F32)?.contiguous()?;
        if rows == 0 {
            return Tensor::zeros((0, self.out_dim), DType::F32, x.device());
        }
        if rows <= DOT_MAX_ROWS && x.device().is_cpu() {
            return self.forward_dot(&x, rows);
        }
        let tile = (tile_elements() / k.max(1)).clamp(1, self.out_dim);
        match &self.onednn {
            Some(products) => self.forward_onednn(products, &x, rows, tile),
            None => self.forward_candle(&x, tile),
        }
    }

    fn forward_candle(&self, x: &Tensor, tile: usize) -> Result<Tensor> {
        let mut parts = Vec::with_capacity(self.out_dim.div_ceil(tile));
        for n0 in (0..self.out_dim).step_by(tile) {
            let nb = tile.min(self.out_dim - n0);
            let w = widen(&self.weight.narrow(0, n0, nb)?)?;
            // The same ops as candle's f32 `Linear`: the product on the transposed view, bias, activation.
            let mut y = x.matmul(&w.t()?)?;
            drop(w);
            if let Some(b) = &self.bias {
                y = y.broadcast_add(&b.narrow(0, n0, nb)?)?;
            }
            if self.gelu {
                y = y.gelu_erf()?;
            }
            parts.push(y);
        }
        if parts.len() == 1 {
            return Ok(parts.pop().expect("one part"));
        }
        Tensor::cat(&parts, 1)
    }

    fn forward_onednn(
        &self,
        products: &TileProducts,
        x: &Tensor,
        rows: usize,
        tile: usize,
    ) -> Result<Tensor> {
        let n = self.out_dim;
        let mut out: Vec<f32> = Vec::with_capacity(rows * n);
        if tile >= n {
            // SAFETY: `out` has room for the rows × n result the one tile writes.
            unsafe { products.run_into(x, &self.weight, self.bias.as_ref(), out.as_mut_ptr())? };
            unsafe { out.set_len(rows * n) };
            return Tensor::from_vec(out, (rows, n), &Device::Cpu);
        }
        // Several tiles: each is computed densely, then its rows are copied into its columns.
        let mut block: Vec<f32> = Vec::with_capacity(rows * tile);
        for n0 in (0..n).step_by(tile) {
            let nb = tile.min(n - n0);
            // oneDNN widens and packs the tile itself, in one pass.
            let w = self.weight.narrow(0, n0, nb)?;
            let bias = self
                .bias
                .as_ref()
                .map(|b| b.narrow(0, n0, nb))
                .transpose()?;
            // SAFETY: `block` has room for rows × nb ≤ rows × tile elements.
            unsafe { products.run_into(x, &w, bias.as_ref(), block.as_mut_ptr())? };
            unsafe { block.set_len(rows * nb) };
            let dst = out.spare_capacity_mut();
            dst.par_chunks_mut(n)
                .zip(block.par_chunks(nb))
                .for_each(|(d, b)| {
                    for (d, b) in d[n0..n0 + nb].iter_mut().zip(b) {
                        d.write(*b);
                    }
                });
            block.clear();
        }
        // SAFETY: the tiles cover every column of every row.
        unsafe { out.set_len(rows * n) };
        Tensor::from_vec(out, (rows, n), &Device::Cpu)
    }

    fn forward_dot(&self, x: &Tensor, rows: usize) -> Result<Tensor> {
        let k = self.in_dim;
        let y = with_cpu_slice::<f32, _>(x, |xs| match self.weight.dtype() {
            DType::BF16 => {
                with_cpu_slice::<half::bf16, _>(&self.weight, |w| Ok(dot_rows(xs, w, rows, k)))
            }
            DType::F16 => {
                with_cpu_slice::<half::f16, _>(&self.weight, |w| Ok(dot_rows(xs, w, rows, k)))
            }
            other => candle_core::bail!("widened weights in {other:?}"),
        })?;
        let mut y = Tensor::from_vec(y, (rows, self.out_dim), &Device::Cpu)?;
        if let Some(b) = &self.bias {
            y = y.broadcast_add(b)?;
        }
        if self.gelu {
            y = y.gelu_erf()?;
        }
        Ok(y)
    }
}

/// Σ_k x[k]·w[k] with the weight widened in registers: 32 f32 lanes, so the adds of consecutive chunks do
/// not wait on each other.
#[inline(always)]
fn dot<W: Elem>(x: &[f32], w: &[W]) -> f32 {
    const L: usize = 32;
    let mut lanes = [0f32; L];
    let (xc, wc) = (x.chunks_exact(L), w.chunks_exact(L));
    let (xr, wr) = (xc.remainder(), wc.remainder());
    for (xs, ws) in xc.zip(wc) {
        for i in 0..L {
            lanes[i] += xs[i] * ws[i].f();
        }
    }
    let mut tail = 0f32;
    for (a, b) in xr.iter().zip(wr) {
        tail += a * b.f();
    }
    lanes.iter().sum::<f32>() + tail
}

/// `out[n·rows + m] = x_m · w_n` for a block of weight rows: each weight row is read once for all `rows`.
#[inline(always)]
fn dot_block<W: Elem>(x: &[f32], w: &[W], out: &mut [f32], rows: usize, k: usize) {
    for (o, wr) in out.chunks_exact_mut(rows).zip(w.chunks_exact(k)) {
        for (m, o) in o.iter_mut().enumerate() {
            *o = dot(&x[m * k..(m + 1) * k], wr);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
unsafe fn dot_block_avx512<W: Elem>(x: &[f32], w: &[W], out: &mut [f32], rows: usize, k: usize) {
    dot_block(x, w, out, rows, k)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn dot_block_avx2<W: Elem>(x: &[f32], w: &[W], out: &mut [f32], rows: usize, k: usize) {
    dot_block(x, w, out, rows, k)
}

type DotBlock<W> = fn(&[f32], &[W], &mut [f32], usize, usize);

/// The AVX-512 build where the CPU has it, else the AVX2 one (Zen 1 and most client CPUs), else portable.
fn dot_kernel<W: Elem>() -> DotBlock<W> {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::kernels::has_avx512() {
            // SAFETY: chosen only where the CPU has the features the function was compiled for.
            return |x, w, o, r, k| unsafe { dot_block_avx512(x, w, o, r, k) };
        }
        if std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
            && std::is_x86_feature_detected!("f16c")
        {
            // SAFETY: as above.
            return |x, w, o, r, k| unsafe { dot_block_avx2(x, w, o, r, k) };
        }
    }
    dot_block::<W>
}

/// `y = x · wᵀ` for `x: [rows, k]` f32 and `w: [n, k]` half, as `[rows, n]` f32.
fn dot_rows<W: Elem>(x: &[f32], w: &[W], rows: usize, k: usize) -> Vec<f32> {
    let n = w.len() / k.max(1);
    let kernel = dot_kernel::<W>();
    // Output channels in blocks of 64: enough blocks for every thread, each weight block 64 rows long.
    const BLOCK: usize = 64;
    let mut by_channel = vec![0f32; n * rows];
    by_channel
        .par_chunks_mut(BLOCK * rows)
        .zip(w.par_chunks(BLOCK * k))
        .for_each(|(o, wb)| kernel(x, wb, o, rows, k));
    rows_from_channels(by_channel, rows, n)
}

/// `[n, rows]` results of a few rows' dot products (channel-major, as the dot kernels write them) as
/// `[rows, n]`.
pub(crate) fn rows_from_channels(by_channel: Vec<f32>, rows: usize, n: usize) -> Vec<f32> {
    if rows == 1 {
        return by_channel;
    }
    let mut y = vec![0f32; rows * n];
    for (c, o) in by_channel.chunks_exact(rows).enumerate() {
        for (m, v) in o.iter().enumerate() {
            y[m * n + c] = *v;
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{max_abs, max_diff, rand};

    fn rel(a: &Tensor, b: &Tensor) -> f32 {
        max_diff(a, b) / max_abs(b).max(1e-12)
    }

    #[test]
    fn widening_is_exact() {
        let w = rand(&[37, 53], 1, 1).to_dtype(DType::BF16).unwrap();
        let got = widen(&w).unwrap();
        let want = w.to_dtype(DType::F32).unwrap();
        assert_eq!(max_diff(&got, &want), 0.0);
        let h = rand(&[5, 7], 2, 1).to_dtype(DType::F16).unwrap();
        assert_eq!(
            max_diff(&widen(&h).unwrap(), &h.to_dtype(DType::F32).unwrap()),
            0.0
        );
    }

    #[test]
    fn every_dot_kernel_build_agrees() {
        let (rows, n, k) = (3, 70, 45);
        let x = rand(&[rows, k], 1, 1);
        let w = rand(&[n, k], 2, 1).to_dtype(DType::BF16).unwrap();
        let xs: Vec<f32> = x.flatten_all().unwrap().to_vec1().unwrap();
        let ws: Vec<half::bf16> = w.flatten_all().unwrap().to_vec1().unwrap();
        let (xs, ws) = (&xs[..], &ws[..]);
        let mut portable = vec![0f32; n * rows];
        dot_block(xs, ws, &mut portable, rows, k);
        let mut fast = vec![0f32; n * rows];
        dot_kernel::<half::bf16>()(xs, ws, &mut fast, rows, k);
        // The same sums in the same order: vectorising does not change them.
        assert_eq!(portable, fast);
        // Each build this CPU can run, not only the one chosen.
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2")
                && std::is_x86_feature_detected!("fma")
                && std::is_x86_feature_detected!("f16c")
            {
                let mut avx2 = vec![0f32; n * rows];
                // SAFETY: the CPU has the features the function was compiled for.
                unsafe { dot_block_avx2(xs, ws, &mut avx2, rows, k) };
                assert_eq!(portable, avx2);
            }
            if crate::kernels::has_avx512() {
                let mut avx512 = vec![0f32; n * rows];
                // SAFETY: as above.
                unsafe { dot_block_avx512(xs, ws, &mut avx512, rows, k) };
                assert_eq!(portable, avx512);
            }
        }
        // And they are the products: against candle's f32 product of the widened weight.
        let want = x
            .matmul(&w.to_dtype(DType::F32).unwrap().t().unwrap())
            .unwrap();
        let got = Tensor::from_vec(dot_rows(xs, ws, rows, k), (rows, n), &Device::Cpu).unwrap();
        assert!(rel(&got, &want) < 1e-6, "{}", rel(&got, &want));
    }
}
