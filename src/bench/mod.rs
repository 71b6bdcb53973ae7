//! `gta1 bench`: ScreenSpot-style benchmark runner. Local mode runs the model in process and encodes each
//! screenshot once for all its instructions; remote mode sends each sample to one of several OpenAI-compatible
//! endpoints (ours or vLLM). Results are appended to `results.jsonl` and fsynced per line, so `--resume` after a
//! crash or Ctrl-C loses nothing.

pub mod dataset;
pub mod report;
pub mod score;

use crate::engine::{Engine, GroundJob};
use crate::error::{Error, Result};
use crate::grounding::coords::{MappedPoint, Size};
use crate::grounding::parse::ParsedPoint;
use crate::grounding::profile::{ContentOrder, Profile};
use crate::grounding::ZoomTrace;
use crate::grounding::{read_answer, GroundOptions};
use crate::preprocess::smart_resize;
use base64::Engine as _;
use dataset::{Dataset, Sample};
use report::SampleResult;
use score::{judge, Target, Verdict};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Where predictions come from.
pub enum Predictor<'a> {
    /// The model in process, through the same engine (queue, image and prefix caches) as `gta1 serve`.
    Local {
        engine: &'a Engine,
        profile: Box<Profile>,
    },
    Remote(Box<Remote>),
}

/// Remote mode: OpenAI-compatible endpoints asked with a profile's request.
pub struct Remote {
    pub endpoints: Vec<String>,
    pub api_key: Option<String>,
    pub profile: Profile,
    /// Concurrent requests per endpoint.
    pub concurrency: usize,
    pub api: RemoteApi,
    /// Longest one try of a request may take (`--request-timeout`); a try that runs out is retried once.
    pub request_timeout: Duration,
}

/// Tries of one sample's request that may end by timing out (each gets the whole `request_timeout`).
const TIMEOUT_TRIES: usize = 2;

/// `url` with its user name and password (if any) replaced by `***`: how an endpoint appears in messages,
/// `results.jsonl` and reports.
pub fn redact_url(url: &str) -> String {
    match url::Url::parse(url) {
        Ok(mut u) if !u.username().is_empty() || u.password().is_some() => {
            let _ = u.set_username("***");
            let _ = u.set_password(None);
            u.to_string()
        }
        _ => url.to_string(),
    }
}

/// `text` with `endpoint`'s credentials (its user info as the URL spells it, which is how libraries print
/// it, and the password wherever it appears) replaced by `***`: for messages that quote a URL.
fn scrub(text: &str, endpoint: &str) -> String {
    let Ok(u) = url::Url::parse(endpoint) else {
        return text.to_string();
    };
    let (user, pass) = (u.username(), u.password().unwrap_or(""));
    let mut out = text.to_string();
    if !pass.is_empty() {
        out = out.replace(&format!("{user}:{pass}@"), "***@");
        // Bare, only where it cannot be an ordinary word of the message.
        if pass.len() >= 6 {
            out = out.replace(pass, "***");
        }
    }
    if !user.is_empty() {
        out = out.replace(&format!("//{user}@"), "//***@");
    }
    out
}

/// Whether a transport error is a timeout (the try ran out of `request_timeout`).
fn is_timeout(e: &ureq::Transport) -> bool {
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        if let Some(io) = s.downcast_ref::<std::io::Error>() {
            return matches!(
                io.kind(),
                std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
            );
        }
        source = s.source();
    }
    e.to_string().contains("timed out")
}

/// The answer's point as written, in native and resized pixels (unclamped), and the image's native size.
#[derive(Debug, Clone, Copy)]
struct Predicted {
    parsed: ParsedPoint,
    point: MappedPoint,
    original: Size,
    /// The point is a zoom walk's, already in native pixels: the answer-format rules (OSWorld-G's relative
    /// coordinates) do not apply to it.
    zoomed: bool,
}

type Prediction = Option<Predicted>;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemoteApi {
    /// `/v1/chat/completions` with the profile's prompt (works with vLLM too).
    Chat,
    /// gta1's native `/v1/ground`.
    Ground,
}

#[derive(Debug, Clone, Default)]
pub struct BenchOptions {
    pub limit: Option<usize>,
    pub filters: Vec<(String, String)>,
    pub max_pixels: Option<usize>,
    pub resume: bool,
    pub gallery: bool,
    /// Draw every sample, not only the misses (implies `gallery`).
    pub gallery_all: bool,
    pub out: PathBuf,
    /// Print progress lines (when stderr is not a terminal) at most this often.
    pub progress_every: Duration,
    /// Zoom-in refinement (in process, or a gta1 endpoint's `/v1/ground`): every depth up to D is scored
    /// from the one walk.
    pub zoom: Option<crate::grounding::zoom::ZoomOptions>,
}

/// Selects the samples to run: filters (`key=value` on labels or `category`), then `limit`.
pub fn select(ds: &Dataset, opts: &BenchOptions) -> Vec<Sample> {
    let mut v: Vec<Sample> = ds
        .samples
        .iter()
        .filter(|s| {
            opts.filters.iter().all(|(k, val)| {
                if k == "category" {
                    s.categories.iter().any(|c| c == val)
                } else {
                    s.labels.get(k).is_some_and(|x| x == val)
                }
            })
        })
        .cloned()
        .collect();
    if let Some(n) = opts.limit {
        v.truncate(n);
    }
    v
}

/// Appends results, one fsynced JSON line each.
struct ResultsFile {
    file: std::fs::File,
}

impl ResultsFile {
    fn append(&mut self, r: &SampleResult) -> Result<()> {
        let mut line = serde_json::to_string(r).expect("results serialise");
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .map_err(|e| Error::io("results.jsonl", e))?;
        self.file
            .sync_data()
            .map_err(|e| Error::io("results.jsonl", e))
    }
}

