//! Image preprocessing against the transformers slow (PIL) processor: decoded RGB, resized pixels and
//! pixel_values must be identical (spec §1; references from tests/fixtures/generate_fixtures.py).

mod common;

use common::*;
use gta1::model::config::PreprocessorConfig;
use gta1::preprocess::{decode_image, to_rgb, ImageProcessor, PixelBudget};

fn processor() -> ImageProcessor {
    ImageProcessor::new(PreprocessorConfig {
        min_pixels: 3136,
        max_pixels: 12_845_056,
        ..PreprocessorConfig::default()
    })
}

#[test]
fn every_color_mode_matches_pil_exactly() {
    let dir = fixtures().join("preprocess");
    let refs = load_refs(&dir.join("reference.safetensors"));
    let entries = read_json(&dir.join("reference.json"));
    let p = processor();
    let mut checked = 0;
    for (key, e) in entries.as_object().unwrap() {
        if e.get("shared").is_some() {
            continue;
        }
        let file = e["file"].as_str().unwrap();
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let rgb = to_rgb(&decode_image(&bytes, 1 << 30).unwrap()).unwrap();
        let want_decoded = refs[&format!("{key}:decoded")]
            .flatten_all()
            .unwrap()
            .to_vec1::<u8>()
            .unwrap();
        if file.ends_with(".jpg") {
            // JPEG decoders (libjpeg-turbo in PIL, zune-jpeg here) may differ by a level on some pixels.
            let worst = rgb
                .data
                .iter()
                .zip(&want_decoded)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap();
            let mean: f64 = rgb
                .data
                .iter()
                .zip(&want_decoded)
                .map(|(a, b)| a.abs_diff(*b) as f64)
                .sum::<f64>()
                / rgb.data.len() as f64;
            assert!(
                worst <= 8 && mean < 0.5,
                "{key}: JPEG decode differs by up to {worst} (mean {mean})"
            );
            continue;
        }
        assert_eq!(
            rgb.data, want_decoded,
            "{key}: decoded RGB differs from PIL convert('RGB')"
        );
        let budget = PixelBudget {
            min_pixels: e["min_pixels"].as_u64().unwrap() as usize,
            max_pixels: e["max_pixels"].as_u64().unwrap() as usize,
        };
        let out = p.process(&rgb, budget).unwrap();
        let grid: Vec<usize> = e["grid_thw"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(out.grid_thw.to_vec(), grid, "{key}: grid");
        let want_resized = refs[&format!("{key}:resized")]
            .flatten_all()
            .unwrap()
            .to_vec1::<u8>()
            .unwrap();
        assert_eq!(
            out.resized.data, want_resized,
            "{key}: bicubic resize differs from Pillow"
        );
        assert_eq!(
            sha256_f32(&out.pixel_values),
            e["pixel_values_sha256"].as_str().unwrap(),
            "{key}: pixel_values"
        );
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} cases checked");
}

#[test]
fn real_screenshots_match_pil_exactly() {
    let entries = read_json(&fixtures().join("preprocess/reference.json"));
    let p = processor();
    let mut checked = 0;
    for (key, e) in entries.as_object().unwrap() {
        // `"shared": true` marks the real screenshots, which live in tests/data.
        if e.get("shared").is_none() {
            continue;
        }
        let bytes = std::fs::read(test_data().join(e["file"].as_str().unwrap())).unwrap();
        let budget = PixelBudget {
            min_pixels: e["min_pixels"].as_u64().unwrap() as usize,
            max_pixels: e["max_pixels"].as_u64().unwrap() as usize,
        };
        let out = p.process_bytes(&bytes, budget).unwrap();
        let grid: Vec<usize> = e["grid_thw"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(out.grid_thw.to_vec(), grid, "{key}");
        let head: Vec<f32> = e["pixel_values_head"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        assert_eq!(&out.pixel_values[..8], &head[..], "{key}: first values");
        assert_eq!(
            sha256_f32(&out.pixel_values),
            e["pixel_values_sha256"].as_str().unwrap(),
            "{key}: pixel_values"
        );
        checked += 1;
    }
    assert_eq!(checked, 6);
}

#[test]
fn garbage_and_truncated_images_are_errors_not_panics() {
    let p = processor();
    let budget = p.default_budget();
    assert!(p.process_bytes(b"not an image at all", budget).is_err());
    let png = std::fs::read(fixtures().join("preprocess/rgb.png")).unwrap();
    for cut in [8, 30, png.len() / 2] {
        assert!(
            p.process_bytes(&png[..cut], budget).is_err(),
            "truncated at {cut}"
        );
    }
    // A 1x1 image is upscaled to the minimum size, as the reference does.
    let mut one = Vec::new();
    image::RgbImage::new(1, 1)
        .write_to(&mut std::io::Cursor::new(&mut one), image::ImageFormat::Png)
        .unwrap();
    assert_eq!(p.process_bytes(&one, budget).unwrap().grid_thw, [1, 4, 4]);
    // Above the decoded-pixel cap: refused from the header alone.
    let e = decode_image(&png, 100).unwrap_err();
    assert!(e.to_string().contains("above the limit"), "{e}");
}
