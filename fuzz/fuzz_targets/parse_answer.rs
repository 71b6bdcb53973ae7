//! Any model answer, however adversarial, parses to a point or to none, never a panic, and a point is finite.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Some(p) = gta1::grounding::parse::parse_point(text) {
            assert!(p.x.is_finite() && p.y.is_finite());
        }
    }
});
