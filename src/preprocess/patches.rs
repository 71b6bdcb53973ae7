//! Rescale, normalise and flatten an image into merge-ordered patch rows (spec §1.5, §1.6).

use super::resize::RgbImage;
use rayon::prelude::*;

/// Maps a (channel, u8) pair to its normalised f32 value. Exact by construction: the reference computes
/// `((u · (1/255)) as f64 → f32 − mean) / std` per element, a pure function of the byte, so a table is exact.
#[derive(Debug, Clone)]
pub struct Normalizer {
    table: [[f32; 256]; 3],
}

impl Normalizer {
    pub fn new(mean: [f32; 3], std: [f32; 3]) -> Self {
        let mut table = [[0f32; 256]; 3];
        for (c, row) in table.iter_mut().enumerate() {
            for (u, v) in row.iter_mut().enumerate() {
                let x = (u as f64 * (1.0 / 255.0)) as f32;
                *v = (x - mean[c]) / std[c];
            }
        }
        Self { table }
    }
    #[inline]
    pub fn get(&self, channel: usize, value: u8) -> f32 {
        self.table[channel][value as usize]
    }
}

/// Flattens an RGB image whose sides are multiples of `patch·merge` into `[gh·gw, 3·T·P·P]` rows.
///
/// Row `r = ((bh·(gw/M) + bw)·M + mh)·M + mw` and column `c = ((ch·T + tt)·P + py)·P + px` (the reference's
/// permutation (0,3,6,4,7,2,1,5,8)); a still image is repeated over the T temporal slots.
pub fn patchify(
    img: &RgbImage,
    patch: usize,
    merge: usize,
    temporal: usize,
    norm: &Normalizer,
) -> Vec<f32> {
    let (gh, gw) = (img.height / patch, img.width / patch);
    let (lh, lw) = (gh / merge, gw / merge);
    let row_len = 3 * temporal * patch * patch;
    let mut out = vec![0f32; gh * gw * row_len];
    out.par_chunks_mut(row_len)
        .enumerate()
        .for_each(|(r, row)| {
            let mw = r % merge;
            let mh = (r / merge) % merge;
            let bw = (r / (merge * merge)) % lw;
            let bh = r / (merge * merge * lw);
            debug_assert!(bh < lh);
            let y0 = (bh * merge + mh) * patch;
            let x0 = (bw * merge + mw) * patch;
            for ch in 0..3 {
                for py in 0..patch {
                    let src = &img.data[((y0 + py) * img.width + x0) * 3..];
                    for px in 0..patch {
                        let v = norm.get(ch, src[px * 3 + ch]);
                        for tt in 0..temporal {
                            row[((ch * temporal + tt) * patch + py) * patch + px] = v;
                        }
                    }
                }
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_follow_merge_order() {
        // 56x28 image (grid 2x4): pixel value encodes the patch it belongs to.
        let (w, h) = (56, 28);
        let mut data = vec![0u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                let patch_id = (y / 14) * 4 + x / 14;
                data[(y * w + x) * 3] = patch_id as u8;
            }
        }
        let img = RgbImage {
            width: w,
            height: h,
            data,
        };
        let n = Normalizer::new([0.0; 3], [1.0; 3]);
        let rows = patchify(&img, 14, 2, 2, &n);
        let row_len = 1176;
        // Merge block (0,0) holds patches (0,0),(0,1),(1,0),(1,1) = ids 0,1,4,5; block (0,1) holds 2,3,6,7.
        let first: Vec<u8> = (0..8)
            .map(|r| (rows[r * row_len] * 255.0).round() as u8)
            .collect();
        assert_eq!(first, vec![0, 1, 4, 5, 2, 3, 6, 7]);
        // Temporal copies are identical: column (ch 0, tt 1) equals (ch 0, tt 0).
        assert_eq!(rows[196], rows[0]);
    }
}
