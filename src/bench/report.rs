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
    /// With `--zoom`: the steps and each depth's verdict.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zoom: Option<ZoomRecord>,
}

/// A sample's zoom-in walk: its steps, why it ended, and each depth 0..=D judged (depth k is the walk cut
/// after its k-th zoom step; a walk that ended early keeps its last point for the deeper depths).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoomRecord {
    pub steps: Vec<ZoomStepRecord>,
    pub stopped: String,
    pub depths: Vec<DepthRecord>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoomStepRecord {
    /// The crop in the screenshot's pixels: x1, y1, x2, y2.
    #[serde(rename = "box")]
    pub crop: [usize; 4],
    pub point: [f64; 2],
    pub confidence: Option<f64>,
    pub time_ms: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthRecord {
    pub correct: bool,
    /// The time of the walk up to this depth.
    pub time_ms: f64,
    /// Model calls up to this depth.
    pub calls: usize,
}

/// One depth's accuracy and cost over the samples that ran with `--zoom`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthStats {
    pub depth: usize,
    pub total: usize,
    pub correct: usize,
    /// Percent.
    pub accuracy: f64,
    pub mean_time_ms: f64,
    pub mean_calls: f64,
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
    /// With `--zoom`: every depth from 0 to D, beside each other.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zoom: Option<Vec<DepthStats>>,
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
        zoom: zoom_stats(results),
    }
}

/// Each depth's accuracy and mean cost over the samples with a zoom record.
fn zoom_stats(results: &[SampleResult]) -> Option<Vec<DepthStats>> {
    let zoomed: Vec<&ZoomRecord> = results.iter().filter_map(|r| r.zoom.as_ref()).collect();
    let depths = zoomed.iter().map(|z| z.depths.len()).max()?;
    let n = zoomed.len();
    Some(
        (0..depths)
            .map(|k| {
                let at = |z: &ZoomRecord| z.depths.get(k).or(z.depths.last()).copied();
                let picked: Vec<DepthRecord> = zoomed.iter().filter_map(|z| at(z)).collect();
                let correct = picked.iter().filter(|d| d.correct).count();
                DepthStats {
                    depth: k,
                    total: n,
                    correct,
                    accuracy: 100.0 * correct as f64 / n as f64,
                    mean_time_ms: picked.iter().map(|d| d.time_ms).sum::<f64>() / n as f64,
                    mean_calls: picked.iter().map(|d| d.calls as f64).sum::<f64>() / n as f64,
                }
            })
            .collect(),
    )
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
        md.push_str(&format!("\n{}\n", paper_line(p)));
    }
    md
}

/// "Published for P: X (source); measured here: Y (±D)." — in report.md and report.html alike.
fn paper_line(p: &PaperComparison) -> String {
    format!(
        "Published for {}: {:.1} ({}); measured here: {:.1} ({:+.1}).",
        p.profile, p.published, p.source, p.measured, p.difference
    )
}

/// One table of the paper's layout: what `report.md` and `report.html` both print, so their numbers are the
/// same by construction.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub title: String,
    pub header: Vec<String>,
    pub rows: Vec<Row>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub cells: Vec<String>,
    /// The overall row (bold).
    pub total: bool,
}

fn row(cells: Vec<String>) -> Row {
    Row {
        cells,
        total: false,
    }
}

/// The paper's table for the dataset's family, then (with `--zoom`) each depth beside depth 0.
pub fn tables(r: &Report) -> Vec<Table> {
    let mut t = format_tables(r);
    if let Some(z) = &r.zoom {
        t.push(Table {
            title: "Zoom-in".into(),
            header: [
                "Depth",
                "Correct",
                "Accuracy",
                "Mean time per sample",
                "Model calls per sample",
            ]
            .map(String::from)
            .to_vec(),
            rows: z
                .iter()
                .map(|d| {
                    row(vec![
                        d.depth.to_string(),
                        format!("{}/{}", d.correct, d.total),
                        format!("{:.1}", d.accuracy),
                        format!("{:.0} ms", d.mean_time_ms),
                        format!("{:.2}", d.mean_calls),
                    ])
                })
                .collect(),
        });
    }
    t
}

