//! Resolving `--model`: a local checkpoint directory, or a Hugging Face hub id downloaded into the standard
//! cache (`HF_HOME/hub/models--owner--name/{blobs,snapshots,refs}`, the layout `huggingface_hub` and
//! `hf-hub` share, so existing caches are used as they are; token from `HF_TOKEN` or `HF_HOME/token`;
//! mirror from `HF_ENDPOINT`).
//!
//! The hub's answers are untrusted input. `hf-hub`'s download layer turns them into paths unchecked (an
//! `etag: ../../x` header overwrote a file outside the cache; a sibling `../x` made a symlink outside) and has
//! no read timeout, so gta1 downloads with its own small client and uses `hf-hub` only for where the cache
//! and the token live: every id, revision, commit, etag and file name is checked before it becomes a path
//! (one plain component, or for revisions plain components), every request has connect and read timeouts and
//! a floor on the transfer rate, every file a size cap, a blob whose etag is a sha256 is verified against
//! it, and a partial download is removed.

use crate::error::{Error, Result};
use crate::model::files::{self, Kind};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The model used when none is given.
pub const DEFAULT_MODEL: &str = "HelloKKMe/GTA1-7B";

const REQUIRED: &[&str] = &["config.json"];
/// Fetched when the repository has them: configs, chat templates and every kind of tokenizer file
/// (`tokenizer.json`; `vocab.json` + `merges.txt`; `tiktoken.model` with its `tokenization_*.py`).
/// Each with the kind that sets its size cap.
const OPTIONAL: &[(&str, Kind)] = &[
    ("preprocessor_config.json", Kind::Json),
    ("generation_config.json", Kind::Json),
    ("tokenizer_config.json", Kind::Json),
    ("chat_template.jinja", Kind::Source),
    ("chat_template.json", Kind::Json),
    ("tokenizer.json", Kind::Tokenizer),
    ("vocab.json", Kind::Json),
    ("merges.txt", Kind::Tokenizer),
    ("tiktoken.model", Kind::Tokenizer),
];
const INDEX: &str = "model.safetensors.index.json";
const SINGLE: &str = "model.safetensors";

/// Returns a directory holding the checkpoint: `model` itself when it is a directory, else the hub snapshot.
pub fn resolve_model(model: &str, revision: Option<&str>) -> Result<PathBuf> {
    let path = Path::new(model);
    if path.is_dir() {
        return Ok(path.to_path_buf());
    }
    if path.exists() || model.starts_with('.') || model.starts_with('/') {
        return Err(Error::Input(format!(
            "--model {model}: not a checkpoint directory and not a hub id of the form owner/name"
        )));
    }
    check_repo_id(model)?;
    let revision = revision.unwrap_or("main");
    check_revision(revision)?;
    Hub::from_env()?.snapshot(model, revision)
}

/// A hub repository id: `owner/name`, each 1–96 of `A-Z a-z 0-9 . _ -`, not starting or ending with `.` or
/// `-`, without `--` or `..` (the hub's own rules).
pub fn check_repo_id(id: &str) -> Result<()> {
    let part_ok = |p: &str| {
        !p.is_empty()
            && p.len() <= 96
            && p.bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
            && !p.starts_with(['.', '-'])
            && !p.ends_with(['.', '-'])
            && !p.contains("--")
            && !p.contains("..")
    };
    let mut parts = id.split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(o), Some(n), None) if part_ok(o) && part_ok(n) => Ok(()),
        _ => Err(Error::Input(format!(
            "--model {id:?}: not a checkpoint directory and not a hub id of the form owner/name (letters, \
             digits, `.`, `_`, `-`)"
        ))),
    }
}

/// A revision: a 40-hex commit, or a branch or tag name of plain components (`main`, `v1.0`, `refs/pr/3`):
/// each of `A-Z a-z 0-9 . _ - +`, none empty, `.` or `..` or starting with `.`.
pub fn check_revision(rev: &str) -> Result<()> {
    let ok = !rev.is_empty()
        && rev.len() <= 255
        && rev.split('/').all(|c| {
            !c.is_empty()
                && !c.starts_with('.')
                && c.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-' | b'+'))
        });
    if ok {
        Ok(())
    } else {
        Err(Error::Input(format!(
            "--revision {rev:?}: not a branch, tag or commit (give e.g. main, v1.0 or a 40-character commit \
             hash; letters, digits, `.`, `_`, `-`, `+`, components separated by `/`)"
        )))
    }
}

