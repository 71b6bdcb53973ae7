//! `gta1 serve`: the axum HTTP layer. It validates requests, fetches images, and hands jobs to the
//! [`Engine`](crate::engine::Engine); it never touches tensors.

pub mod error;
pub mod media;
pub mod openai;

use crate::engine::{ChatEvent, ChatJob, ChatOutput, Engine, EngineError, GroundJob};
use crate::generate::SamplingParams;
use crate::grounding::GroundOptions;
use axum::body::Bytes;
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
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Limits and switches of the HTTP layer.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub api_key: Option<String>,
    pub max_body_bytes: usize,
    /// Opt-in cap on max_tokens; without one, any value that fits the context is accepted (as vLLM does).
    pub max_new_tokens_limit: Option<usize>,
    pub default_max_tokens: usize,
    pub request_timeout: Duration,
    pub media: MediaPolicy,
}

#[derive(Clone)]
pub struct AppState {
    pub engine: Engine,
    pub cfg: Arc<ServerConfig>,
}

const OPENAPI: &str = include_str!("openapi.json");

/// The router with every endpoint, the body limit, auth and metrics.
pub fn router(state: AppState) -> Router {
    let api = Router::new()
        .route("/v1/chat/completions", post(chat_completions))
        .route("/v1/ground", post(ground))
        .route("/call_llm", post(call_llm))
        .route("/v1/models", get(models))
        .route_layer(middleware::from_fn_with_state(state.clone(), auth));
    Router::new()
        .merge(api)
        .route("/health", get(health))
        .route("/metrics", get(metrics))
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
        .layer(axum::extract::DefaultBodyLimit::max(
            state.cfg.max_body_bytes,
        ))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            refuse_large_bodies,
        ))
        .layer(middleware::from_fn_with_state(state.clone(), record))
        .with_state(state)
}

