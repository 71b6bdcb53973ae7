//! `gta1 serve`: the axum HTTP layer. It validates requests, fetches images, and hands jobs to the
//! [`Engine`](crate::engine::Engine); it never touches tensors.

pub mod error;
pub mod guard;
pub mod listen;
pub mod mcp;
pub mod media;
pub mod openai;
pub mod ui;

use crate::engine::{Admission, ChatHandle, ChatJob, ChatOutput, Engine, EngineError, GroundJob};
use crate::generate::SamplingParams;
use crate::grounding::GroundOptions;
use axum::body::{Body, Bytes};
use axum::extract::{rejection::BytesRejection, MatchedPath, Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use error::ApiError;
use media::MediaPolicy;
use openai::{CallLlmRequest, ChatRequest, GroundRequest};
use serde_json::json;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tokio::time::Instant;

/// Limits and switches of the HTTP layer.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Keys accepted in `Authorization: Bearer` (none: no authentication). Each key is a tenant with caches
    /// of its own.
    pub api_keys: Vec<String>,
    /// Who shares cache entries within one key and `cache_salt` (`--cache-scope`).
    pub cache_scope: CacheScope,
    pub max_body_bytes: usize,
    /// Opt-in cap on max_tokens; without one, any value that fits the context is accepted (as vLLM does).
    pub max_new_tokens_limit: Option<usize>,
    pub default_max_tokens: usize,
    /// From admission to the answer (image downloads included); then 504 and the job is cancelled.
    pub request_timeout: Duration,
    /// The whole body must arrive within this time (408 after), so a stalled upload frees its connection.
    pub body_read_timeout: Duration,
    /// Images in one request (400 beyond), checked before any is fetched.
    pub max_images_per_request: usize,
    /// Bytes of all images of one request together, checked while they are fetched.
    pub max_total_image_bytes: usize,
    /// Largest `max_pixels` a request may ask for (400 beyond): the pixel budget bounds the vision pass's
    /// time and memory.
    pub max_pixels_limit: usize,
    pub media: MediaPolicy,
    /// Serve the playground page at `/` (`--no-ui` turns it off).
    pub ui: bool,
    /// The `Host` values answered (`--allowed-host`; the DNS-rebinding guard, [`guard`]).
    pub allowed_hosts: guard::HostPolicy,
    /// `/metrics` without the API key (`--public-metrics`); by default it follows `--api-key`.
    pub public_metrics: bool,
    /// The MCP tools may capture this machine's screen for an HTTP caller (`--allow-screen-capture`).
    pub allow_screen_capture: bool,
}

/// Who shares cache entries within one API key and `cache_salt` (docs/security.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheScope {
    /// Requests with the same `x-session-id`; a request without one reuses only its own work (its further
    /// instructions and choices).
    Session,
    /// Every request (a single-user machine).
    Shared,
}

/// The tenant a request authenticated as: the SHA-256 of its API key (set by [`auth`] when keys are
/// configured).
#[derive(Debug, Clone, Copy)]
pub struct Tenant([u8; 32]);

/// Longest `cache_salt` accepted.
const MAX_CACHE_SALT: usize = 1024;
/// At most this many `stop` strings (OpenAI's own limit is 4; vLLM takes more), each at most
/// [`MAX_STOP_BYTES`] bytes: the stop search then costs a bounded time per token.
pub const MAX_STOP_STRINGS: usize = 16;
pub const MAX_STOP_BYTES: usize = 256;

/// Who sent a request, as far as the caches care: the tenant [`auth`] found and the `x-session-id` header
/// (already checked by [`session_and_drain`]). An extractor, so that every API handler takes it the same way.
pub struct Caller {
    tenant: Option<Tenant>,
    session: Option<header::HeaderValue>,
}

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Caller {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _: &S,
    ) -> Result<Self, Self::Rejection> {
        Ok(Caller::of_parts(parts))
    }
}

impl Caller {
    /// Read from a request's head (also by the MCP tools, which get it from rmcp).
    fn of_parts(parts: &axum::http::request::Parts) -> Self {
        Caller {
            tenant: parts.extensions.get::<Tenant>().copied(),
            session: parts.headers.get(SESSION_HEADER).cloned(),
        }
    }

    /// The cache domain of the request: its tenant (API key), its `cache_salt` and, under
    /// [`CacheScope::Session`], its `x-session-id` (a private domain when it sends none).
    fn cache_domain(
        &self,
        cfg: &ServerConfig,
        salt: Option<&str>,
    ) -> Result<crate::pipeline::CacheDomain, ApiError> {
        use crate::pipeline::CacheDomain;
        if let Some(salt) = salt {
            if salt.is_empty() || salt.len() > MAX_CACHE_SALT {
                return Err(ApiError::bad_request(format!(
                    "cache_salt must be 1 to {MAX_CACHE_SALT} bytes (got {}); leave it out to use the key's \
                     and session's caches",
                    salt.len()
                ))
                .param("cache_salt"));
            }
        }
        let session = self.session.as_ref().map(|v| v.as_bytes());
        if cfg.cache_scope == CacheScope::Session && session.is_none() {
            return Ok(CacheDomain::private());
        }
        let mut parts: Vec<(&str, &[u8])> = Vec::new();
        if let Some(t) = &self.tenant {
            parts.push(("tenant", &t.0));
        }
        if let Some(salt) = salt {
            parts.push(("salt", salt.as_bytes()));
        }
        if cfg.cache_scope == CacheScope::Session {
            parts.extend(session.map(|id| ("session", id)));
        }
        Ok(CacheDomain::of(&parts))
    }
}