/// Reads `results.jsonl`, tolerating a torn last line from a crash.
pub fn read_results(path: &Path) -> Vec<SampleResult> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Largest answer body read from a remote endpoint.
const MAX_ANSWER_BYTES: u64 = 4 << 20;
/// Bytes of a raw answer (or error) kept in the results and reports; the rest is cut, saying how much.
const MAX_RAW_BYTES: usize = 4096;

/// `raw` cut to [`MAX_RAW_BYTES`] at a character boundary, saying how much was cut.
fn capped(raw: String) -> String {
    if raw.len() <= MAX_RAW_BYTES {
        return raw;
    }
    let mut end = MAX_RAW_BYTES;
    while !raw.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… [{} more bytes cut]", &raw[..end], raw.len() - end)
}

/// A point in native pixels of a screenshot of `original` size in the frame the dataset's box is in:
/// ScreenSpot-Pro normalises the box by the record's img_size and the point by the image read.
fn in_box_frame(
    sample: &Sample,
    (x, y): (f64, f64),
    original: crate::preprocess::Size,
) -> (f64, f64) {
    match sample.rules.box_frame {
        Some((fw, fh)) => (
            x / original.width as f64 * fw,
            y / original.height as f64 * fh,
        ),
        None => (x, y),
    }
}

/// Whether a point in native pixels hits the sample's target, as the dataset's official script judges it.
fn hits(sample: &Sample, native: (f64, f64), original: crate::preprocess::Size) -> bool {
    judge(Some(in_box_frame(sample, native, original)), &sample.target) == Verdict::Correct
}

/// With zoom the prediction is the walk's last good point (in native pixels, and in the first call's
/// resized image), when the walk moved it.
fn follow_walk(pred: &mut Prediction, z: &ZoomTrace, resized: Size) {
    if let (Some(p), Some(last)) = (pred.as_mut(), z.refined()) {
        p.point = last.mapped(p.original, resized);
        p.parsed.x = last.x;
        p.parsed.y = last.y;
        p.zoomed = true;
    }
}

/// A zoom walk as the results keep it, each depth 0..=`depth` judged.
fn zoom_record(
    sample: &Sample,
    z: &ZoomTrace,
    depth: usize,
    original: crate::preprocess::Size,
) -> report::ZoomRecord {
    let steps: Vec<report::ZoomStepRecord> = z
        .steps
        .iter()
        .map(|s| report::ZoomStepRecord {
            crop: [s.crop.x1, s.crop.y1, s.crop.x2, s.crop.y2],
            point: [s.x, s.y],
            confidence: s.confidence,
            time_ms: s.time_ms,
        })
        .collect();
    let depths = (0..=depth)
        .map(|k| {
            let upto = &steps[..steps.len().min(k + 1)];
            report::DepthRecord {
                correct: upto
                    .last()
                    .is_some_and(|s| hits(sample, (s.point[0], s.point[1]), original)),
                time_ms: upto.iter().map(|s| s.time_ms).sum(),
                calls: upto.len().max(1),
            }
        })
        .collect();
    report::ZoomRecord {
        steps,
        stopped: z.stopped.clone(),
        depths,
    }
}

fn record(
    sample: &Sample,
    raw: String,
    point: Prediction,
    latency_ms: f64,
    error: Option<String>,
) -> SampleResult {
    let rules = sample.rules;
    let raw = capped(raw);
    let error = error.map(capped);
    // A point that overflowed (±inf, NaN) is no point: the sample is a miss with its raw answer, kept in
    // every report (JSON has no infinity, so such a line would not read back).
    let point = point.filter(|p| {
        [
            p.parsed.x,
            p.parsed.y,
            p.point.native.x,
            p.point.native.y,
            p.point.resized.x,
            p.point.resized.y,
        ]
        .iter()
        .all(|v| v.is_finite())
    });
    let native = point.map(|p| {
        let (px, py) = (p.parsed.x, p.parsed.y);
        if rules.relative_if_unit
            && !p.zoomed
            && (0.0..=1.0).contains(&px)
            && (0.0..=1.0).contains(&py)
        {
            // OSWorld-G's parser: coordinates all within [0, 1] are relative to the image.
            (px * p.original.width as f64, py * p.original.height as f64)
        } else {
            (p.point.native.x, p.point.native.y)
        }
    });
    let (verdict, correct) = if error.is_some() {
        (Verdict::WrongFormat, false)
    } else if native.is_none() && rules.unparseable_as_origin {
        // OSWorld-G scores an unparseable answer as the point (0, 0); it still counts as "wrong format".
        let hit = judge(Some((0.0, 0.0)), &sample.target) == Verdict::Correct;
        (Verdict::WrongFormat, hit)
    } else {
        let judged = match point {
            Some(p) => native.map(|n| in_box_frame(sample, n, p.original)),
            None => native,
        };
        let v = judge(judged, &sample.target);
        (v, v == Verdict::Correct)
    };
    SampleResult {
        id: sample.id.clone(),
        image: sample.image.display().to_string(),
        instruction: sample.instruction.clone(),
        prediction: native.map(|(x, y)| [x, y]),
        prediction_resized: point.map(|p| [p.point.resized.x, p.point.resized.y]),
        raw,
        correct,
        verdict,
        latency_ms,
        labels: sample.labels.clone(),
        categories: sample.categories.clone(),
        error,
        refusal_item: sample.target == Target::Refusal,
        zoom: None,
    }
}

struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: usize,
    last: Instant,
    every: Duration,
    start: Instant,
}

impl Progress {
    fn new(total: usize, every: Duration) -> Self {
        let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} samples  {per_sec}  eta {eta}",
                )
                .expect("valid template"),
            );
            b
        });
        Self {
            bar,
            total,
            done: 0,
            last: Instant::now(),
            every,
            start: Instant::now(),
        }
    }
    fn tick(&mut self) {
        self.done += 1;
        if let Some(b) = &self.bar {
            b.inc(1);
        } else if self.last.elapsed() >= self.every || self.done == self.total {
            let rate = self.done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
            let eta = (self.total - self.done) as f64 / rate.max(1e-9);
            eprintln!(
                "bench: {}/{} samples, {rate:.2}/s, eta {eta:.0} s",
                self.done, self.total
            );
            self.last = Instant::now();
        }
    }
}

