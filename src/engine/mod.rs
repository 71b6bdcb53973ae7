//! The engine: one worker thread that owns the model, fed by a queue whose admission is bounded by a
//! semaphore (`max_concurrent_requests` = queued + running). HTTP handlers never touch tensors; they submit a
//! [`Job`] and await its events. A job whose receiver is gone (client disconnected, timeout) is cancelled at the
//! next token.

mod metrics;

pub use metrics::{KvBudget, Metrics};

use crate::error::{Cause, Error};
use crate::generate::{FinishReason, SamplingParams};
use crate::grounding::{GroundOptions, GroundResult, Grounder};
use crate::pipeline::{ImageRef, Size, Timings};
use crate::prompt::Message;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::{mpsc, oneshot, OwnedSemaphorePermit, Semaphore};

/// Why a job failed, with the HTTP status class it maps to.
#[derive(Debug, Clone, thiserror::Error)]
pub enum EngineError {
    /// The request is well-formed but its content cannot be served (bad image, too many tokens, ...): 400.
    #[error("{0}")]
    Invalid(String),
    /// Queue full: 429.
    #[error("the server is at its limit of {0} concurrent requests; retry shortly")]
    Overloaded(usize),
    /// The model failed: 500.
    #[error("inference failed: {0}")]
    Internal(String),
    /// The engine thread is gone: 503.
    #[error("the model worker is not running")]
    Unavailable,
}

/// The one mapping from library errors to response classes: by cause, whatever library raised them. Server
/// faults keep their detail in the log only; the client gets a message without internals.
impl From<Error> for EngineError {
    fn from(e: Error) -> Self {
        match e.cause() {
            Cause::Input => EngineError::Invalid(e.to_string()),
            Cause::Cancelled => EngineError::Invalid("the request was cancelled".into()),
            Cause::Server => {
                tracing::error!(error = %e, "inference failed");
                EngineError::Internal(match e {
                    Error::Candle(_) => "a model computation failed; see the server log".into(),
                    other => other.to_string(),
                })
            }
        }
    }
}

/// A chat completion request, already validated and with its images fetched.
#[derive(Debug, Clone)]
pub struct ChatJob {
    pub messages: Vec<Message>,
    /// Encoded image bytes, in the order of the image parts.
    pub images: Vec<Vec<u8>>,
    pub params: SamplingParams,
    pub n: usize,
    pub stop: Vec<String>,
    pub max_pixels: Option<usize>,
    /// Whose cache entries the job may reuse.
    pub cache_domain: crate::pipeline::CacheDomain,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub text: String,
    pub finish_reason: &'static str,
    pub completion_tokens: usize,
    /// Per generated token when the request asked for logprobs.
    pub logprobs: Option<Vec<WireLogprob>>,
}

/// A token's text and log-probability, with the top alternatives: OpenAI's `logprobs.content` entries.
#[derive(Debug, Clone, PartialEq)]
pub struct WireLogprob {
    pub token: String,
    pub logprob: f32,
    pub top: Vec<(String, f32)>,
}

#[derive(Debug, Clone)]
pub struct ChatOutput {
    pub choices: Vec<Choice>,
    pub prompt_tokens: usize,
    /// This job's own time per stage (ms), with what the caches served.
    pub timings: Timings,
    /// The image-cache key of each image, in order (the `x-gta1-screenshot-key` header).
    pub image_keys: Vec<[u8; 32]>,
}

/// New text of choice `index`, streamed while a chat job runs.
#[derive(Debug)]
pub struct Delta {
    pub index: usize,
    pub text: String,
}

/// How many deltas wait for a slow stream before the worker starts merging them (it never waits).
const DELTA_BUFFER: usize = 256;

/// What the handler holds while its chat job runs. Dropping it cancels the job at the next layer or token.
pub struct ChatHandle {
    /// Text as it is generated, when the job was submitted for streaming. The worker never blocks on it: when
    /// the buffer is full, new text waits in the worker and goes out merged with the next delta, and the final
    /// answer in `done` holds every choice's full text, so a reader that fell behind can send the rest.
    pub deltas: Option<mpsc::Receiver<Delta>>,
    pub done: oneshot::Receiver<Result<ChatOutput, EngineError>>,
}

/// The worker's end of a [`ChatHandle`].
struct ChatReply {
    deltas: Option<mpsc::Sender<Delta>>,
    done: oneshot::Sender<Result<ChatOutput, EngineError>>,
}

