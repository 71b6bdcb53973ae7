//! Pillow-exact bicubic resize of 8-bit RGB images (spec §1.4: Pillow ≤ 12 `Resample.c`).
//!
//! No maintained crate reproduces Pillow's fixed-point arithmetic bit for bit (22-bit coefficients, an 8-bit
//! image between the two passes, horizontal pass first), and the model was trained on exactly these pixels, so
//! this is implemented here and checked byte for byte against Pillow in the parity tests.

use rayon::prelude::*;

/// Bits of the fixed-point coefficients: 32 − 8 − 2 (Pillow's `PRECISION_BITS`).
const PRECISION_BITS: u32 = 22;

/// An 8-bit RGB image, rows packed, 3 bytes per pixel.
#[derive(Clone, PartialEq, Eq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<u8>,
}

impl std::fmt::Debug for RgbImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RgbImage({}x{})", self.width, self.height)
    }
}

/// Keys cubic convolution with a = −0.5 (Pillow's `bicubic_filter`).
fn bicubic(x: f64) -> f64 {
    const A: f64 = -0.5;
    let x = x.abs();
    if x < 1.0 {
        ((A + 2.0) * x - (A + 3.0)) * x * x + 1.0
    } else if x < 2.0 {
        (((x - 5.0) * x + 8.0) * x - 4.0) * A
    } else {
        0.0
    }
}

/// Per output sample: the first input index and its fixed-point weights.
struct Taps {
    starts: Vec<usize>,
    /// `ksize` weights per output sample (zero-padded).
    weights: Vec<i32>,
    ksize: usize,
}

/// Pillow's `precompute_coeffs` followed by `normalize_coeffs_8bpc`.
fn taps(in_size: usize, out_size: usize) -> Taps {
    let scale = in_size as f64 / out_size as f64;
    let filterscale = scale.max(1.0);
    let support = 2.0 * filterscale;
    let ksize = support.ceil() as usize * 2 + 1;
    let ss = 1.0 / filterscale;
    let mut starts = Vec::with_capacity(out_size);
    let mut weights = vec![0i32; out_size * ksize];
    let mut w = vec![0f64; ksize];
    for i in 0..out_size {
        let center = (i as f64 + 0.5) * scale;
        // C casts truncate toward zero; the operands here are ≥ −support, so truncation matters near 0.
        let lo = ((center - support + 0.5) as i64).max(0) as usize;
        let hi = ((center + support + 0.5) as i64).min(in_size as i64) as usize;
        let n = hi - lo;
        let mut sum = 0.0;
        for (j, wj) in w.iter_mut().enumerate().take(n) {
            *wj = bicubic((j as f64 + lo as f64 - center + 0.5) * ss);
            sum += *wj;
        }
        let k = &mut weights[i * ksize..(i + 1) * ksize];
        for j in 0..n {
            let v = if sum != 0.0 { w[j] / sum } else { w[j] };
            let scaled = v * (1u32 << PRECISION_BITS) as f64;
            k[j] = if v < 0.0 {
                (scaled - 0.5) as i32
            } else {
                (scaled + 0.5) as i32
            };
        }
        starts.push(lo);
    }
    Taps {
        starts,
        weights,
        ksize,
    }
}

#[inline]
fn clip8(acc: i32) -> u8 {
    (acc >> PRECISION_BITS).clamp(0, 255) as u8
}

const HALF: i32 = 1 << (PRECISION_BITS - 1);

fn resize_horizontal(src: &RgbImage, out_w: usize) -> RgbImage {
    let t = taps(src.width, out_w);
    let mut data = vec![0u8; out_w * src.height * 3];
    data.par_chunks_mut(out_w * 3)
        .enumerate()
        .for_each(|(y, out_row)| {
            let row = &src.data[y * src.width * 3..(y + 1) * src.width * 3];
            for (x, px) in out_row.chunks_exact_mut(3).enumerate() {
                let k = &t.weights[x * t.ksize..(x + 1) * t.ksize];
                let lo = t.starts[x];
                let n = (src.width - lo).min(t.ksize);
                let (mut r, mut g, mut b) = (HALF, HALF, HALF);
                for (j, &kj) in k.iter().enumerate().take(n) {
                    let p = (lo + j) * 3;
                    r += row[p] as i32 * kj;
                    g += row[p + 1] as i32 * kj;
                    b += row[p + 2] as i32 * kj;
                }
                px[0] = clip8(r);
                px[1] = clip8(g);
                px[2] = clip8(b);
            }
        });
    RgbImage {
        width: out_w,
        height: src.height,
        data,
    }
}

fn resize_vertical(src: &RgbImage, out_h: usize) -> RgbImage {
    let t = taps(src.height, out_h);
    let stride = src.width * 3;
    let mut data = vec![0u8; stride * out_h];
    data.par_chunks_mut(stride).enumerate().for_each_init(
        || vec![0i32; stride],
        |acc, (y, out_row)| {
            acc.fill(HALF);
            let k = &t.weights[y * t.ksize..(y + 1) * t.ksize];
            let lo = t.starts[y];
            let n = (src.height - lo).min(t.ksize);
            for (j, &kj) in k.iter().enumerate().take(n) {
                let row = &src.data[(lo + j) * stride..(lo + j + 1) * stride];
                for (a, &p) in acc.iter_mut().zip(row) {
                    *a += p as i32 * kj;
                }
            }
            for (o, &a) in out_row.iter_mut().zip(acc.iter()) {
                *o = clip8(a);
            }
        },
    );
    RgbImage {
        width: src.width,
        height: out_h,
        data,
    }
}

/// `Image.resize((width, height), BICUBIC)`: horizontal pass, then vertical, each skipped when its size is
/// unchanged; an unchanged size returns a copy.
pub fn resize_bicubic(src: &RgbImage, width: usize, height: usize) -> RgbImage {
    let mut img = if width != src.width {
        resize_horizontal(src, width)
    } else {
        src.clone()
    };
    if height != img.height {
        img = resize_vertical(&img, height);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one_in_fixed_point() {
        for (i, o) in [(10, 7), (7, 10), (1920, 1932), (2560, 1316), (3, 56)] {
            let t = taps(i, o);
            for x in 0..o {
                let s: i64 = t.weights[x * t.ksize..(x + 1) * t.ksize]
                    .iter()
                    .map(|&k| k as i64)
                    .sum();
                assert!(
                    (s - (1 << PRECISION_BITS)).abs() <= t.ksize as i64,
                    "{i}->{o} at {x}: {s}"
                );
            }
        }
    }

    #[test]
    fn constant_image_stays_constant() {
        let src = RgbImage {
            width: 37,
            height: 23,
            data: [10u8, 200, 77].repeat(37 * 23),
        };
        let out = resize_bicubic(&src, 56, 28);
        assert_eq!((out.width, out.height), (56, 28));
        assert!(out.data.chunks(3).all(|p| p == [10, 200, 77]));
    }

    #[test]
    fn same_size_is_a_copy() {
        let src = RgbImage {
            width: 3,
            height: 2,
            data: (0..18).collect(),
        };
        assert_eq!(resize_bicubic(&src, 3, 2), src);
    }
}
