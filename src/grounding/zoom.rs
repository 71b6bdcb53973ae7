//! Zoom-in refinement (test-time scaling for grounding, docs/zoom.md): ground on the whole screenshot, crop a
//! window around the point, ground the same instruction on the crop (which the model sees at a higher
//! effective resolution), map the answer back to the screenshot's pixels, and again.
//!
//! The geometry is ZoomClick's iterative narrowing (Princeton-AI2-Lab/ZoomClick, commit
//! 6a0c3633eb6985a21d99c94400bc64fe54ac5221, `grounding/eval_sspro_zoomclick.py`: `crop_center_px`,
//! `PrezoomIterativeNarrowingRunner`) with its published parameters (`scripts/run_zoomclick_*.slurm`): each
//! window is half the current view's side (`in_ratio 0.5`) but at least 768 pixels (`in_min_crop 768`), no
//! larger than the view, centred on the point and clipped at the screenshot's edges (`center_mode clip`; the
//! code's default `shift` keeps the size and slides inside instead). Narrowing stops when the window cannot
//! shrink. Their pre-zoom over 2×2 patches is not done. ZoomClick's `in_depth` counts model calls; gta1's
//! `depth` counts zoom steps after the first call (`in_depth 3` = `depth 2`). `tests/zoom.rs` checks the boxes
//! and points against values their code computed (tests/fixtures/zoom/).
//!
//! Gating (UI-Zoomer's idea, with gta1's own confidence): with `below_confidence`, a step whose confidence
//! reaches it ends the walk, so an easy target costs one call.

use super::coords::MappedPoint;
use crate::preprocess::Size;

/// How the window is kept inside the screenshot.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    Default,
    schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum CenterMode {
    /// Centred on the point, cut at the edges (smaller near them): ZoomClick's published runs.
    #[default]
    Clip,
    /// The full window size, slid to stay inside.
    Shift,
}

/// `zoom` of a request (`/v1/ground`, `--zoom`, the MCP tool).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ZoomOptions {
    /// Zoom steps after the call on the whole screenshot (0: none).
    pub depth: usize,
    /// Stop as soon as a step's confidence reaches this (none: always `depth` steps, unless a step fails or
    /// the window cannot shrink).
    pub below_confidence: Option<f64>,
    /// The window's side as a fraction of the view's.
    pub shrink: f64,
    /// The smallest window side in pixels (a view smaller than this is not cut further).
    pub min_crop: usize,
    pub center: CenterMode,
    /// ZoomClick's pre-zoom at step 0: also ground on the four quarters of the screenshot and keep a
    /// quarter's point when it lies within [`PREZOOM_PX`] pixels of the direct one (five calls at step 0).
    pub prezoom: bool,
}

/// ZoomClick's `prezoom_px_thresh` (their published runs: 50).
pub const PREZOOM_PX: f64 = 50.0;

/// ZoomClick's 2×2 patches (`generate_patches(2)`), normalised to the screenshot.
pub const PATCHES: [(f64, f64, f64, f64); 4] = [
    (0.0, 0.0, 0.5, 0.5),
    (0.5, 0.0, 1.0, 0.5),
    (0.0, 0.5, 0.5, 1.0),
    (0.5, 0.5, 1.0, 1.0),
];

/// A patch's crop in the screenshot's pixels, as their `image.crop((int(x1 * W), …))` cuts it.
pub fn patch_box(original: Size, k: usize) -> CropBox {
    let (x1, y1, x2, y2) = PATCHES[k];
    let (w, h) = (original.width as f64, original.height as f64);
    CropBox {
        x1: (x1 * w) as usize,
        y1: (y1 * h) as usize,
        x2: (x2 * w) as usize,
        y2: (y2 * h) as usize,
    }
}

/// What the pre-zoom chose.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Prezoom {
    /// `direct`, `patch_1` … `patch_4` (a quarter within the threshold), or `fallback_center`.
    pub chosen: String,
    /// The quarter chosen (0-based), when one was.
    #[serde(skip)]
    pub patch: Option<usize>,
    /// The point in the screenshot's pixels.
    pub x: f64,
    pub y: f64,
    /// Each quarter's point in the screenshot's pixels (its centre when it answered none).
    pub patches: Vec<[f64; 2]>,
    /// The nearest quarter's distance from the direct point, in pixels.
    pub min_distance: Option<f64>,
}