async fn auth(State(s): State<AppState>, headers: HeaderMap, req: Request, next: Next) -> Response {
    if let Some(key) = &s.cfg.api_key {
        use subtle::ConstantTimeEq;
        // RFC 7235: the scheme is case-insensitive. The key is compared in constant time.
        let given = headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().split_once(' '))
            .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
            .map(|(_, token)| token.trim());
        let ok = given.is_some_and(|g| bool::from(g.as_bytes().ct_eq(key.as_bytes())));
        if !ok {
            // Read the body first so the client is not cut off mid-upload (it would see a broken pipe instead
            // of the 401).
            let _ = axum::body::to_bytes(req.into_body(), s.cfg.max_body_bytes).await;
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

/// A declared `Content-Length` above the limit gets its 413 after the upload is read (up to a cap), so the
/// client sees the error message rather than a connection reset mid-upload.
async fn refuse_large_bodies(State(s): State<AppState>, req: Request, next: Next) -> Response {
    let declared = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    match declared {
        Some(n) if n > s.cfg.max_body_bytes as u64 => {
            if n <= (s.cfg.max_body_bytes as u64)
                .saturating_mul(4)
                .max(64 << 20)
            {
                use tokio_stream::StreamExt;
                let mut body = req.into_body().into_data_stream();
                while let Some(Ok(_)) = body.next().await {}
            }
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "invalid_request_error",
                format!(
                    "the request body ({n} bytes) is larger than the server's limit of {} bytes: send a smaller \
                     (or JPEG) screenshot or raise --max-body-bytes",
                    s.cfg.max_body_bytes
                ),
            )
            .into_response()
        }
        _ => next.run(req).await,
    }
}

/// Counts every request by endpoint and status and times it; adds `x-total-time` (ms).
async fn record(State(s): State<AppState>, req: Request, next: Next) -> Response {
    let endpoint = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string())
        .unwrap_or_else(|| "other".into());
    let start = Instant::now();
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

async fn fetch_images(cfg: &ServerConfig, refs: Vec<String>) -> Result<Vec<Vec<u8>>, ApiError> {
    let media = cfg.media.clone();
    tokio::task::spawn_blocking(move || {
        refs.iter()
            .map(|u| media.fetch(u))
            .collect::<Result<Vec<_>, _>>()
    })
    .await
    .map_err(|e| ApiError::from(EngineError::Internal(e.to_string())))?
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

async fn collect(
    cfg: &ServerConfig,
    mut rx: tokio::sync::mpsc::Receiver<ChatEvent>,
) -> Result<ChatOutput, ApiError> {
    let wait = async {
        while let Some(ev) = rx.recv().await {
            if let ChatEvent::Done(r) = ev {
                return r.map_err(ApiError::from);
            }
        }
        Err(ApiError::from(EngineError::Unavailable))
    };
    tokio::time::timeout(cfg.request_timeout, wait)
        .await
        .unwrap_or_else(|_| {
            Err(ApiError::new(
                StatusCode::GATEWAY_TIMEOUT,
                "timeout",
                format!(
                    "the request took longer than {:?}; it was cancelled",
                    cfg.request_timeout
                ),
            ))
        })
}

async fn chat_completions(
    State(s): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    match chat_inner(s, body).await {
        Ok(r) => r,
        Err(e) => e.into_response(),
    }
}

async fn chat_inner(
    s: AppState,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let req: ChatRequest = parse_body(body)?;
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
        s.engine_stop_ids(),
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
    let images = fetch_images(&s.cfg, refs).await?;
    let job = ChatJob {
        messages,
        images,
        params,
        n,
        stop: req.stop.map(|s| s.into_vec()).unwrap_or_default(),
        max_pixels: req.max_pixels,
    };
    let rx = s.engine.chat(job)?;
    let id = completion_id();
    let created = now();
    let model = req.model.unwrap_or_else(|| s.engine.model_name.to_string());
    let include_usage = req.stream_options.is_some_and(|o| o.include_usage);
    if req.stream {
        return Ok(stream_response(
            rx,
            id,
            created,
            model,
            n,
            s.cfg.request_timeout,
            include_usage,
        )
        .into_response());
    }
    let out = collect(&s.cfg, rx).await?;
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

fn with_timings(mut resp: Response, out: &ChatOutput) -> Response {
    let t = &out.timings;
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
    // What the caches served this request (its stage times exclude that work).
    let c = &t.cache;
    if let Ok(v) = format!(
        "images_cached={}; images_encoded={}; prefix_tokens={}",
        c.images_cached, c.images_encoded, c.prefix_tokens
    )
    .parse()
    {
        h.insert("x-cache", v);
    }
    resp
}

fn stream_response(
    mut rx: tokio::sync::mpsc::Receiver<ChatEvent>,
    id: String,
    created: u64,
    model: String,
    n: usize,
    timeout: Duration,
    include_usage: bool,
) -> impl IntoResponse {
    let stream = async_stream(
        move |tx: tokio::sync::mpsc::Sender<Result<Event, std::convert::Infallible>>| async move {
            let chunk = |index: usize, delta: serde_json::Value, finish: Option<&str>| {
                Event::default().data(
                json!({"id": id, "object": "chat.completion.chunk", "created": created, "model": model,
                       "choices": [{"index": index, "delta": delta, "logprobs": null, "finish_reason": finish}]})
                .to_string(),
            )
            };
            for i in 0..n {
                if tx
                    .send(Ok(chunk(
                        i,
                        json!({"role": "assistant", "content": ""}),
                        None,
                    )))
                    .await
                    .is_err()
                {
                    return;
                }
            }
            let deadline = tokio::time::Instant::now() + timeout;
            loop {
                let ev = match tokio::time::timeout_at(deadline, rx.recv()).await {
                    Ok(Some(ev)) => ev,
                    Ok(None) => return,
                    Err(_) => {
                        let e = json!({"error": {"message": "the request timed out and was cancelled", "type": "timeout", "param": null, "code": 504}});
                        let _ = tx.send(Ok(Event::default().data(e.to_string()))).await;
                        break;
                    }
                };
                match ev {
                    ChatEvent::Delta { index, text } => {
                        if tx
                            .send(Ok(chunk(index, json!({"content": text}), None)))
                            .await
                            .is_err()
                        {
                            return; // client gone: dropping rx cancels the job
                        }
                    }
                    ChatEvent::Done(Ok(out)) => {
                        for (i, c) in out.choices.iter().enumerate() {
                            let _ = tx
                                .send(Ok(chunk(i, json!({}), Some(c.finish_reason))))
                                .await;
                        }
                        if include_usage {
                            let completion: usize =
                                out.choices.iter().map(|c| c.completion_tokens).sum();
                            let usage = json!({"id": id, "object": "chat.completion.chunk", "created": created,
                                "model": model, "choices": [],
                                "usage": {"prompt_tokens": out.prompt_tokens, "completion_tokens": completion,
                                          "total_tokens": out.prompt_tokens + completion}});
                            let _ = tx.send(Ok(Event::default().data(usage.to_string()))).await;
                        }
                        break;
                    }
                    ChatEvent::Done(Err(e)) => {
                        let e = ApiError::from(e);
                        let body = json!({"error": {"message": e.message, "type": e.kind, "param": null, "code": e.status.as_u16()}});
                        let _ = tx.send(Ok(Event::default().data(body.to_string()))).await;
                        break;
                    }
                }
            }
            let _ = tx.send(Ok(Event::default().data("[DONE]"))).await;
        },
    );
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

async fn call_llm(State(s): State<AppState>, body: Result<Bytes, BytesRejection>) -> Response {
    let r: Result<Response, ApiError> = async {
        let req: CallLlmRequest = parse_body(body)?;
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
        let images = fetch_images(&s.cfg, refs).await?;
        let job = ChatJob {
            messages,
            images,
            params,
            n: 1,
            stop: vec![],
            max_pixels: None,
        };
        let out = collect(&s.cfg, s.engine.chat(job)?).await?;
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

async fn ground(State(s): State<AppState>, body: Result<Bytes, BytesRejection>) -> Response {
    let r: Result<Response, ApiError> = async {
        let req: GroundRequest = parse_body(body)?;
        let mut instructions = req.instructions.unwrap_or_default();
        if let Some(i) = req.instruction {
            instructions.insert(0, i);
        }
        if instructions.is_empty() || instructions.iter().any(|i| i.trim().is_empty()) {
            return Err(ApiError::bad_request("give a non-empty `instruction` (or `instructions`)").param("instruction"));
        }
        if instructions.len() > 64 {
            return Err(ApiError::bad_request("at most 64 instructions per request").param("instructions"));
        }
        let image = fetch_images(&s.cfg, vec![req.image]).await?.remove(0);
        if let Some(n) = req.max_new_tokens {
            check_max_tokens(&s.cfg, n, "max_new_tokens")?;
        }
        let opts = GroundOptions { max_pixels: req.max_pixels, max_new_tokens: req.max_new_tokens, ..Default::default() };
        let rx = s.engine.ground(GroundJob { image, instructions, opts })?;
        let out = tokio::time::timeout(s.cfg.request_timeout, rx)
            .await
            .map_err(|_| ApiError::new(StatusCode::GATEWAY_TIMEOUT, "timeout", "the request timed out"))?
            .map_err(|_| ApiError::from(EngineError::Unavailable))?;
        let (sizes, results) = out.map_err(ApiError::from)?;
        let items: Vec<_> = results
            .iter()
            .map(|r| {
                json!({
                    "instruction": r.instruction,
                    "x": r.point.map(|p| p.native.x), "y": r.point.map(|p| p.native.y),
                    "point_resized": r.point.map(|p| json!({"x": p.resized.x, "y": p.resized.y})),
                    "parsed": r.parsed.map(|p| json!({"x": p.x, "y": p.y})),
                    "raw": r.raw,
                    "confidence": r.confidence,
                    "error": if r.point.is_none() { Some("the answer contains no point") } else { None },
                    "timings_ms": r.timings,
                })
            })
            .collect();
        Ok(Json(json!({
            "profile": s.engine.profile_name.to_string(),
            "resized": sizes.resized,
            "original": sizes.original,
            "results": items,
        }))
        .into_response())
    }
    .await;
    r.unwrap_or_else(|e| e.into_response())
}

async fn models(State(s): State<AppState>) -> Json<serde_json::Value> {
    Json(json!({"object": "list", "data": [{
        "id": s.engine.model_name.to_string(), "object": "model", "created": 0, "owned_by": "gta1",
        "profile": s.engine.profile_name.to_string(), "max_model_len": s.engine.context_length,
    }]}))
}

async fn health(State(s): State<AppState>) -> Response {
    if s.engine.is_ready() {
        Json(json!({"status": "ok", "in_flight": s.engine.in_flight()})).into_response()
    } else {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            "the model is loading",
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
