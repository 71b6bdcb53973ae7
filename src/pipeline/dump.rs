//! `--dump`: what the model saw, written so it can be compared with transformers' inputs.

use super::{ImageRef, Pipeline};
use crate::error::{Error, Result};
use candle_core::{Device, Tensor};
use std::collections::HashMap;
use std::path::Path;

/// Writes `resized.png`, `prompt.txt` and `inputs.safetensors` (`pixel_values` f32 [N,1176], `image_grid_thw`
/// i64 [1,3], `input_ids` i64 [L], `position_ids` i64 [3,L]) into `dir`, for the prompt `input_ids` (rendered as
/// `prompt_text`) over the screenshot `bytes`.
pub fn write(
    dir: &Path,
    p: &Pipeline,
    bytes: &[u8],
    image: &ImageRef,
    prompt_text: &str,
    input_ids: &[u32],
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let img = p.processor.process_bytes(bytes, image.budget)?;
    let resized = image::RgbImage::from_raw(
        img.resized.width as u32,
        img.resized.height as u32,
        img.resized.data.clone(),
    )
    .ok_or_else(|| Error::Internal("resized buffer has the wrong size".into()))?;
    let path = dir.join("resized.png");
    resized
        .save(&path)
        .map_err(|e| Error::Image(format!("cannot write {}: {e}", path.display())))?;
    let path = dir.join("prompt.txt");
    std::fs::write(&path, prompt_text).map_err(|e| Error::io(&path, e))?;
    let positions = p.model.positions(input_ids, &[img.grid_thw])?;
    let rows = img.grid_thw.iter().product::<usize>();
    // Inputs are written from host memory whatever device the model runs on.
    let dev = Device::Cpu;
    let l = input_ids.len();
    let pos: Vec<i64> = [&positions.t, &positions.h, &positions.w]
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
                input_ids.iter().map(|&x| x as i64).collect::<Vec<_>>(),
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