/// ZoomClick's `prezoom_first_iteration_distance`: `direct` is the whole-screenshot point and `patches` each
/// quarter's point, both in their own view's pixels (None: no point); the choice in the screenshot's pixels.
pub fn prezoom(
    original: Size,
    direct: Option<(f64, f64)>,
    patches: &[Option<(f64, f64)>],
) -> Prezoom {
    let (w, h) = (original.width as f64, original.height as f64);
    let norm: Vec<(f64, f64)> = patches
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let (x1, y1, x2, y2) = PATCHES[k];
            let b = patch_box(original, k).size();
            match p {
                // Their backends answer normalised to the image they are shown: the patch crop.
                Some((px, py)) => (
                    x1 + px / b.width as f64 * (x2 - x1),
                    y1 + py / b.height as f64 * (y2 - y1),
                ),
                None => ((x1 + x2) / 2.0, (y1 + y2) / 2.0),
            }
        })
        .collect();
    let points: Vec<[f64; 2]> = norm.iter().map(|(x, y)| [x * w, y * h]).collect();
    // The quarter chosen, the point (normalised) and the nearest quarter's distance.
    let (patch, point, min_distance) = match direct {
        Some((dx, dy)) => {
            let d = (dx / w, dy / h);
            let best = norm
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    (
                        k,
                        (((p.0 - d.0) * w).powi(2) + ((p.1 - d.1) * h).powi(2)).sqrt(),
                    )
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match best {
                Some((k, dist)) if dist < PREZOOM_PX => (Some(k), norm[k], Some(dist)),
                Some((_, dist)) => (None, d, Some(dist)),
                None => (None, d, None),
            }
        }
        None if !norm.is_empty() => (Some(0), norm[0], None),
        None => (None, (0.5, 0.5), None),
    };
    let chosen = match (patch, direct) {
        (Some(k), _) => format!("patch_{}", k + 1),
        (None, Some(_)) => "direct".to_string(),
        (None, None) => "fallback_center".to_string(),
    };
    Prezoom {
        chosen,
        patch,
        x: point.0 * w,
        y: point.1 * h,
        patches: points,
        min_distance,
    }
}

/// Most zoom steps one request may ask for (each is a model call).
pub const MAX_DEPTH: usize = 8;

impl Default for ZoomOptions {
    fn default() -> Self {
        ZoomOptions {
            depth: 0,
            below_confidence: None,
            shrink: 0.5,
            min_crop: 768,
            center: CenterMode::Clip,
            prezoom: false,
        }
    }
}

impl ZoomOptions {
    /// Checks a request's values: what is wrong and the accepted range.
    pub fn validate(&self) -> Result<(), String> {
        if self.depth > MAX_DEPTH {
            return Err(format!(
                "zoom.depth is {}: at most {MAX_DEPTH} steps",
                self.depth
            ));
        }
        if let Some(c) = self.below_confidence {
            if !(c.is_finite() && (0.0..=1.0).contains(&c)) {
                return Err(format!(
                    "zoom.below_confidence is {c}: give a number from 0 to 1"
                ));
            }
        }
        if !(self.shrink.is_finite() && self.shrink > 0.0 && self.shrink < 1.0) {
            return Err(format!(
                "zoom.shrink is {}: give a fraction between 0 and 1 (ZoomClick: 0.5)",
                self.shrink
            ));
        }
        if !(28..=1 << 16).contains(&self.min_crop) {
            return Err(format!(
                "zoom.min_crop is {}: give 28 to 65536 pixels (ZoomClick: 768)",
                self.min_crop
            ));
        }
        Ok(())
    }
}

/// A rectangle of the screenshot in its own pixels: `x1..x2` × `y1..y2` (ends exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CropBox {
    pub x1: usize,
    pub y1: usize,
    pub x2: usize,
    pub y2: usize,
}