fn format_tables(r: &Report) -> Vec<Table> {
    let o = &r.overall;
    let get = |dim: &str, key: &str| r.slices.get(dim).and_then(|m| m.get(key));
    let present = |dim: &str| -> Vec<String> {
        r.slices
            .get(dim)
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default()
    };
    match r.format {
        Format::Screenspot | Format::ScreenspotV2 => {
            let title = if r.format == Format::ScreenspotV2 {
                "ScreenSpot-v2"
            } else {
                "ScreenSpot"
            };
            let splits = ordered(present("split"), &["mobile", "desktop", "web"]);
            let mut header = Vec::new();
            let mut cells = Vec::new();
            let mut filled = Vec::new();
            for s in &splits {
                for t in ["text", "icon"] {
                    header.push(format!("{} {}", cap(s), cap(t)));
                    let st = get("split/ui_type", &format!("{s}/{t}"));
                    if let Some(st) = st.filter(|s| s.total > 0) {
                        filled.push(st.accuracy);
                    }
                    cells.push(pct(st));
                }
            }
            header.push("Avg (sample-weighted)".into());
            header.push("Avg (cell mean)".into());
            cells.push(pct(Some(o)));
            cells.push(if filled.is_empty() {
                "–".to_string()
            } else {
                format!("{:.1}", filled.iter().sum::<f64>() / filled.len() as f64)
            });
            vec![Table {
                title: title.into(),
                header,
                rows: vec![row(cells)],
            }]
        }
        Format::ScreenspotPro => {
            let groups = ordered(
                present("group"),
                &["Dev", "Creative", "CAD", "Scientific", "Office", "OS"],
            );
            let mut rows: Vec<Row> = groups
                .iter()
                .map(|g| {
                    row(vec![
                        g.clone(),
                        pct(get("group/ui_type", &format!("{g}/text"))),
                        pct(get("group/ui_type", &format!("{g}/icon"))),
                        pct(get("group", g)),
                    ])
                })
                .collect();
            rows.push(Row {
                cells: vec![
                    "Overall".into(),
                    pct(get("ui_type", "text")),
                    pct(get("ui_type", "icon")),
                    pct(Some(o)),
                ],
                total: true,
            });
            vec![Table {
                title: "ScreenSpot-Pro".into(),
                header: ["Group", "Text", "Icon", "Avg"].map(String::from).to_vec(),
                rows,
            }]
        }
        Format::OsworldG => {
            let cats = ordered(
                present("category"),
                &[
                    "text_matching",
                    "element_recognition",
                    "layout_understanding",
                    "fine_grained_manipulation",
                    "refusal",
                ],
            );
            let line = |name: &str, s: &Stats| {
                vec![
                    name.to_string(),
                    s.total.to_string(),
                    s.correct.to_string(),
                    pct(Some(s)),
                ]
            };
            let mut rows: Vec<Row> = cats
                .iter()
                .map(|c| row(line(c, &get("category", c).copied().unwrap_or_default())))
                .collect();
            rows.push(Row {
                cells: line("Overall", o),
                total: true,
            });
            if let Some(w) = &r.overall_without_refusal {
                rows.push(row(line("Overall without refusal items", w)));
            }
            vec![Table {
                title: "OSWorld-G".into(),
                header: ["Category", "Total", "Correct", "Accuracy"]
                    .map(String::from)
                    .to_vec(),
                rows,
            }]
        }
    }
}

/// "N samples, C correct (A%), W wrong format, E errors."
fn summary(o: &Stats) -> String {
    format!(
        "{} samples, {} correct ({:.1}%), {} wrong format, {} errors.",
        o.total, o.correct, o.accuracy, o.wrong_format, o.errors
    )
}

fn markdown_tables(r: &Report) -> String {
    let mut md = String::new();
    for t in tables(r) {
        md += &format!(
            "## {}

| {} |
|",
            md_cell(&t.title),
            t.header
                .iter()
                .map(|c| md_cell(c))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        md += &"---|".repeat(t.header.len());
        md += "
";
        for row in &t.rows {
            let mut cells: Vec<String> = row.cells.iter().map(|c| md_cell(c)).collect();
            if row.total {
                cells[0] = format!("**{}**", cells[0]);
            }
            md += &format!(
                "| {} |
",
                cells.join(" | ")
            );
        }
    }
    md += &format!(
        "
{}
",
        summary(&r.overall)
    );
    md
}

/// The file name `gta1 bench --gallery` gives a sample's drawing (inside `gallery/`): the id's letters,
/// digits and `-` (others as `_`, at most 80), then 12 hex digits of its sha256, so ids that differ only in
/// punctuation (`a/b`, `a_b`, `a.b`) get their own pictures and a long id a name the file system takes.
pub fn gallery_name(id: &str) -> String {
    use sha2::Digest;
    let name: String = id
        .chars()
        .take(80)
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let digest = sha2::Sha256::digest(id.as_bytes());
    format!("{name}-{}.png", hex::encode(&digest[..6]))
}

/// A table cell of report.md: `|` escaped, line breaks as spaces, HTML's `<`, `>`, `&` as entities
/// (Markdown viewers render raw HTML).
fn md_cell(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '|' => out.push_str("\\|"),
            '\n' | '\r' => out.push(' '),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            c => out.push(c),
        }
    }
    out
}

fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// `report.html`: one self-contained file (inline styles and SVG, no script) with the paper's tables (from
/// [`tables`], as `report.md`), accuracy per slice as bars, the latency distribution, and the misses (or,
/// when `all`, every sample) as thumbnails of their `gallery/` drawings, linked full-size. `gallery` holds the
/// file names present in `gallery/`.
pub fn html(
    r: &Report,
    results: &[SampleResult],
    gallery: &std::collections::BTreeSet<String>,
    all: bool,
) -> String {
    let mut h = String::new();
    h += "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
    h += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; script-src 'none'; \
          style-src 'unsafe-inline'; img-src 'self' file: data:\">\n";
    h += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
    h += "<title>gta1 bench report</title>\n<style>\n";
    h += "body{font:14px/1.45 system-ui,sans-serif;color:#1d2330;margin:24px auto;max-width:1100px;padding:0 16px}\n\
          h1{font-size:22px}h2{font-size:17px;margin-top:28px}table{border-collapse:collapse;margin:8px 0}\n\
          th,td{border:1px solid #d9dde5;padding:4px 10px;text-align:right;font-variant-numeric:tabular-nums}\n\
          th:first-child,td:first-child{text-align:left}tr.total td{font-weight:700}.muted{color:#6a7385}\n\
          .bar{display:flex;align-items:center;gap:8px;margin:2px 0}.bar .label{width:240px;overflow:hidden;\
          text-overflow:ellipsis;white-space:nowrap}.bar .track{flex:1;background:#eef0f4;height:14px;border-radius:3px}\n\
          .bar .fill{background:#2f81f7;height:14px;border-radius:3px}.bar .value{width:150px;font-variant-numeric:tabular-nums}\n\
          .thumbs{display:grid;grid-template-columns:repeat(auto-fill,minmax(240px,1fr));gap:12px}\n\
          figure{margin:0;border:1px solid #d9dde5;border-radius:6px;padding:6px;background:#fff}\n\
          figure img{width:100%;height:auto;display:block}figcaption{font-size:12px;word-break:break-word}\n\
          .ok{color:#1a7f37}.miss{color:#b42318}\n</style></head><body>\n";
    h += &format!(
        "<h1>gta1 bench report</h1>\n<p class=\"muted\">format {}; from results.jsonl; the numbers are those of \
         report.md and report.json.</p>\n",
        esc(&format!("{:?}", r.format))
    );
    for (i, t) in tables(r).iter().enumerate() {
        h += &format!(
            "<h2>{}</h2>\n<table data-table=\"{i}\"><thead><tr>",
            esc(&t.title)
        );
        for c in &t.header {
            h += &format!("<th>{}</th>", esc(c));
        }
        h += "</tr></thead><tbody>\n";
        for row in &t.rows {
            h += if row.total {
                "<tr class=\"total\">"
            } else {
                "<tr>"
            };
            for c in &row.cells {
                h += &format!("<td>{}</td>", esc(c));
            }
            h += "</tr>\n";
        }
        h += "</tbody></table>\n";
    }
    h += &format!("<p id=\"summary\">{}</p>\n", esc(&summary(&r.overall)));
    if let Some(p) = &r.paper {
        h += &format!("<p id=\"paper\">{}</p>\n", esc(&paper_line(p)));
    }
    // Accuracy per slice, as bars.
    h += "<h2>Accuracy by slice</h2>\n";
    for (dim, values) in &r.slices {
        h += &format!(
            "<h3 class=\"muted\">{}</h3>\n<div class=\"bars\" data-dimension=\"{}\">\n",
            esc(dim),
            esc(dim)
        );
        for (value, st) in values {
            h += &format!(
                "<div class=\"bar\"><span class=\"label\" title=\"{v}\">{v}</span><span class=\"track\">\
                 <span class=\"fill\" style=\"display:block;width:{w:.1}%\"></span></span><span class=\"value\">\
                 {a:.1}% ({c}/{t})</span></div>\n",
                v = esc(value),
                w = st.accuracy.clamp(0.0, 100.0),
                a = st.accuracy,
                c = st.correct,
                t = st.total
            );
        }
        h += "</div>\n";
    }
    h += &latency_svg(results);
    // The misses (or every sample) as thumbnails.
    let shown: Vec<&SampleResult> = results.iter().filter(|s| all || !s.correct).collect();
    h += &format!(
        "<h2>{} ({})</h2>\n",
        if all { "Every sample" } else { "Misses" },
        shown.len()
    );
    if !shown.is_empty() && gallery.is_empty() {
        h += "<p class=\"muted\">Run with --gallery (misses) or --gallery-all (every sample) for pictures with \
              the target (green) and the predicted point (red).</p>\n";
    }
    h += "<div class=\"thumbs\">\n";
    for s in shown {
        let name = gallery_name(&s.id);
        h += "<figure>";
        if gallery.contains(&name) {
            h += &format!(
                "<a href=\"gallery/{n}\"><img src=\"gallery/{n}\" loading=\"lazy\" alt=\"{id}\"></a>",
                n = esc(&name),
                id = esc(&s.id)
            );
        }
        let mut what = match (&s.error, s.prediction) {
            (Some(e), _) => format!("error: {e}"),
            (None, Some([x, y])) => format!("predicted ({x:.1}, {y:.1})"),
            (None, None) => format!("no point: {}", s.raw),
        };
        if let Some(z) = &s.zoom {
            for (k, st) in z.steps.iter().enumerate() {
                let [x1, y1, x2, y2] = st.crop;
                what += &format!(
                    "; step {k}: box ({x1}, {y1})–({x2}, {y2}) → ({:.1}, {:.1}){}",
                    st.point[0],
                    st.point[1],
                    if z.depths.get(k).is_some_and(|d| d.correct) {
                        " hit"
                    } else {
                        ""
                    }
                );
            }
            what += &format!("; {}", z.stopped);
        }
        h += &format!(
            "<figcaption><b class=\"{cls}\">{verdict}</b> {id}<br>{inst}<br><span class=\"muted\">{what}</span>\
             </figcaption></figure>\n",
            cls = if s.correct { "ok" } else { "miss" },
            verdict = if s.correct { "hit" } else { "miss" },
            id = esc(&s.id),
            inst = esc(&s.instruction),
            what = esc(&what)
        );
    }
    h += "</div>\n</body></html>\n";
    h
}

