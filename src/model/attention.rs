//! Scaled dot-product attention: the one function every attention layer calls (spec §3.5, §4.2).
//!
//! Never builds an N×N score matrix for the whole sequence: windowed segments are batched per run of equal
//! lengths, and long segments (full-attention vision blocks, text prefill) are processed in query chunks whose
//! score block stays under [`SCORE_BUDGET`] elements. Peak memory is therefore O(N·window) for the vision
//! tower and O(N) per chunk for prefill.

use crate::backend::Backend;
use crate::kernels::Elem;
use candle_core::{DType, Result, Tensor};
use rayon::prelude::*;

/// Upper bound on the elements of one score block (`heads × query rows × keys`): 4 Mi f32 = 16 MiB, small enough for the allocator to reuse between chunks.
pub const SCORE_BUDGET: usize = 4 << 20;

thread_local! {
    static BUDGET_OVERRIDE: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Overrides [`SCORE_BUDGET`] (elements) on the calling thread, for benchmarks and tests; 0 restores it.
pub fn set_score_budget(elements: usize) {
    BUDGET_OVERRIDE.with(|b| b.set(elements));
}

fn budget() -> usize {
    match BUDGET_OVERRIDE.with(|b| b.get()) {
        0 => SCORE_BUDGET,
        n => n,
    }
}

/// Which keys each query may attend to.
#[derive(Debug, Clone, Copy)]
pub enum Mask<'a> {
    /// Non-causal attention inside each segment `[cu[i], cu[i+1])`, none across segments (vision windows and
    /// per-image full attention). Queries and keys are the same sequence.
    Segments(&'a [usize]),
    /// Causal over a KV cache: query `i` sits at absolute position `offset + i` and sees keys `0..=offset + i`.
    Causal { offset: usize },
}

/// `q: [S, H, D]`, `k`, `v: [T, KVH, D]` (token-major, as projections produce them) → `[S, H·D]`.
///
/// Grouped-query attention is done by viewing the H query heads as KVH groups of H/KVH, so the KV heads are
/// never copied. Softmax runs in f32 (the reference's eager path), products in the input dtype.
pub fn attention(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    mask: Mask,
    scale: f64,
    backend: Backend,
) -> Result<Tensor> {
    // The scale is applied to the f32 scores inside the softmax kernel (as the reference scales the scores,
    // §7.2), which costs no pass of its own.
    if crate::backend::device::device_path(q.device()) {
        return on_device(q, k, v, mask, scale);
    }
    let scale = scale as f32;
    match q.dtype() {
        DType::F32 => attention_in::<f32>(q, k, v, mask, scale, backend),
        DType::BF16 => attention_in::<half::bf16>(q, k, v, mask, scale, backend),
        DType::F16 => attention_in::<half::f16>(q, k, v, mask, scale, backend),
        other => candle_core::bail!("attention in {other:?} is not supported"),
    }
}

/// [`attention`] with the output in `T`, q's dtype.
fn attention_in<T: Elem>(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    mask: Mask,
    scale: f32,
    backend: Backend,
) -> Result<Tensor> {
    match mask {
        Mask::Segments(cu) => segments::<T>(q, k, v, cu, scale, backend),
        Mask::Causal { offset } => causal::<T>(q, k, v, offset, scale, backend),
    }
}

/// Causal attention over a KV cache, in query chunks under the score budget, written token-major like
/// [`segments`] ([`write_token_major`]).
fn causal<T: Elem>(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    offset: usize,
    scale: f32,
    backend: Backend,
) -> Result<Tensor> {
    let (s, h, d) = q.dims3()?;
    let kvh = k.dim(1)?;
    let groups = h / kvh;
    let qh = q.transpose(0, 1)?.contiguous()?; // [H, S, D]
    let kh = k.transpose(0, 1)?.contiguous()?; // [KVH, T, D]
    let vh = v.transpose(0, 1)?.contiguous()?;
    let t = kh.dim(1)?;
    let chunk = (budget() / (h * t).max(1)).clamp(1, s.max(1));
    let mut out: Vec<T> = vec![T::from_f(0.0); s * h * d];
    let mut a = 0;
    while a < s {
        let c = chunk.min(s - a);
        // Keys beyond the last query of the chunk are masked anyway: leave them out.
        let kv_len = (offset + a + c).min(t);
        let k_c = kh.narrow(1, 0, kv_len)?;
        let v_c = vh.narrow(1, 0, kv_len)?;
        let q_c = qh.narrow(1, a, c)?.reshape((kvh, groups * c, d))?; // query head j → kv head j / groups
        let scores = backend.matmul(&q_c, &k_c.t()?, DType::F32)?;
        // Row g·c + i is query i of the chunk (absolute position offset + a + i): it sees keys
        // 0..=offset + a + i. The mask is applied while exponentiating; no bias tensor is built.
        let mask = super::softmax::Causal {
            queries: c,
            first: offset + a,
        };
        // The exponentials in the value dtype, as the reference casts the weights before the product.
        let (e, inv) = super::softmax::exp_rows_causal(&scores, scale, T::DTYPE, Some(mask))?;
        let o = backend.matmul(&e, &v_c, DType::F32)?; // [KVH, G·c, D]: query head j's c rows in order
        let (o, inv) = (o.reshape((1, h, c, d))?, inv.reshape((1, h, c, 1))?);
        write_token_major(&mut out, &o, &inv, a, 0, h)?;
        a += c;
    }
    Tensor::from_vec(out, (s, h * d), q.device())
}

/// Non-causal attention inside each segment, all written into one token-major `[S, H·D]` output.
///
/// The products read q, k and v where they lie (token-major `[S, H, D]`) through strided views — a batch of
/// `r` equal windows is `[r, H, len, D]` — so nothing is copied head-major first; the normalisation by the row
/// sums, the cast to the model dtype and the move back to token-major are one pass ([`write_token_major`]).
fn segments<T: Elem>(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    cu: &[usize],
    scale: f32,
    backend: Backend,
) -> Result<Tensor> {
    let (s, h, d) = q.dims3()?;
    let groups = h / k.dim(1)?;
    // Grouped KV heads (none in a released vision tower): repeated once, so every query head has its own.
    let (k, v) = if groups > 1 {
        (repeat_kv(k, groups)?, repeat_kv(v, groups)?)
    } else {
        (k.contiguous()?, v.contiguous()?)
    };
    let q = q.contiguous()?;
    let mut out: Vec<T> = vec![T::from_f(0.0); s * h * d];
    let mut i = 0;
    while i + 1 < cu.len() {
        let len = cu[i + 1] - cu[i];
        let mut j = i + 1;
        while j + 1 < cu.len() && cu[j + 1] - cu[j] == len {
            j += 1;
        }
        let (start, runs) = (cu[i], j - i);
        i = j;
        if len == 0 {
            continue;
        }
        if h * len * len <= budget() {
            // Whole segments, as many per batch as fit the budget: `[r, H, len, D]` views of the rows.
            let per_batch = (budget() / (h * len * len)).clamp(1, runs);
            let mut r0 = 0;
            while r0 < runs {
                let r = per_batch.min(runs - r0);
                let a = start + r0 * len;
                let rows = |t: &Tensor| -> Result<Tensor> {
                    t.narrow(0, a, r * len)?
                        .reshape((r, len, h, d))?
                        .permute((0, 2, 1, 3))
                };
                let scores = backend.matmul(&rows(&q)?, &rows(&k)?.transpose(2, 3)?, DType::F32)?;
                let (e, inv) = super::softmax::exp_rows(&scores, scale, T::DTYPE)?;
                let o = backend.matmul(&e, &rows(&v)?, DType::F32)?; // [r, H, len, D]
                write_token_major(&mut out, &o, &inv, a, 0, h)?;
                r0 += r;
            }
            continue;
        }
        // Long segments: one head at a time, queries in chunks that each see the whole segment. Going head by
        // head lets a chunk hold budget/len query rows instead of budget/(heads·len), so the keys and values are
        // re-packed by the products H times less often (this halved the full-attention blocks' time).
        let chunk = (budget() / len).max(1);
        for r in 0..runs {
            let a = start + r * len;
            for head in 0..h {
                let of_head = |t: &Tensor, from: usize, n: usize| -> Result<Tensor> {
                    t.narrow(0, from, n)?.narrow(1, head, 1)?.squeeze(1)
                };
                let kt = of_head(&k, a, len)?.t()?; // [D, len]
                let vh = of_head(&v, a, len)?; // [len, D]
                let mut q0 = 0;
                while q0 < len {
                    let c = chunk.min(len - q0);
                    let scores = backend.matmul(&of_head(&q, a + q0, c)?, &kt, DType::F32)?;
                    let (e, inv) = super::softmax::exp_rows(&scores, scale, T::DTYPE)?;
                    let o = backend.matmul(&e, &vh, DType::F32)?; // [c, D]
                    write_token_major(&mut out, &o, &inv, a + q0, head, h)?;
                    q0 += c;
                }
            }
        }
    }
    Tensor::from_vec(out, (s, h * d), q.device())
}

/// Writes `o · inv` (`o`: f32 `[B, Hb, L, D]` or `[L, D]` for one head, `inv`: the matching `[.., 1]` inverse
/// row sums) rounded to `T` into the token-major `out` (`[S, H, D]`): query row `(b, hh, l)` is token
/// `token0 + b·L + l`, head `head0 + hh`.
fn write_token_major<T: Elem>(
    out: &mut [T],
    o: &Tensor,
    inv: &Tensor,
    token0: usize,
    head0: usize,
    h: usize,
) -> Result<()> {
    let dims = o.dims();
    let (b, hb, l, d) = match *dims {
        [b, hb, l, d] => (b, hb, l, d),
        [l, d] => (1, 1, l, d),
        _ => candle_core::bail!("attention output of rank {}", dims.len()),
    };
    let o = o.contiguous()?;
    let inv = inv.contiguous()?;
    let (os, _) = o.storage_and_layout();
    let (is, _) = inv.storage_and_layout();
    let (
        candle_core::Storage::Cpu(candle_core::CpuStorage::F32(ov)),
        candle_core::Storage::Cpu(candle_core::CpuStorage::F32(iv)),
    ) = (&*os, &*is)
    else {
        candle_core::bail!("attention outputs are f32 on the CPU");
    };
    let (ov, iv) = (
        &ov[o.layout().start_offset()..],
        &iv[inv.layout().start_offset()..],
    );
    out[token0 * h * d..(token0 + b * l) * h * d]
        .par_chunks_mut(h * d)
        .enumerate()
        .for_each(|(t, dst)| {
            let (bi, li) = (t / l, t % l);
            for hh in 0..hb {
                let row = (bi * hb + hh) * l + li;
                let scale = iv[row];
                let src = &ov[row * d..(row + 1) * d];
                let dst = &mut dst[(head0 + hh) * d..(head0 + hh + 1) * d];
                for (x, y) in dst.iter_mut().zip(src) {
                    *x = T::from_f(y * scale);
                }
            }
        });
    Ok(())
}

/// Upper bound on the elements of one f32 score block on a GPU: 64 Mi = 256 MiB (with its softmax and the
/// weights in the model dtype, under 0.7 GiB in flight), which keeps a 1080p full-attention block to a few dozen
/// query chunks.
pub const DEVICE_SCORE_BUDGET: usize = 64 << 20;

fn device_budget() -> usize {
    match BUDGET_OVERRIDE.with(|b| b.get()) {
        0 => DEVICE_SCORE_BUDGET,
        n => n,
    }
}

/// [`attention`] on candle ops alone, for GPUs (where the CPU kernels above cannot reach the data): the
/// reference's eager order (spec §7.2) — scores in the model dtype, scaled and soft-maxed in f32, the weights
/// cast back to the model dtype for the product with `v`. The same batching and query chunks as on the CPU
/// bound every score block by [`DEVICE_SCORE_BUDGET`]; the causal mask is a bias of one chunk's
/// `queries × keys`, never the sequence's N×N. Runs on any device (the tests run it on the CPU).
pub fn on_device(q: &Tensor, k: &Tensor, v: &Tensor, mask: Mask, scale: f64) -> Result<Tensor> {
    match mask {
        Mask::Segments(cu) => segments_on_device(q, k, v, cu, scale),
        Mask::Causal { offset } => causal_on_device(q, k, v, offset, scale),
    }
}

/// `q·kᵀ·scale` over the last two dimensions (equal batch dimensions): the product in the model dtype, the
/// scores in f32.
fn scaled_scores(q: &Tensor, k: &Tensor, scale: f64) -> Result<Tensor> {
    q.matmul(&k.t()?)?.to_dtype(DType::F32)? * scale
}

/// `softmax(scores)·v`: the weights cast to v's dtype before the product, as the reference casts them.
fn weighted(scores: &Tensor, v: &Tensor) -> Result<Tensor> {
    candle_nn::ops::softmax_last_dim(scores)?
        .to_dtype(v.dtype())?
        .matmul(v)
}

fn segments_on_device(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    cu: &[usize],
    scale: f64,
) -> Result<Tensor> {
    let (s, h, d) = q.dims3()?;
    let groups = h / k.dim(1)?;
    let (k, v) = if groups > 1 {
        (repeat_kv(k, groups)?, repeat_kv(v, groups)?)
    } else {
        (k.clone(), v.clone())
    };
    let mut pieces = Vec::new();
    let mut i = 0;
    while i + 1 < cu.len() {
        let len = cu[i + 1] - cu[i];
        let mut j = i + 1;
        while j + 1 < cu.len() && cu[j + 1] - cu[j] == len {
            j += 1;
        }
        let (start, runs) = (cu[i], j - i);
        i = j;
        if len == 0 {
            continue;
        }
        if h * len * len <= device_budget() {
            // Whole segments, as many per batch as fit: `[r, H, len, D]` head-major copies of the rows.
            let per_batch = (device_budget() / (h * len * len)).clamp(1, runs);
            let mut r0 = 0;
            while r0 < runs {
                let r = per_batch.min(runs - r0);
                let a = start + r0 * len;
                let rows = |t: &Tensor| -> Result<Tensor> {
                    t.narrow(0, a, r * len)?
                        .reshape((r, len, h, d))?
                        .transpose(1, 2)?
                        .contiguous()
                };
                let o = weighted(&scaled_scores(&rows(q)?, &rows(&k)?, scale)?, &rows(&v)?)?; // [r, H, len, D]
                pieces.push(o.transpose(1, 2)?.reshape((r * len, h * d))?);
                r0 += r;
            }
            continue;
        }
        // Long segments (full attention over a large image): all heads, queries in chunks that see the whole
        // segment.
        let chunk = (device_budget() / (h * len)).max(1);
        for r in 0..runs {
            let a = start + r * len;
            let head_major = |t: &Tensor, from: usize, n: usize| -> Result<Tensor> {
                t.narrow(0, from, n)?.transpose(0, 1)?.contiguous() // [H, n, D]
            };
            let (kh, vh) = (head_major(&k, a, len)?, head_major(&v, a, len)?);
            let mut q0 = 0;
            while q0 < len {
                let c = chunk.min(len - q0);
                let o = weighted(&scaled_scores(&head_major(q, a + q0, c)?, &kh, scale)?, &vh)?; // [H, c, D]
                pieces.push(o.transpose(0, 1)?.reshape((c, h * d))?);
                q0 += c;
            }
        }
    }
    if pieces.is_empty() {
        return Tensor::zeros((s, h * d), q.dtype(), q.device());
    }
    Tensor::cat(&pieces, 0)
}

fn causal_on_device(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    offset: usize,
    scale: f64,
) -> Result<Tensor> {
    let (s, h, d) = q.dims3()?;
    let kvh = k.dim(1)?;
    let groups = h / kvh;
    // Head-major copies; query head j reads KV head j / groups through the `[KVH, groups·c, D]` view, so the
    // KV heads are never repeated.
    let qh = q.transpose(0, 1)?.contiguous()?; // [H, S, D]
    let kh = k.transpose(0, 1)?.contiguous()?; // [KVH, T, D]
    let vh = v.transpose(0, 1)?.contiguous()?;
    let t = kh.dim(1)?;
    let chunk = (device_budget() / (h * t).max(1)).clamp(1, s.max(1));
    let mut pieces = Vec::new();
    let mut a = 0;
    while a < s {
        let c = chunk.min(s - a);
        let first = offset + a; // absolute position of the chunk's first query
        let kv_len = (first + c).min(t);
        let q_c = qh
            .narrow(1, a, c)?
            .contiguous()?
            .reshape((kvh, groups * c, d))?;
        let (k_c, v_c) = (kh.narrow(1, 0, kv_len)?, vh.narrow(1, 0, kv_len)?);
        // Query i sees keys 0..=first + i: only a chunk of several queries needs a mask.
        let bias = if c > 1 {
            let keys = Tensor::arange(0u32, kv_len as u32, q.device())?.reshape((1, kv_len))?;
            let queries =
                Tensor::arange(first as u32, (first + c) as u32, q.device())?.reshape((c, 1))?;
            let hidden = keys.broadcast_gt(&queries)?.to_dtype(DType::F32)?;
            Some((hidden * -1e30)?.reshape((1, 1, c, kv_len))?)
        } else {
            None
        };
        // Narrowed keys and values keep the cache's batch stride: made contiguous for the batched products.
        let (k_c, v_c) = (k_c.contiguous()?, v_c.contiguous()?);
        let mut scores = scaled_scores(&q_c, &k_c, scale)?; // [KVH, groups·c, kv_len]
        if let Some(b) = bias {
            // One chunk's bias, broadcast over the query heads of each KV head.
            scores = scores
                .reshape((kvh, groups, c, kv_len))?
                .broadcast_add(&b)?
                .reshape((kvh, groups * c, kv_len))?;
        }
        let o = weighted(&scores, &v_c)?; // [KVH, groups·c, D] = [H, c, D]
        pieces.push(o.reshape((h, c, d))?.transpose(0, 1)?.reshape((c, h * d))?);
        a += c;
    }
    Tensor::cat(&pieces, 0)
}

/// Token-major `[T, KVH, D]` → `[T, KVH·groups, D]`: query head j reads KV head j / groups.
fn repeat_kv(x: &Tensor, groups: usize) -> Result<Tensor> {
    let (t, kvh, d) = x.dims3()?;
    x.unsqueeze(2)?
        .broadcast_as((t, kvh, groups, d))?
        .contiguous()?
        .reshape((t, kvh * groups, d))
}

/// `[KVH, …]` → `[KVH·groups, …]`, each KV head repeated for its block of query heads.
#[cfg(test)]
fn repeat_heads(x: &Tensor, groups: usize) -> Result<Tensor> {
    let mut dims = x.dims().to_vec();
    let x = x.unsqueeze(1)?;
    let mut rep = x.dims().to_vec();
    rep[1] = groups;
    let y = x.broadcast_as(rep)?.contiguous()?;
    dims[0] *= groups;
    y.reshape(dims)
}

/// Reference implementation for tests: one dense product with an explicit mask.
#[cfg(test)]
pub(crate) fn dense_reference(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    allowed: &dyn Fn(usize, usize) -> bool,
    scale: f64,
) -> Result<Tensor> {
    let (s, h, d) = q.dims3()?;
    let (t, kvh, _) = k.dims3()?;
    let g = h / kvh;
    let qh = q.transpose(0, 1)?.contiguous()?;
    let kh = repeat_heads(&k.transpose(0, 1)?.contiguous()?, g)?;
    let vh = repeat_heads(&v.transpose(0, 1)?.contiguous()?, g)?;
    let mut m = vec![0f32; s * t];
    for i in 0..s {
        for j in 0..t {
            if !allowed(i, j) {
                m[i * t + j] = f32::NEG_INFINITY;
            }
        }
    }
    let bias = Tensor::from_vec(m, (s, t), q.device())?;
    let scores = (qh.matmul(&kh.t()?)? * scale)?.broadcast_add(&bias)?;
    let p = candle_nn::ops::softmax(&scores, candle_core::D::Minus1)?;
    p.matmul(&vh)?.transpose(0, 1)?.reshape((s, h * d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::max_diff;
    use candle_core::Device;

    fn rand(shape: (usize, usize, usize), seed: u64) -> Tensor {
        crate::test_util::rand(&[shape.0, shape.1, shape.2], seed, 1)
    }

    #[test]
    fn segments_match_a_dense_block_diagonal_mask() {
        let (q, k, v) = (
            rand((23, 4, 8), 1),
            rand((23, 4, 8), 2),
            rand((23, 4, 8), 3),
        );
        let cu = [0usize, 4, 8, 8, 12, 20, 23];
        let seg = |i: usize| cu.windows(2).position(|w| w[0] <= i && i < w[1]).unwrap();
        let want = dense_reference(&q, &k, &v, &|i, j| seg(i) == seg(j), 0.3).unwrap();
        // Grouped KV heads through the batched path too.
        let (k2, v2) = (rand((23, 2, 8), 4), rand((23, 2, 8), 5));
        let want_gqa = dense_reference(&q, &k2, &v2, &|i, j| seg(i) == seg(j), 0.3).unwrap();
        for be in Backend::available() {
            let got = attention(&q, &k, &v, Mask::Segments(&cu), 0.3, be).unwrap();
            assert!(max_diff(&want, &got) < 1e-6, "{be:?}");
            let got = attention(&q, &k2, &v2, Mask::Segments(&cu), 0.3, be).unwrap();
            assert!(max_diff(&want_gqa, &got) < 1e-6, "{be:?}");
        }
    }

    #[test]
    fn long_segments_in_query_chunks_match_dense() {
        // A tiny budget forces the head-by-head chunked path, with grouped KV heads.
        set_score_budget(40);
        let q = rand((23, 4, 8), 11);
        let (k, v) = (rand((23, 2, 8), 12), rand((23, 2, 8), 13));
        let cu = [0usize, 10, 23];
        let seg = |i: usize| usize::from(i >= 10);
        let want = dense_reference(&q, &k, &v, &|i, j| seg(i) == seg(j), 0.3).unwrap();
        let causal_want = dense_reference(&q, &k, &v, &|i, j| j <= i, 0.3).unwrap();
        for be in Backend::available() {
            let got = attention(&q, &k, &v, Mask::Segments(&cu), 0.3, be).unwrap();
            let causal_got = attention(&q, &k, &v, Mask::Causal { offset: 0 }, 0.3, be).unwrap();
            assert!(max_diff(&want, &got) < 1e-6, "{be:?}");
            assert!(max_diff(&causal_want, &causal_got) < 1e-6, "{be:?}");
        }
        set_score_budget(0);
    }

    #[test]
    fn causal_with_gqa_and_offset_matches_dense() {
        let q = rand((5, 4, 8), 4);
        let (k, v) = (rand((9, 2, 8), 5), rand((9, 2, 8), 6));
        let want = dense_reference(&q, &k, &v, &|i, j| j <= 4 + i, 0.5).unwrap();
        let q1 = rand((1, 4, 8), 7);
        let want1 = dense_reference(&q1, &k, &v, &|_, _| true, 0.5).unwrap();
        for be in Backend::available() {
            let got = attention(&q, &k, &v, Mask::Causal { offset: 4 }, 0.5, be).unwrap();
            assert!(max_diff(&want, &got) < 1e-6, "{be:?}");
            // Single decode step.
            let got = attention(&q1, &k, &v, Mask::Causal { offset: 8 }, 0.5, be).unwrap();
            assert!(max_diff(&want1, &got) < 1e-6, "{be:?}");
        }
    }

    #[test]
    fn bf16_attention_is_close_to_f32_on_every_backend() {
        let q = rand((40, 4, 16), 21);
        let (k, v) = (rand((40, 2, 16), 22), rand((40, 2, 16), 23));
        let bf = |t: &Tensor| t.to_dtype(DType::BF16).unwrap();
        let cu = [0usize, 16, 32, 40];
        let want = attention(&q, &k, &v, Mask::Segments(&cu), 0.25, Backend::Candle).unwrap();
        let want_c = attention(
            &q,
            &k,
            &v,
            Mask::Causal { offset: 0 },
            0.25,
            Backend::Candle,
        )
        .unwrap();
        for be in Backend::available()
            .into_iter()
            .filter(|b| b.computes(DType::BF16))
        {
            let got = attention(&bf(&q), &bf(&k), &bf(&v), Mask::Segments(&cu), 0.25, be).unwrap();
            assert_eq!(got.dtype(), DType::BF16);
            let d = max_diff(&want, &got.to_dtype(DType::F32).unwrap());
            assert!(d < 2e-2, "{be:?}: {d}");
            let got = attention(
                &bf(&q),
                &bf(&k),
                &bf(&v),
                Mask::Causal { offset: 0 },
                0.25,
                be,
            )
            .unwrap();
            let d = max_diff(&want_c, &got.to_dtype(DType::F32).unwrap());
            assert!(d < 2e-2, "{be:?}: {d}");
        }
    }

    /// The candle-ops path that GPUs run, here on the CPU: every layout (batched windows, grouped KV heads,
    /// long segments in query chunks, causal prefill in chunks with an offset, a decode step) against the
    /// dense reference, with the default budget and with one small enough to force the chunks.
    #[test]
    fn the_device_path_matches_dense_in_every_layout() {
        let q = rand((23, 4, 8), 31);
        let (k, v) = (rand((23, 4, 8), 32), rand((23, 4, 8), 33));
        let (k2, v2) = (rand((23, 2, 8), 34), rand((23, 2, 8), 35));
        let cu = [0usize, 4, 8, 8, 12, 20, 23];
        let seg = |i: usize| cu.windows(2).position(|w| w[0] <= i && i < w[1]).unwrap();
        let q5 = rand((5, 4, 8), 36);
        let q1 = rand((1, 4, 8), 37);
        for budget in [0, 40] {
            set_score_budget(budget);
            for (k, v) in [(&k, &v), (&k2, &v2)] {
                let want = dense_reference(&q, k, v, &|i, j| seg(i) == seg(j), 0.3).unwrap();
                let got = on_device(&q, k, v, Mask::Segments(&cu), 0.3).unwrap();
                assert!(max_diff(&want, &got) < 1e-6, "segments, budget {budget}");
                let want = dense_reference(&q, k, v, &|i, j| j <= i, 0.3).unwrap();
                let got = on_device(&q, k, v, Mask::Causal { offset: 0 }, 0.3).unwrap();
                assert!(max_diff(&want, &got) < 1e-6, "causal, budget {budget}");
                let (kc, vc) = (k.narrow(0, 0, 9).unwrap(), v.narrow(0, 0, 9).unwrap());
                let want = dense_reference(&q5, &kc, &vc, &|i, j| j <= 4 + i, 0.5).unwrap();
                let got = on_device(&q5, &kc, &vc, Mask::Causal { offset: 4 }, 0.5).unwrap();
                assert!(
                    max_diff(&want, &got) < 1e-6,
                    "causal with offset, budget {budget}"
                );
                let want = dense_reference(&q1, &kc, &vc, &|_, _| true, 0.5).unwrap();
                let got = on_device(&q1, &kc, &vc, Mask::Causal { offset: 8 }, 0.5).unwrap();
                assert!(max_diff(&want, &got) < 1e-6, "decode step, budget {budget}");
            }
        }
        set_score_budget(0);
        // bf16 in, bf16 out, close to f32.
        let bf = |t: &Tensor| t.to_dtype(DType::BF16).unwrap();
        let want = dense_reference(&q, &k2, &v2, &|i, j| j <= i, 0.3).unwrap();
        let got = on_device(&bf(&q), &bf(&k2), &bf(&v2), Mask::Causal { offset: 0 }, 0.3).unwrap();
        assert_eq!(got.dtype(), DType::BF16);
        assert!(max_diff(&want, &got) < 2e-2);
    }

    /// On a GPU (when this build has CUDA and one is present) [`attention`] takes the device path and agrees
    /// with the CPU kernels.
    #[test]
    fn a_gpu_agrees_with_the_cpu_kernels() {
        for gpu in crate::backend::device::test_gpus() {
            let q = rand((40, 4, 16), 41);
            let (k, v) = (rand((40, 2, 16), 42), rand((40, 2, 16), 43));
            let on = |t: &Tensor| t.to_device(&gpu).unwrap();
            let cu = [0usize, 16, 32, 40];
            for mask in [Mask::Segments(&cu), Mask::Causal { offset: 0 }] {
                let want = attention(&q, &k, &v, mask, 0.25, Backend::Candle).unwrap();
                let got =
                    attention(&on(&q), &on(&k), &on(&v), mask, 0.25, Backend::Candle).unwrap();
                assert!(!got.device().is_cpu());
                assert!(
                    max_diff(&want, &got.to_device(&Device::Cpu).unwrap()) < 1e-5,
                    "{mask:?}"
                );
            }
        }
    }
}