impl CropBox {
    pub fn whole(s: Size) -> Self {
        CropBox {
            x1: 0,
            y1: 0,
            x2: s.width,
            y2: s.height,
        }
    }
    pub fn size(&self) -> Size {
        Size {
            width: self.x2 - self.x1,
            height: self.y2 - self.y1,
        }
    }
}

/// Python's `round` (half to even), as ZoomClick's `int(round(…))`.
fn round(v: f64) -> i64 {
    v.round_ties_even() as i64
}

/// The next window inside a view of `view` pixels for a point at `(px, py)` pixels of that view
/// (ZoomClick's target size and `crop_center_px`), in the view's pixels; None when it cannot shrink.
pub fn next_window(view: Size, (px, py): (f64, f64), o: &ZoomOptions) -> Option<CropBox> {
    let (w, h) = (view.width as i64, view.height as i64);
    let side = |len: i64| (round(len as f64 * o.shrink).max(o.min_crop as i64)).min(len);
    let (tw, th) = (side(w), side(h));
    if tw == w && th == h {
        return None;
    }
    // ZoomClick rounds the normalised point times the size; (px / w) * w is px up to the last bit.
    let (cx, cy) = (
        round(px / w as f64 * w as f64),
        round(py / h as f64 * h as f64),
    );
    let tw = tw.clamp(1, w);
    let th = th.clamp(1, h);
    let mut x1 = round(cx as f64 - tw as f64 / 2.0);
    let mut y1 = round(cy as f64 - th as f64 / 2.0);
    let mut x2 = x1 + tw;
    let mut y2 = y1 + th;
    match o.center {
        CenterMode::Clip => {
            let (mut ix1, mut iy1) = (x1.max(0), y1.max(0));
            let (mut ix2, mut iy2) = (x2.min(w), y2.min(h));
            if ix2 <= ix1 {
                ix1 = cx.clamp(0, w - 1);
                ix2 = (ix1 + 1).min(w);
            }
            if iy2 <= iy1 {
                iy1 = cy.clamp(0, h - 1);
                iy2 = (iy1 + 1).min(h);
            }
            (x1, y1, x2, y2) = (ix1, iy1, ix2, iy2);
        }
        CenterMode::Shift => {
            if x1 < 0 {
                x2 -= x1;
                x1 = 0;
            }
            if y1 < 0 {
                y2 -= y1;
                y1 = 0;
            }
            if x2 > w {
                x1 = (x1 - (x2 - w)).max(0);
                x2 = w;
            }
            if y2 > h {
                y1 = (y1 - (y2 - h)).max(0);
                y2 = h;
            }
            if x2 <= x1 {
                x2 = (x1 + 1).min(w);
            }
            if y2 <= y1 {
                y2 = (y1 + 1).min(h);
            }
        }
    }
    Some(CropBox {
        x1: x1 as usize,
        y1: y1 as usize,
        x2: x2 as usize,
        y2: y2 as usize,
    })
}

/// The walk's state: the current view (a box of the screenshot) and the steps so far.
#[derive(Debug, Clone)]
pub struct Walk {
    pub options: ZoomOptions,
    pub view: CropBox,
    pub steps: Vec<ZoomStep>,
    /// Why the walk ended (set once it has).
    pub stopped: Option<String>,
}

/// One model call of the walk (also read back from a gta1 endpoint's `/v1/ground` answer).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ZoomStep {
    /// The part of the screenshot the model saw, in the screenshot's pixels.
    #[serde(rename = "box")]
    pub crop: CropBox,
    /// The size the crop was resized to (the size the step's prompt states).
    pub resized: Size,
    /// The point in the screenshot's pixels.
    pub x: f64,
    pub y: f64,
    pub confidence: Option<f64>,
    /// The model's answer at this step.
    pub raw: String,
    pub time_ms: f64,
}

impl ZoomStep {
    /// The step's point in the screenshot's pixels and in the resized image of the first call.
    pub fn mapped(&self, original: Size, resized: Size) -> super::coords::MappedPoint {
        use super::coords::Point;
        MappedPoint {
            native: Point {
                x: self.x,
                y: self.y,
            },
            resized: Point {
                x: self.x * resized.width as f64 / original.width as f64,
                y: self.y * resized.height as f64 / original.height as f64,
            },
        }
    }
}