/// The distribution of per-sample latencies as an inline SVG histogram, with its percentiles.
fn latency_svg(results: &[SampleResult]) -> String {
    let mut ms: Vec<f64> = results
        .iter()
        .filter(|r| r.error.is_none() && r.latency_ms.is_finite())
        .map(|r| r.latency_ms)
        .collect();
    if ms.is_empty() {
        return String::new();
    }
    ms.sort_by(f64::total_cmp);
    let q = |p: f64| ms[((ms.len() - 1) as f64 * p).round() as usize];
    let (lo, hi) = (ms[0], ms[ms.len() - 1]);
    const BINS: usize = 20;
    let width = ((hi - lo) / BINS as f64).max(1e-9);
    let mut counts = [0usize; BINS];
    for &m in &ms {
        counts[(((m - lo) / width) as usize).min(BINS - 1)] += 1;
    }
    let top = *counts.iter().max().unwrap_or(&1) as f64;
    let (w, h) = (600.0, 140.0);
    let mut svg = format!(
        "<h2>Latency</h2>\n<p id=\"latency\">{} samples: median {:.0} ms, p90 {:.0} ms, p99 {:.0} ms, \
         min {:.0} ms, max {:.0} ms</p>\n<svg width=\"{w}\" height=\"{}\" viewBox=\"0 0 {w} {}\" role=\"img\" \
         aria-label=\"latency histogram\">\n",
        ms.len(),
        q(0.5),
        q(0.9),
        q(0.99),
        lo,
        hi,
        h + 20.0,
        h + 20.0
    );
    let bw = w / BINS as f64;
    for (i, &c) in counts.iter().enumerate() {
        let bh = if top > 0.0 { h * c as f64 / top } else { 0.0 };
        svg += &format!(
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#2f81f7\"><title>{:.0}–{:.0} ms: \
             {c}</title></rect>\n",
            i as f64 * bw + 1.0,
            h - bh,
            bw - 2.0,
            bh,
            lo + i as f64 * width,
            lo + (i + 1) as f64 * width
        );
    }
    svg += &format!(
        "<text x=\"0\" y=\"{:.0}\" font-size=\"11\" fill=\"#6a7385\">{lo:.0} ms</text><text x=\"{w}\" y=\"{:.0}\" \
         font-size=\"11\" fill=\"#6a7385\" text-anchor=\"end\">{hi:.0} ms</text>\n</svg>\n",
        h + 15.0,
        h + 15.0
    );
    svg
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
            zoom: None,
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
    #[test]
    fn markdown_cells_cannot_break_the_table() {
        assert_eq!(md_cell("a|b\nc<script>&"), "a\\|b c&lt;script&gt;&amp;");
    }
}