fn is_commit(s: &str) -> bool {
    s.len() == 40 && s.bytes().all(|b| b.is_ascii_hexdigit())
}

/// Timeouts and caps of hub downloads.
#[derive(Debug, Clone)]
pub struct HubLimits {
    pub connect: Duration,
    /// Longest wait for any byte (headers or body).
    pub read: Duration,
    /// Whole-request limit for the API call and the small files.
    pub small_request: Duration,
    /// After this long a transfer must average at least `min_rate` bytes per second (a hub that drips a byte
    /// a second is cut off).
    pub grace: Duration,
    pub min_rate: u64,
}

impl Default for HubLimits {
    fn default() -> Self {
        Self {
            connect: Duration::from_secs(15),
            read: Duration::from_secs(60),
            small_request: Duration::from_secs(300),
            grace: Duration::from_secs(60),
            min_rate: 64 << 10,
        }
    }
}

/// A hub endpoint and the cache it downloads into.
pub struct Hub {
    pub endpoint: String,
    pub token: Option<String>,
    /// `HF_HOME/hub` (or the default).
    pub cache: PathBuf,
    pub limits: HubLimits,
    pub progress: bool,
}

impl Hub {
    /// The endpoint (`HF_ENDPOINT`, default huggingface.co), the cache and the token as `huggingface_hub`
    /// finds them; `GTA1_HUB_TIMEOUT` (seconds) sets the read timeout.
    pub fn from_env() -> Result<Self> {
        let cache = hf_hub::Cache::from_env();
        let token = std::env::var("HF_TOKEN")
            .ok()
            .filter(|t| !t.trim().is_empty())
            .or_else(|| cache.token());
        let endpoint = std::env::var("HF_ENDPOINT")
            .ok()
            .filter(|e| !e.is_empty())
            .unwrap_or_else(|| "https://huggingface.co".into());
        let url = url::Url::parse(&endpoint).ok().filter(|u| {
            matches!(u.scheme(), "http" | "https") && u.host().is_some() && u.query().is_none()
        });
        if url.is_none() {
            return Err(Error::Input(format!(
                "HF_ENDPOINT {endpoint:?} is not an http(s) URL such as https://huggingface.co"
            )));
        }
        let mut limits = HubLimits::default();
        if let Ok(v) = std::env::var("GTA1_HUB_TIMEOUT") {
            let secs: f64 = v
                .parse()
                .ok()
                .filter(|s: &f64| s.is_finite() && *s >= 1.0 && *s <= 3600.0)
                .ok_or_else(|| {
                    Error::Input(format!(
                        "GTA1_HUB_TIMEOUT {v:?} must be a number of seconds from 1 to 3600"
                    ))
                })?;
            limits.read = Duration::from_secs_f64(secs);
            limits.grace = Duration::from_secs_f64(secs);
        }
        Ok(Self {
            endpoint: endpoint.trim_end_matches('/').to_string(),
            token,
            cache: cache.path().clone(),
            limits,
            progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        })
    }

    fn agent(&self, redirects: u32) -> ureq::Agent {
        ureq::AgentBuilder::new()
            .timeout_connect(self.limits.connect)
            .timeout_read(self.limits.read)
            .timeout_write(self.limits.read)
            .redirects(redirects)
            .user_agent(concat!("gta1/", env!("CARGO_PKG_VERSION")))
            .build()
    }

    /// A GET of `url` following `redirects`, with the whole-request limit unless it fetches a shard (shards are
    /// held to the rate floor instead).
    fn get(&self, url: &str, redirects: u32, kind: Kind) -> ureq::Request {
        let req = self.agent(redirects).get(url);
        if kind == Kind::Shard {
            req
        } else {
            req.timeout(self.limits.small_request)
        }
    }

    fn repo_dir(&self, id: &str) -> PathBuf {
        self.cache
            .join(hf_hub::Repo::model(id.to_string()).folder_name())
    }

