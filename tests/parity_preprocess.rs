//! Image preprocessing against the transformers slow (PIL) processor: decoded RGB, resized pixels and
//! pixel_values must be identical (spec §1; references from tests/fixtures/generate_fixtures.py).

mod common;

use common::*;
use gta1::model::config::PreprocessorConfig;
use gta1::preprocess::{decode_rgb, image_size, ImageProcessor, PixelBudget};
use sha2::{Digest, Sha256};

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
        let rgb = decode_rgb(&bytes, 1 << 30).unwrap();
        let want_decoded = refs[&format!("{key}:decoded")]
            .flatten_all()
            .unwrap()
            .to_vec1::<u8>()
            .unwrap();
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
    let e = decode_rgb(&png, 100).unwrap_err();
    assert!(e.to_string().contains("above the limit"), "{e}");
    // JPEG too: garbage after the magic, truncation, the pixel cap.
    let jpg = std::fs::read(fixtures().join("jpeg/baseline_420.jpg")).unwrap();
    for cut in [3, 30, jpg.len() / 2, jpg.len() - 2] {
        assert!(
            p.process_bytes(&jpg[..cut], budget).is_err(),
            "JPEG truncated at {cut}"
        );
    }
    let mut junk = jpg[..4].to_vec();
    junk.extend(std::iter::repeat_n(0xA5u8, 500));
    assert!(p.process_bytes(&junk, budget).is_err());
    assert!(decode_rgb(&jpg, 100)
        .unwrap_err()
        .to_string()
        .contains("above the limit"));
    assert!(image_size(&jpg, 100)
        .unwrap_err()
        .to_string()
        .contains("above the limit"));
}

/// JPEG screenshots in every layout agents send decode to exactly the pixels transformers' `load_image`
/// gives (Pillow with libjpeg-turbo, EXIF orientation applied, then RGB), and process to identical
/// pixel_values; the header-only size agrees with the decoded, upright one.
#[test]
fn jpeg_decodes_exactly_as_the_reference() {
    let dir = fixtures().join("jpeg");
    let entries = read_json(&dir.join("reference.json"));
    let p = processor();
    let mut checked = 0;
    for (file, e) in entries.as_object().unwrap() {
        if file.starts_with('_') {
            continue;
        }
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let rgb = decode_rgb(&bytes, 1 << 30).unwrap();
        let size = [rgb.width as u64, rgb.height as u64];
        let want: Vec<u64> = e["size"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(size.to_vec(), want, "{file}: size");
        assert_eq!(
            image_size(&bytes, 1 << 30).unwrap(),
            (rgb.width, rgb.height),
            "{file}: header size"
        );
        assert_eq!(
            format!("{:x}", Sha256::digest(&rgb.data)),
            e["decoded_sha256"].as_str().unwrap(),
            "{file}: decoded RGB differs from Pillow ({} mode, orientation {})",
            e["mode"],
            e["exif_orientation"]
        );
        let out = p.process(&rgb, p.default_budget()).unwrap();
        let grid: Vec<u64> = out.grid_thw.iter().map(|&g| g as u64).collect();
        let want_grid: Vec<u64> = e["grid_thw"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(grid, want_grid, "{file}: grid");
        assert_eq!(
            sha256_f32(&out.pixel_values),
            e["pixel_values_sha256"].as_str().unwrap(),
            "{file}: pixel_values"
        );
        checked += 1;
    }
    assert_eq!(checked, 12);
}