impl ChatReply {
    /// The handler dropped its end: the client left or the request timed out.
    fn cancelled(&self) -> bool {
        self.done.is_closed()
    }
}

/// A place in the queue, taken before any work for the request (image downloads included), so a burst is
/// refused with 429 before it costs anything. Dropping it gives the place back.
pub struct Admission {
    _permit: OwnedSemaphorePermit,
    gauge: prometheus::IntGauge,
}

impl Drop for Admission {
    fn drop(&mut self) {
        self.gauge.dec();
    }
}

pub struct GroundJob {
    pub image: Vec<u8>,
    pub instructions: Vec<String>,
    pub opts: GroundOptions,
}

pub type GroundOutput = Result<(ImageSizes, Vec<GroundResult>), EngineError>;

#[derive(Debug, Clone, Copy)]
pub struct ImageSizes {
    pub resized: Size,
    pub original: Size,
    /// Milliseconds the job waited in the queue.
    pub queue_ms: f64,
    /// The screenshot's image-cache key.
    pub key: [u8; 32],
}

enum Work {
    Chat(ChatJob, ChatReply),
    Ground(GroundJob, oneshot::Sender<GroundOutput>),
    Warmup(oneshot::Sender<Result<(), EngineError>>),
}

struct Job {
    work: Work,
    enqueued: Instant,
    /// Released before the answer is sent: a client (or a gateway holding it to one request per admitted
    /// slot) that sends its next request the moment it has the answer must find the slot free.
    _admission: Option<Admission>,
}

/// Handle to the worker. Cheap to clone.
#[derive(Clone)]
pub struct Engine {
    tx: std::sync::mpsc::Sender<Job>,
    permits: Arc<Semaphore>,
    max_concurrent: usize,
    ready: Arc<AtomicBool>,
    /// Cleared when the model thread ends (it never should): `/live` then fails.
    alive: Arc<AtomicBool>,
    pub metrics: Arc<Metrics>,
    pub model_name: Arc<str>,
    pub profile_name: Arc<str>,
    pub context_length: usize,
    pub stop_ids: Arc<[u32]>,
    /// Where and how the model computes, for `/health`, `/v1/models` and the log.
    pub compute: Arc<ComputeInfo>,
}

/// Device, backend and dtypes of the loaded model.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ComputeInfo {
    /// `cpu` or `cuda:N`, and on a GPU its name and memory (total, and free once the model was loaded).
    #[serde(flatten)]
    pub device: crate::backend::device::DeviceInfo,
    pub backend: String,
    /// The dtype of activations and products.
    pub dtype: String,
    /// The dtype the weights are kept in (bf16 with f32 products: widened at each product).
    pub weights_dtype: String,
    /// `none` or `int8` (product weights int8, `--quantize`).
    pub quantize: &'static str,
}

impl ComputeInfo {
    pub fn of(model: &crate::model::Qwen25VL) -> Self {
        let name = |d: candle_core::DType| format!("{d:?}").to_lowercase();
        Self {
            device: crate::backend::device::DeviceInfo::of(model.device()),
            backend: model.backend().describe_on(model.device()),
            dtype: name(model.dtype()),
            weights_dtype: name(model.storage_dtype()),
            quantize: model.quantize().name(),
        }
    }
}