/// The smallest pixel budget that still gives one visual token (a 28×28 tile, spec §1).
pub const MIN_PIXELS_BUDGET: usize = 28 * 28;

#[derive(Clone)]
pub struct AppState {
    pub engine: Engine,
    pub cfg: Arc<ServerConfig>,
    pub life: Arc<Lifecycle>,
}

/// Whether the server is draining (after SIGTERM; [`listen::Drain`]), for the probes and the drain's headers.
/// Loading is told apart by the listener itself: the full router is not installed yet.
#[derive(Debug, Default)]
pub struct Lifecycle {
    draining: std::sync::atomic::AtomicBool,
}

impl Lifecycle {
    pub fn draining(&self) -> bool {
        self.draining.load(std::sync::atomic::Ordering::Acquire)
    }
    pub fn start_draining(&self) {
        self.draining
            .store(true, std::sync::atomic::Ordering::Release);
    }
}

/// The request header a client sets to keep one screenshot's requests on one replica: gateways hash it
/// (Envoy's `hash_policy`, HAProxy's `balance hdr`, the llm-d router's session-affinity scorer). gta1 echoes
/// it.
pub const SESSION_HEADER: &str = "x-session-id";
/// The response header with gta1's key of each screenshot of the request (hex SHA-256 of the pixel budget
/// and the bytes, what its image cache is keyed by; comma-separated, in order): a routing key a client or
/// gateway can reuse.
pub const SCREENSHOT_KEY_HEADER: &str = "x-gta1-screenshot-key";
/// Longest `x-session-id` accepted (a gateway hashes it; anything longer is not an id).
const MAX_SESSION_ID: usize = 256;

const OPENAPI: &str = include_str!("openapi.json");

/// The router with every endpoint, the body limit, auth and metrics.
pub fn router(state: AppState) -> Router {
    let api = Router::new()
        .route("/v1/chat/completions", post(chat_completions))
        .route("/v1/ground", post(ground))
        .route("/call_llm", post(call_llm))
        .route("/v1/models", get(models))
        // Layers run outside in: the key, then the content type, are checked before a byte of the body
        // is read.
        .route_layer(middleware::from_fn_with_state(state.clone(), read_body))
        .route_layer(middleware::from_fn_with_state(state.clone(), json_only))
        .route_layer(middleware::from_fn_with_state(state.clone(), auth));
    // MCP over streamable HTTP, behind the same key, content-type check and body limits as the API.
    let mcp = Router::new()
        .route_service("/mcp", mcp::http_service(state.clone()))
        .route_layer(middleware::from_fn_with_state(state.clone(), read_body))
        .route_layer(middleware::from_fn_with_state(state.clone(), json_only))
        .route_layer(middleware::from_fn_with_state(state.clone(), auth));
    let mut metrics_route = Router::new().route("/metrics", get(metrics));
    if !state.cfg.public_metrics {
        metrics_route =
            metrics_route.route_layer(middleware::from_fn_with_state(state.clone(), auth));
    }
    let pages = if state.cfg.ui {
        ui::routes()
    } else {
        Router::new()
    };
    Router::new()
        .merge(api)
        .merge(mcp)
        .merge(pages)
        .merge(metrics_route)
        .route("/health", get(health))
        .route(
            "/openapi.json",
            get(|| async { ([(header::CONTENT_TYPE, "application/json")], OPENAPI) }),
        )
        .fallback(|| async {
            ApiError::new(
                StatusCode::NOT_FOUND,
                "not_found",
                "no such endpoint; see /openapi.json",
            )
        })
        .route("/live", get(live))
        .layer(axum::extract::DefaultBodyLimit::max(
            state.cfg.max_body_bytes,
        ))
        .layer(middleware::from_fn_with_state(state.clone(), record))
        .with_state(state)
}

/// What the listener serves from its first second: while `full` is empty (the model loading) `/live` is 200
/// and everything else 503; then every request goes to `full`. The host guard, the hardening headers and the
/// session and drain headers apply to both.
pub fn switching_router(
    cfg: Arc<ServerConfig>,
    life: Arc<Lifecycle>,
    full: Arc<std::sync::OnceLock<Router>>,
) -> Router {
    use tower::ServiceExt;
    let loading = Router::new()
        .route(
            "/live",
            get(|| async { Json(json!({"status": "alive", "model": "loading"})) }),
        )
        .fallback(|| async {
            let mut resp = ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "unavailable",
                "the model is loading; retry when /health answers 200",
            )
            .into_response();
            resp.headers_mut()
                .insert(header::RETRY_AFTER, header::HeaderValue::from_static("5"));
            resp
        });
    Router::new()
        .fallback(move |req: Request| {
            let full = full.clone();
            let loading = loading.clone();
            async move {
                let to = full.get().cloned().unwrap_or(loading);
                match to.oneshot(req).await {
                    Ok(resp) => resp,
                    Err(never) => match never {},
                }
            }
        })
        .layer(middleware::from_fn_with_state(
            (life, cfg.clone()),
            session_and_drain,
        ))
        .layer(middleware::from_fn_with_state(cfg, host_guard))
}

/// The DNS-rebinding guard on every route, and the hardening headers on every response ([`guard`]).
async fn host_guard(State(cfg): State<Arc<ServerConfig>>, req: Request, next: Next) -> Response {
    let mut resp = match guard::check_host(&cfg.allowed_hosts, req.headers()) {
        Some(refused) => {
            discard_later(req.into_body(), &cfg);
            refused.into_response()
        }
        None => next.run(req).await,
    };
    guard::harden(&mut resp);
    resp
}

