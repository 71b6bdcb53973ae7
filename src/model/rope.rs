//! Rotary position embeddings: the vision tower's 2-D rotary (spec §3.2), the decoder's M-RoPE (spec §4.3) and
//! the 3-axis position ids of `get_rope_index` (spec §4.4).
//!
//! Both rotaries use the rotate-half (NeoX) convention, applied with `candle_nn::rotary_emb::rope_thd` on
//! `[1, seq, heads, head_dim]` tensors with `cos`/`sin` of shape `[seq, head_dim/2]`.

use candle_core::{DType, Device, Result, Tensor};

/// `1 / theta^(2i/dim)` for i in 0..dim/2, in f32 as the reference computes it (`theta ** (arange/dim)`, then
/// the reciprocal).
pub fn inv_freq(dim: usize, theta: f64) -> Vec<f32> {
    (0..dim / 2)
        .map(|i| 1.0 / (theta as f32).powf((2 * i) as f32 / dim as f32))
        .collect()
}

/// Applies rotate-half rotary to `x: [seq, heads, dim]` with `cos`/`sin: [seq, dim/2]` (any float dtype that
/// matches `x`).
pub fn apply_rotary(x: &Tensor, cos: &Tensor, sin: &Tensor) -> Result<Tensor> {
    let x = x.unsqueeze(0)?.contiguous()?;
    candle_nn::rotary_emb::rope_thd(&x, cos, sin)?.squeeze(0)
}

/// 3-axis position ids of one sequence: `t`, `h`, `w` have the sequence's length.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PositionIds {
    pub t: Vec<i64>,
    pub h: Vec<i64>,
    pub w: Vec<i64>,
    /// `max(position) + 1 − L`: added to the cache index for every generated token (spec §4.5).
    pub rope_delta: i64,
}

impl PositionIds {
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Positions of a generated token at absolute cache index `index`: the same on all three axes.
    pub fn decode_position(&self, index: usize) -> i64 {
        index as i64 + self.rope_delta
    }
}

/// The ids that mark an image in the token sequence.
#[derive(Debug, Clone, Copy)]
pub struct VisionTokens {
    pub vision_start: u32,
    pub image: u32,
}

/// `get_rope_index` for one unpadded sequence of images and text (spec §4.4).
///
/// An image is a `vision_start` token immediately followed by an image token; its `t·h·w/merge²` image tokens are
/// contiguous from the first image token at or after the cursor. Text resumes at 1 + the image's largest
/// position, not at base + token count.
pub fn rope_index(
    input_ids: &[u32],
    grids: &[[usize; 3]],
    merge: usize,
    ids: VisionTokens,
) -> std::result::Result<PositionIds, String> {
    let n = input_ids.len();
    let (mut t, mut h, mut w) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let image_starts = input_ids
        .windows(2)
        .filter(|p| p[0] == ids.vision_start && p[1] == ids.image)
        .count();
    if image_starts != grids.len() {
        return Err(format!(
            "the prompt marks {image_starts} images (vision_start followed by an image token) but {} were given",
            grids.len()
        ));
    }
    let mut next: i64 = 0;
    let mut cursor = 0usize;
    for grid in grids {
        let Some(offset) = input_ids[cursor..].iter().position(|&x| x == ids.image) else {
            return Err("fewer image tokens than images".into());
        };
        let start = cursor + offset;
        for _ in cursor..start {
            t.push(next);
            h.push(next);
            w.push(next);
            next += 1;
        }
        let (gt, lh, lw) = (grid[0], grid[1] / merge, grid[2] / merge);
        let count = gt * lh * lw;
        if start + count > n
            || input_ids[start..start + count]
                .iter()
                .any(|&x| x != ids.image)
        {
            return Err(format!(
                "an image of grid {grid:?} needs {count} consecutive image tokens at position {start}"
            ));
        }
        // Images have second_per_grid = 0, so the temporal axis stays at `next` for every frame.
        for _tt in 0..gt {
            for y in 0..lh {
                for x in 0..lw {
                    t.push(next);
                    h.push(next + y as i64);
                    w.push(next + x as i64);
                }
            }
        }
        next += lh.max(lw) as i64;
        cursor = start + count;
    }
    for _ in cursor..n {
        t.push(next);
        h.push(next);
        w.push(next);
        next += 1;
    }
    let max = t.iter().chain(&h).chain(&w).copied().max().unwrap_or(-1);
    Ok(PositionIds {
        rope_delta: max + 1 - n as i64,
        t,
        h,
        w,
    })
}