impl Engine {
    /// Starts the worker thread that owns `grounder`.
    /// `image_cache` is how many vision encodings of recent screenshots to keep (0 disables the cache).
    pub fn start(grounder: Grounder, max_concurrent: usize, model_name: &str) -> Self {
        let (tx, rx) = std::sync::mpsc::channel::<Job>();
        let p = &grounder.pipeline;
        let prefix_budget = p.prefix_cache_budget();
        let bytes_per_token = p.kv_bytes_per_token();
        let kv = KvBudget {
            bytes_per_token,
            budget_bytes: if prefix_budget > 0 {
                prefix_budget
            } else {
                bytes_per_token * p.context_length()
            },
            dtype: format!("{:?}", p.model.dtype()).to_lowercase(),
            prefix_caching: prefix_budget > 0,
        };
        let metrics = Arc::new(Metrics::new(model_name, kv, p.stats.clone()));
        let ready = Arc::new(AtomicBool::new(false));
        let context_length = grounder.pipeline.context_length();
        let profile_name: Arc<str> = grounder.profile.name.as_str().into();
        let stop_ids: Arc<[u32]> = grounder.pipeline.stop_ids.clone().into();
        let compute = Arc::new(ComputeInfo::of(&grounder.pipeline.model));
        let m = metrics.clone();
        let alive = Arc::new(AtomicBool::new(true));
        let flag = alive.clone();
        std::thread::Builder::new()
            .name("gta1-model".into())
            .spawn(move || {
                /// Clears the flag however the thread ends, a panic included.
                struct Ended(Arc<AtomicBool>);
                impl Drop for Ended {
                    fn drop(&mut self) {
                        self.0.store(false, Ordering::Release);
                    }
                }
                let _ended = Ended(flag);
                worker(grounder, rx, m)
            })
            .expect("spawn the model thread");
        let m = metrics.clone();
        std::thread::Builder::new()
            .name("gta1-memory".into())
            .spawn(move || release_memory_when_quiet(&m))
            .expect("spawn the memory thread");
        Self {
            tx,
            permits: Arc::new(Semaphore::new(max_concurrent)),
            max_concurrent,
            ready,
            alive,
            metrics,
            model_name: model_name.into(),
            profile_name,
            context_length,
            stop_ids,
            compute,
        }
    }

    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::Acquire)
    }

    /// Whether the model thread is still running.
    pub fn worker_alive(&self) -> bool {
        self.alive.load(Ordering::Acquire)
    }

    /// Runs one forward pass (a small image and a short prompt) and marks the engine ready when it succeeds.
    pub async fn warm_up(&self) -> Result<(), EngineError> {
        let (tx, rx) = oneshot::channel();
        self.send(Job {
            work: Work::Warmup(tx),
            enqueued: Instant::now(),
            _admission: None,
        })?;
        rx.await.map_err(|_| EngineError::Unavailable)??;
        self.ready.store(true, Ordering::Release);
        Ok(())
    }

    /// A place in the queue, or [`EngineError::Overloaded`] (429) when `max_concurrent` requests are in.
    pub fn admit(&self) -> Result<Admission, EngineError> {
        self.permits
            .clone()
            .try_acquire_owned()
            .map(|p| {
                self.metrics.admitted.inc();
                Admission {
                    _permit: p,
                    gauge: self.metrics.admitted.clone(),
                }
            })
            .map_err(|_| EngineError::Overloaded(self.max_concurrent))
    }

    fn send(&self, job: Job) -> Result<(), EngineError> {
        self.metrics.queue_depth.inc();
        self.tx.send(job).map_err(|_| {
            self.metrics.queue_depth.dec();
            EngineError::Unavailable
        })
    }

    /// Submits an admitted chat job; with `stream` its text also arrives as it is generated.
    pub fn chat(
        &self,
        admission: Admission,
        job: ChatJob,
        stream: bool,
    ) -> Result<ChatHandle, EngineError> {
        let (delta_tx, delta_rx) = match stream {
            true => {
                let (tx, rx) = mpsc::channel(DELTA_BUFFER);
                (Some(tx), Some(rx))
            }
            false => (None, None),
        };
        let (done_tx, done_rx) = oneshot::channel();
        let reply = ChatReply {
            deltas: delta_tx,
            done: done_tx,
        };
        self.send(Job {
            work: Work::Chat(job, reply),
            enqueued: Instant::now(),
            _admission: Some(admission),
        })?;
        Ok(ChatHandle {
            deltas: delta_rx,
            done: done_rx,
        })
    }

    /// Submits an admitted grounding job. Dropping the receiver cancels it.
    pub fn ground(
        &self,
        admission: Admission,
        job: GroundJob,
    ) -> Result<oneshot::Receiver<GroundOutput>, EngineError> {
        let (tx, rx) = oneshot::channel();
        self.send(Job {
            work: Work::Ground(job, tx),
            enqueued: Instant::now(),
            _admission: Some(admission),
        })?;
        Ok(rx)
    }

    /// Requests admitted and not finished (queued + running).
    pub fn in_flight(&self) -> usize {
        self.max_concurrent - self.permits.available_permits()
    }
}

/// Submits a job and waits for it from a plain thread (the benchmark runner's local mode): the same queue,
/// caches and worker as the server's requests.
impl Engine {
    pub fn ground_blocking(&self, job: GroundJob) -> GroundOutput {
        let (tx, rx) = oneshot::channel();
        self.send(Job {
            work: Work::Ground(job, tx),
            enqueued: Instant::now(),
            _admission: None,
        })?;
        rx.blocking_recv().map_err(|_| EngineError::Unavailable)?
    }
}