/// What a step's model call gave: the point in the view's own pixels, unclamped (None: no point).
pub struct StepAnswer {
    pub point: Option<(f64, f64)>,
    pub resized: Size,
    pub confidence: Option<f64>,
    pub raw: String,
    pub time_ms: f64,
}

impl Walk {
    pub fn new(original: Size, options: ZoomOptions) -> Self {
        Walk {
            options,
            view: CropBox::whole(original),
            steps: Vec::new(),
            stopped: None,
        }
    }

    /// Takes the answer for the current view; returns the next view to ground on, or None when the walk has
    /// ended (`stopped` says why). A step without a point, with one outside the view or not finite, ends the
    /// walk at the last good step.
    pub fn advance(&mut self, a: StepAnswer) -> Option<CropBox> {
        let k = self.steps.len();
        let size = self.view.size();
        let Some((px, py)) = a.point else {
            self.stopped = Some(format!(
                "step {k}: the answer contains no point ({:?}); the last good point is kept",
                a.raw.chars().take(100).collect::<String>()
            ));
            return None;
        };
        if !(px.is_finite() && py.is_finite()) {
            self.stopped = Some(format!(
                "step {k}: the point is not finite; the last good point is kept"
            ));
            return None;
        }
        let inside =
            (0.0..=size.width as f64).contains(&px) && (0.0..=size.height as f64).contains(&py);
        if !inside {
            self.stopped = Some(format!(
                "step {k}: the answer ({px:.1}, {py:.1}) is outside the {}x{} crop; the last good point is kept",
                size.width, size.height
            ));
            return None;
        }
        self.steps.push(ZoomStep {
            crop: self.view,
            resized: a.resized,
            x: self.view.x1 as f64 + px,
            y: self.view.y1 as f64 + py,
            confidence: a.confidence,
            raw: a.raw,
            time_ms: a.time_ms,
        });
        if k >= self.options.depth {
            self.stopped = Some(format!("reached depth {}", self.options.depth));
            return None;
        }
        if let (Some(c), Some(min)) = (a.confidence, self.options.below_confidence) {
            if c >= min {
                self.stopped = Some(format!(
                    "step {k}: confidence {c:.3} reached {min} (zoom.below_confidence)"
                ));
                return None;
            }
        }
        let Some(w) = next_window(size, (px, py), &self.options) else {
            self.stopped = Some(format!(
                "step {k}: the {}x{} view cannot shrink further (zoom.min_crop {})",
                size.width, size.height, self.options.min_crop
            ));
            return None;
        };
        self.view = CropBox {
            x1: self.view.x1 + w.x1,
            y1: self.view.y1 + w.y1,
            x2: self.view.x1 + w.x2,
            y2: self.view.y1 + w.y2,
        };
        Some(self.view)
    }

    /// The last good step (None when even the first call gave no point).
    pub fn last(&self) -> Option<&ZoomStep> {
        self.steps.last()
    }
}

