//! `--draw`: where the model clicked, marked on the screenshot (with `--dump`, `crate::pipeline::dump`, how
//! users debug "the click is off by 30 px").

use super::coords::Point;
use crate::error::{Error, Result};
use std::path::Path;

/// Writes the screenshot with each point marked by a crosshair and a circle: a dark outline under a bright
/// red stroke, visible on light and dark UIs.
pub fn draw(screenshot: &[u8], points: &[Point], out: &Path) -> Result<()> {
    marked(screenshot, points)?
        .save(out)
        .map_err(|e| Error::Image(format!("cannot write {}: {e}", out.display())))
}

/// The marked screenshot as a PNG at most `max_width` pixels wide (scaled down with its aspect kept), for
/// an answer that carries the picture (the MCP `ground_annotated` tool: hosts cap a tool's output).
pub fn marked_png(screenshot: &[u8], points: &[Point], max_width: u32) -> Result<Vec<u8>> {
    let mut img = marked(screenshot, points)?;
    if img.width() > max_width {
        let h = ((img.height() as u64 * max_width as u64) / img.width() as u64).max(1) as u32;
        img = image::imageops::resize(&img, max_width, h, image::imageops::FilterType::Triangle);
    }
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .map_err(|e| Error::Image(format!("cannot encode the marked screenshot: {e}")))?;
    Ok(out)
}

fn marked(screenshot: &[u8], points: &[Point]) -> Result<image::RgbImage> {
    // Decoded as the model saw it (upright), so the points land where the model meant.
    let rgb =
        crate::preprocess::decode_rgb(screenshot, crate::preprocess::DEFAULT_MAX_DECODED_PIXELS)?;
    let mut img = image::RgbImage::from_raw(rgb.width as u32, rgb.height as u32, rgb.data)
        .ok_or_else(|| Error::Internal("decoded image has the wrong size".into()))?;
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
    Ok(img)
}
