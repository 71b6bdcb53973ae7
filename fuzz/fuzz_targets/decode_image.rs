//! Arbitrary bytes sent as a screenshot: an error or a valid preprocessed image, never a panic.
#![no_main]
use gta1::model::config::PreprocessorConfig;
use gta1::preprocess::{ImageProcessor, PixelBudget};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = ImageProcessor::new(PreprocessorConfig::default());
    let budget = PixelBudget { min_pixels: 3136, max_pixels: 200_704 };
    if let Ok(img) = p.process_bytes(data, budget) {
        assert_eq!(img.pixel_values.len(), img.grid_thw.iter().product::<usize>() * 1176);
    }
});
