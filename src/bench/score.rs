//! Scoring exactly as the official scripts (`docs/benchmarks.md`): inclusive point-in-box, polygon
//! by ray casting, the OSWorld-G refusal rule, and unparseable answers counted wrong ("wrong format").

use serde::{Deserialize, Serialize};

/// What a sample asks for, in native pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Target {
    Box {
        x1: f64,
        y1: f64,
        x2: f64,
        y2: f64,
    },
    Polygon {
        points: Vec<(f64, f64)>,
    },
    /// The element does not exist: only a refusal (a negative point) is correct.
    Refusal,
}

/// How one prediction was judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Correct,
    Wrong,
    /// No point in the answer: wrong, and counted separately.
    WrongFormat,
}

/// The plain even-odd ray cast of OSWorld-G's `GroundingEval`, with no special case for edges: points on the
/// left and top edges count as inside, points on the right and bottom edges (and the far vertex) as outside.
pub fn point_in_polygon(x: f64, y: f64, poly: &[(f64, f64)]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (xi, yi) = poly[i];
        let (xj, yj) = poly[j];
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Judges a point as written in the answer, mapped to native pixels but **not clamped** (a refusal is a
/// negative point, which clamping would erase). `None` = no point in the answer.
pub fn judge(point: Option<(f64, f64)>, target: &Target) -> Verdict {
    let Some((x, y)) = point else {
        return Verdict::WrongFormat;
    };
    let hit = match target {
        Target::Box { x1, y1, x2, y2 } => *x1 <= x && x <= *x2 && *y1 <= y && y <= *y2,
        Target::Polygon { points } => point_in_polygon(x, y, points),
        Target::Refusal => x < 0.0 && y < 0.0,
    };
    if hit {
        Verdict::Correct
    } else {
        Verdict::Wrong
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const B: Target = Target::Box {
        x1: 10.0,
        y1: 20.0,
        x2: 30.0,
        y2: 40.0,
    };

    #[test]
    fn box_boundaries_are_inclusive() {
        assert_eq!(judge(Some((10.0, 20.0)), &B), Verdict::Correct);
        assert_eq!(judge(Some((30.0, 40.0)), &B), Verdict::Correct);
        assert_eq!(judge(Some((30.0001, 40.0)), &B), Verdict::Wrong);
        assert_eq!(judge(Some((9.999, 25.0)), &B), Verdict::Wrong);
        assert_eq!(judge(None, &B), Verdict::WrongFormat);
    }

    #[test]
    fn polygons_by_ray_casting() {
        // An L shape: the notch (15, 15) is outside.
        let l = Target::Polygon {
            points: vec![
                (0.0, 0.0),
                (20.0, 0.0),
                (20.0, 10.0),
                (10.0, 10.0),
                (10.0, 20.0),
                (0.0, 20.0),
            ],
        };
        assert_eq!(judge(Some((5.0, 5.0)), &l), Verdict::Correct);
        assert_eq!(judge(Some((5.0, 15.0)), &l), Verdict::Correct);
        assert_eq!(judge(Some((15.0, 15.0)), &l), Verdict::Wrong);
        assert_eq!(judge(Some((-1.0, 5.0)), &l), Verdict::Wrong);
        // Edges as the official ray cast decides them (hand-computed on a square): left and top edges are
        // inside, right and bottom edges and the far vertex outside.
        let sq = Target::Polygon {
            points: vec![(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
        };
        assert_eq!(judge(Some((0.0, 5.0)), &sq), Verdict::Correct, "left edge");
        assert_eq!(judge(Some((5.0, 0.0)), &sq), Verdict::Correct, "top edge");
        assert_eq!(judge(Some((10.0, 5.0)), &sq), Verdict::Wrong, "right edge");
        assert_eq!(judge(Some((5.0, 10.0)), &sq), Verdict::Wrong, "bottom edge");
        assert_eq!(judge(Some((10.0, 10.0)), &sq), Verdict::Wrong, "far vertex");
        assert_eq!(
            judge(Some((0.0, 0.0)), &sq),
            Verdict::Correct,
            "near vertex"
        );
        assert_eq!(
            judge(Some((20.0, 5.0)), &l),
            Verdict::Wrong,
            "right edge of the L"
        );
    }

    #[test]
    fn refusal_rule() {
        assert_eq!(
            judge(Some((-1.0, -1.0)), &Target::Refusal),
            Verdict::Correct
        );
        assert_eq!(judge(Some((-1.0, 5.0)), &Target::Refusal), Verdict::Wrong);
        assert_eq!(judge(Some((3.0, 4.0)), &Target::Refusal), Verdict::Wrong);
        assert_eq!(
            judge(None, &Target::Refusal),
            Verdict::WrongFormat,
            "an unparseable answer is never a refusal"
        );
        // A negative point on a normal box is a miss.
        assert_eq!(judge(Some((-1.0, -1.0)), &B), Verdict::Wrong);
    }
}
