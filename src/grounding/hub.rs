//! Resolving `--model`: a local checkpoint directory, or a Hugging Face hub id downloaded into the standard
//! cache (`HF_HOME/hub/models--owner--name/{blobs,snapshots,refs}`, the layout `huggingface_hub` and
//! `hf-hub` share, so existing caches are used as they are; token from `HF_TOKEN` or `HF_HOME/token`;
//! mirror from `HF_ENDPOINT`).
//!
//! The hub's answers are untrusted input. `hf-hub`'s download layer turns them into paths unchecked (an
//! `etag: ../../x` header overwrote a file outside the cache; a sibling `../x` made a symlink outside) and has
//! no read timeout, so gta1 downloads with its own small client and uses `hf-hub` only for where the cache
//! and the token live: every id, revision, commit, etag and file name is checked before it becomes a path
//! (one plain component, or for revisions plain components); every request has a connect timeout, a
//! deadline for its response headers, a timeout on each read and, from its start, a floor on the transfer
//! rate; bodies are asked for and accepted only uncompressed; every file has a size cap and a shard must
//! declare its size; a blob whose etag is a sha256 or a git sha1 is verified against it (a cached small
//! file too, so a truncated one is fetched again); a pinned commit must be the one the hub answers; the
//! listing is parsed into the few fields used, with a cap on its length; credentials in `HF_ENDPOINT` are
//! never printed; cache folders that are symbolic links are not written through; and a partial or refused
//! download is removed.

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
    /// From sending a request to the end of its response headers (a hub dripping headers is cut off).
    pub headers: Duration,
    /// Longest wait for any byte of a body.
    pub read: Duration,
    /// From a request's start, after this long its transfer must average at least `min_rate` bytes per
    /// second (a hub that drips a byte a second is cut off).
    pub grace: Duration,
    pub min_rate: u64,
}

impl Default for HubLimits {
    /// As `huggingface_hub` has them: 10 s to connect, to the first byte of an answer and between reads.
    fn default() -> Self {
        Self {
            connect: Duration::from_secs(10),
            headers: Duration::from_secs(10),
            read: Duration::from_secs(10),
            grace: Duration::from_secs(60),
            min_rate: 64 << 10,
        }
    }
}

/// Files a listing may name (the hub's own limit on a repository is of this order).
const MAX_SIBLINGS: usize = 100_000;
/// `tokenization_*.py` files fetched for a tiktoken tokenizer without an `auto_map` naming its module.
const MAX_TOKENIZER_SOURCES: usize = 4;