fn profile_of(p: &Predictor) -> Profile {
    match p {
        Predictor::Local { profile, .. } => (**profile).clone(),
        Predictor::Remote(r) => r.profile.clone(),
    }
}

/// The profile's published figure for this dataset (OSWorld-G: refined or original instructions by the file).
fn paper_comparison(ds: &Dataset, p: &Profile, measured: f64) -> Option<report::PaperComparison> {
    let f = &p.paper;
    let published = match ds.format {
        dataset::Format::ScreenspotPro => f.screenspot_pro,
        dataset::Format::ScreenspotV2 => f.screenspot_v2,
        dataset::Format::OsworldG if ds.refined => f.osworld_g_refined,
        dataset::Format::OsworldG => f.osworld_g,
        dataset::Format::Screenspot => None,
    }?;
    Some(report::PaperComparison {
        profile: p.name.clone(),
        source: f.source.clone().unwrap_or_else(|| "published".into()),
        published,
        measured,
        difference: ((measured - published) * 10.0).round() / 10.0,
    })
}

/// What makes two runs the same run: `--resume` continues a run only when this matches (`OUT/run.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunManifest {
    pub format: dataset::Format,
    /// SHA-256 of every sample (id, image path, instruction, target, labels), in order: the dataset files'
    /// content as loaded.
    pub dataset_sha256: String,
    pub samples: usize,
    /// The model served in process, or `remote`.
    pub model: String,
    pub profile: String,
    pub max_pixels: Option<usize>,
    /// `chat` or `ground` for remote runs.
    pub remote_api: Option<String>,
    /// `--zoom` D and `--zoom-below-confidence`.
    #[serde(default)]
    pub zoom_depth: Option<usize>,
    #[serde(default)]
    pub zoom_below_confidence: Option<f64>,
}

impl RunManifest {
    fn of(ds: &Dataset, backend: &Predictor, opts: &BenchOptions) -> Self {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        for s in &ds.samples {
            let line = serde_json::json!([s.id, s.image, s.instruction, s.target, s.labels]);
            h.update(line.to_string().as_bytes());
            h.update(b"\n");
        }
        let digest: [u8; 32] = h.finalize().into();
        let (model, profile, remote_api) = match backend {
            Predictor::Local { engine, profile } => {
                (engine.model_name.to_string(), profile.name.clone(), None)
            }
            Predictor::Remote(r) => (
                "remote".to_string(),
                r.profile.name.clone(),
                Some(match r.api {
                    RemoteApi::Chat => "chat".to_string(),
                    RemoteApi::Ground => "ground".to_string(),
                }),
            ),
        };
        Self {
            format: ds.format,
            dataset_sha256: hex::encode(digest),
            samples: ds.samples.len(),
            model,
            profile,
            max_pixels: opts.max_pixels,
            remote_api,
            zoom_depth: opts.zoom.map(|z| z.depth),
            zoom_below_confidence: opts.zoom.and_then(|z| z.below_confidence),
        }
    }

    /// The fields in which `self` (this run) differs from `other` (the one in OUT), for the message.
    fn differences(&self, other: &RunManifest) -> Vec<String> {
        let a = serde_json::to_value(self).unwrap_or_default();
        let b = serde_json::to_value(other).unwrap_or_default();
        a.as_object()
            .into_iter()
            .flatten()
            .filter(|(k, v)| b.get(k.as_str()) != Some(v))
            .map(|(k, v)| {
                format!(
                    "{k}: {} in OUT, {v} now",
                    b.get(k.as_str()).cloned().unwrap_or_default()
                )
            })
            .collect()
    }
}