    /// Downloads what gta1 needs of `id` at `revision` (both checked by the caller) and returns the snapshot
    /// folder. Offline, a complete cached snapshot of that revision is used.
    pub fn snapshot(&self, id: &str, revision: &str) -> Result<PathBuf> {
        let repo = self.repo_dir(id);
        let info = match self.info(id, revision) {
            Ok(info) => info,
            Err(Fetch::Unreachable(e)) => {
                if let Some(dir) = cached_snapshot(&repo, revision) {
                    tracing::warn!(
                        "the hub is unreachable ({e}); using the cached snapshot {}",
                        dir.display()
                    );
                    return Ok(dir);
                }
                return Err(offline(id, revision, &e));
            }
            Err(Fetch::Refused(e)) => return Err(e),
        };
        let snap = repo.join("snapshots").join(&info.commit);
        let fetch = |name: &str, kind: Kind| -> Result<()> {
            self.fetch(id, &info.commit, &repo, name, kind)
                .map_err(|e| match e {
                    Fetch::Unreachable(m) => offline(id, revision, &format!("{name}: {m}")),
                    Fetch::Refused(e) => e,
                })
        };
        for f in REQUIRED {
            fetch(f, Kind::Json)?;
        }
        let has = |n: &str| info.files.iter().any(|f| f == n);
        for &(f, kind) in OPTIONAL {
            if has(f) {
                fetch(f, kind)?;
            }
        }
        // The tiktoken tokenizers' split pattern lives in a Python file whose name varies by checkpoint.
        for f in &info.files {
            if f.starts_with("tokenization_") && f.ends_with(".py") {
                fetch(f, Kind::Source)?;
            }
        }
        if has(INDEX) {
            fetch(INDEX, Kind::Json)?;
            let index = snap.join(INDEX);
            let v = crate::model::config::read_json(&index)?;
            for shard in crate::model::weights::shard_names(&v, &index)? {
                files::check_plain_name(&shard, &format!("{id}'s {INDEX}"))?;
                fetch(&shard, Kind::Shard)?;
            }
        } else if has(SINGLE) {
            fetch(SINGLE, Kind::Shard)?;
        } else {
            return Err(Error::Input(format!(
                "{id}@{revision} has no {SINGLE} or {INDEX}: gta1 loads safetensors checkpoints"
            )));
        }
        if revision != info.commit {
            write_ref(&repo, revision, &info.commit)?;
        }
        Ok(snap)
    }

    /// The revision's commit and file list (`/api/models/{id}/revision/{rev}`).
    fn info(&self, id: &str, revision: &str) -> std::result::Result<RepoInfo, Fetch> {
        let url = format!(
            "{}/api/models/{id}/revision/{}",
            self.endpoint,
            revision.replace('/', "%2F")
        );
        let resp = self.send(self.get(&url, 5, Kind::Json))?;
        let mut body = Vec::new();
        resp.into_reader()
            .take(Kind::Json.cap() + 1)
            .read_to_end(&mut body)
            .map_err(|e| Fetch::Unreachable(format!("reading {url}: {e}")))?;
        let bad = |why: &str| {
            Fetch::Refused(Error::Input(format!(
                "the hub's answer for {id}@{revision} is not usable: {why}"
            )))
        };
        if body.len() as u64 > Kind::Json.cap() {
            return Err(bad("larger than 64 MiB"));
        }
        let v: serde_json::Value = serde_json::from_slice(&body).map_err(|_| bad("not JSON"))?;
        let commit = v
            .get("sha")
            .and_then(|s| s.as_str())
            .filter(|s| is_commit(s))
            .ok_or_else(|| bad("its `sha` is not a 40-character commit hash"))?
            .to_ascii_lowercase();
        // Names that are not plain are never fetched (gta1 needs only top-level files).
        let files = v
            .get("siblings")
            .and_then(|s| s.as_array())
            .map(|a| {
                a.iter()
                    .filter_map(|s| s.get("rfilename")?.as_str())
                    .filter(|n| files::check_plain_name(n, "the hub").is_ok())
                    .map(String::from)
                    .collect()
            })
            .unwrap_or_default();
        Ok(RepoInfo { commit, files })
    }

    fn send(&self, req: ureq::Request) -> std::result::Result<ureq::Response, Fetch> {
        let req = match &self.token {
            Some(t) => req.set("Authorization", &format!("Bearer {t}")),
            None => req,
        };
        match req.call() {
            Ok(r) => Ok(r),
            Err(ureq::Error::Status(code, r)) => {
                let what = match code {
                    401 | 403 => "not allowed: a private or gated repository needs HF_TOKEN",
                    404 => "not found: check the id, the revision and the file",
                    _ => "an error",
                };
                Err(Fetch::Refused(Error::Input(format!(
                    "the hub answered {code} for {}: {what}",
                    r.get_url()
                ))))
            }
            Err(e) => Err(Fetch::Unreachable(e.to_string())),
        }
    }