/// Checks and echoes `x-session-id` (400 when it is not a short printable id), and while draining marks
/// every response `Connection: close`, so that a gateway's pooled connections leave this replica too.
async fn session_and_drain(
    State((life, cfg)): State<(Arc<Lifecycle>, Arc<ServerConfig>)>,
    req: Request,
    next: Next,
) -> Response {
    if req.headers().get_all(SESSION_HEADER).iter().count() > 1 {
        let resp = ApiError::bad_request(format!(
            "the {SESSION_HEADER} header is sent more than once: send it once (a gateway hashes one id, the \
             caches follow one id)"
        ))
        .into_response();
        discard_later(req.into_body(), &cfg);
        return closing(resp);
    }
    let session = req.headers().get(SESSION_HEADER).cloned();
    if let Some(id) = &session {
        let printable = id.as_bytes().iter().all(|b| (0x21..0x7f).contains(b));
        if id.is_empty() || id.len() > MAX_SESSION_ID || !printable {
            let resp = ApiError::bad_request(format!(
                "the {SESSION_HEADER} header must be 1 to {MAX_SESSION_ID} printable ASCII characters without \
                 spaces (got {} bytes); send a short id, e.g. your agent's random id and a hash of the screenshot",
                id.len()
            ))
            .into_response();
            discard_later(req.into_body(), &cfg);
            return closing(resp);
        }
    }
    let mut resp = next.run(req).await;
    if let Some(id) = session {
        resp.headers_mut().insert(SESSION_HEADER, id);
    }
    if life.draining() {
        resp.headers_mut().insert(
            header::CONNECTION,
            header::HeaderValue::from_static("close"),
        );
    }
    resp
}

/// POST bodies must say they are JSON (the CSRF guard, [`guard`]): 415 before the body is read.
async fn json_only(State(s): State<AppState>, req: Request, next: Next) -> Response {
    if req.method() == axum::http::Method::POST {
        if let Some(refused) = guard::check_json_content_type(req.headers()) {
            discard_later(req.into_body(), &s.cfg);
            return refused.into_response();
        }
    }
    next.run(req).await
}

async fn auth(
    State(s): State<AppState>,
    headers: HeaderMap,
    mut req: Request,
    next: Next,
) -> Response {
    if !s.cfg.api_keys.is_empty() {
        use sha2::{Digest, Sha256};
        use subtle::ConstantTimeEq;
        // RFC 7235: the scheme is case-insensitive. The key is compared in constant time.
        let given = headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().split_once(' '))
            .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
            .map(|(_, token)| token.trim());
        // Every key is compared, so the time does not tell which one matched.
        let mut matched = subtle::Choice::from(0);
        for key in &s.cfg.api_keys {
            matched |= given.map_or(subtle::Choice::from(0), |g| {
                g.as_bytes().ct_eq(key.as_bytes())
            });
        }
        if bool::from(matched) {
            let key = given.unwrap_or_default();
            req.extensions_mut()
                .insert(Tenant(Sha256::digest(key.as_bytes()).into()));
        } else {
            // Answered before any of the body is read, which is then dropped as it arrives: an
            // unauthenticated upload costs no memory, and its client still reads the 401.
            discard_later(req.into_body(), &s.cfg);
            return ApiError::new(
                StatusCode::UNAUTHORIZED,
                "authentication_error",
                "missing or wrong API key: send `Authorization: Bearer <key>`",
            )
            .into_response();
        }
    }
    next.run(req).await
}

/// Reads and drops a body the server answered without, for at most `--body-read-timeout` and a few times
/// `--max-body-bytes` (what nginx calls a lingering close): closing at once, with the client still
/// uploading, resets the connection before the client has read the answer.
fn discard_later(body: Body, cfg: &ServerConfig) {
    use tokio_stream::StreamExt;
    let cap = (cfg.max_body_bytes as u64).saturating_mul(4);
    let within = cfg.body_read_timeout;
    tokio::spawn(async move {
        let mut data = body.into_data_stream();
        let drain = async {
            let mut seen = 0u64;
            while let Some(Ok(chunk)) = data.next().await {
                seen += chunk.len() as u64;
                if seen > cap {
                    break;
                }
            }
        };
        let _ = tokio::time::timeout(within, drain).await;
    });
}

fn declared_length(headers: &HeaderMap) -> Option<u64> {
    headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok())
}

/// Marks a response sent before its request's body was read: the connection cannot be reused.
fn closing(mut resp: Response) -> Response {
    resp.headers_mut().insert(
        header::CONNECTION,
        header::HeaderValue::from_static("close"),
    );
    resp
}