/// 1-D positions `0..L` on all three axes (so the M-RoPE tables give 1-D RoPE), `rope_delta` 0: OpenCUA's
/// numbering, vLLM's for any checkpoint without `mrope_section`. The image tokens are still checked against the
/// grids, as [`rope_index`] checks them.
pub fn linear_positions(
    input_ids: &[u32],
    grids: &[[usize; 3]],
    merge: usize,
    image_token: u32,
) -> std::result::Result<PositionIds, String> {
    let unit = (merge * merge).max(1);
    let want: usize = grids.iter().map(|g| g[0] * g[1] * g[2] / unit).sum();
    let have = input_ids.iter().filter(|&&t| t == image_token).count();
    if have != want {
        return Err(format!(
            "the prompt has {have} image tokens but the image grids {grids:?} need {want}"
        ));
    }
    let p: Vec<i64> = (0..input_ids.len() as i64).collect();
    Ok(PositionIds {
        t: p.clone(),
        h: p.clone(),
        w: p,
        rope_delta: 0,
    })
}

/// The decoder's M-RoPE tables (spec §4.3).
#[derive(Debug, Clone)]
pub struct MRope {
    inv_freq: Vec<f32>,
    /// For each frequency index j < head_dim/2: which axis (0 = T, 1 = H, 2 = W) supplies its position.
    axis_of: Vec<usize>,
    dtype: DType,
    device: Device,
}

impl MRope {
    pub fn new(
        head_dim: usize,
        theta: f64,
        mrope_section: &[usize],
        dtype: DType,
        device: &Device,
    ) -> Self {
        let axis_of = mrope_section
            .iter()
            .enumerate()
            .flat_map(|(axis, &len)| std::iter::repeat_n(axis, len))
            .collect();
        Self {
            inv_freq: inv_freq(head_dim, theta),
            axis_of,
            dtype,
            device: device.clone(),
        }
    }

    /// `cos`, `sin` of shape `[seq, head_dim/2]`, computed in f32 and cast to the model dtype (spec §7.1).
    pub fn cos_sin(&self, t: &[i64], h: &[i64], w: &[i64]) -> Result<(Tensor, Tensor)> {
        let half = self.inv_freq.len();
        let seq = t.len();
        let mut angles = Vec::with_capacity(seq * half);
        for n in 0..seq {
            let pos = [t[n], h[n], w[n]];
            for j in 0..half {
                angles.push(pos[self.axis_of[j]] as f32 * self.inv_freq[j]);
            }
        }
        let a = Tensor::from_vec(angles, (seq, half), &self.device)?;
        Ok((
            a.cos()?.to_dtype(self.dtype)?,
            a.sin()?.to_dtype(self.dtype)?,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDS: VisionTokens = VisionTokens {
        vision_start: 1003,
        image: 1001,
    };

    #[test]
    fn worked_example_of_the_spec() {
        // 15 text tokens (the last is vision_start), a 1x20x30 image (150 tokens), 10 text tokens.
        let mut ids = vec![5u32; 14];
        ids.push(1003);
        ids.extend(std::iter::repeat_n(1001, 150));
        ids.extend(std::iter::repeat_n(7, 10));
        let p = rope_index(&ids, &[[1, 20, 30]], 2, IDS).unwrap();
        assert_eq!(p.len(), 175);
        assert_eq!(p.rope_delta, 40 - 175);
        assert_eq!(p.t[15], 15);
        assert_eq!(p.h[15..165].iter().max(), Some(&24));
        assert_eq!(p.w[15..165].iter().max(), Some(&29));
        assert_eq!(&p.t[165..], &(30..40).collect::<Vec<i64>>()[..]);
        assert_eq!(p.decode_position(175), 40);
    }

    #[test]
    fn mismatched_image_counts_are_errors() {
        let ids = [1u32, 1003, 1001, 1001, 2];
        assert!(rope_index(&ids, &[], 2, IDS).is_err());
        assert!(rope_index(&ids, &[[1, 4, 4]], 2, IDS).is_err());
        assert!(rope_index(&ids, &[[1, 2, 4]], 2, IDS).is_ok());
    }

    #[test]
    fn linear_positions_number_every_token_and_check_the_images() {
        let mut ids = vec![5u32, 6, 7];
        ids.extend(std::iter::repeat_n(1001, 6)); // a 1x4x6 grid: 6 merged tokens
        ids.push(8);
        let p = linear_positions(&ids, &[[1, 4, 6]], 2, 1001).unwrap();
        assert_eq!(p.t, (0..10).collect::<Vec<i64>>());
        assert_eq!((p.h.clone(), p.w.clone()), (p.t.clone(), p.t.clone()));
        assert_eq!(p.rope_delta, 0);
        assert_eq!(p.decode_position(10), 10);
        assert!(linear_positions(&ids, &[[1, 4, 4]], 2, 1001).is_err());
        assert!(linear_positions(&ids, &[], 2, 1001).is_err());
    }

    #[test]
    fn text_only_is_plain_positions() {
        let p = rope_index(&[1, 2, 3], &[], 2, IDS).unwrap();
        assert_eq!(p.t, vec![0, 1, 2]);
        assert_eq!(p.rope_delta, 0);
    }
}
