//! Screenshot bytes → `pixel_values [N, 1176]` and `image_grid_thw`, exactly as the transformers slow (PIL)
//! image processor computes them (spec §1).

mod decode;
mod patches;
mod resize;
mod smart_resize;

pub use decode::{decode_rgb, image_size};
pub use patches::{patchify, Normalizer};
pub use resize::{resize_bicubic, RgbImage};
pub use smart_resize::{smart_resize, MAX_ASPECT_RATIO};

use crate::error::Result;
use crate::model::config::PreprocessorConfig;
use image::DynamicImage;

/// Default cap on decoded pixels (a decompression-bomb guard): 100 megapixels.
pub const DEFAULT_MAX_DECODED_PIXELS: u64 = 100_000_000;

/// One preprocessed image: what the vision tower consumes plus the sizes needed to map coordinates back.
#[derive(Debug, Clone)]
pub struct ImageInput {
    /// Row-major `[grid_t·grid_h·grid_w, patch_dim]`, rows in merge order (spec §1.6).
    pub pixel_values: Vec<f32>,
    /// `[grid_t, grid_h, grid_w]` in patches.
    pub grid_thw: [usize; 3],
    /// The image the model saw (after smart_resize).
    pub resized: RgbImage,
    /// Native size `(width, height)`.
    pub original_size: (usize, usize),
}

impl ImageInput {
    /// Number of LLM tokens (`<|image_pad|>`) the image expands to: t·h·w / merge².
    pub fn num_tokens(&self, merge_size: usize) -> usize {
        self.grid_thw.iter().product::<usize>() / (merge_size * merge_size)
    }
    pub fn resized_size(&self) -> (usize, usize) {
        (self.resized.width, self.resized.height)
    }
}

/// Width and height in pixels (the one size type of the crate: no (w, h) / (h, w) tuples in interfaces).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Size {
    pub width: usize,
    pub height: usize,
}

/// transformers' `convert_to_rgb` (5.x, PIL path): images with transparency are composited onto white with
/// Pillow's `alpha_composite`; others are converted with `convert("RGB")` (grey replicated). Note: spec §1.2
/// describes 4.57, which dropped alpha without compositing; 5.x and Qwen's `qwen_vl_utils` composite.
///
/// 16-bit inputs follow Pillow's readers: 16-bit RGB(A) and grey+alpha PNGs keep the high byte of each sample,
/// while 16-bit grey (`I;16`) is clipped to 255 by the I;16 → RGB conversion.
pub fn to_rgb(img: &DynamicImage) -> Result<RgbImage> {
    let (width, height) = (img.width() as usize, img.height() as usize);
    let rgba = |p: [u8; 4]| composite_on_white(p);
    let data: Vec<u8> = match img {
        DynamicImage::ImageRgb8(b) => b.as_raw().clone(),
        DynamicImage::ImageRgba8(b) => b
            .as_raw()
            .chunks_exact(4)
            .flat_map(|p| rgba([p[0], p[1], p[2], p[3]]))
            .collect(),
        DynamicImage::ImageLuma8(b) => b.as_raw().iter().flat_map(|&v| [v, v, v]).collect(),
        DynamicImage::ImageLumaA8(b) => b
            .as_raw()
            .chunks_exact(2)
            .flat_map(|p| rgba([p[0], p[0], p[0], p[1]]))
            .collect(),
        DynamicImage::ImageRgb16(b) => b.as_raw().iter().map(|&v| (v >> 8) as u8).collect(),
        DynamicImage::ImageRgba16(b) => b
            .as_raw()
            .chunks_exact(4)
            .flat_map(|p| {
                rgba([
                    (p[0] >> 8) as u8,
                    (p[1] >> 8) as u8,
                    (p[2] >> 8) as u8,
                    (p[3] >> 8) as u8,
                ])
            })
            .collect(),
        DynamicImage::ImageLuma16(b) => b
            .as_raw()
            .iter()
            .flat_map(|&v| {
                let c = v.min(255) as u8;
                [c, c, c]
            })
            .collect(),
        DynamicImage::ImageLumaA16(b) => b
            .as_raw()
            .chunks_exact(2)
            .flat_map(|p| {
                let c = (p[0] >> 8) as u8;
                rgba([c, c, c, (p[1] >> 8) as u8])
            })
            .collect(),
        other => other.to_rgb8().into_raw(),
    };
    Ok(RgbImage {
        width,
        height,
        data,
    })
}

/// Pillow's `alpha_composite(white, src)` for one pixel (`AlphaComposite.c`, 7 extra precision bits), which for
/// an opaque white background reduces to these integer steps.
#[inline]
fn composite_on_white([r, g, b, a]: [u8; 4]) -> [u8; 3] {
    if a == 0 {
        return [255, 255, 255];
    }
    const PRECISION: u32 = 7;
    let a = a as u32;
    let coef1 = a << PRECISION; // a·255·255·2^7 / (255·255)
    let coef2 = (255 << PRECISION) - coef1;
    let mix = |c: u8| -> u8 {
        let tmp = c as u32 * coef1 + 255 * coef2 + (0x80 << PRECISION);
        let div255 = ((tmp >> 8) + tmp) >> 8;
        (div255 >> PRECISION) as u8
    };
    [mix(r), mix(g), mix(b)]
}

/// The per-call pixel budget (the processor's `min_pixels`/`max_pixels`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelBudget {
    pub min_pixels: usize,
    pub max_pixels: usize,
}

/// The image processor of spec §1, configured from `preprocessor_config.json`.
#[derive(Debug, Clone)]
pub struct ImageProcessor {
    pub config: PreprocessorConfig,
    /// Images above this many pixels are refused from their header, before decoding (decompression bombs).
    pub max_decoded_pixels: u64,
    normalizer: Normalizer,
}

impl ImageProcessor {
    pub fn new(config: PreprocessorConfig) -> Self {
        let normalizer = Normalizer::new(config.image_mean, config.image_std);
        Self {
            config,
            normalizer,
            max_decoded_pixels: DEFAULT_MAX_DECODED_PIXELS,
        }
    }

    pub fn default_budget(&self) -> PixelBudget {
        PixelBudget {
            min_pixels: self.config.min_pixels,
            max_pixels: self.config.max_pixels,
        }
    }

    /// smart_resize → bicubic resize → rescale/normalise → temporal duplication → merge-ordered patches.
    pub fn process(&self, rgb: &RgbImage, budget: PixelBudget) -> Result<ImageInput> {
        let c = &self.config;
        let (h, w) = smart_resize(
            rgb.height,
            rgb.width,
            c.factor(),
            budget.min_pixels,
            budget.max_pixels,
        )?;
        let resized = resize_bicubic(rgb, w, h);
        let grid_thw = [1, h / c.patch_size, w / c.patch_size];
        let pixel_values = patchify(
            &resized,
            c.patch_size,
            c.merge_size,
            c.temporal_patch_size,
            &self.normalizer,
        );
        Ok(ImageInput {
            pixel_values,
            grid_thw,
            resized,
            original_size: (rgb.width, rgb.height),
        })
    }

    /// Decodes (as the reference loads images, [`decode_rgb`]) and processes encoded image bytes.
    pub fn process_bytes(&self, bytes: &[u8], budget: PixelBudget) -> Result<ImageInput> {
        self.process(&decode_rgb(bytes, self.max_decoded_pixels)?, budget)
    }
}