/// Reads the whole body within `--body-read-timeout` (408 after, connection closed) and within
/// `--max-body-bytes` (413), before the handler runs. A declared length above the limit is refused at once,
/// the upload dropped as it arrives.
async fn read_body(State(s): State<AppState>, req: Request, next: Next) -> Response {
    use tokio_stream::StreamExt;
    let (parts, body) = req.into_parts();
    // Memory is handed back only after a quiet second without API requests (health checks do not count).
    s.engine
        .metrics
        .activity
        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let limit = s.cfg.max_body_bytes;
    let declared = declared_length(&parts.headers);
    let too_large = |n: Option<u64>| {
        let size = n.map(|n| format!(" ({n} bytes)")).unwrap_or_default();
        ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "invalid_request_error",
            format!(
                "the request body{size} is larger than the server's limit of {limit} bytes: send a smaller \
                 (or JPEG) screenshot or raise --max-body-bytes"
            ),
        )
    };
    if let Some(n) = declared.filter(|&n| n > limit as u64) {
        discard_later(body, &s.cfg);
        return too_large(Some(n)).into_response();
    }
    let mut data = body.into_data_stream();
    let read = async {
        let mut buf = Vec::with_capacity(declared.unwrap_or(0) as usize);
        while let Some(chunk) = data.next().await {
            let chunk = chunk
                .map_err(|e| ApiError::bad_request(format!("cannot read the request body: {e}")))?;
            if buf.len() + chunk.len() > limit {
                return Err(too_large(None));
            }
            buf.extend_from_slice(&chunk);
        }
        Ok(buf)
    };
    match tokio::time::timeout(s.cfg.body_read_timeout, read).await {
        Ok(Ok(buf)) => next.run(Request::from_parts(parts, Body::from(buf))).await,
        Ok(Err(e)) => closing(e.into_response()),
        Err(_) => closing(
            ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                "timeout",
                format!(
                    "the request body did not arrive within {:?} (--body-read-timeout); the connection is closed",
                    s.cfg.body_read_timeout
                ),
            )
            .into_response(),
        ),
    }
}

/// Counts every request by endpoint and status and times it; adds `x-total-time` (ms).
async fn record(State(s): State<AppState>, req: Request, next: Next) -> Response {
    let endpoint = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "other".into());
    let start = std::time::Instant::now();
    let mut resp = next.run(req).await;
    let secs = start.elapsed().as_secs_f64();
    let m = &s.engine.metrics;
    m.requests
        .with_label_values(&[&endpoint, resp.status().as_str()])
        .inc();
    m.request_seconds
        .with_label_values(&[&endpoint])
        .observe(secs);
    if let Ok(v) = format!("{:.1}", secs * 1e3).parse() {
        resp.headers_mut().insert("x-total-time", v);
    }
    resp
}

fn parse_body<T: serde::de::DeserializeOwned>(
    body: Result<Bytes, BytesRejection>,
) -> Result<T, ApiError> {
    let bytes = body.map_err(|e| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "invalid_request_error",
                "the request body is larger than the server's limit: send a smaller (or JPEG) screenshot or raise --max-body-bytes",
            )
        } else {
            ApiError::bad_request(format!("cannot read the request body: {e}"))
        }
    })?;
    serde_json::from_slice(&bytes).map_err(|e| {
        let status = if e.is_data() {
            StatusCode::UNPROCESSABLE_ENTITY
        } else {
            StatusCode::BAD_REQUEST
        };
        ApiError::new(
            status,
            "invalid_request_error",
            format!("invalid JSON body: {e}"),
        )
    })
}

/// Fetches a request's images (data URLs, allowed URLs and files) off the async threads, within the
/// request's deadline and its total-bytes limit. The fetch holds the request's admission until it ends (a
/// download that outlives a timed-out request still counts against `--max-concurrent-requests`), and ends
/// by the deadline itself.
async fn fetch_images(
    cfg: &ServerConfig,
    admission: Admission,
    refs: Vec<String>,
    deadline: Instant,
) -> Result<(Admission, Vec<Vec<u8>>), ApiError> {
    if refs.is_empty() {
        return Ok((admission, Vec::new()));
    }
    let media = cfg.media.clone();
    let total = cfg.max_total_image_bytes;
    let until = deadline.into_std();
    let fetch = tokio::task::spawn_blocking(move || {
        let images = media.fetch_all(&refs, total, until);
        (admission, images)
    });
    match tokio::time::timeout_at(deadline, fetch).await {
        Ok(Ok((admission, images))) => images.map(|i| (admission, i)),
        Ok(Err(e)) => Err(ApiError::from(EngineError::Internal(e.to_string()))),
        Err(_) => Err(timed_out(cfg)),
    }
}

fn timed_out(cfg: &ServerConfig) -> ApiError {
    ApiError::new(
        StatusCode::GATEWAY_TIMEOUT,
        "timeout",
        format!(
            "the request took longer than {:?} (--request-timeout); it was cancelled",
            cfg.request_timeout
        ),
    )
}

/// The order every request with images follows: the limits the request shows, then a place in the queue
/// (429 when full), then its images, fetched within the deadline that starts at admission.
async fn admit_with_images(
    s: &AppState,
    refs: Vec<String>,
    max_pixels: Option<usize>,
) -> Result<(Admission, Instant, Vec<Vec<u8>>), ApiError> {
    check_images(&s.cfg, &refs, max_pixels)?;
    let admission = s.engine.admit()?;
    let deadline = Instant::now() + s.cfg.request_timeout;
    let (admission, images) = fetch_images(&s.cfg, admission, refs, deadline).await?;
    Ok((admission, deadline, images))
}

/// Limits known from the request itself, checked before it is admitted or any image is fetched.
fn check_images(
    cfg: &ServerConfig,
    refs: &[String],
    max_pixels: Option<usize>,
) -> Result<(), ApiError> {
    if refs.len() > cfg.max_images_per_request {
        return Err(ApiError::bad_request(format!(
            "the request has {} images, above this server's limit of {} (--max-images-per-request)",
            refs.len(),
            cfg.max_images_per_request
        ))
        .param("messages"));
    }
    if let Some(p) = max_pixels {
        if !(MIN_PIXELS_BUDGET..=cfg.max_pixels_limit).contains(&p) {
            return Err(ApiError::bad_request(format!(
                "max_pixels is {p}: it must be between {MIN_PIXELS_BUDGET} (one 28x28 tile) and this server's \
                 limit of {} (--max-pixels-limit)",
                cfg.max_pixels_limit
            ))
            .param("max_pixels"));
        }
    }
    Ok(())
}