/// Runs the benchmark, writing `results.jsonl`, `report.json`, `report.md` (and `gallery/`) into `opts.out`.
pub fn run(ds: &Dataset, backend: Predictor, opts: &BenchOptions) -> Result<report::Report> {
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;
    let results_path = opts.out.join("results.jsonl");
    let manifest_path = opts.out.join("run.json");
    let manifest = RunManifest::of(ds, &backend, opts);
    let profile = profile_of(&backend);
    let selected = select(ds, opts);
    if opts.resume && results_path.exists() {
        // Resuming into the results of another run would mix two runs' numbers in one report.
        let theirs: Option<RunManifest> = std::fs::read_to_string(&manifest_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        match theirs {
            None => {
                return Err(Error::Input(format!(
                    "--resume: {} has results but no readable run.json, so it cannot be told apart from \
                     another run; use a new --out (or run without --resume to start over)",
                    opts.out.display()
                )))
            }
            Some(t) if t != manifest => {
                return Err(Error::Input(format!(
                    "--resume: {} holds results of another run ({}); use a new --out, or run without \
                     --resume to start over",
                    opts.out.display(),
                    manifest.differences(&t).join("; ")
                )))
            }
            Some(_) => {}
        }
    }
    if !opts.resume && results_path.exists() {
        std::fs::remove_file(&results_path).map_err(|e| Error::io(&results_path, e))?;
    }
    std::fs::write(
        &manifest_path,
        serde_json::to_string_pretty(&manifest).expect("manifest serialises"),
    )
    .map_err(|e| Error::io(&manifest_path, e))?;
    let done: HashSet<String> = read_results(&results_path)
        .into_iter()
        .map(|r| r.id)
        .collect();
    let todo: Vec<Sample> = selected
        .iter()
        .filter(|s| !done.contains(&s.id))
        .cloned()
        .collect();
    // Repair a torn last line so appends start on a fresh line.
    if let Ok(text) = std::fs::read_to_string(&results_path) {
        if !text.is_empty() && !text.ends_with('\n') {
            let keep: String = text
                .lines()
                .filter(|l| serde_json::from_str::<SampleResult>(l).is_ok())
                .map(|l| format!("{l}\n"))
                .collect();
            std::fs::write(&results_path, keep).map_err(|e| Error::io(&results_path, e))?;
        }
    }
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&results_path)
        .map_err(|e| Error::io(&results_path, e))?;
    let out = Arc::new(Mutex::new(ResultsFile { file }));
    let progress = Arc::new(Mutex::new(Progress::new(todo.len(), opts.progress_every)));
    match backend {
        Predictor::Local { engine, profile } => {
            run_local(engine, &profile, &todo, opts, &out, &progress)?
        }
        Predictor::Remote(r) => run_remote(&r, &todo, opts, &out, &progress)?,
    }
    if let Some(b) = &progress.lock().unwrap().bar {
        b.finish_and_clear();
    }
    // The report covers the selected samples, from the file (so resumed runs include earlier results).
    let wanted: HashSet<&str> = selected.iter().map(|s| s.id.as_str()).collect();
    let mut by_id: BTreeMap<String, SampleResult> = BTreeMap::new();
    for r in read_results(&results_path) {
        if wanted.contains(r.id.as_str()) {
            by_id.insert(r.id.clone(), r);
        }
    }
    let order: Vec<SampleResult> = selected
        .iter()
        .filter_map(|s| by_id.get(&s.id).cloned())
        .collect();
    let mut rep = report::build(ds.format, &order);
    rep.paper = paper_comparison(ds, &profile, rep.overall.accuracy);
    let json = serde_json::to_string_pretty(&rep).expect("report serialises");
    std::fs::write(opts.out.join("report.json"), json)
        .map_err(|e| Error::io(opts.out.join("report.json"), e))?;
    std::fs::write(opts.out.join("report.md"), report::markdown(&rep))
        .map_err(|e| Error::io(opts.out.join("report.md"), e))?;
    let drawn = if opts.gallery || opts.gallery_all {
        write_gallery(
            &selected,
            &order,
            &opts.out.join("gallery"),
            opts.gallery_all,
        )
    } else {
        Default::default()
    };
    std::fs::write(
        opts.out.join("report.html"),
        report::html(&rep, &order, &drawn, opts.gallery_all),
    )
    .map_err(|e| Error::io(opts.out.join("report.html"), e))?;
    Ok(rep)
}

fn run_local(
    engine: &Engine,
    profile: &Profile,
    todo: &[Sample],
    opts: &BenchOptions,
    out: &Mutex<ResultsFile>,
    progress: &Mutex<Progress>,
) -> Result<()> {
    // Samples of one screenshot run back to back, so the engine's image and prefix caches serve all but the
    // first of them (its vision pass and prompt prefix are reused).
    let mut groups: Vec<(PathBuf, Vec<&Sample>)> = Vec::new();
    for s in todo {
        match groups.iter_mut().find(|(p, _)| *p == s.image) {
            Some((_, v)) => v.push(s),
            None => groups.push((s.image.clone(), vec![s])),
        }
    }
    let gopts = GroundOptions {
        max_pixels: opts.max_pixels,
        zoom: opts.zoom,
        ..Default::default()
    };
    for (path, samples) in groups {
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) => {
                let msg = format!("cannot read image {}: {e}", path.display());
                for s in samples {
                    out.lock().unwrap().append(&record(
                        s,
                        String::new(),
                        None,
                        0.0,
                        Some(msg.clone()),
                    ))?;
                    progress.lock().unwrap().tick();
                }
                continue;
            }
        };
        for s in samples {
            let t = Instant::now();
            let job = GroundJob {
                image: bytes.clone(),
                instructions: vec![s.instruction.clone()],
                opts: gopts.clone(),
            };
            let r = match engine.ground_blocking(job) {
                Ok((sizes, mut results)) => {
                    let r = results.remove(0);
                    let (parsed, point) = read_answer(
                        &r.raw,
                        profile.coordinates,
                        sizes.resized,
                        sizes.original,
                        false,
                    );
                    let mut pred = parsed.zip(point).map(|(parsed, point)| Predicted {
                        parsed,
                        point,
                        original: sizes.original,
                        zoomed: false,
                    });
                    if let Some(z) = &r.zoom {
                        follow_walk(&mut pred, z, sizes.resized);
                    }
                    let mut rec = record(s, r.raw, pred, r.timings.total, None);
                    if let (Some(z), Some(o)) = (&r.zoom, &opts.zoom) {
                        rec.zoom = Some(zoom_record(s, z, o.depth, sizes.original));
                    }
                    rec
                }
                Err(e) => record(
                    s,
                    String::new(),
                    None,
                    t.elapsed().as_secs_f64() * 1e3,
                    Some(e.to_string()),
                ),
            };
            out.lock().unwrap().append(&r)?;
            progress.lock().unwrap().tick();
        }
    }
    Ok(())
}

fn mime_of(path: &Path) -> &'static str {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("webp") => "image/webp",
        _ => "image/png",
    }
}

/// A remote answer: the raw text, the point, and with `--zoom` the walk and the screenshot's size.
type RemoteAnswer = (String, Prediction, Option<(ZoomTrace, Size)>);