/// A hub endpoint and the cache it downloads into.
pub struct Hub {
    pub endpoint: String,
    /// `user:password@` of `HF_ENDPOINT`, removed from every message.
    pub userinfo: Option<String>,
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
            limits.headers = Duration::from_secs_f64(secs);
            limits.read = Duration::from_secs_f64(secs);
            limits.grace = Duration::from_secs_f64(secs);
        }
        let userinfo = url.as_ref().and_then(|u| {
            let end = endpoint.find('@')?;
            let start = endpoint.find("://")? + 3;
            (!u.username().is_empty() || u.password().is_some())
                .then(|| endpoint[start..=end].to_string())
        });
        Ok(Self {
            userinfo,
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

    /// A GET of `url` following `redirects`, asking for the body as it is stored (no compression: a small
    /// gzip body can inflate without bound).
    fn get(&self, url: &str, redirects: u32) -> ureq::Request {
        self.agent(redirects)
            .get(url)
            .set("Accept-Encoding", "identity")
    }

    /// `text` without the credentials of `HF_ENDPOINT`.
    fn redact(&self, text: &str) -> String {
        match &self.userinfo {
            Some(u) => text.replace(u.as_str(), ""),
            None => text.to_string(),
        }
    }

    /// Sends `req` and waits for its response headers at most `limits.headers`: ureq's timeouts are per read,
    /// so a hub that drips its headers a byte at a time would hold the call forever. On the deadline the
    /// call is left to its thread, which ends with the connection (the per-read timeout, or the hub); its
    /// answer is dropped unread.
    // ureq's own error type, as `Request::call` returns it.
    #[allow(clippy::result_large_err)]
    fn call(&self, req: ureq::Request) -> std::result::Result<ureq::Response, ureq::Error> {
        let url = req.url().to_string();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("gta1-hub".into())
            .spawn(move || {
                let _ = tx.send(req.call());
            })
            .map_err(|e| ureq::Error::from(std::io::Error::other(e)))?;
        match rx.recv_timeout(self.limits.headers) {
            Ok(r) => r,
            Err(_) => Err(ureq::Error::from(std::io::Error::new(
                std::io::ErrorKind::TimedOut,
                format!(
                    "{}: no complete answer within {:.0?} (GTA1_HUB_TIMEOUT sets this limit)",
                    self.redact(&url),
                    self.limits.headers
                ),
            ))),
        }
    }

    /// Refuses a compressed body (asked for identity; decoding one would lift the size caps).
    fn check_encoding(&self, r: &ureq::Response, name: &str) -> std::result::Result<(), Fetch> {
        match r.header("content-encoding").map(str::trim) {
            None | Some("") => Ok(()),
            Some(e) if e.eq_ignore_ascii_case("identity") => Ok(()),
            Some(e) => Err(Fetch::Refused(Error::Input(format!(
                "the hub sent {name} with content-encoding {:?} though gta1 asked for it uncompressed: refused",
                e.chars().take(40).collect::<String>()
            )))),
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
                let e = self.redact(&e);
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
        if is_commit(revision) && !revision.eq_ignore_ascii_case(&info.commit) {
            return Err(Error::Input(format!(
                "--revision {revision} pins a commit, but the hub answered {id} at commit {}: refused (a \
                 mirror that serves another commit is not the checkpoint asked for)",
                info.commit
            )));
        }
        let snap = repo.join("snapshots").join(&info.commit);
        check_not_linked(&[
            &repo,
            &repo.join("blobs"),
            &repo.join("snapshots"),
            &snap,
            &repo.join("refs"),
        ])?;
        let fetch = |name: &str, kind: Kind| -> Result<()> {
            self.fetch(id, &info.commit, &repo, name, kind)
                .map_err(|e| match e {
                    Fetch::Unreachable(m) => {
                        offline(id, revision, &self.redact(&format!("{name}: {m}")))
                    }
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
        // A tiktoken tokenizer's split pattern lives in the Python module its `auto_map` names.
        if has("tiktoken.model") {
            for f in tokenizer_sources(&snap, &info.files)? {
                fetch(&f, Kind::Source)?;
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

    /// The revision's commit and file list (`/api/models/{id}/revision/{rev}`), read into those two fields
    /// alone (the rest of the answer is skipped, not built), at most [`MAX_SIBLINGS`] names.
    fn info(&self, id: &str, revision: &str) -> std::result::Result<RepoInfo, Fetch> {
        let url = format!(
            "{}/api/models/{id}/revision/{}",
            self.endpoint,
            revision.replace('/', "%2F")
        );
        let start = Instant::now();
        let resp = self.send(self.get(&url, 5))?;
        self.check_encoding(&resp, "the repository listing")?;
        let cap = Kind::Json.cap();
        let body = self.read_small(resp, "the repository listing", cap, start)?;
        let bad = |why: &str| {
            Fetch::Refused(Error::Input(format!(
                "the hub's answer for {id}@{revision} is not usable: {why}"
            )))
        };
        let listing: Listing = serde_json::from_slice(&body).map_err(|e| {
            if e.to_string().contains("siblings") {
                bad(&format!("it lists more than {MAX_SIBLINGS} files"))
            } else {
                bad("not JSON with a `sha`")
            }
        })?;
        let commit = Some(listing.sha)
            .filter(|s| is_commit(s))
            .ok_or_else(|| bad("its `sha` is not a 40-character commit hash"))?
            .to_ascii_lowercase();
        // Names that are not plain are never fetched (gta1 needs only top-level files).
        let files = listing
            .siblings
            .0
            .into_iter()
            .filter(|n| files::check_plain_name(n, "the hub").is_ok())
            .collect();
        Ok(RepoInfo { commit, files })
    }

    /// Reads a body of at most `cap` bytes under the rate floor (from `start`).
    fn read_small(
        &self,
        resp: ureq::Response,
        what: &str,
        cap: u64,
        start: Instant,
    ) -> std::result::Result<Vec<u8>, Fetch> {
        let mut body = Vec::new();
        self.stream_body(resp, what, cap, start, |chunk| {
            body.extend_from_slice(chunk);
            Ok(())
        })?;
        Ok(body)
    }

    /// Reads a body of at most `limit` bytes (refused beyond), handing each chunk to `sink`, under the rate
    /// floor from the request's `start`; returns the number of bytes read.
    fn stream_body(
        &self,
        resp: ureq::Response,
        what: &str,
        limit: u64,
        start: Instant,
        mut sink: impl FnMut(&[u8]) -> std::result::Result<(), Fetch>,
    ) -> std::result::Result<u64, Fetch> {
        let mut reader = resp.into_reader().take(limit + 1);
        let mut buf = vec![0u8; 1 << 16];
        let mut total = 0u64;
        loop {
            let n = match reader.read(&mut buf) {
                Ok(n) => n,
                // A signal (SIGTERM while loading, which then exits cleanly) interrupts a read with a
                // timeout: not the hub's fault, and the read is retried.
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(Fetch::Unreachable(format!("{what}: {e}"))),
            };
            if n == 0 {
                return Ok(total);
            }
            total += n as u64;
            if total > limit {
                return Err(Fetch::Refused(Error::Input(format!(
                    "the hub sent more than {limit} bytes for {what}: refused"
                ))));
            }
            sink(&buf[..n])?;
            self.check_rate(total, start, what)?;
        }
    }

    /// The rate floor: after `grace` from the request's start, at least `min_rate` bytes per second.
    fn check_rate(&self, total: u64, start: Instant, what: &str) -> std::result::Result<(), Fetch> {
        let t = start.elapsed();
        if t > self.limits.grace && (total as f64) < self.limits.min_rate as f64 * t.as_secs_f64() {
            return Err(Fetch::Unreachable(format!(
                "{what} arrives too slowly ({total} bytes in {:.0} s, under {} KiB/s): the hub or the \
                 network is stalled",
                t.as_secs_f64(),
                self.limits.min_rate >> 10
            )));
        }
        Ok(())
    }

    fn send(&self, req: ureq::Request) -> std::result::Result<ureq::Response, Fetch> {
        let req = match &self.token {
            Some(t) => req.set("Authorization", &format!("Bearer {t}")),
            None => req,
        };
        match self.call(req) {
            Ok(r) => Ok(r),
            Err(ureq::Error::Status(code, r)) => {
                let what = match code {
                    401 | 403 => "not allowed: a private or gated repository needs HF_TOKEN",
                    404 => "not found: check the id, the revision and the file",
                    _ => "an error",
                };
                Err(Fetch::Refused(Error::Input(format!(
                    "the hub answered {code} for {}: {what}",
                    self.redact(r.get_url())
                ))))
            }
            Err(e) => Err(Fetch::Unreachable(self.redact(&e.to_string()))),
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
            if kind == Kind::Shard || cached_is_whole(&link, kind) {
                return Ok(());
            }
            // Truncated or altered since: fetched again.
            tracing::warn!("{} is damaged; downloading it again", link.display());
            if let Ok(blob) = std::fs::canonicalize(&link) {
                if blob.starts_with(repo.join("blobs")) {
                    let _ = std::fs::remove_file(blob);
                }
            }
            let _ = std::fs::remove_file(&link);
        }
        let url = format!("{}/{id}/resolve/{commit}/{name}", self.endpoint);
        let start = Instant::now();
        let first = self.send(self.get(&url, 0))?;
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
            match self.call(self.get(location.as_str(), 5)) {
                Ok(r) => r,
                Err(ureq::Error::Status(code, _)) => {
                    return Err(refused(format!(
                        "the hub's storage answered {code} for {name} of {id}"
                    )))
                }
                Err(e) => return Err(Fetch::Unreachable(self.redact(&e.to_string()))),
            }
        } else {
            first
        };
        self.check_encoding(&resp, name)?;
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
        if kind == Kind::Shard && size.is_none() {
            return Err(refused(format!(
                "the hub gave no size for {name} of {id} (no x-linked-size or content-length): a shard is \
                 downloaded only with a declared size"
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
        check_not_linked(&[&blobs, &snap])?;
        let part = Partial::create(&blobs, name)?;
        let digest = BlobDigest::for_etag(etag.as_deref(), size);
        let digest = self.copy(resp, &part, name, size, kind, start, digest)?;
        let blob_name = match (etag, digest) {
            (Some(e), Some(d)) if !e.eq_ignore_ascii_case(&d) => {
                return Err(refused(format!(
                    "{name} of {id} does not match its digest (the hub's etag {e}): the download is \
                     corrupt, truncated or was altered"
                )));
            }
            (Some(e), _) => e,
            (None, d) => d.expect("without an etag the sha256 is computed"),
        };
        let blob = blobs.join(&blob_name);
        part.commit(&blob)?;
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(Path::new("../../blobs").join(&blob_name), &link)
            .map_err(|e| Error::io(&link, e))?;
        Ok(())
    }

    /// Streams the body into `part` (at most `size`, or the cap), enforcing the rate floor from the
    /// request's `start`, and computes `digest` over it; returns that digest.
    #[allow(clippy::too_many_arguments)]
    fn copy(
        &self,
        resp: ureq::Response,
        part: &Partial,
        name: &str,
        size: Option<u64>,
        kind: Kind,
        start: Instant,
        mut digest: BlobDigest,
    ) -> std::result::Result<Option<String>, Fetch> {
        let mut out = std::io::BufWriter::new(&part.file);
        let bar = indicatif::ProgressBar::with_draw_target(
            size,
            if self.progress && kind == Kind::Shard {
                indicatif::ProgressDrawTarget::stderr()
            } else {
                indicatif::ProgressDrawTarget::hidden()
            },
        );
        bar.set_message(name.to_string());
        // Without a terminal (Docker, Kubernetes, nohup) the bar is hidden: a log line every few seconds
        // instead, so a download of many minutes is seen to progress.
        let mut log = (!self.progress && kind == Kind::Shard).then(|| LogProgress::new(name, size));
        let limit = size.unwrap_or(kind.cap());
        let total = self.stream_body(resp, name, limit, start, |chunk| {
            digest.update(chunk);
            out.write_all(chunk).map_err(|e| Error::io(&part.path, e))?;
            bar.inc(chunk.len() as u64);
            if let Some(log) = &mut log {
                log.add(chunk.len() as u64);
            }
            Ok(())
        })?;
        bar.finish_and_clear();
        out.flush().map_err(|e| Error::io(&part.path, e))?;
        if let Some(size) = size.filter(|&s| s != total) {
            return Err(Fetch::Unreachable(format!(
                "{name} ended after {total} of {size} bytes"
            )));
        }
        Ok(digest.finish())
    }
}

/// `1.5 GiB`, `12.0 MiB`, `3.2 KiB`, `17 B`.
fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        n if n >= 1 << 30 => format!("{:.1} GiB", b / (1u64 << 30) as f64),
        n if n >= 1 << 20 => format!("{:.1} MiB", b / (1u64 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB", b / 1024.0),
        n => format!("{n} B"),
    }
}

/// Download progress as log lines, at most one every [`LogProgress::EVERY`]: bytes, rate and time left.
struct LogProgress {
    name: String,
    size: Option<u64>,
    done: u64,
    start: Instant,
    last: Instant,
}

impl LogProgress {
    const EVERY: Duration = Duration::from_secs(5);

    fn new(name: &str, size: Option<u64>) -> Self {
        let now = Instant::now();
        Self {
            name: name.to_string(),
            size,
            done: 0,
            start: now,
            last: now,
        }
    }

    fn add(&mut self, n: u64) {
        self.done += n;
        if self.last.elapsed() < Self::EVERY {
            return;
        }
        self.last = Instant::now();
        let secs = self.start.elapsed().as_secs_f64().max(1e-3);
        let rate = self.done as f64 / secs;
        let of = match self.size {
            Some(size) => {
                let left = size.saturating_sub(self.done) as f64 / rate.max(1.0);
                format!(
                    " of {} ({:.0} %), about {} left",
                    human(size),
                    self.done as f64 * 100.0 / size.max(1) as f64,
                    if left >= 90.0 {
                        format!("{:.0} min", left / 60.0)
                    } else {
                        format!("{left:.0} s")
                    }
                )
            }
            None => String::new(),
        };
        tracing::info!(
            file = %self.name,
            bytes = self.done,
            "downloading {}: {}{of}, {}/s",
            self.name,
            human(self.done),
            human(rate as u64)
        );
    }
}

/// What names and verifies a blob: the digest its etag is (an LFS file's sha256; a small file's git blob
/// sha1, over `blob <len>\0` + the bytes), or, without an etag, the sha256 that names it. Only that one
/// digest is computed.
enum BlobDigest {
    Sha256(sha2::Sha256),
    /// `None` where the length is not known first: such a body cannot be checked and is refused.
    GitSha1(Option<sha1::Sha1>),
    /// An etag that is no digest names the blob unchecked.
    Unchecked,
}

impl BlobDigest {
    fn for_etag(etag: Option<&str>, len: Option<u64>) -> Self {
        use sha2::Digest;
        let hex = |e: &str, n: usize| e.len() == n && e.bytes().all(|b| b.is_ascii_hexdigit());
        match etag {
            None => Self::Sha256(sha2::Sha256::new()),
            Some(e) if hex(e, 64) => Self::Sha256(sha2::Sha256::new()),
            Some(e) if hex(e, 40) => Self::GitSha1(len.map(|n| {
                let mut h = sha1::Sha1::new();
                h.update(format!("blob {n}\0").as_bytes());
                h
            })),
            Some(_) => Self::Unchecked,
        }
    }

    fn update(&mut self, b: &[u8]) {
        use sha2::Digest;
        match self {
            Self::Sha256(h) => h.update(b),
            Self::GitSha1(Some(h)) => h.update(b),
            Self::GitSha1(None) | Self::Unchecked => {}
        }
    }

    /// The digest in hex (empty, matching no etag, for a git sha1 of unknown length); `None` when unchecked.
    fn finish(self) -> Option<String> {
        use sha2::Digest;
        match self {
            Self::Sha256(h) => Some(format!("{:x}", h.finalize())),
            Self::GitSha1(h) => Some(h.map(|h| format!("{:x}", h.finalize())).unwrap_or_default()),
            Self::Unchecked => None,
        }
    }

    /// Whether `bytes` are what the blob name `etag` says (true for a name that is no digest).
    fn verifies(etag: &str, bytes: &[u8]) -> bool {
        let mut d = Self::for_etag(Some(etag), Some(bytes.len() as u64));
        d.update(bytes);
        d.finish().is_none_or(|d| d.eq_ignore_ascii_case(etag))
    }
}

/// Whether a cached small file is whole: its blob's name, where it is a digest, matches its bytes, and a
/// JSON file parses.
fn cached_is_whole(link: &Path, kind: Kind) -> bool {
    let Ok(bytes) = files::read(link, kind) else {
        return false;
    };
    let blob = std::fs::read_link(link)
        .ok()
        .and_then(|t| t.file_name().map(|n| n.to_string_lossy().into_owned()));
    if blob.is_some_and(|b| !BlobDigest::verifies(&b, &bytes)) {
        return false;
    }
    kind != Kind::Json || serde_json::from_slice::<serde::de::IgnoredAny>(&bytes).is_ok()
}

/// The `tokenization_*.py` files to fetch: the modules `tokenizer_config.json`'s `auto_map` names
/// (`"tokenization_opencua.TikTokenV3"` → `tokenization_opencua.py`) that the listing has; without an
/// `auto_map`, the listing's `tokenization_*.py`, at most [`MAX_TOKENIZER_SOURCES`].
fn tokenizer_sources(snap: &Path, listed: &[String]) -> Result<Vec<String>> {
    let config = snap.join("tokenizer_config.json");
    let mut named = Vec::new();
    if files::present(&config) {
        let v = crate::model::config::read_json(&config)?;
        if let Some(map) = v.get("auto_map").and_then(|m| m.as_object()) {
            for entry in map.values() {
                let refs: Vec<&str> = match entry {
                    serde_json::Value::String(s) => vec![s.as_str()],
                    serde_json::Value::Array(a) => a.iter().filter_map(|x| x.as_str()).collect(),
                    _ => vec![],
                };
                for r in refs {
                    let module = r.rsplit_once("--").map_or(r, |(_, m)| m);
                    let module = module.split('.').next().unwrap_or("");
                    let file = format!("{module}.py");
                    if module.starts_with("tokenization_")
                        && listed.contains(&file)
                        && !named.contains(&file)
                    {
                        named.push(file);
                    }
                }
            }
        }
    }
    if !named.is_empty() {
        return Ok(named);
    }
    let all: Vec<String> = listed
        .iter()
        .filter(|f| f.starts_with("tokenization_") && f.ends_with(".py"))
        .cloned()
        .collect();
    if all.len() > MAX_TOKENIZER_SOURCES {
        return Err(Error::Input(format!(
            "the repository has {} tokenization_*.py files and no auto_map in tokenizer_config.json naming \
             the one its tokenizer uses: gta1 fetches at most {MAX_TOKENIZER_SOURCES} such files",
            all.len()
        )));
    }
    Ok(all)
}

/// The two fields of a repository listing gta1 reads.
#[derive(serde::Deserialize)]
struct Listing {
    sha: String,
    #[serde(default)]
    siblings: Siblings,
}

/// The listing's file names, at most [`MAX_SIBLINGS`] (an error beyond, before more are kept).
#[derive(Default)]
struct Siblings(Vec<String>);

impl<'de> serde::Deserialize<'de> for Siblings {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        #[derive(serde::Deserialize)]
        struct Sibling {
            rfilename: Option<String>,
        }
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Siblings;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a list of files")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<Siblings, A::Error> {
                let mut out = Vec::new();
                while let Some(s) = seq.next_element::<Sibling>()? {
                    if out.len() == MAX_SIBLINGS {
                        return Err(serde::de::Error::custom("too many siblings"));
                    }
                    if let Some(n) = s.rfilename {
                        out.push(n);
                    }
                }
                Ok(Siblings(out))
            }
        }
        d.deserialize_seq(Visit)
    }
}

/// A download in progress: `blobs/.<name>.<pid>.<nanoseconds>.<n>.part`, removed unless committed. The time
/// in the name keeps it unique across restarts: as PID 1 in a container the pid and the counter repeat.
struct Partial {
    path: PathBuf,
    file: std::fs::File,
    done: bool,
}

/// Partial files being written, so that a process stopped while loading ([`remove_partials`]) leaves none.
static PARTIALS: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A partial file untouched for this long belongs to a download that died (a live one writes every second;
/// the rate floor ends a stalled one within a minute): it is removed when a download starts beside it.
const STALE_PARTIAL: Duration = Duration::from_secs(15 * 60);

/// Removes the partial files of this process's downloads in progress: called before the process exits on a
/// signal (exiting runs no destructor).
pub fn remove_partials() {
    let paths = std::mem::take(&mut *PARTIALS.lock().unwrap_or_else(|p| p.into_inner()));
    for p in paths {
        let _ = std::fs::remove_file(p);
    }
}

/// Removes partial files in `blobs` left by downloads that died (killed, power lost): hidden `.part` files
/// not written for [`STALE_PARTIAL`]. A partial another process is still writing is recent and kept.
fn remove_stale_partials(blobs: &Path) {
    let Ok(entries) = std::fs::read_dir(blobs) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with('.') && name.ends_with(".part")) {
            continue;
        }
        let stale = e
            .metadata()
            .ok()
            .filter(|m| m.is_file())
            .and_then(|m| m.modified().ok())
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > STALE_PARTIAL);
        if stale {
            tracing::info!(file = %e.path().display(), "removing a partial download left by a stopped process");
            let _ = std::fs::remove_file(e.path());
        }
    }
}

impl Partial {
    fn create(blobs: &Path, name: &str) -> Result<Self> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        remove_stale_partials(blobs);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let path = blobs.join(format!(".{name}.{}.{nanos}.{n}.part", std::process::id()));
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        PARTIALS
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(path.clone());
        Ok(Self {
            path,
            file,
            done: false,
        })
    }

    fn commit(mut self, to: &Path) -> Result<()> {
        std::fs::rename(&self.path, to).map_err(|e| Error::io(to, e))?;
        self.done = true;
        self.forget();
        Ok(())
    }

    fn forget(&self) {
        PARTIALS
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .retain(|p| p != &self.path);
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.path);
            self.forget();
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

/// Refuses to write through a cache folder that is a symbolic link (it could point anywhere).
fn check_not_linked(dirs: &[&Path]) -> Result<()> {
    for d in dirs {
        if std::fs::symlink_metadata(d).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(Error::Input(format!(
                "the hub cache folder {} is a symbolic link; gta1 does not write through one: remove it \
                 (or point HF_HOME at a plain folder)",
                d.display()
            )));
        }
    }
    Ok(())
}

/// `refs/<revision>` ← commit (the revision was checked: plain components only).
fn write_ref(repo: &Path, revision: &str, commit: &str) -> Result<()> {
    let path = repo.join("refs").join(revision);
    let dir = path.parent().expect("refs/<revision> has a parent");
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    check_not_linked(&[dir])?;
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