fn now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

fn completion_id() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    format!(
        "chatcmpl-{:x}{:06x}",
        now(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// At least one new token, and no more than the operator's `--max-new-tokens-limit` when one is set; whether
/// the tokens fit the context is checked once the prompt is known (a 400 with the numbers).
fn check_max_tokens(cfg: &ServerConfig, n: usize, param: &'static str) -> Result<(), ApiError> {
    if n == 0 {
        return Err(ApiError::bad_request(format!("{param} must be at least 1")).param(param));
    }
    if let Some(cap) = cfg.max_new_tokens_limit {
        if n > cap {
            return Err(ApiError::bad_request(format!(
                "{param} is {n}, above this server's limit of {cap} (--max-new-tokens-limit)"
            ))
            .param(param));
        }
    }
    Ok(())
}

/// Validated sampling settings shared by chat/completions and call_llm.
fn sampling(
    cfg: &ServerConfig,
    max_tokens: Option<usize>,
    temperature: Option<f64>,
    top_p: Option<f64>,
    top_k: Option<i64>,
    seed: Option<u64>,
    stop_ids: Vec<u32>,
) -> Result<SamplingParams, ApiError> {
    let max_new_tokens = max_tokens.unwrap_or(cfg.default_max_tokens);
    check_max_tokens(cfg, max_new_tokens, "max_tokens")?;
    let temperature = temperature.unwrap_or(0.0);
    if !(0.0..=2.0).contains(&temperature) {
        return Err(ApiError::bad_request(format!(
            "temperature must be in [0, 2], got {temperature}"
        ))
        .param("temperature"));
    }
    if let Some(p) = top_p {
        if !(p > 0.0 && p <= 1.0) {
            return Err(
                ApiError::bad_request(format!("top_p must be in (0, 1], got {p}")).param("top_p"),
            );
        }
    }
    let top_k = match top_k {
        None | Some(-1) | Some(0) => None,
        Some(k) if k > 0 => Some(k as usize),
        Some(k) => {
            return Err(
                ApiError::bad_request(format!("top_k must be positive or -1, got {k}"))
                    .param("top_k"),
            )
        }
    };
    Ok(SamplingParams {
        max_new_tokens,
        temperature,
        top_p,
        top_k,
        repetition_penalty: 1.0,
        seed: seed.unwrap_or(0),
        stop_ids,
        logprobs: None,
    })
}

/// The answer of a chat job, or 504 at the deadline (dropping the handle cancels the job).
async fn collect(
    cfg: &ServerConfig,
    handle: ChatHandle,
    deadline: Instant,
) -> Result<ChatOutput, ApiError> {
    match tokio::time::timeout_at(deadline, handle.done).await {
        Ok(Ok(r)) => r.map_err(ApiError::from),
        Ok(Err(_)) => Err(ApiError::from(EngineError::Unavailable)),
        Err(_) => Err(timed_out(cfg)),
    }
}

async fn chat_completions(
    State(s): State<AppState>,
    caller: Caller,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    match chat_inner(s, caller, body).await {
        Ok(r) => r,
        Err(e) => e.into_response(),
    }
}

async fn chat_inner(
    s: AppState,
    caller: Caller,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let req: ChatRequest = parse_body(body)?;
    let cache_domain = caller.cache_domain(&s.cfg, req.cache_salt.as_deref())?;
    let stop = req.stop.map(|s| s.into_vec()).unwrap_or_default();
    if stop.len() > MAX_STOP_STRINGS || stop.iter().any(|s| s.len() > MAX_STOP_BYTES) {
        return Err(ApiError::bad_request(format!(
            "stop has {} strings, the longest {} bytes: at most {MAX_STOP_STRINGS} strings of at most \
             {MAX_STOP_BYTES} bytes each are accepted",
            stop.len(),
            stop.iter().map(String::len).max().unwrap_or(0)
        ))
        .param("stop"));
    }
    let (messages, refs) = openai::to_messages(&req.messages)?;
    let n = req.n.unwrap_or(1);
    if n == 0 || n > 8 {
        return Err(
            ApiError::bad_request(format!("n must be between 1 and 8, got {n}")).param("n"),
        );
    }
    let mut params = sampling(
        &s.cfg,
        req.max_completion_tokens.or(req.max_tokens),
        req.temperature,
        req.top_p,
        req.top_k,
        req.seed,
        if req.ignore_eos {
            Vec::new()
        } else {
            s.engine_stop_ids()
        },
    )?;
    match (req.logprobs.unwrap_or(false), req.top_logprobs) {
        (_, Some(k)) if k > 20 => {
            return Err(ApiError::bad_request(format!(
                "top_logprobs must be between 0 and 20, got {k}"
            ))
            .param("top_logprobs"))
        }
        (false, Some(_)) => {
            return Err(
                ApiError::bad_request("top_logprobs needs `logprobs: true`").param("top_logprobs")
            )
        }
        (true, _) if req.stream => {
            return Err(ApiError::bad_request(
                "logprobs are not available with stream yet: ask without `stream`",
            )
            .param("logprobs"))
        }
        (true, k) => params.logprobs = Some(k.unwrap_or(0)),
        (false, None) => {}
    }
    let (admission, deadline, images) = admit_with_images(&s, refs, req.max_pixels).await?;
    let job = ChatJob {
        messages,
        images,
        params,
        n,
        stop,
        max_pixels: req.max_pixels,
        cache_domain,
    };
    let handle = s.engine.chat(admission, job, req.stream)?;
    let id = completion_id();
    let created = now();
    let model = req.model.unwrap_or_else(|| s.engine.model_name.to_string());
    let include_usage = req.stream_options.is_some_and(|o| o.include_usage);
    if req.stream {
        return Ok(
            stream_response(handle, id, created, model, n, deadline, include_usage).into_response(),
        );
    }
    let out = collect(&s.cfg, handle, deadline).await?;
    let completion: usize = out.choices.iter().map(|c| c.completion_tokens).sum();
    let choices: Vec<_> = out
        .choices
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let logprobs = c.logprobs.as_ref().map(|lps| {
                let entry = |t: &str, lp: f32| json!({"token": t, "logprob": lp, "bytes": t.as_bytes()});
                json!({"content": lps.iter().map(|l| {
                    let mut e = entry(&l.token, l.logprob);
                    e["top_logprobs"] = l.top.iter().map(|(t, lp)| entry(t, *lp)).collect();
                    e
                }).collect::<Vec<_>>()})
            });
            json!({"index": i, "message": {"role": "assistant", "content": c.text}, "logprobs": logprobs,
                   "finish_reason": c.finish_reason})
        })
        .collect();
    let body = json!({
        "id": id, "object": "chat.completion", "created": created, "model": model, "choices": choices,
        "usage": {"prompt_tokens": out.prompt_tokens, "completion_tokens": completion,
                  "total_tokens": out.prompt_tokens + completion},
    });
    Ok(with_timings(Json(body).into_response(), &out))
}