fn worker(g: Grounder, rx: std::sync::mpsc::Receiver<Job>, metrics: Arc<Metrics>) {
    while let Ok(job) = rx.recv() {
        metrics.queue_depth.dec();
        let Job {
            work,
            enqueued,
            _admission: mut admission,
        } = job;
        let queued = enqueued.elapsed().as_secs_f64();
        metrics.queue_seconds.observe(queued);
        metrics.running.inc();
        // A panic inside the model must not take the server down: it fails this job only.
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match work {
            Work::Chat(c, reply) => {
                if reply.cancelled() {
                    return;
                }
                let r = run_chat(&g, &c, &reply, queued * 1e3, &metrics);
                // Counters first: a client that reads /metrics after its answer sees its own request.
                metrics.sync_caches(&g.pipeline);
                let ChatReply { deltas, done } = reply;
                drop(deltas); // ends the stream of deltas before the answer arrives
                admission.take();
                let _ = done.send(r);
            }
            Work::Ground(j, tx) => {
                if tx.is_closed() {
                    return;
                }
                let r = run_ground(&g, &j, queued * 1e3, &metrics, &|| tx.is_closed());
                metrics.sync_caches(&g.pipeline);
                admission.take();
                let _ = tx.send(r);
            }
            Work::Warmup(tx) => {
                let r = warm_up(&g);
                metrics.sync_caches(&g.pipeline);
                let _ = tx.send(r);
            }
        }));
        if outcome.is_err() {
            tracing::error!(
                "a request panicked in the model worker; it failed, the server goes on"
            );
            metrics.sync_caches(&g.pipeline);
        }
        g.pipeline
            .stats
            .kv_active_tokens
            .store(0, Ordering::Relaxed);
        metrics.running.dec();
        metrics.activity.fetch_add(1, Ordering::Relaxed);
    }
}

/// Once the server has been quiet for a second after some work (nothing admitted, no request seen), hands
/// the allocator's free memory back to the system: the process keeps freed memory for reuse while it works
/// (`memory::keep_freed_memory_for_reuse`), and would otherwise never return to its idle size after a burst.
fn release_memory_when_quiet(metrics: &Metrics) {
    use std::sync::atomic::Ordering::Relaxed;
    let mut seen = metrics.activity.load(Relaxed);
    let mut worked = false;
    loop {
        std::thread::sleep(std::time::Duration::from_secs(1));
        let now = metrics.activity.load(Relaxed);
        if now != seen {
            seen = now;
            worked = true;
        } else if worked && metrics.admitted.get() == 0 && metrics.running.get() == 0 {
            worked = false;
            crate::memory::release_free_memory();
        }
    }
}

