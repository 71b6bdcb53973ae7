//! The vision tower `Qwen2_5_VisionTransformerPretrainedModel` (spec §3): patch embedding, 2-D rotary, window
//! and full attention blocks, patch merger, un-permute.

use super::attention::{attention, Mask};
use super::config::VisionConfig;
use super::fused::residual_add;
use super::layers::{Epilogue, GatedMlp, Linear, Products, RmsNorm};
use super::rope::{apply_rotary, inv_freq};
use crate::backend::Backend;
use candle_core::{DType, Device, Module, Result, Tensor};
use candle_nn::VarBuilder;

/// The vision RMSNorm eps is hardcoded in the reference, whatever the config says (spec §3.5).
const VISION_EPS: f64 = 1e-6;

/// Window layout of a batch of images (spec §3.3): everything integer, computed once per request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WindowLayout {
    /// Merged-token order after windowing: `window_index[i]` is the original merged token at position i.
    pub window_index: Vec<usize>,
    /// Window boundaries in patches, consecutive duplicates removed.
    pub cu_window_seqlens: Vec<usize>,
    /// Per-frame full-attention boundaries in patches.
    pub cu_seqlens: Vec<usize>,
}

impl WindowLayout {
    pub fn new(grids: &[[usize; 3]], merge: usize, window_merged: usize) -> Self {
        let unit = merge * merge;
        let vw = window_merged;
        let mut window_index = Vec::new();
        let mut cu_window = vec![0usize];
        let mut cu_seqlens = vec![0usize];
        let mut offset = 0usize;
        for &[gt, gh, gw] in grids {
            let (lh, lw) = (gh / merge, gw / merge);
            // The reference pads by `vw - n % vw`, a whole empty window when n divides evenly; empty windows are
            // dropped, so iterating over ceil(n / vw) windows gives the same result.
            let (nwh, nww) = (lh.div_ceil(vw), lw.div_ceil(vw));
            for t in 0..gt {
                for wy in 0..nwh {
                    for wx in 0..nww {
                        let mut count = 0;
                        for y in wy * vw..((wy + 1) * vw).min(lh) {
                            for x in wx * vw..((wx + 1) * vw).min(lw) {
                                window_index.push(offset + (t * lh + y) * lw + x);
                                count += 1;
                            }
                        }
                        let last = *cu_window.last().unwrap();
                        if count > 0 {
                            cu_window.push(last + count * unit);
                        }
                    }
                }
                let last = *cu_seqlens.last().unwrap();
                cu_seqlens.push(last + gh * gw);
            }
            offset += gt * lh * lw;
        }
        Self {
            window_index,
            cu_window_seqlens: cu_window,
            cu_seqlens,
        }
    }

    /// `argsort(window_index)`: the permutation that restores row-major merged order.
    pub fn reverse_index(&self) -> Vec<usize> {
        let mut rev = vec![0usize; self.window_index.len()];
        for (pos, &orig) in self.window_index.iter().enumerate() {
            rev[orig] = pos;
        }
        rev
    }
}

/// Rotary angles `[N, head_dim/2]` (f32) in patch-row order: row angles then column angles (spec §3.2).
fn rotary_angles(grids: &[[usize; 3]], merge: usize, head_dim: usize) -> Vec<f32> {
    let freqs = inv_freq(head_dim / 2, 10_000.0);
    let nf = freqs.len();
    let mut out = Vec::new();
    for &[gt, gh, gw] in grids {
        let (lh, lw) = (gh / merge, gw / merge);
        for _ in 0..gt {
            for bh in 0..lh {
                for bw in 0..lw {
                    for mh in 0..merge {
                        for mw in 0..merge {
                            let (y, x) = ((bh * merge + mh) as f32, (bw * merge + mw) as f32);
                            out.extend(freqs.iter().map(|f| y * f));
                            out.extend(freqs.iter().map(|f| x * f));
                        }
                    }
                }
            }
        }
    }
    debug_assert_eq!(out.len() % (2 * nf), 0);
    out
}

struct VisionAttention {
    qkv: Linear,
    proj: Linear,
    backend: Backend,
    heads: usize,
    head_dim: usize,
}

impl VisionAttention {
    fn forward(&self, x: &Tensor, cos: &Tensor, sin: &Tensor, cu: &[usize]) -> Result<Tensor> {
        let n = x.dim(0)?;
        let qkv = self
            .qkv
            .forward(x)?
            .reshape((n, 3, self.heads, self.head_dim))?;
        let dtype = x.dtype();
        // Rotation in f32, whatever the model dtype (spec §3.2): one fused pass on the CPU.
        let (q, k) = match super::fused::rotary_qk(&qkv, cos, sin) {
            Some(qk) => qk?,
            None => {
                let rot = |i: usize| -> Result<Tensor> {
                    let t = qkv.narrow(1, i, 1)?.squeeze(1)?.to_dtype(DType::F32)?;
                    apply_rotary(&t, cos, sin)?.to_dtype(dtype)
                };
                (rot(0)?, rot(1)?)
            }
        };
        let v = qkv.narrow(1, 2, 1)?.squeeze(1)?;
        let scale = 1.0 / (self.head_dim as f64).sqrt();
        let o = attention(&q, &k, &v, Mask::Segments(cu), scale, self.backend)?;
        self.proj.forward(&o)
    }
}