/// The part of a decoded screenshot in `b`, as PNG bytes (lossless: the model sees exactly those pixels).
pub fn crop_png(rgb: &crate::preprocess::RgbImage, b: CropBox) -> crate::Result<Vec<u8>> {
    let s = b.size();
    let mut data = Vec::with_capacity(s.width * s.height * 3);
    for y in b.y1..b.y2 {
        let row = (y * rgb.width + b.x1) * 3;
        data.extend_from_slice(&rgb.data[row..row + s.width * 3]);
    }
    let mut out = Vec::new();
    use image::ImageEncoder as _;
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::NoFilter,
    )
    .write_image(
        &data,
        s.width as u32,
        s.height as u32,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| crate::Error::Image(format!("cannot encode the zoom crop: {e}")))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn size(width: usize, height: usize) -> Size {
        Size { width, height }
    }

    #[test]
    fn windows_halve_down_to_the_minimum_and_clip_at_the_edges() {
        let o = ZoomOptions::default();
        // 3840×2160, point in the middle: 1920×1080 around it.
        let b = next_window(size(3840, 2160), (1920.0, 1080.0), &o).unwrap();
        assert_eq!((b.x1, b.y1, b.x2, b.y2), (960, 540, 2880, 1620));
        // At the top-left corner the window is cut to the screenshot.
        let b = next_window(size(3840, 2160), (10.0, 5.0), &o).unwrap();
        assert_eq!((b.x1, b.y1, b.x2, b.y2), (0, 0, 970, 545));
        // Shift keeps the size.
        let s = ZoomOptions {
            center: CenterMode::Shift,
            ..o
        };
        let b = next_window(size(3840, 2160), (10.0, 5.0), &s).unwrap();
        assert_eq!((b.x1, b.y1, b.x2, b.y2), (0, 0, 1920, 1080));
        // A 1000×700 view: the width goes to 768, the height stays (min(768, 700)).
        let b = next_window(size(1000, 700), (500.0, 350.0), &o).unwrap();
        assert_eq!(b.size(), size(768, 700));
        // A view at the minimum cannot shrink.
        assert!(next_window(size(768, 700), (10.0, 10.0), &o).is_none());
    }

    #[test]
    fn a_walk_maps_back_and_stops_where_it_should() {
        let o = ZoomOptions {
            depth: 2,
            ..Default::default()
        };
        let mut w = Walk::new(size(3840, 2160), o);
        let answer = |x: f64, y: f64, c: f64| StepAnswer {
            point: Some((x, y)),
            resized: size(100, 100),
            confidence: Some(c),
            raw: String::new(),
            time_ms: 1.0,
        };
        let v = w.advance(answer(1920.0, 1080.0, 0.5)).unwrap();
        assert_eq!((v.x1, v.y1), (960, 540));
        // 100 px into the crop is 1060 of the screenshot.
        let v = w.advance(answer(100.0, 50.0, 0.5)).unwrap();
        assert_eq!(w.steps[1].x, 1060.0);
        assert_eq!(w.steps[1].y, 590.0);
        // Near the view's corner the next window is clipped: 960×768 wanted, 580×434 inside.
        assert_eq!(v.size(), size(580, 434));
        assert!(w.advance(answer(10.0, 10.0, 0.5)).is_none());
        assert_eq!(w.steps.len(), 3);
        assert!(w.stopped.as_deref().unwrap().contains("depth 2"));

        // Confident at the first step: one call.
        let g = ZoomOptions {
            depth: 3,
            below_confidence: Some(0.9),
            ..Default::default()
        };
        let mut w = Walk::new(size(3840, 2160), g);
        assert!(w.advance(answer(5.0, 5.0, 0.95)).is_none());
        assert_eq!(w.steps.len(), 1);
        assert!(w.stopped.as_deref().unwrap().contains("below_confidence"));

        // Outside the crop, not finite, no point: the last good point stays.
        for bad in [Some((5000.0, 10.0)), Some((f64::NAN, 1.0)), None] {
            let mut w = Walk::new(
                size(3840, 2160),
                ZoomOptions {
                    depth: 3,
                    ..Default::default()
                },
            );
            w.advance(answer(1920.0, 1080.0, 0.2)).unwrap();
            let r = w.advance(StepAnswer {
                point: bad,
                ..answer(0.0, 0.0, 0.1)
            });
            assert!(r.is_none());
            assert_eq!(w.steps.len(), 1);
            assert_eq!(w.last().unwrap().x, 1920.0);
            assert!(
                w.stopped.as_deref().unwrap().starts_with("step 1"),
                "{:?}",
                w.stopped
            );
        }
    }

    #[test]
    fn requests_out_of_range_are_refused() {
        let ok = ZoomOptions {
            depth: 3,
            below_confidence: Some(0.8),
            ..Default::default()
        };
        assert!(ok.validate().is_ok());
        assert!(ZoomOptions { depth: 99, ..ok }.validate().is_err());
        assert!(ZoomOptions {
            below_confidence: Some(1.5),
            ..ok
        }
        .validate()
        .is_err());
        assert!(ZoomOptions { shrink: 1.0, ..ok }.validate().is_err());
        assert!(ZoomOptions { min_crop: 0, ..ok }.validate().is_err());
    }
}