/// One sample against one endpoint, sent with its screenshot's session id: returns (raw answer,
/// native+resized point).
fn remote_sample(
    agent: &ureq::Agent,
    remote: &Remote,
    endpoint: &str,
    session: &str,
    s: &Sample,
    max_pixels: Option<usize>,
    zoom: Option<crate::grounding::zoom::ZoomOptions>,
) -> std::result::Result<RemoteAnswer, String> {
    let (profile, api) = (&remote.profile, remote.api);
    let bytes = std::fs::read(&s.image)
        .map_err(|e| format!("cannot read image {}: {e}", s.image.display()))?;
    let (nw, nh) = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?
        .into_dimensions()
        .map_err(|e| format!("cannot read image {}: {e}", s.image.display()))?;
    let (nw, nh) = (nw as usize, nh as usize);
    let max = max_pixels.unwrap_or(profile.max_pixels);
    let (rh, rw) = smart_resize(nh, nw, 28, profile.min_pixels, max).map_err(|e| e.to_string())?;
    let url = format!(
        "data:{};base64,{}",
        mime_of(&s.image),
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    let base = server_root(endpoint);
    let (path, body) = match api {
        RemoteApi::Ground => {
            let mut body =
                serde_json::json!({"image": url, "instruction": s.instruction, "max_pixels": max});
            if let Some(z) = zoom {
                body["zoom"] = serde_json::json!({"depth": z.depth, "below_confidence": z.below_confidence,
                    "shrink": z.shrink, "min_crop": z.min_crop, "center": z.center, "prezoom": z.prezoom});
            }
            ("/v1/ground", body)
        }
        RemoteApi::Chat => {
            let image = serde_json::json!({"type": "image_url", "image_url": {"url": url}});
            let text =
                serde_json::json!({"type": "text", "text": profile.user_text(&s.instruction)});
            let parts = match profile.content_order {
                ContentOrder::ImageFirst => vec![image, text],
                ContentOrder::TextFirst => vec![text, image],
            };
            let mut messages = Vec::new();
            if let Some(sys) = profile.system_text(rw, rh) {
                messages.push(serde_json::json!({"role": "system", "content": sys}));
            }
            messages.push(serde_json::json!({"role": "user", "content": parts}));
            (
                "/v1/chat/completions",
                serde_json::json!({"model": profile.name, "messages": messages, "max_tokens": profile.max_new_tokens,
                                   "temperature": 0.0}),
            )
        }
    };
    // The pixel-budget extension goes to OpenAI-style servers only when asked for (others may reject it).
    let mut body = body;
    if let (RemoteApi::Chat, Some(m)) = (api, max_pixels) {
        body["max_pixels"] = serde_json::json!(m);
    }
    let mut backoff = Duration::from_millis(200);
    let mut timeouts = 0usize;
    let shown = redact_url(endpoint);
    let endpoint = shown.as_str();
    let v: serde_json::Value = loop {
        let mut req = agent
            .post(&format!("{base}{path}"))
            .set("content-type", "application/json")
            .set(crate::server::SESSION_HEADER, session);
        if let Some(k) = &remote.api_key {
            req = req.set("authorization", &format!("Bearer {k}"));
        }
        match req
            .timeout(remote.request_timeout)
            .send_string(&body.to_string())
        {
            // Redirects are not followed (the agent's `redirects(0)`): a POST is not replayed elsewhere,
            // and a target such as `file:///etc/passwd` is never requested.
            Ok(r) if (300..400).contains(&r.status()) => {
                let to = r.header("location").map(redact_url).unwrap_or_default();
                return Err(format!(
                    "{endpoint} answered {} redirecting to {to:?}: redirects are not followed; give the \
                     final http(s) URL as --endpoint",
                    r.status()
                ));
            }
            Ok(r) => {
                let mut text = Vec::new();
                r.into_reader()
                    .take(MAX_ANSWER_BYTES + 1)
                    .read_to_end(&mut text)
                    .map_err(|e| format!("reading the answer of {endpoint}: {e}"))?;
                if text.len() as u64 > MAX_ANSWER_BYTES {
                    return Err(format!(
                        "{endpoint} answered with more than {MAX_ANSWER_BYTES} bytes: not an answer to a \
                         grounding request"
                    ));
                }
                break serde_json::from_slice(&text)
                    .map_err(|e| format!("bad JSON from {endpoint}: {e}"))?;
            }
            Err(ureq::Error::Status(code, _))
                if (code == 429 || code >= 500) && backoff < Duration::from_secs(30) =>
            {
                std::thread::sleep(backoff);
                backoff *= 2;
            }
            Err(ureq::Error::Status(code, r)) => {
                let mut text = String::new();
                let _ = r
                    .into_reader()
                    .take(MAX_RAW_BYTES as u64)
                    .read_to_string(&mut text);
                return Err(format!("{endpoint} answered {code}: {text}"));
            }
            // A try that ran out of time is retried once: a silent endpoint costs a sample at most
            // TIMEOUT_TRIES × --request-timeout.
            Err(ureq::Error::Transport(t)) if is_timeout(&t) => {
                timeouts += 1;
                if timeouts >= TIMEOUT_TRIES {
                    return Err(format!(
                        "{endpoint} did not answer within {:?} (--request-timeout), {timeouts} tries",
                        remote.request_timeout
                    ));
                }
            }
            // A dropped connection (a server that closed an idle keep-alive socket, restarted, or is
            // briefly unreachable) is retried with the same backoff; the sample fails only after it.
            Err(ureq::Error::Transport(_)) if backoff < Duration::from_secs(30) => {
                std::thread::sleep(backoff);
                backoff *= 2;
            }
            Err(e) => return Err(format!("{endpoint}: {e}")),
        }
    };
    let raw = match api {
        RemoteApi::Chat => v["choices"][0]["message"]["content"]
            .as_str()
            .unwrap_or_default()
            .to_string(),
        RemoteApi::Ground => v["results"][0]["raw"]
            .as_str()
            .unwrap_or_default()
            .to_string(),
    };
    // The same reading as local mode: the same model scores the same whichever way it is reached.
    let original = Size {
        width: nw,
        height: nh,
    };
    let (parsed, point) = read_answer(
        &raw,
        profile.coordinates,
        Size {
            width: rw,
            height: rh,
        },
        original,
        false,
    );
    let mut pred = parsed.zip(point).map(|(parsed, point)| Predicted {
        parsed,
        point,
        original,
        zoomed: false,
    });
    let trace = match zoom {
        None => None,
        Some(_) => {
            let t: ZoomTrace = serde_json::from_value(v["results"][0]["zoom"].clone()).map_err(|e| {
                format!(
                    "{endpoint} answered without readable zoom steps ({e}): --zoom needs a gta1 endpoint \
                     (--remote-api ground)"
                )
            })?;
            follow_walk(
                &mut pred,
                &t,
                Size {
                    width: rw,
                    height: rh,
                },
            );
            Some((t, original))
        }
    };
    Ok((raw, pred, trace))
}

/// A screenshot's session id (`run-<this run's random tag>-shot-` and 16 hex digits of the SHA-256 of its
/// bytes; of its path when it cannot be read, which its request then reports) and the endpoint of `n` that
/// serves it. The random tag keeps the id unguessable: under `--cache-scope session` the id is also a cache
/// boundary, which a bare hash of a screenshot another client has would not be.
fn screenshot_session(run: &str, image: &Path, n: usize) -> (String, usize) {
    use sha2::{Digest, Sha256};
    let digest: [u8; 32] = match std::fs::read(image) {
        Ok(bytes) => Sha256::digest(&bytes).into(),
        Err(_) => Sha256::digest(image.to_string_lossy().as_bytes()).into(),
    };
    let id = hex::encode(&digest[..8]);
    let slot = u64::from_be_bytes(digest[..8].try_into().expect("8 bytes")) % n.max(1) as u64;
    (format!("run-{run}-shot-{id}"), slot as usize)
}

/// 8 random hex digits for this run's session ids (the system's random source; the clock and pid where
/// there is none).
fn run_tag() -> String {
    use std::io::Read;
    let mut b = [0u8; 4];
    let random = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut b));
    if random.is_err() {
        use sha2::{Digest, Sha256};
        let seed = format!("{:?}{}", std::time::SystemTime::now(), std::process::id());
        b.copy_from_slice(&Sha256::digest(seed.as_bytes())[..4]);
    }
    hex::encode(b)
}