    /// Places `name` of `commit` in the snapshot: `snapshots/<commit>/<name>` → `../../blobs/<etag>`.
    fn fetch(
        &self,
        id: &str,
        commit: &str,
        repo: &Path,
        name: &str,
        kind: Kind,
    ) -> std::result::Result<(), Fetch> {
        let refused = |m: String| Fetch::Refused(Error::Input(m));
        files::check_plain_name(name, "the hub")?;
        let snap = repo.join("snapshots").join(commit);
        let link = snap.join(name);
        if link.is_file() {
            return Ok(());
        }
        let url = format!("{}/{id}/resolve/{commit}/{name}", self.endpoint);
        let first = self.send(self.get(&url, 0, kind))?;
        let header = |r: &ureq::Response, k: &str| r.header(k).map(str::to_string);
        let etag = header(&first, "x-linked-etag").or_else(|| header(&first, "etag"));
        let linked_size = header(&first, "x-linked-size");
        let resp = if (300..400).contains(&first.status()) {
            let location = first
                .header("location")
                .and_then(|l| url::Url::parse(&url).ok()?.join(l).ok())
                .filter(|u| matches!(u.scheme(), "http" | "https"))
                .ok_or_else(|| refused(format!("the hub redirected {name} to no usable URL")))?;
            // The token is not sent on to the storage host.
            match self.get(location.as_str(), 5, kind).call() {
                Ok(r) => r,
                Err(ureq::Error::Status(code, _)) => {
                    return Err(refused(format!(
                        "the hub's storage answered {code} for {name} of {id}"
                    )))
                }
                Err(e) => return Err(Fetch::Unreachable(e.to_string())),
            }
        } else {
            first
        };
        let size = linked_size
            .or_else(|| header(&resp, "content-length"))
            .map(|s| {
                s.trim().parse::<u64>().map_err(|_| {
                    refused(format!("the hub gave {name} a size that is not a number"))
                })
            })
            .transpose()?;
        if let Some(size) = size.filter(|&s| s > kind.cap()) {
            return Err(refused(format!(
                "the hub says {name} of {id} is {size} bytes; gta1 accepts at most {} for that file",
                kind.cap()
            )));
        }
        let etag = etag
            .map(|e| {
                let e = e.trim().trim_start_matches("W/").trim_matches('"').to_string();
                let ok = !e.is_empty()
                    && e.len() <= 128
                    && e.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
                ok.then_some(e).ok_or_else(|| {
                    refused(format!(
                        "the hub gave {name} of {id} an etag that cannot name a cache file (letters, digits, \
                         `-`, `_` expected)"
                    ))
                })
            })
            .transpose()?;
        let blobs = repo.join("blobs");
        std::fs::create_dir_all(&blobs).map_err(|e| Error::io(&blobs, e))?;
        std::fs::create_dir_all(&snap).map_err(|e| Error::io(&snap, e))?;
        let part = Partial::create(&blobs, name)?;
        let digest = self.copy(resp, &part, name, size, kind)?;
        let blob_name = match etag {
            Some(e) => {
                if e.len() == 64
                    && e.bytes().all(|b| b.is_ascii_hexdigit())
                    && !e.eq_ignore_ascii_case(&digest)
                {
                    return Err(refused(format!(
                        "{name} of {id} does not match its sha256 (the hub's etag): the download is corrupt \
                         or was altered"
                    )));
                }
                e
            }
            None => digest,
        };
        let blob = blobs.join(&blob_name);
        part.commit(&blob)?;
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(Path::new("../../blobs").join(&blob_name), &link)
            .map_err(|e| Error::io(&link, e))?;
        Ok(())
    }

