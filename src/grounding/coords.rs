//! Mapping a parsed answer to the screenshot's own pixels (`docs/gta1.md`, "Rescaling").

use serde::{Deserialize, Serialize};

/// The space a profile's answers are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoordinateSpace {
    /// Pixels of the smart-resized image the model saw (GTA1, UI-TARS-1.5, Qwen2.5-VL).
    Resized,
    /// 0–1000 relative (Qwen2-VL, OS-Atlas, UI-TARS 1.0).
    Relative1000,
    /// 0–1 relative.
    Relative1,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

pub use crate::preprocess::Size;

/// The answer's point in resized pixels and in native pixels (clamped to the image).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MappedPoint {
    pub native: Point,
    pub resized: Point,
}

/// Maps `(x, y)` written in `space` to resized and native pixels (resized → native by W/W′ and H/H′), without
/// clamping: benchmarks judge refusals by the sign of the raw point.
pub fn map_point_unclamped(
    x: f64,
    y: f64,
    space: CoordinateSpace,
    resized: Size,
    native: Size,
) -> MappedPoint {
    let (rw, rh) = (resized.width as f64, resized.height as f64);
    let (rx, ry) = match space {
        CoordinateSpace::Resized => (x, y),
        CoordinateSpace::Relative1000 => (x / 1000.0 * rw, y / 1000.0 * rh),
        CoordinateSpace::Relative1 => (x * rw, y * rh),
    };
    MappedPoint {
        resized: Point { x: rx, y: ry },
        native: Point {
            x: rx * native.width as f64 / rw,
            y: ry * native.height as f64 / rh,
        },
    }
}

/// [`map_point_unclamped`], then clamped to each image.
pub fn map_point(
    x: f64,
    y: f64,
    space: CoordinateSpace,
    resized: Size,
    native: Size,
) -> MappedPoint {
    let m = map_point_unclamped(x, y, space, resized, native);
    let clamp = |v: f64, max: usize| v.clamp(0.0, (max.max(1) - 1) as f64);
    MappedPoint {
        resized: Point {
            x: clamp(m.resized.x, resized.width),
            y: clamp(m.resized.y, resized.height),
        },
        native: Point {
            x: clamp(m.native.x, native.width),
            y: clamp(m.native.y, native.height),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: Size = Size {
        width: 1932,
        height: 1092,
    };
    const N: Size = Size {
        width: 1920,
        height: 1080,
    };

    #[test]
    fn resized_pixels_scale_by_the_size_ratio() {
        let m = map_point(966.0, 546.0, CoordinateSpace::Resized, R, N);
        assert_eq!(m.native, Point { x: 960.0, y: 540.0 });
        assert_eq!(m.resized, Point { x: 966.0, y: 546.0 });
        // 1932 → 1920: x·1920/1932. 100 → 99.379…
        let m = map_point(100.0, 0.0, CoordinateSpace::Resized, R, N);
        assert!((m.native.x - 99.378_881).abs() < 1e-5);
    }

    #[test]
    fn relative_spaces() {
        let m = map_point(500.0, 250.0, CoordinateSpace::Relative1000, R, N);
        assert_eq!(m.native, Point { x: 960.0, y: 270.0 });
        let m = map_point(0.5, 0.25, CoordinateSpace::Relative1, R, N);
        assert_eq!(m.native, Point { x: 960.0, y: 270.0 });
    }

    #[test]
    fn clamped_to_the_image() {
        let m = map_point(-5.0, 5000.0, CoordinateSpace::Resized, R, N);
        assert_eq!(m.native, Point { x: 0.0, y: 1079.0 });
        assert_eq!(m.resized, Point { x: 0.0, y: 1091.0 });
    }
}