/// The server's root URL from an `--endpoint` given either way (`http://host:8000` or OpenAI's base URL
/// `http://host:8000/v1`).
fn server_root(endpoint: &str) -> &str {
    endpoint.trim_end_matches('/').trim_end_matches("/v1")
}

fn run_remote(
    remote: &Remote,
    todo: &[Sample],
    opts: &BenchOptions,
    out: &Mutex<ResultsFile>,
    progress: &Mutex<Progress>,
) -> Result<()> {
    let endpoints = &remote.endpoints;
    if endpoints.is_empty() {
        return Err(Error::Input(
            "remote mode needs at least one --endpoint".into(),
        ));
    }
    let agent = ureq::AgentBuilder::new()
        .timeout(remote.request_timeout)
        .redirects(0)
        .build();
    // A mistyped endpoint fails the run at once, not each sample after its retries: any HTTP answer to
    // GET /v1/models (even 404 or 401) shows a server is there.
    for endpoint in endpoints {
        let url = format!("{}/v1/models", server_root(endpoint));
        if let Err(ureq::Error::Transport(t)) =
            agent.get(&url).timeout(Duration::from_secs(10)).call()
        {
            return Err(Error::Input(scrub(
                &format!(
                    "cannot reach the endpoint {}: {t}; is the server running, and is the URL right?",
                    redact_url(endpoint)
                ),
                endpoint,
            )));
        }
    }
    // Every request of one screenshot goes to one endpoint, with the screenshot's session id, so that its
    // 2nd..nth instructions find its vision encoding in that server's caches.
    let mut queues: Vec<Vec<(&Sample, String)>> = vec![Vec::new(); endpoints.len()];
    // A screenshot is read and hashed once, however many instructions it has.
    let run = run_tag();
    let mut sessions: HashMap<&Path, (String, usize)> = HashMap::new();
    for s in todo {
        let (session, slot) = sessions
            .entry(s.image.as_path())
            .or_insert_with(|| screenshot_session(&run, &s.image, endpoints.len()))
            .clone();
        queues[slot].push((s, session));
    }
    let next: Vec<Mutex<usize>> = queues.iter().map(|_| Mutex::new(0)).collect();
    let failure: Mutex<Option<Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        // `concurrency` workers per endpoint, each taking the next sample of its endpoint's queue.
        for w in 0..endpoints.len() * remote.concurrency.max(1) {
            let e = w % endpoints.len();
            let endpoint = &endpoints[e];
            let (queue, next, failure, agent) = (&queues[e], &next[e], &failure, &agent);
            scope.spawn(move || loop {
                let i = {
                    let mut n = next.lock().unwrap();
                    let i = *n;
                    *n += 1;
                    i
                };
                let Some((s, session)) = queue.get(i) else {
                    break;
                };
                let t = Instant::now();
                // A panic in one sample (a library's, on an answer nobody foresaw) fails that sample only:
                // the run goes on and its report is written.
                let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    remote_sample(
                        agent,
                        remote,
                        endpoint,
                        session,
                        s,
                        opts.max_pixels,
                        opts.zoom,
                    )
                }))
                .unwrap_or_else(|_| {
                    Err(format!(
                        "the request to {} failed inside gta1 (a panic); see the log",
                        redact_url(endpoint)
                    ))
                })
                .map_err(|e| scrub(&e, endpoint));
                let r = match answer {
                    Ok((raw, point, trace)) => {
                        let mut rec = record(s, raw, point, t.elapsed().as_secs_f64() * 1e3, None);
                        if let (Some((z, size)), Some(o)) = (&trace, &opts.zoom) {
                            rec.zoom = Some(zoom_record(s, z, o.depth, *size));
                        }
                        rec
                    }
                    Err(e) => record(
                        s,
                        String::new(),
                        None,
                        t.elapsed().as_secs_f64() * 1e3,
                        Some(e),
                    ),
                };
                if let Err(e) = out.lock().unwrap().append(&r) {
                    *failure.lock().unwrap() = Some(e);
                    break;
                }
                progress.lock().unwrap().tick();
            });
        }
    });
    match failure.into_inner().unwrap() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Images of the misses (or, with `all`, of every sample) with the ground-truth target (green) and the