/// `x-gta1-screenshot-key`: the hex image-cache key of each screenshot, comma-separated.
fn screenshot_keys(resp: &mut Response, keys: &[[u8; 32]]) {
    if keys.is_empty() {
        return;
    }
    let keys: Vec<String> = keys.iter().map(hex::encode).collect();
    if let Ok(v) = keys.join(",").parse() {
        resp.headers_mut().insert(SCREENSHOT_KEY_HEADER, v);
    }
}

/// `x-cache`: what the caches served the request (its stage times exclude that work).
fn cache_header(resp: &mut Response, c: &crate::pipeline::CacheUse) {
    if let Ok(v) = format!(
        "images_cached={}; images_encoded={}; prefix_tokens={}",
        c.images_cached, c.images_encoded, c.prefix_tokens
    )
    .parse()
    {
        resp.headers_mut().insert("x-cache", v);
    }
}

fn with_timings(mut resp: Response, out: &ChatOutput) -> Response {
    screenshot_keys(&mut resp, &out.image_keys);
    timing_headers(&mut resp, &out.timings);
    resp
}

/// `x-cache` and the stage-time headers (ms) of a request's own work.
fn timing_headers(resp: &mut Response, t: &crate::pipeline::Timings) {
    cache_header(resp, &t.cache);
    let h = resp.headers_mut();
    for (name, v) in [
        ("x-queue-time", t.queue),
        (
            "x-compute-time",
            t.preprocess + t.vision + t.prefill + t.decode,
        ),
        ("x-vision-time", t.vision),
        ("x-model-time", t.vision + t.prefill + t.decode),
    ] {
        if let Ok(v) = format!("{v:.1}").parse() {
            h.insert(name, v);
        }
    }
}

/// Where a stream's events go: the response body, with the request's deadline on every send.
struct Sink {
    tx: tokio::sync::mpsc::Sender<Result<Event, std::convert::Infallible>>,
    deadline: Instant,
}

impl Sink {
    /// Sends one event; `false` when the client is gone or has not taken it by the deadline.
    async fn send(&self, data: String) -> bool {
        let ev = Ok(Event::default().data(data));
        matches!(
            tokio::time::timeout_at(self.deadline, self.tx.send(ev)).await,
            Ok(Ok(()))
        )
    }

    /// The last event of a stream that ran past its deadline, if the client still has room for it.
    fn timed_out(&self) {
        let e = ApiError::new(
            StatusCode::GATEWAY_TIMEOUT,
            "timeout",
            "the request timed out and was cancelled",
        );
        let _ = self
            .tx
            .try_send(Ok(Event::default().data(e.body().to_string())));
    }
}

