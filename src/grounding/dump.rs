//! `--dump` and `--draw`: what the model saw, and where it clicked. This is how users debug "the click is off
//! by 30 px".

use super::coords::Point;
use super::{EncodedImage, GroundResult};
use crate::error::{Error, Result};
use candle_core::{Device, Tensor};
use std::collections::HashMap;
use std::path::Path;

/// Writes `resized.png`, `prompt.txt` and `inputs.safetensors` (`pixel_values` f32 [N,1176], `image_grid_thw`
/// i64 [1,3], `input_ids` i64 [L], `position_ids` i64 [3,L]) into `dir`.
pub fn write(dir: &Path, enc: &EncodedImage, r: &GroundResult) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let img = &enc.image;
    let resized = image::RgbImage::from_raw(
        img.resized.width as u32,
        img.resized.height as u32,
        img.resized.data.clone(),
    )
    .ok_or_else(|| Error::Image("resized buffer has the wrong size".into()))?;
    let p = dir.join("resized.png");
    resized
        .save(&p)
        .map_err(|e| Error::Image(format!("cannot write {}: {e}", p.display())))?;
    let p = dir.join("prompt.txt");
    std::fs::write(&p, &r.prompt_text).map_err(|e| Error::io(&p, e))?;
    let rows = img.grid_thw.iter().product::<usize>();
    // Inputs are written from host memory whatever device the model runs on.
    let dev = Device::Cpu;
    let l = r.input_ids.len();
    let pos: Vec<i64> = [&r.positions.t, &r.positions.h, &r.positions.w]
        .iter()
        .flat_map(|v| v.iter().copied())
        .collect();
    let tensors: HashMap<String, Tensor> = [
        (
            "pixel_values",
            Tensor::from_slice(
                &img.pixel_values,
                (rows, img.pixel_values.len() / rows),
                &dev,
            )?,
        ),
        (
            "image_grid_thw",
            Tensor::from_vec(
                img.grid_thw.iter().map(|&x| x as i64).collect::<Vec<_>>(),
                (1, 3),
                &dev,
            )?,
        ),
        (
            "input_ids",
            Tensor::from_vec(
                r.input_ids.iter().map(|&x| x as i64).collect::<Vec<_>>(),
                l,
                &dev,
            )?,
        ),
        ("position_ids", Tensor::from_vec(pos, (3, l), &dev)?),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    candle_core::safetensors::save(&tensors, dir.join("inputs.safetensors"))?;
    Ok(())
}

/// Writes the screenshot with each point marked by a crosshair and a circle: a dark outline under a bright
/// red stroke, visible on light and dark UIs.
pub fn draw(screenshot: &[u8], points: &[Point], out: &Path) -> Result<()> {
    let img =
        crate::preprocess::decode_image(screenshot, crate::preprocess::DEFAULT_MAX_DECODED_PIXELS)?;
    let mut img = img.to_rgb8();
    let (w, h) = (img.width() as i64, img.height() as i64);
    let radius = ((w.min(h) as f64) / 60.0).clamp(8.0, 40.0);
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && x < w && y < h {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    for p in points {
        let (cx, cy) = (p.x.round() as i64, p.y.round() as i64);
        for (thick, colour) in [(3i64, [0u8, 0, 0]), (1, [255, 40, 40])] {
            let arm = radius as i64 * 2;
            for d in -arm..=arm {
                for t in -thick..=thick {
                    put(cx + d, cy + t, colour);
                    put(cx + t, cy + d, colour);
                }
            }
            let steps = (radius * 8.0) as i64;
            for s in 0..steps {
                let a = s as f64 / steps as f64 * std::f64::consts::TAU;
                for t in -thick..=thick {
                    let r = radius + t as f64;
                    put(
                        cx + (r * a.cos()).round() as i64,
                        cy + (r * a.sin()).round() as i64,
                        colour,
                    );
                }
            }
        }
    }
    img.save(out)
        .map_err(|e| Error::Image(format!("cannot write {}: {e}", out.display())))
}