/// One pre-norm transformer block (spec §3.5).
pub struct VisionBlock {
    norm1: RmsNorm,
    attn: VisionAttention,
    norm2: RmsNorm,
    mlp: GatedMlp,
}

impl VisionBlock {
    pub fn load(vb: VarBuilder, cfg: &VisionConfig, products: Products) -> Result<Self> {
        let hd = cfg.hidden_size;
        let id = cfg.intermediate_size;
        let norm1 = RmsNorm::load(vb.pp("norm1"), hd, VISION_EPS)?;
        let norm2 = RmsNorm::load(vb.pp("norm2"), hd, VISION_EPS)?;
        Ok(Self {
            attn: VisionAttention {
                qkv: Linear::load(
                    vb.pp("attn.qkv"),
                    hd,
                    3 * hd,
                    true,
                    products.attention_input(&norm1)?,
                )?,
                proj: Linear::load(vb.pp("attn.proj"), hd, hd, true, products)?,
                backend: products.backend,
                heads: cfg.num_heads,
                head_dim: cfg.head_dim(),
            },
            mlp: GatedMlp::load(vb.pp("mlp"), hd, id, true, products, &norm2)?,
            norm1,
            norm2,
        })
    }

    /// `x: [N, hidden]` in window order; `cos`/`sin: [N, head_dim/2]` f32 in the same order.
    pub fn forward(&self, x: &Tensor, cos: &Tensor, sin: &Tensor, cu: &[usize]) -> Result<Tensor> {
        let x = residual_add(
            x,
            &self.attn.forward(&self.norm1.forward(x)?, cos, sin, cu)?,
        )?;
        residual_add(&x, &self.mlp.forward(&self.norm2.forward(&x)?)?)
    }
}

/// RMSNorm per patch, concatenate each 2×2 group, Linear → exact GELU → Linear (spec §3.6).
struct PatchMerger {
    ln_q: RmsNorm,
    fc1: Linear,
    fc2: Linear,
    merged_dim: usize,
}

impl Module for PatchMerger {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let x = self.ln_q.forward(x)?;
        let n = x.dim(0)? * x.dim(1)? / self.merged_dim;
        let x = x.reshape((n, self.merged_dim))?;
        // fc1 carries the exact GELU as its epilogue.
        self.fc2.forward(&self.fc1.forward(&x)?)
    }
}

/// The whole vision tower.
pub struct VisionTower {
    patch_embed: Linear,
    blocks: Vec<VisionBlock>,
    merger: PatchMerger,
    cfg: VisionConfig,
    dtype: DType,
    device: Device,
}

impl VisionTower {
    pub fn load(vb: VarBuilder, cfg: &VisionConfig, products: Products) -> Result<Self> {
        let (c, t, p) = (cfg.in_channels, cfg.temporal_patch_size, cfg.patch_size);
        // Conv3d with stride == kernel is a matmul over the flattened (c, t, py, px) patch (spec §3.1).
        let w = vb
            .pp("patch_embed.proj")
            .get_with_hints_dtype(
                (cfg.hidden_size, c, t, p, p),
                "weight",
                Default::default(),
                products.storage,
            )?
            .reshape((cfg.hidden_size, cfg.patch_dim()))?;
        let merged_dim = cfg.hidden_size * cfg.spatial_merge_size * cfg.spatial_merge_size;
        let blocks = (0..cfg.depth)
            .map(|i| VisionBlock::load(vb.pp(format!("blocks.{i}")), cfg, products))
            .collect::<Result<Vec<_>>>()?;
        let m = vb.pp("merger");
        let ln_q = RmsNorm::load(m.pp("ln_q"), cfg.hidden_size, VISION_EPS)?;
        let merger = PatchMerger {
            // Its input is four normed patches side by side.
            fc1: Linear::with_epilogue(
                m.pp("mlp.0"),
                merged_dim,
                merged_dim,
                Epilogue::GeluErf,
                products.reading(&ln_q, merged_dim / cfg.hidden_size)?,
            )?,
            fc2: Linear::load(
                m.pp("mlp.2"),
                merged_dim,
                cfg.out_hidden_size,
                true,
                products,
            )?,
            ln_q,
            merged_dim,
        };
        Ok(Self {
            patch_embed: Linear::new(w, None, Epilogue::None, products.unquantized())?,
            blocks,
            merger,
            cfg: cfg.clone(),
            dtype: vb.dtype(),
            device: vb.device().clone(),
        })
    }

    pub fn config(&self) -> &VisionConfig {
        &self.cfg
    }

    pub fn blocks(&self) -> &[VisionBlock] {
        &self.blocks
    }