/// Server-sent events for a chat job. The task that feeds them waits on the client, never the model worker:
/// deltas the client has not taken yet pile up in the worker as text and arrive merged. Each send has the
/// request's deadline; a client that leaves (also while the job is queued) or stops reading ends the task,
/// which drops the handle and so cancels the job.
fn stream_response(
    mut handle: ChatHandle,
    id: String,
    created: u64,
    model: String,
    n: usize,
    deadline: Instant,
    include_usage: bool,
) -> impl IntoResponse {
    let stream = async_stream(move |tx| async move {
        let sink = Sink { tx, deadline };
        let chunk = |index: usize, delta: serde_json::Value, finish: Option<&str>| {
            json!({"id": id, "object": "chat.completion.chunk", "created": created, "model": model,
                   "choices": [{"index": index, "delta": delta, "logprobs": null, "finish_reason": finish}]})
            .to_string()
        };
        for i in 0..n {
            if !sink
                .send(chunk(i, json!({"role": "assistant", "content": ""}), None))
                .await
            {
                return;
            }
        }
        // Bytes of each choice's text sent so far: the answer carries the rest.
        let mut sent = vec![0usize; n];
        if let Some(mut deltas) = handle.deltas.take() {
            loop {
                let delta = tokio::select! {
                    d = deltas.recv() => d,
                    _ = sink.tx.closed() => return,
                    _ = tokio::time::sleep_until(deadline) => return sink.timed_out(),
                };
                let Some(d) = delta else { break };
                sent[d.index] += d.text.len();
                if !sink
                    .send(chunk(d.index, json!({"content": d.text}), None))
                    .await
                {
                    return;
                }
            }
        }
        let done = tokio::select! {
            r = &mut handle.done => r,
            _ = sink.tx.closed() => return,
            _ = tokio::time::sleep_until(deadline) => return sink.timed_out(),
        };
        match done {
            Ok(Ok(out)) => {
                for (i, c) in out.choices.iter().enumerate() {
                    if let Some(rest) = c.text.get(sent[i]..).filter(|r| !r.is_empty()) {
                        if !sink.send(chunk(i, json!({"content": rest}), None)).await {
                            return;
                        }
                    }
                }
                for (i, c) in out.choices.iter().enumerate() {
                    if !sink.send(chunk(i, json!({}), Some(c.finish_reason))).await {
                        return;
                    }
                }
                if include_usage {
                    let completion: usize = out.choices.iter().map(|c| c.completion_tokens).sum();
                    let usage = json!({"id": id, "object": "chat.completion.chunk", "created": created,
                        "model": model, "choices": [],
                        "usage": {"prompt_tokens": out.prompt_tokens, "completion_tokens": completion,
                                  "total_tokens": out.prompt_tokens + completion}});
                    if !sink.send(usage.to_string()).await {
                        return;
                    }
                }
            }
            Ok(Err(e)) => {
                if !sink.send(ApiError::from(e).body().to_string()).await {
                    return;
                }
            }
            Err(_) => {
                let e = ApiError::from(EngineError::Unavailable);
                if !sink.send(e.body().to_string()).await {
                    return;
                }
            }
        }
        sink.send("[DONE]".into()).await;
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// A stream fed by a task; the task stops when the receiver (the HTTP response) is dropped.
fn async_stream<F, Fut>(
    f: F,
) -> tokio_stream::wrappers::ReceiverStream<Result<Event, std::convert::Infallible>>
where
    F: FnOnce(tokio::sync::mpsc::Sender<Result<Event, std::convert::Infallible>>) -> Fut,
    Fut: std::future::Future<Output = ()> + Send + 'static,
{
    let (tx, rx) = tokio::sync::mpsc::channel(64);
    tokio::spawn(f(tx));
    tokio_stream::wrappers::ReceiverStream::new(rx)
}

async fn call_llm(
    State(s): State<AppState>,
    caller: Caller,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    let r: Result<Response, ApiError> = async {
        let req: CallLlmRequest = parse_body(body)?;
        let cache_domain = caller.cache_domain(&s.cfg, req.cache_salt.as_deref())?;
        let (messages, refs) = openai::to_messages(&req.messages)?;
        let params = sampling(
            &s.cfg,
            req.max_new_tokens,
            req.temperature,
            req.top_p,
            None,
            None,
            s.engine_stop_ids(),
        )?;
        let (admission, deadline, images) = admit_with_images(&s, refs, None).await?;
        let job = ChatJob {
            messages,
            images,
            params,
            n: 1,
            stop: vec![],
            max_pixels: None,
            cache_domain,
        };
        let handle = s.engine.chat(admission, job, false)?;
        let out = collect(&s.cfg, handle, deadline).await?;
        let c = &out.choices[0];
        Ok(Json(json!({"response": c.text, "error": "",
            "usage": {"prompt_tokens": out.prompt_tokens, "completion_tokens": c.completion_tokens,
                      "total_tokens": out.prompt_tokens + c.completion_tokens}}))
        .into_response())
    }
    .await;
    r.unwrap_or_else(|e| {
        let status = e.status;
        (
            status,
            Json(json!({"response": "", "error": e.message, "usage": null})),
        )
            .into_response()
    })
}

async fn ground(
    State(s): State<AppState>,
    caller: Caller,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    let r: Result<Response, ApiError> = async {
        let req: GroundRequest = parse_body(body)?;
        let cache_domain = caller.cache_domain(&s.cfg, req.cache_salt.as_deref())?;
        let mut instructions = req.instructions.unwrap_or_default();
        if let Some(i) = req.instruction {
            instructions.insert(0, i);
        }
        let zoom = req.zoom.map(|z| z.options()).transpose()?;
        let answer = ground_answer(
            &s,
            Screenshot::Ref(req.image),
            instructions,
            GroundParams {
                max_pixels: req.max_pixels,
                max_new_tokens: req.max_new_tokens,
                zoom,
            },
            cache_domain,
        )
        .await?;
        let mut resp = Json(&answer.body).into_response();
        screenshot_keys(&mut resp, &[answer.key]);
        timing_headers(&mut resp, &answer.timings);
        Ok(resp)
    }
    .await;
    r.unwrap_or_else(|e| e.into_response())
}

/// Where a grounding request's screenshot comes from.
pub enum Screenshot {
    /// A reference the media policy resolves: a data URL or base64, an http(s) URL, an allowed local path.
    Ref(String),
    /// Bytes already in hand (a screen capture, a file the MCP stdio server read).
    Bytes(Vec<u8>),
}

/// What a grounding request may set beside its screenshot and instructions.
#[derive(Debug, Clone, Copy, Default)]
pub struct GroundParams {
    pub max_pixels: Option<usize>,
    pub max_new_tokens: Option<usize>,
    pub zoom: Option<crate::grounding::zoom::ZoomOptions>,
}

/// Instructions in one grounding request (400 beyond).
pub const MAX_INSTRUCTIONS: usize = 64;

/// A grounding answer with what the HTTP layer reports beside it.
pub struct GroundAnswer {
    pub body: openai::GroundResponse,
    /// The screenshot's image-cache key.
    pub key: [u8; 32],
    /// The time and cache use of all its instructions together.
    pub timings: crate::pipeline::Timings,
}

/// Grounds instructions on one screenshot the way `/v1/ground` does (the limits, a place in the queue, the
/// image fetched within the deadline, the job cancelled at it): the endpoint and the MCP tools both call it.
pub async fn ground_answer(
    s: &AppState,
    image: Screenshot,
    instructions: Vec<String>,
    params: GroundParams,
    cache_domain: crate::pipeline::CacheDomain,
) -> Result<GroundAnswer, ApiError> {
    let GroundParams {
        max_pixels,
        max_new_tokens,
        zoom,
    } = params;
    if instructions.is_empty() || instructions.iter().any(|i| i.trim().is_empty()) {
        return Err(
            ApiError::bad_request("give a non-empty `instruction` (or `instructions`)")
                .param("instruction"),
        );
    }
    if instructions.len() > MAX_INSTRUCTIONS {
        return Err(ApiError::bad_request(format!(
            "at most {MAX_INSTRUCTIONS} instructions per request"
        ))
        .param("instructions"));
    }
    if let Some(n) = max_new_tokens {
        check_max_tokens(&s.cfg, n, "max_new_tokens")?;
    }
    let (admission, deadline, image) = match image {
        Screenshot::Ref(r) => {
            let (admission, deadline, mut images) =
                admit_with_images(s, vec![r], max_pixels).await?;
            (admission, deadline, images.remove(0))
        }
        Screenshot::Bytes(bytes) => {
            check_images(&s.cfg, &[], max_pixels)?;
            let limit = s.cfg.max_total_image_bytes.min(s.cfg.media.max_bytes);
            if bytes.len() > limit {
                return Err(ApiError::bad_request(format!(
                    "the image is {} bytes, above this server's limit of {limit} bytes \
                     (--max-total-image-bytes, --max-body-bytes): send a smaller (JPEG) image",
                    bytes.len()
                )));
            }
            let admission = s.engine.admit()?;
            (admission, Instant::now() + s.cfg.request_timeout, bytes)
        }
    };
    let opts = GroundOptions {
        max_pixels,
        max_new_tokens,
        cache_domain,
        zoom,
        ..Default::default()
    };
    let rx = s.engine.ground(
        admission,
        GroundJob {
            image,
            instructions,
            opts,
        },
    )?;
    // At the deadline the receiver is dropped, which stops the job at its next layer or token.
    let out = tokio::time::timeout_at(deadline, rx)
        .await
        .map_err(|_| timed_out(&s.cfg))?
        .map_err(|_| ApiError::from(EngineError::Unavailable))?;
    let (sizes, results) = out.map_err(ApiError::from)?;
    let items = results
        .iter()
        .map(|r| openai::GroundItem {
            instruction: r.instruction.clone(),
            x: r.point.map(|p| p.native.x),
            y: r.point.map(|p| p.native.y),
            point_resized: r.point.map(|p| openai::WirePoint {
                x: p.resized.x,
                y: p.resized.y,
            }),
            parsed: r.parsed.map(|p| openai::WirePoint { x: p.x, y: p.y }),
            raw: r.raw.clone(),
            confidence: r.confidence,
            error: r
                .point
                .is_none()
                .then(|| "the answer contains no point".to_string()),
            timings_ms: serde_json::to_value(r.timings).unwrap_or_default(),
            zoom: r.zoom.as_ref().map(Into::into),
        })
        .collect();
    let mut sum = crate::pipeline::Timings {
        queue: sizes.queue_ms,
        ..Default::default()
    };
    for r in &results {
        sum.add_stages(&r.timings);
    }
    Ok(GroundAnswer {
        body: openai::GroundResponse {
            profile: s.engine.profile_name.to_string(),
            resized: sizes.resized.into(),
            original: sizes.original.into(),
            results: items,
        },
        key: sizes.key,
        timings: sum,
    })
}

async fn models(State(s): State<AppState>) -> Json<serde_json::Value> {
    Json(json!({"object": "list", "data": [{
        "id": s.engine.model_name.to_string(), "object": "model", "created": 0, "owned_by": "gta1",
        "profile": s.engine.profile_name.to_string(), "max_model_len": s.engine.context_length,
        "compute": &*s.engine.compute,
    }]}))
}

/// Readiness (`/health`): 200 once the model has warmed up, 503 while it loads and from the moment a drain
/// starts, so a gateway or endpoint picker routes only to replicas that will answer.
async fn health(State(s): State<AppState>) -> Response {
    if s.life.draining() {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            "draining: this replica is shutting down and finishing its requests; send new ones elsewhere",
        )
        .into_response()
    } else if s.engine.is_ready() {
        Json(json!({"status": "ok", "in_flight": s.engine.in_flight(), "compute": &*s.engine.compute}))
            .into_response()
    } else {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            "the model is loading",
        )
        .into_response()
    }
}

/// Liveness (`/live`): 200 while the process can serve, loading and draining included; 503 only when the
/// model worker has died (a restart is the cure).
async fn live(State(s): State<AppState>) -> Response {
    if s.engine.worker_alive() {
        Json(json!({"status": "alive"})).into_response()
    } else {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            "the model worker has stopped; restart the server",
        )
        .into_response()
    }
}

async fn metrics(State(s): State<AppState>) -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        s.engine.metrics.render(),
    )
}

impl AppState {
    fn engine_stop_ids(&self) -> Vec<u32> {
        self.engine.stop_ids.to_vec()
    }
}