    /// Streams the body into `part` (at most `size`, or the cap), enforcing the rate floor; returns the
    /// sha256 in hex.
    fn copy(
        &self,
        resp: ureq::Response,
        part: &Partial,
        name: &str,
        size: Option<u64>,
        kind: Kind,
    ) -> std::result::Result<String, Fetch> {
        use sha2::Digest;
        let limit = size.unwrap_or(kind.cap());
        let mut reader = resp.into_reader().take(limit + 1);
        let mut out = std::io::BufWriter::new(&part.file);
        let mut hash = sha2::Sha256::new();
        let mut buf = vec![0u8; 1 << 16];
        let mut total = 0u64;
        let start = Instant::now();
        let bar = indicatif::ProgressBar::with_draw_target(
            size,
            if self.progress && kind == Kind::Shard {
                indicatif::ProgressDrawTarget::stderr()
            } else {
                indicatif::ProgressDrawTarget::hidden()
            },
        );
        bar.set_message(name.to_string());
        loop {
            let n = reader
                .read(&mut buf)
                .map_err(|e| Fetch::Unreachable(format!("{name}: {e}")))?;
            if n == 0 {
                break;
            }
            total += n as u64;
            if total > limit {
                return Err(Fetch::Refused(Error::Input(format!(
                    "the hub sent more than {limit} bytes for {name}: refused"
                ))));
            }
            hash.update(&buf[..n]);
            out.write_all(&buf[..n])
                .map_err(|e| Error::io(&part.path, e))?;
            bar.inc(n as u64);
            let t = start.elapsed();
            if t > self.limits.grace
                && (total as f64) < self.limits.min_rate as f64 * t.as_secs_f64()
            {
                return Err(Fetch::Unreachable(format!(
                    "{name} arrives too slowly ({total} bytes in {:.0} s, under {} KiB/s): the hub or the \
                     network is stalled",
                    t.as_secs_f64(),
                    self.limits.min_rate >> 10
                )));
            }
        }
        bar.finish_and_clear();
        out.flush().map_err(|e| Error::io(&part.path, e))?;
        if let Some(size) = size.filter(|&s| s != total) {
            return Err(Fetch::Unreachable(format!(
                "{name} ended after {total} of {size} bytes"
            )));
        }
        Ok(format!("{:x}", hash.finalize()))
    }
}

/// A download in progress: `blobs/.<name>.<pid>.<n>.part`, removed unless committed.
struct Partial {
    path: PathBuf,
    file: std::fs::File,
    done: bool,
}

impl Partial {
    fn create(blobs: &Path, name: &str) -> Result<Self> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let path = blobs.join(format!(".{name}.{}.{n}.part", std::process::id()));
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        Ok(Self {
            path,
            file,
            done: false,
        })
    }

    fn commit(mut self, to: &Path) -> Result<()> {
        std::fs::rename(&self.path, to).map_err(|e| Error::io(to, e))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

struct RepoInfo {
    commit: String,
    files: Vec<String>,
}

/// Why a hub request failed: the network (retry later, or work offline from the cache), or an answer gta1
/// refuses.
enum Fetch {
    Unreachable(String),
    Refused(Error),
}

impl From<Error> for Fetch {
    fn from(e: Error) -> Self {
        Fetch::Refused(e)
    }
}

fn offline(id: &str, revision: &str, e: &dyn std::fmt::Display) -> Error {
    Error::Input(format!(
        "cannot download {id}@{revision} from the Hugging Face hub ({e}). If this machine is offline, \
         download the checkpoint elsewhere and pass its directory: --model /path/to/checkpoint"
    ))
}

/// `refs/<revision>` ← commit (the revision was checked: plain components only).
fn write_ref(repo: &Path, revision: &str, commit: &str) -> Result<()> {
    let path = repo.join("refs").join(revision);
    let dir = path.parent().expect("refs/<revision> has a parent");
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("ref"),
        std::process::id()
    ));
    std::fs::write(&tmp, commit).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| Error::io(&path, e))
}

/// The cached snapshot of `revision`, when it has a config and complete weights.
fn cached_snapshot(repo: &Path, revision: &str) -> Option<PathBuf> {
    let commit = if is_commit(revision) {
        revision.to_ascii_lowercase()
    } else {
        let bytes = std::fs::File::open(repo.join("refs").join(revision))
            .ok()
            .and_then(|f| {
                let mut s = String::new();
                f.take(128).read_to_string(&mut s).ok()?;
                Some(s)
            })?;
        let c = bytes.trim().to_string();
        is_commit(&c).then_some(c)?
    };
    let snap = repo.join("snapshots").join(commit);
    if !snap.join("config.json").is_file() {
        return None;
    }
    crate::model::weights::weight_files(&snap)
        .ok()
        .filter(|w| w.iter().all(|p| p.is_file()))
        .map(|_| snap)
}

#[cfg(test)]
mod tests;