    /// The rotary tables of a batch of images, already permuted into window order: `(cos, sin)` `[N, hd/2]` f32.
    pub fn rotary(&self, grids: &[[usize; 3]], layout: &WindowLayout) -> Result<(Tensor, Tensor)> {
        let m = self.cfg.spatial_merge_size;
        let unit = m * m;
        let half = self.cfg.head_dim() / 2;
        let angles = rotary_angles(grids, m, self.cfg.head_dim());
        let mut permuted = Vec::with_capacity(angles.len());
        let group = unit * half;
        for &w in &layout.window_index {
            permuted.extend_from_slice(&angles[w * group..(w + 1) * group]);
        }
        let n = permuted.len() / half;
        let a = Tensor::from_vec(permuted, (n, half), &self.device)?;
        Ok((a.cos()?, a.sin()?))
    }

    /// Patch embedding and window reordering: `pixel_values [N, patch_dim]` → `[N, hidden]` in window order.
    pub fn embed(&self, pixel_values: &Tensor, layout: &WindowLayout) -> Result<Tensor> {
        let unit = self.cfg.spatial_merge_size * self.cfg.spatial_merge_size;
        let x = self
            .patch_embed
            .forward(&pixel_values.to_device(&self.device)?.to_dtype(self.dtype)?)?;
        let n = x.dim(0)?;
        let hidden = x.dim(1)?;
        let idx = index_tensor(&layout.window_index, &self.device)?;
        x.reshape((n / unit, unit * hidden))?
            .index_select(&idx, 0)?
            .reshape((n, hidden))
    }

    /// Full forward: `pixel_values [N, patch_dim]` (f32) of images with `grids` → `[N/4, out_hidden]`, rows in
    /// row-major merged order per image, images in order.
    pub fn forward(&self, pixel_values: &Tensor, grids: &[[usize; 3]]) -> Result<Tensor> {
        let out = self.forward_until(pixel_values, grids, &|| false)?;
        Ok(out.expect("never interrupted"))
    }

    /// [`Self::forward`] that asks `stop` before each block and returns `None` once it says yes: a cancelled
    /// request leaves the worker within one block instead of finishing a pass of many seconds.
    pub fn forward_until(
        &self,
        pixel_values: &Tensor,
        grids: &[[usize; 3]],
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<Tensor>> {
        let expected: usize = grids.iter().map(|g| g[0] * g[1] * g[2]).sum();
        let (n, dim) = pixel_values.dims2()?;
        if n != expected || dim != self.cfg.patch_dim() {
            candle_core::bail!(
                "pixel_values has shape [{n}, {dim}] but the image grids {grids:?} need [{expected}, {}]",
                self.cfg.patch_dim()
            );
        }
        let m = self.cfg.spatial_merge_size;
        if grids.iter().any(|g| g[1] % m != 0 || g[2] % m != 0) {
            candle_core::bail!(
                "image grid sides must be multiples of the merge size {m}: {grids:?}"
            );
        }
        let layout = WindowLayout::new(grids, m, self.cfg.window_merged());
        let (cos, sin) = self.rotary(grids, &layout)?;
        let mut x = self.embed(pixel_values, &layout)?;
        for (i, block) in self.blocks.iter().enumerate() {
            if stop() {
                return Ok(None);
            }
            let cu = if self.cfg.fullatt_block_indexes.contains(&i) {
                &layout.cu_seqlens
            } else {
                &layout.cu_window_seqlens
            };
            x = block.forward(&x, &cos, &sin, cu)?;
        }
        let merged = self.merger.forward(&x)?;
        let rev = index_tensor(&layout.reverse_index(), &self.device)?;
        merged.index_select(&rev, 0).map(Some)
    }
}

pub(crate) fn index_tensor(idx: &[usize], device: &Device) -> Result<Tensor> {
    let v: Vec<u32> = idx.iter().map(|&i| i as u32).collect();
    Tensor::from_vec(v, idx.len(), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_layout_of_a_grid_that_divides_evenly() {
        // 16x16 patches → 8x8 merged → exactly 2x2 windows of 4x4 merged tokens.
        let l = WindowLayout::new(&[[1, 16, 16]], 2, 4);
        assert_eq!(l.cu_window_seqlens, vec![0, 64, 128, 192, 256]);
        assert_eq!(l.cu_seqlens, vec![0, 256]);
        assert_eq!(&l.window_index[..5], &[0, 1, 2, 3, 8]);
    }

    #[test]
    fn window_layout_with_partial_windows_and_two_images() {
        // 10x16 → 5x8 merged: windows of 4x4, 4x4, 1x4, 1x4 tokens.
        let l = WindowLayout::new(&[[1, 10, 16], [1, 4, 4]], 2, 4);
        assert_eq!(l.cu_window_seqlens, vec![0, 64, 128, 144, 160, 176]);
        assert_eq!(l.cu_seqlens, vec![0, 160, 176]);
        assert_eq!(l.window_index.len(), 44);
        assert_eq!(l.window_index[40..], [40, 41, 42, 43]);
        let rev = l.reverse_index();
        for (i, &r) in rev.iter().enumerate() {
            assert_eq!(l.window_index[r], i);
        }
    }
}