/// predicted point (red), named by [`report::gallery_name`]; returns the names written (for `report.html`).
fn write_gallery(
    samples: &[Sample],
    results: &[SampleResult],
    dir: &Path,
    all: bool,
) -> std::collections::BTreeSet<String> {
    let mut written = std::collections::BTreeSet::new();
    if let Err(e) = std::fs::create_dir_all(dir) {
        tracing::warn!("no gallery: cannot create {}: {e}", dir.display());
        return written;
    }
    let by_id: HashMap<&str, &SampleResult> = results.iter().map(|r| (r.id.as_str(), r)).collect();
    for s in samples {
        let Some(r) = by_id.get(s.id.as_str()) else {
            continue;
        };
        if r.correct && !all {
            continue;
        }
        let Ok(rgb) = std::fs::read(&s.image)
            .map_err(|e| Error::io(&s.image, e))
            .and_then(|b| {
                crate::preprocess::decode_rgb(&b, crate::preprocess::DEFAULT_MAX_DECODED_PIXELS)
            })
        else {
            continue;
        };
        let Some(mut img) =
            image::RgbImage::from_raw(rgb.width as u32, rgb.height as u32, rgb.data)
        else {
            continue;
        };
        draw_target(&mut img, &s.target, r.prediction);
        let name = report::gallery_name(&s.id);
        let p = dir.join(&name);
        // One picture that cannot be written costs that picture, not the report.
        match img.save(&p) {
            Ok(()) => {
                written.insert(name);
            }
            Err(e) => tracing::warn!("gallery: cannot write {}: {e}", p.display()),
        }
    }
    written
}

/// The target (green) and the predicted point (red) on a sample's picture. Everything drawn is clipped to
/// the picture first, so coordinates of any size (±1e15, infinity) cost nothing.
fn draw_target(img: &mut image::RgbImage, target: &Target, prediction: Option<[f64; 2]>) {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let green = [0, 200, 0];
    let line = |img: &mut image::RgbImage, a: (f64, f64), b: (f64, f64), c: [u8; 3]| {
        let Some((a, b)) = clip_segment(a, b, w, h) else {
            return;
        };
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) as u64).max(1);
        for k in 0..=steps {
            let f = k as f64 / steps as f64;
            let (x, y) = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
            if x >= 0.0 && y >= 0.0 && x < w && y < h {
                img.put_pixel(x as u32, y as u32, image::Rgb(c));
            }
        }
    };
    match target {
        Target::Box { x1, y1, x2, y2 } => {
            for t in 0..3 {
                let t = t as f64;
                let (l, r, top, bot) = (x1 + t, x2 - t, y1 + t, y2 - t);
                line(img, (*x1, top), (*x2, top), green);
                line(img, (*x1, bot), (*x2, bot), green);
                line(img, (l, *y1), (l, *y2), green);
                line(img, (r, *y1), (r, *y2), green);
            }
        }
        Target::Polygon { points } => {
            for i in 0..points.len() {
                let (a, b) = (points[i], points[(i + 1) % points.len()]);
                line(img, a, b, green);
            }
        }
        Target::Refusal => {}
    }
    if let Some([x, y]) = prediction.filter(|p| p.iter().all(|v| v.is_finite())) {
        for t in -1..=1 {
            let t = t as f64;
            line(img, (x - 15.0, y + t), (x + 15.0, y + t), [255, 0, 0]);
            line(img, (x + t, y - 15.0), (x + t, y + 15.0), [255, 0, 0]);
        }
    }
}

