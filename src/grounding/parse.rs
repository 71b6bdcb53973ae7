//! Answer parsing: the first point in a model's answer, in any of the formats of this model family
//! (`docs/gta1.md`, "Other output formats"). The coordinate space is the profile's business, not the
//! parser's: this returns the numbers as written.

use regex::Regex;
use std::sync::LazyLock;

/// A point as written in the answer (not yet mapped, not clamped: a negative point is a refusal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParsedPoint {
    pub x: f64,
    pub y: f64,
    /// Which format matched.
    pub format: AnswerFormat,
    /// Byte range of the match in the answer (what the point's tokens are).
    pub span: (usize, usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnswerFormat {
    /// `<|box_start|>(x1,y1),(x2,y2)<|box_end|>`, or `(x1,y1),(x2,y2)` as clients see it with special tokens
    /// removed: the centre of the box.
    BoxTokens,
    /// `[x1, y1, x2, y2]` (e.g. Qwen2.5-VL's `"bbox_2d"`): the centre of the box.
    Bbox,
    /// `(x,y)`, also inside `click(start_box='(x,y)')` and `<answer>(x,y)</answer>`.
    Paren,
    /// `[x, y]`.
    Bracket,
    /// `x=…, y=…`, as in `pyautogui.click(x=…, y=…)`.
    Keywords,
}

const NUM: &str = r"(-?\d*\.?\d+)";

static PATTERNS: LazyLock<Vec<(AnswerFormat, Regex)>> = LazyLock::new(|| {
    let p = |f: AnswerFormat, s: String| (f, Regex::new(&s).expect("valid answer regex"));
    vec![
        p(
            AnswerFormat::BoxTokens,
            format!(
                r"(?:<\|box_start\|>\s*)?\(\s*{NUM}\s*,\s*{NUM}\s*\)\s*,\s*\(\s*{NUM}\s*,\s*{NUM}\s*\)(?:\s*<\|box_end\|>)?"
            ),
        ),
        p(
            AnswerFormat::Bbox,
            format!(r"\[\s*{NUM}\s*,\s*{NUM}\s*,\s*{NUM}\s*,\s*{NUM}\s*\]"),
        ),
        p(AnswerFormat::Paren, format!(r"\(\s*{NUM}\s*,\s*{NUM}\s*\)")),
        p(
            AnswerFormat::Bracket,
            format!(r"\[\s*{NUM}\s*,\s*{NUM}\s*\]"),
        ),
        p(
            AnswerFormat::Keywords,
            format!(r"(?i)\bx\s*=\s*{NUM}\s*,\s*y\s*=\s*{NUM}"),
        ),
    ]
});

/// The first point of `answer` (earliest in the text; at the same position the more specific format wins).
/// `None` when the answer holds no point.
pub fn parse_point(answer: &str) -> Option<ParsedPoint> {
    let mut best: Option<(usize, usize, ParsedPoint)> = None;
    for (rank, (format, re)) in PATTERNS.iter().enumerate() {
        let Some(c) = re.captures(answer) else {
            continue;
        };
        let whole = c.get(0).unwrap();
        let start = whole.start();
        let nums: Option<Vec<f64>> = (1..c.len())
            .map(|i| c.get(i)?.as_str().parse::<f64>().ok())
            .collect();
        let Some(n) = nums.filter(|n| n.iter().all(|v| v.is_finite())) else {
            continue;
        };
        let (x, y) = if n.len() == 4 {
            ((n[0] + n[2]) / 2.0, (n[1] + n[3]) / 2.0)
        } else {
            (n[0], n[1])
        };
        let cand = ParsedPoint {
            x,
            y,
            format: *format,
            span: (whole.start(), whole.end()),
        };
        if best
            .as_ref()
            .is_none_or(|(s, r, _)| start < *s || (start == *s && rank < *r))
        {
            best = Some((start, rank, cand));
        }
    }
    best.map(|(_, _, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn xy(s: &str) -> Option<(f64, f64)> {
        parse_point(s).map(|p| (p.x, p.y))
    }

    #[test]
    fn every_documented_format() {
        assert_eq!(xy("(812,340)"), Some((812.0, 340.0)));
        assert_eq!(xy("( 12.5 , -3 )"), Some((12.5, -3.0)));
        assert_eq!(xy("[100, 200]"), Some((100.0, 200.0)));
        assert_eq!(xy("x=5, y=6"), Some((5.0, 6.0)));
        assert_eq!(xy("pyautogui.click(x=812, y=340)"), Some((812.0, 340.0)));
        assert_eq!(
            xy("<|box_start|>(10,20),(30,40)<|box_end|>"),
            Some((20.0, 30.0))
        );
        assert_eq!(xy("<|box_start|>(10,20)<|box_end|>"), Some((10.0, 20.0)));
        // The same box with the special tokens removed (an OpenAI client's view) reads the same.
        assert_eq!(xy("(10,20),(30,40)"), Some((20.0, 30.0)));
        assert_eq!(xy("(10,20), (30,40)"), Some((20.0, 30.0)));
        assert_eq!(xy("click(start_box='(11,22)')"), Some((11.0, 22.0)));
        assert_eq!(xy("<answer>(7,8)</answer>"), Some((7.0, 8.0)));
        assert_eq!(
            xy(r#"{"bbox_2d": [10, 20, 30, 60], "label": "Save"}"#),
            Some((20.0, 40.0))
        );
        assert_eq!(xy(".5,.25 is not a point; (.5,.25) is"), Some((0.5, 0.25)));
    }

    #[test]
    fn first_point_wins_and_no_point_is_none() {
        assert_eq!(xy("(1,2) then (3,4)"), Some((1.0, 2.0)));
        assert_eq!(xy("x=9, y=9 then (3,4)"), Some((9.0, 9.0)));
        assert_eq!(xy("I cannot find it."), None);
        assert_eq!(xy(""), None);
        assert_eq!(xy("(1,)"), None);
    }

    proptest! {
        #[test]
        fn never_panics_on_any_text(s in "\\PC*") {
            let _ = parse_point(&s);
        }

        #[test]
        fn finds_an_embedded_point(pre in "[a-z ]{0,20}", x in -5000i32..5000, y in -5000i32..5000, post in "[a-z ]{0,20}") {
            let p = parse_point(&format!("{pre}({x}, {y}){post}")).unwrap();
            prop_assert_eq!((p.x, p.y), (x as f64, y as f64));
        }
    }
}
