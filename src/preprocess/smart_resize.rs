//! `smart_resize`: the target size of an image, a multiple of the resize factor within a pixel budget
//! (spec §1.3, transformers ≥ 4.53).

use crate::error::{Error, Result};

/// The largest accepted ratio between the long and the short side (strictly greater is refused).
pub const MAX_ASPECT_RATIO: f64 = 200.0;

/// Returns `(height, width)` of the resized image, both multiples of `factor`.
///
/// Follows the reference operation for operation: Python's `round` (half to even), `h / beta / factor` in that
/// order, and the `max(factor, …)` clamp when shrinking.
pub fn smart_resize(
    height: usize,
    width: usize,
    factor: usize,
    min_pixels: usize,
    max_pixels: usize,
) -> Result<(usize, usize)> {
    if height == 0 || width == 0 {
        return Err(Error::Image(format!(
            "image has no pixels ({width}x{height})"
        )));
    }
    let most = crate::model::config::bounds::PIXELS;
    if min_pixels > max_pixels || max_pixels > most || min_pixels == 0 {
        return Err(Error::Input(format!(
            "min_pixels {min_pixels} and max_pixels {max_pixels}: both must be from 1 to {most}, min_pixels \
             at most max_pixels"
        )));
    }
    let (h, w, f) = (height as f64, width as f64, factor as f64);
    let ratio = h.max(w) / h.min(w);
    if ratio > MAX_ASPECT_RATIO {
        return Err(Error::Image(format!(
            "absolute aspect ratio must be at most {MAX_ASPECT_RATIO}, got {ratio:.1} ({width}x{height}); \
             crop the image to a less extreme shape"
        )));
    }
    let mut hb = ((h / f).round_ties_even() * f) as usize;
    let mut wb = ((w / f).round_ties_even() * f) as usize;
    if hb * wb > max_pixels {
        let beta = ((h * w) / max_pixels as f64).sqrt();
        hb = factor.max(((h / beta / f).floor() * f) as usize);
        wb = factor.max(((w / beta / f).floor() * f) as usize);
    } else if hb * wb < min_pixels {
        let beta = (min_pixels as f64 / (h * w)).sqrt();
        hb = ((h * beta / f).ceil() * f) as usize;
        wb = ((w * beta / f).ceil() * f) as usize;
    }
    Ok((hb, wb))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table of spec §1.3 (transformers 4.57.6), for both pixel budgets.
    #[test]
    fn matches_the_reference_table() {
        let cases = [
            ((70, 500), (56, 504), (56, 504)),
            ((42, 42), (56, 56), (56, 56)),
            ((283, 411), (280, 420), (280, 420)),
            ((480, 640), (476, 644), (476, 644)),
            ((1080, 1920), (1092, 1932), (728, 1316)),
            ((4000, 3000), (4004, 2996), (1148, 840)),
            ((1000, 1000), (1008, 1008), (980, 980)),
            ((10, 10), (56, 56), (56, 56)),
            ((20, 30), (56, 84), (56, 84)),
            ((56, 11200), (56, 11200), (56, 11200)),
        ];
        for ((h, w), big, small) in cases {
            assert_eq!(
                smart_resize(h, w, 28, 3136, 12_845_056).unwrap(),
                big,
                "{h}x{w} max 12845056"
            );
            assert_eq!(
                smart_resize(h, w, 28, 3136, 1_003_520).unwrap(),
                small,
                "{h}x{w} max 1003520"
            );
        }
    }

    #[test]
    fn refuses_extreme_aspect_ratios() {
        for (h, w) in [(3, 700), (100, 20_001)] {
            let e = smart_resize(h, w, 28, 3136, 12_845_056).unwrap_err();
            assert!(e.to_string().contains("aspect ratio"), "{e}");
        }
        assert!(smart_resize(0, 10, 28, 3136, 12_845_056).is_err());
    }

    #[test]
    fn results_are_multiples_of_the_factor_within_budget() {
        for h in (1..3000).step_by(97) {
            for w in (1..3000).step_by(89) {
                if let Ok((a, b)) = smart_resize(h, w, 28, 3136, 1_003_520) {
                    assert!(a % 28 == 0 && b % 28 == 0 && a >= 28 && b >= 28);
                    assert!(a * b <= 1_003_520, "{h}x{w} -> {a}x{b}");
                }
            }
        }
    }
}