/// The part of segment a–b inside `[-1, w] × [-1, h]` (Liang–Barsky), or `None` when none is or a
/// coordinate is not a number.
fn clip_segment(a: (f64, f64), b: (f64, f64), w: f64, h: f64) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 + 1.0),
        (dx, w - a.0),
        (-dy, a.1 + 1.0),
        (dy, h - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::dataset::AnswerRules;
    use crate::grounding::coords::Point;
    use crate::grounding::parse::AnswerFormat;

    fn sample(target: Target, rules: AnswerRules) -> Sample {
        Sample {
            rules,
            id: "s".into(),
            image: "x.png".into(),
            instruction: "i".into(),
            target,
            labels: Default::default(),
            categories: vec![],
        }
    }

    fn pred(x: f64, y: f64, native_scale: f64) -> Prediction {
        Some(Predicted {
            parsed: ParsedPoint {
                x,
                y,
                format: AnswerFormat::Paren,
                span: (0, 0),
            },
            point: MappedPoint {
                resized: Point { x, y },
                native: Point {
                    x: x * native_scale,
                    y: y * native_scale,
                },
            },
            original: Size {
                width: 1000,
                height: 500,
            },
            zoomed: false,
        })
    }

    const OSWORLD: AnswerRules = AnswerRules {
        relative_if_unit: true,
        unparseable_as_origin: true,
        box_frame: None,
    };

    #[test]
    fn screenspot_pro_normalises_the_box_by_img_size_and_the_point_by_the_image_read() {
        // The record says 2000×1000; the mirror's file is 1000×500 (pred: original 1000×500).
        let b = Target::Box {
            x1: 800.0,
            y1: 200.0,
            x2: 1200.0,
            y2: 400.0,
        };
        let rules = AnswerRules {
            box_frame: Some((2000.0, 1000.0)),
            ..Default::default()
        };
        // Native (500, 150) on the 1000×500 file is (0.5, 0.3) = (1000, 300) in the record's frame: inside.
        let r = record(
            &sample(b.clone(), rules),
            "(250,75)".into(),
            pred(250.0, 75.0, 2.0),
            0.0,
            None,
        );
        assert!(r.correct);
        assert_eq!(r.prediction, Some([500.0, 150.0]));
        // Without the normalisation the same point misses the box.
        let r = record(
            &sample(b, AnswerRules::default()),
            "(250,75)".into(),
            pred(250.0, 75.0, 2.0),
            0.0,
            None,
        );
        assert!(!r.correct);
    }

    #[test]
    fn osworld_g_reads_unit_coordinates_as_relative_and_no_point_as_the_origin() {
        let b = Target::Box {
            x1: 400.0,
            y1: 100.0,
            x2: 600.0,
            y2: 200.0,
        };
        // (0.5, 0.3) is relative: (500, 150) on the 1000×500 image — inside.
        let r = record(
            &sample(b.clone(), OSWORLD),
            "(0.5,0.3)".into(),
            pred(0.5, 0.3, 2.0),
            0.0,
            None,
        );
        assert!(r.correct);
        assert_eq!(r.prediction, Some([500.0, 150.0]));
        // ScreenSpot reads the same answer in the model's own coordinates: (1, 0.6) native — outside.
        let r = record(
            &sample(b.clone(), AnswerRules::default()),
            "(0.5,0.3)".into(),
            pred(0.5, 0.3, 2.0),
            0.0,
            None,
        );
        assert!(!r.correct);
        // No point: scored as (0, 0), counted as wrong format, correct when the box holds the origin.
        let origin = Target::Box {
            x1: 0.0,
            y1: 0.0,
            x2: 10.0,
            y2: 10.0,
        };
        let r = record(
            &sample(origin.clone(), OSWORLD),
            "no idea".into(),
            None,
            0.0,
            None,
        );
        assert_eq!(r.verdict, Verdict::WrongFormat);
        assert!(r.correct);
        let r = record(&sample(b, OSWORLD), "no idea".into(), None, 0.0, None);
        assert!(!r.correct);
        // ScreenSpot: no point is simply wrong.
        let r = record(
            &sample(origin, AnswerRules::default()),
            "no idea".into(),
            None,
            0.0,
            None,
        );
        assert!(!r.correct);
        // A refusal is still only a negative point; (0, 0) from an unparseable answer is not one.
        let r = record(
            &sample(Target::Refusal, OSWORLD),
            "no idea".into(),
            None,
            0.0,
            None,
        );
        assert!(!r.correct);
        let r = record(
            &sample(Target::Refusal, OSWORLD),
            "(-1,-1)".into(),
            pred(-1.0, -1.0, 2.0),
            0.0,
            None,
        );
        assert!(r.correct);
    }
    /// A box or polygon with coordinates of any size is clipped before drawing: `[-1e15, 1000, 1e15,
    /// 1100]` used to loop over every integer coordinate.
    #[test]
    fn huge_annotations_draw_at_once() {
        let mut img = image::RgbImage::new(200, 100);
        let t = std::time::Instant::now();
        let huge = Target::Box {
            x1: -1e15,
            y1: 10.0,
            x2: 1e15,
            y2: 50.0,
        };
        draw_target(&mut img, &huge, Some([f64::INFINITY, 3.0]));
        let poly = Target::Polygon {
            points: vec![(-1e300, -1e300), (1e300, 50.0), (f64::NAN, 1.0)],
        };
        draw_target(&mut img, &poly, Some([1e18, -1e18]));
        assert!(
            t.elapsed() < std::time::Duration::from_secs(1),
            "{:?}",
            t.elapsed()
        );
        // The visible edge of the huge box is drawn.
        assert_eq!(img.get_pixel(100, 10).0, [0, 200, 0]);
        assert_eq!(
            clip_segment((-5.0, 5.0), (500.0, 5.0), 100.0, 10.0),
            Some(((-1.0, 5.0), (100.0, 5.0)))
        );
        assert_eq!(clip_segment((-5.0, 50.0), (500.0, 50.0), 100.0, 10.0), None);
    }

    /// A point that overflowed is a miss with its raw answer (JSON has no infinity: such a line would not
    /// read back, and the sample vanished from every report); long answers are cut, saying so.
    #[test]
    fn overflowing_points_are_misses_that_keep_their_answer() {
        let b = Target::Box {
            x1: 0.0,
            y1: 0.0,
            x2: 10.0,
            y2: 10.0,
        };
        let r = record(
            &sample(b, AnswerRules::default()),
            "(1e400,5)".into(),
            pred(f64::INFINITY, 5.0, 1.0),
            1.0,
            None,
        );
        assert!(!r.correct);
        assert_eq!(r.prediction, None);
        assert_eq!(r.raw, "(1e400,5)");
        let line = serde_json::to_string(&r).unwrap();
        assert!(
            serde_json::from_str::<SampleResult>(&line).is_ok(),
            "{line}"
        );
        let long = record(
            &sample(Target::Refusal, AnswerRules::default()),
            "x".repeat(1 << 20),
            None,
            1.0,
            None,
        );
        assert!(long.raw.len() < 5000 && long.raw.contains("more bytes cut"));
    }

    #[test]
    fn endpoint_credentials_never_reach_a_message() {
        let e = "http://alice:s3cr%40t@gpu.example:8000/v1";
        assert_eq!(redact_url(e), "http://***@gpu.example:8000/v1");
        assert_eq!(
            redact_url("http://gpu.example:8000"),
            "http://gpu.example:8000"
        );
        let said =
            "http://alice:s3cr%40t@gpu.example:8000/v1/ground: Connection refused (s3cr%40t)";
        let clean = scrub(said, e);
        assert!(
            !clean.contains("s3cr") && !clean.contains("alice"),
            "{clean}"
        );
        assert!(clean.contains("gpu.example:8000"), "{clean}");
    }

    #[test]
    fn gallery_names_are_unique_and_short() {
        let names: HashSet<String> = ["a/b", "a_b", "a.b", "a b"]
            .iter()
            .map(|id| report::gallery_name(id))
            .collect();
        assert_eq!(names.len(), 4, "{names:?}");
        let long = report::gallery_name(&"é".repeat(300));
        assert!(long.len() < 120, "{long}");
    }
}