/// One forward pass through the same path as every request (a small image, one token), uncached so the
/// warm-up leaves nothing in the caches.
fn warm_up(g: &Grounder) -> Result<(), EngineError> {
    let mut png = Vec::new();
    image::RgbImage::from_pixel(56, 56, image::Rgb([128, 128, 128]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| EngineError::Internal(e.to_string()))?;
    let opts = GroundOptions {
        max_new_tokens: Some(1),
        ..Default::default()
    };
    g.ground(&png, &["warm-up".to_string()], &opts)?;
    g.pipeline.reset_caches();
    Ok(())
}

fn observe(metrics: &Metrics, t: &Timings) {
    if t.cache.images_encoded > 0 {
        metrics.preprocess_seconds.observe(t.preprocess / 1e3);
        metrics.vision_seconds.observe(t.vision / 1e3);
    }
    metrics.prefill_seconds.observe(t.prefill / 1e3);
    metrics.decode_seconds.observe(t.decode / 1e3);
}

/// Each instruction through the pipeline; the job stops between instructions, stages and tokens once its
/// client is gone or timed out.
fn run_ground(
    g: &Grounder,
    j: &GroundJob,
    queue_ms: f64,
    metrics: &Metrics,
    cancelled: &dyn Fn() -> bool,
) -> GroundOutput {
    let image = g.pipeline.inspect(&j.image, g.budget(&j.opts))?;
    let mut out = Vec::new();
    for i in &j.instructions {
        if cancelled() {
            return Err(Error::Cancelled.into());
        }
        let mut r = g.ground_instruction(&image, &j.image, i, &j.opts, cancelled)?;
        r.timings.queue = queue_ms;
        observe(metrics, &r.timings);
        metrics.prompt_tokens.observe(r.input_ids.len() as f64);
        metrics.generated_tokens.observe(r.generated_tokens as f64);
        out.push(r);
    }
    let sizes = ImageSizes {
        resized: image.resized,
        original: image.original,
        queue_ms,
        key: image.key,
    };
    Ok((sizes, out))
}

/// Longest prefix of `text` that can be sent without cutting a stop string or a UTF-8 sequence short.
fn safe_prefix_len(text: &str, stop: &[String]) -> usize {
    let hold = stop
        .iter()
        .map(|s| s.len().saturating_sub(1))
        .max()
        .unwrap_or(0);
    let mut end = text.len().saturating_sub(hold);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    if text[..end].ends_with('\u{FFFD}') {
        end -= '\u{FFFD}'.len_utf8();
    }
    end
}

/// The earliest stop string in `text` that ends past `before` (the text before the last token had none):
/// only the tail that the last piece can complete is searched, so each token costs the length of the stop
/// strings, not of the text so far.
fn find_new_stop(text: &str, before: usize, stop: &[String]) -> Option<usize> {
    let longest = stop.iter().map(String::len).max()?;
    let mut from = before.saturating_sub(longest.saturating_sub(1));
    while !text.is_char_boundary(from) {
        from -= 1;
    }
    let tail = &text[from..];
    stop.iter()
        .filter_map(|s| tail.find(s.as_str()))
        .min()
        .map(|p| from + p)
}

/// Sends `text[*sent..end]` of choice `index` if the stream has room, advancing `sent`; when it has none the
/// text stays for the next call (the worker never waits on a client). `false` when the reader is gone.
fn offer(reply: &ChatReply, index: usize, text: &str, sent: &mut usize, end: usize) -> bool {
    use mpsc::error::TrySendError;
    let Some(deltas) = &reply.deltas else {
        return !reply.cancelled();
    };
    if end <= *sent {
        return true;
    }
    let delta = Delta {
        index,
        text: text[*sent..end].to_string(),
    };
    match deltas.try_send(delta) {
        Ok(()) => {
            *sent = end;
            true
        }
        Err(TrySendError::Full(_)) => true,
        Err(TrySendError::Closed(_)) => false,
    }
}

fn run_chat(
    g: &Grounder,
    c: &ChatJob,
    reply: &ChatReply,
    queue_ms: f64,
    metrics: &Metrics,
) -> Result<ChatOutput, EngineError> {
    let p = &g.pipeline;
    let mut times = Timings {
        queue: queue_ms,
        ..Default::default()
    };
    let start = Instant::now();
    let opts = GroundOptions {
        max_pixels: c.max_pixels,
        ..Default::default()
    };
    let budget = g.budget(&opts);
    // Every limit that the request determines is checked before any vision pass: image headers give the
    // token counts, so the context check needs no pixels.
    let images: Vec<ImageRef> = c
        .images
        .iter()
        .enumerate()
        .map(|(k, b)| {
            p.inspect(b, budget)
                .map_err(|e| EngineError::Invalid(format!("image {}: {e}", k + 1)))
        })
        .collect::<Result<_, _>>()?;
    let prompt = p.prompt(&c.messages, &images)?;
    p.check_context(prompt.input_ids.len(), c.params.max_new_tokens)?;
    metrics.prompt_tokens.observe(prompt.input_ids.len() as f64);
    let pairs: Vec<(&ImageRef, &[u8])> = images
        .iter()
        .zip(&c.images)
        .map(|(r, b)| (r, b.as_slice()))
        .collect();
    let mut choices = Vec::new();
    for index in 0..c.n {
        // Choice 2..n reuse choice 1's prompt from the prefix cache: only the last prompt token runs again.
        let pre = p.prefill(
            &prompt,
            &pairs,
            c.cache_domain,
            c.params.max_new_tokens,
            &mut times,
            &|| reply.cancelled(),
        )?;
        let mut params = c.params.clone();
        params.seed = c.params.seed.wrapping_add(index as u64);
        // Incremental detokenisation: each token adds its piece of text (partial UTF-8 is held back by the
        // stream), instead of decoding every token so far at every step.
        let mut pieces = p.prompts.tokenizer().decode_stream(true);
        let mut sent = 0usize;
        let mut text = String::new();
        let mut stopped_by_string = false;
        let mut disconnected = false;
        let out = p.generate(pre, &prompt.input_ids, &params, &mut times, |tok| {
            let before = text.len();
            if let Ok(Some(piece)) = pieces.step(tok) {
                text.push_str(&piece);
            }
            if let Some(pos) = find_new_stop(&text, before, &c.stop) {
                text.truncate(pos);
                stopped_by_string = true;
            }
            let end = if stopped_by_string {
                text.len()
            } else {
                safe_prefix_len(&text, &c.stop)
            };
            if !offer(reply, index, &text, &mut sent, end) {
                disconnected = true;
                return false;
            }
            !stopped_by_string && !reply.cancelled()
        })?;
        metrics.generated_tokens.observe(out.tokens.len() as f64);
        if disconnected || (reply.cancelled() && !stopped_by_string) {
            return Err(Error::Cancelled.into());
        }
        if !stopped_by_string {
            text = p.decode(&out.tokens)?;
        }
        // The rest of this choice now if there is room; otherwise the handler sends it from the answer.
        let end = text.len();
        if text.get(sent..).is_some() {
            offer(reply, index, &text, &mut sent, end);
        }
        let finish_reason = match out.finish {
            _ if stopped_by_string => "stop",
            FinishReason::Stop => "stop",
            FinishReason::Length => "length",
            FinishReason::Cancelled => "stop",
        };
        choices.push(Choice {
            text,
            finish_reason,
            completion_tokens: out.tokens.len(),
            logprobs: c.params.logprobs.map(|_| {
                let text = |id: u32| {
                    p.prompts
                        .tokenizer()
                        .decode(&[id], false)
                        .unwrap_or_default()
                };
                out.logprobs
                    .iter()
                    .map(|l| WireLogprob {
                        token: text(l.token),
                        logprob: l.logprob,
                        top: l.top.iter().map(|&(t, lp)| (text(t), lp)).collect(),
                    })
                    .collect()
            }),
        });
    }
    times.total = start.elapsed().as_secs_f64() * 1e3;
    observe(metrics, &times);
    Ok(ChatOutput {
        choices,
        prompt_tokens: prompt.input_ids.len(),
        timings: times,
        image_keys: images.iter().map(|i| i.key).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::{find_new_stop, safe_prefix_len, EngineError};
    use crate::error::Error;

    #[test]
    fn errors_map_by_cause_not_by_library() {
        let invalid = |e: Error| matches!(EngineError::from(e), EngineError::Invalid(_));
        let internal = |e: Error| matches!(EngineError::from(e), EngineError::Internal(_));
        // The request's fault: 400.
        assert!(invalid(Error::Image("cannot decode image".into())));
        assert!(invalid(Error::Input("too many tokens".into())));
        assert!(invalid(Error::Prompt("unknown role".into())));
        // The server's: 500, whichever library raised it, with no internals in the message.
        assert!(internal(Error::Weights("missing tensor".into())));
        assert!(internal(Error::Internal(
            "cannot decode generated tokens".into()
        )));
        let candle = Error::Candle(candle_core::Error::Msg(
            "shape mismatch [3, 4] vs [4, 3]".into(),
        ));
        match EngineError::from(candle) {
            EngineError::Internal(m) => assert!(!m.contains("shape mismatch"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_stop_search_finds_strings_the_last_piece_completes() {
        let stop = ["END".to_string(), "é!".to_string()];
        // "EN" came before, "D" completes it.
        assert_eq!(find_new_stop("abcEND", 5, &stop), Some(3));
        assert_eq!(find_new_stop("abcEN", 3, &stop), None);
        // A multi-byte start before the window boundary does not split a character.
        assert_eq!(find_new_stop("xé!", 3, &stop), Some(1));
        assert_eq!(find_new_stop("anything", 0, &[]), None);
        // The earliest of several in the new tail.
        assert_eq!(find_new_stop("..é!END", 2, &stop), Some(2));
    }

    #[test]
    fn holds_back_possible_stop_prefixes_and_partial_characters() {
        assert_eq!(safe_prefix_len("hello", &[]), 5);
        assert_eq!(safe_prefix_len("hello", &["END".into()]), 3);
        assert_eq!(safe_prefix_len("ab\u{FFFD}", &[]), 2);
        assert_eq!(safe_prefix_len("aé", &["xy".into()]), 1);
    }
}
