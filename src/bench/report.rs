//! Reports: `report.json` with every slice, and `report.md` in the GTA1 paper's table layouts (percentages with
//! one decimal).

use super::dataset::Format;
use super::score::Verdict;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One line of `results.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleResult {
    pub id: String,
    pub image: String,
    pub instruction: String,
    /// The answer's point in native pixels, not clamped (negative = refusal); null when there is none.
    pub prediction: Option<[f64; 2]>,
    /// The answer's point in the resized image the model saw.
    pub prediction_resized: Option<[f64; 2]>,
    pub raw: String,
    pub verdict: Verdict,
    pub correct: bool,
    pub latency_ms: f64,
    pub labels: BTreeMap<String, String>,
    #[serde(default)]
    pub categories: Vec<String>,
    /// Set when the sample could not be run (missing image, server error); it counts as wrong.
    #[serde(default)]
    pub error: Option<String>,
    #[serde(default)]
    pub refusal_item: bool,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    pub total: usize,
    pub correct: usize,
    pub wrong_format: usize,
    pub errors: usize,
    /// Percent.
    pub accuracy: f64,
}

impl Stats {
    fn add(&mut self, r: &SampleResult) {
        self.total += 1;
        self.correct += r.correct as usize;
        self.wrong_format += (r.verdict == Verdict::WrongFormat && r.error.is_none()) as usize;
        self.errors += r.error.is_some() as usize;
        self.accuracy = 100.0 * self.correct as f64 / self.total as f64;
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub format: Format,
    pub overall: Stats,
    /// `slices[dimension][value]`, e.g. `slices["split"]["mobile"]`, `slices["split/ui_type"]["mobile/text"]`.
    pub slices: BTreeMap<String, BTreeMap<String, Stats>>,
    /// OSWorld-G: overall over the non-refusal items.
    pub overall_without_refusal: Option<Stats>,
    /// The profile's published figure for this benchmark, next to the measured overall.
    #[serde(default)]
    pub paper: Option<PaperComparison>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperComparison {
    pub profile: String,
    pub source: String,
    pub published: f64,
    pub measured: f64,
    /// measured − published, in points.
    pub difference: f64,
}

fn slice_keys(format: Format) -> &'static [&'static str] {
    match format {
        Format::Screenspot | Format::ScreenspotV2 => &["split", "ui_type", "data_source"],
        Format::ScreenspotPro => &["group", "application", "platform", "ui_type"],
        Format::OsworldG => &["box_type"],
    }
}

pub fn build(format: Format, results: &[SampleResult]) -> Report {
    let mut overall = Stats::default();
    let mut slices: BTreeMap<String, BTreeMap<String, Stats>> = BTreeMap::new();
    let mut without_refusal = Stats::default();
    for r in results {
        overall.add(r);
        for k in slice_keys(format) {
            if let Some(v) = r.labels.get(*k) {
                slices
                    .entry(k.to_string())
                    .or_default()
                    .entry(v.clone())
                    .or_default()
                    .add(r);
            }
        }
        let cross = match format {
            Format::Screenspot | Format::ScreenspotV2 => Some("split"),
            Format::ScreenspotPro => Some("group"),
            Format::OsworldG => None,
        };
        if let (Some(c), Some(t)) = (
            cross.and_then(|c| r.labels.get(c).map(|v| (c, v))),
            r.labels.get("ui_type"),
        ) {
            slices
                .entry(format!("{}/ui_type", c.0))
                .or_default()
                .entry(format!("{}/{t}", c.1))
                .or_default()
                .add(r);
        }
        for c in &r.categories {
            slices
                .entry("category".into())
                .or_default()
                .entry(c.clone())
                .or_default()
                .add(r);
        }
        if !r.refusal_item {
            without_refusal.add(r);
        }
    }
    Report {
        format,
        overall,
        slices,
        overall_without_refusal: (format == Format::OsworldG).then_some(without_refusal),
        paper: None,
    }
}

fn pct(s: Option<&Stats>) -> String {
    s.filter(|s| s.total > 0)
        .map_or("–".into(), |s| format!("{:.1}", s.accuracy))
}

fn ordered(present: Vec<String>, preferred: &[&str]) -> Vec<String> {
    let mut out: Vec<String> = preferred
        .iter()
        .filter(|p| present.iter().any(|x| x == *p))
        .map(|p| p.to_string())
        .collect();
    out.extend(
        present
            .into_iter()
            .filter(|x| !preferred.contains(&x.as_str())),
    );
    out
}

/// The paper's table layout for the dataset's family.
pub fn markdown(r: &Report) -> String {
    let mut md = markdown_tables(r);
    if let Some(p) = &r.paper {
        md.push_str(&format!(
            "\nPublished for {}: {:.1} ({}); measured here: {:.1} ({:+.1}).\n",
            p.profile, p.published, p.source, p.measured, p.difference
        ));
    }
    md
}

fn markdown_tables(r: &Report) -> String {
    let mut md = String::new();
    let o = &r.overall;
    let get = |dim: &str, key: &str| r.slices.get(dim).and_then(|m| m.get(key));
    match r.format {
        Format::Screenspot | Format::ScreenspotV2 => {
            let title = if r.format == Format::ScreenspotV2 {
                "ScreenSpot-v2"
            } else {
                "ScreenSpot"
            };
            let splits = ordered(
                r.slices
                    .get("split")
                    .map(|m| m.keys().cloned().collect())
                    .unwrap_or_default(),
                &["mobile", "desktop", "web"],
            );
            md += &format!("## {title}\n\n|");
            for s in &splits {
                md += &format!(" {} Text | {} Icon |", cap(s), cap(s));
            }
            md += " Avg (sample-weighted) | Avg (cell mean) |\n|";
            md += &"---|".repeat(splits.len() * 2 + 2);
            md += "\n|";
            let mut cells = Vec::new();
            for s in &splits {
                for t in ["text", "icon"] {
                    let st = get("split/ui_type", &format!("{s}/{t}"));
                    if let Some(st) = st.filter(|s| s.total > 0) {
                        cells.push(st.accuracy);
                    }
                    md += &format!(" {} |", pct(st));
                }
            }
            let mean = if cells.is_empty() {
                "–".to_string()
            } else {
                format!("{:.1}", cells.iter().sum::<f64>() / cells.len() as f64)
            };
            md += &format!(" {} | {mean} |\n", pct(Some(o)));
        }
        Format::ScreenspotPro => {
            md += "## ScreenSpot-Pro\n\n| Group | Text | Icon | Avg |\n|---|---|---|---|\n";
            let groups = ordered(
                r.slices
                    .get("group")
                    .map(|m| m.keys().cloned().collect())
                    .unwrap_or_default(),
                &["Dev", "Creative", "CAD", "Scientific", "Office", "OS"],
            );
            for g in &groups {
                md += &format!(
                    "| {g} | {} | {} | {} |\n",
                    pct(get("group/ui_type", &format!("{g}/text"))),
                    pct(get("group/ui_type", &format!("{g}/icon"))),
                    pct(get("group", g))
                );
            }
            md += &format!(
                "| **Overall** | {} | {} | {} |\n",
                pct(get("ui_type", "text")),
                pct(get("ui_type", "icon")),
                pct(Some(o))
            );
        }
        Format::OsworldG => {
            md += "## OSWorld-G\n\n| Category | Total | Correct | Accuracy |\n|---|---|---|---|\n";
            let cats = ordered(
                r.slices
                    .get("category")
                    .map(|m| m.keys().cloned().collect())
                    .unwrap_or_default(),
                &[
                    "text_matching",
                    "element_recognition",
                    "layout_understanding",
                    "fine_grained_manipulation",
                    "refusal",
                ],
            );
            for c in &cats {
                let s = get("category", c).copied().unwrap_or_default();
                md += &format!(
                    "| {c} | {} | {} | {} |\n",
                    s.total,
                    s.correct,
                    pct(Some(&s))
                );
            }
            md += &format!(
                "| **Overall** | {} | {} | {} |\n",
                o.total,
                o.correct,
                pct(Some(o))
            );
            if let Some(w) = &r.overall_without_refusal {
                md += &format!(
                    "| Overall without refusal items | {} | {} | {} |\n",
                    w.total,
                    w.correct,
                    pct(Some(w))
                );
            }
        }
    }
    md += &format!(
        "\n{} samples, {} correct ({:.1}%), {} wrong format, {} errors.\n",
        o.total, o.correct, o.accuracy, o.wrong_format, o.errors
    );
    md
}

fn cap(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(split: &str, ty: &str, correct: bool, verdict: Verdict) -> SampleResult {
        let mut labels = BTreeMap::new();
        labels.insert("split".into(), split.into());
        labels.insert("ui_type".into(), ty.into());
        SampleResult {
            id: format!("{split}{ty}{correct}"),
            image: "i.png".into(),
            instruction: "x".into(),
            prediction: None,
            prediction_resized: None,
            raw: String::new(),
            verdict,
            correct,
            latency_ms: 1.0,
            labels,
            categories: vec![],
            error: None,
            refusal_item: false,
        }
    }

    #[test]
    fn screenspot_v2_table_snapshot() {
        let rs = vec![
            r("mobile", "text", true, Verdict::Correct),
            r("mobile", "text", false, Verdict::Wrong),
            r("mobile", "icon", true, Verdict::Correct),
            r("web", "text", false, Verdict::WrongFormat),
            r("web", "icon", true, Verdict::Correct),
            r("web", "icon", true, Verdict::Correct),
            r("desktop", "text", true, Verdict::Correct),
        ];
        let rep = build(Format::ScreenspotV2, &rs);
        assert_eq!(rep.overall.correct, 5);
        assert_eq!(rep.overall.wrong_format, 1);
        let md = markdown(&rep);
        let want = "## ScreenSpot-v2\n\n| Mobile Text | Mobile Icon | Desktop Text | Desktop Icon | Web Text | Web Icon | Avg (sample-weighted) | Avg (cell mean) |\n|---|---|---|---|---|---|---|---|\n| 50.0 | 100.0 | 100.0 | – | 0.0 | 100.0 | 71.4 | 70.0 |\n\n7 samples, 5 correct (71.4%), 1 wrong format, 0 errors.\n";
        assert_eq!(md, want);
    }

    #[test]
    fn osworld_overall_with_and_without_refusal() {
        let mut a = r("-", "-", true, Verdict::Correct);
        a.categories = vec!["text_matching".into()];
        let mut b = r("-", "-", false, Verdict::Wrong);
        b.refusal_item = true;
        b.categories = vec!["refusal".into()];
        let rep = build(Format::OsworldG, &[a, b]);
        assert_eq!(rep.overall.accuracy, 50.0);
        assert_eq!(rep.overall_without_refusal.unwrap().accuracy, 100.0);
        let md = markdown(&rep);
        assert!(md.contains("| text_matching | 1 | 1 | 100.0 |"), "{md}");
        assert!(md.contains("| refusal | 1 | 0 | 0.0 |"), "{md}");
        assert!(
            md.contains("| Overall without refusal items | 1 | 1 | 100.0 |"),
            "{md}"
        );
    }
}
