//! Prometheus metrics of the engine and the HTTP layer (`GET /metrics`): gta1's own `gta1_*` names, and the
//! vLLM names that the Gateway API Inference Extension's model-server protocol reads (its
//! `docs/proposals/003-model-server-protocol`), so an endpoint picker scores gta1 pods as it scores vLLM's.
//! Rendering reads atomics only: `/metrics` never waits for the model.

use crate::pipeline::CacheStats;
use prometheus::{
    Encoder, Gauge, GaugeVec, Histogram, HistogramOpts, IntCounterVec, IntGauge, IntGaugeVec, Opts,
    Registry, TextEncoder,
};
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;

/// Tokens per block in `vllm:cache_config_info`. gta1's prefix cache matches prompts token by token; the
/// picker only uses the block size to turn `num_gpu_blocks` into a token capacity, so vLLM's default is given.
pub const KV_BLOCK_SIZE: usize = 16;

/// The keys-and-values memory of the server, in the terms of vLLM's KV cache.
#[derive(Debug, Clone)]
pub struct KvBudget {
    /// Bytes of keys and values one prompt token holds (all layers, K and V).
    pub bytes_per_token: usize,
    /// The memory set aside for keys and values: the prefix cache's budget (`--prefix-cache-mb`), or one
    /// full context when the prefix cache is off.
    pub budget_bytes: usize,
    /// The dtype keys and values are kept in (`cache_dtype`).
    pub dtype: String,
    pub prefix_caching: bool,
}

impl KvBudget {
    /// `num_gpu_blocks`: blocks of [`KV_BLOCK_SIZE`] tokens the budget holds.
    pub fn blocks(&self) -> usize {
        self.budget_bytes / (KV_BLOCK_SIZE * self.bytes_per_token).max(1)
    }
}

pub struct Metrics {
    registry: Registry,
    pub requests: IntCounterVec,
    pub request_seconds: prometheus::HistogramVec,
    pub queue_seconds: Histogram,
    pub preprocess_seconds: Histogram,
    pub vision_seconds: Histogram,
    pub prefill_seconds: Histogram,
    pub decode_seconds: Histogram,
    pub prompt_tokens: Histogram,
    pub generated_tokens: Histogram,
    pub queue_depth: IntGauge,
    pub running: IntGauge,
    /// Requests admitted and not finished (queued, fetching images or running), bounded by
    /// `--max-concurrent-requests`.
    pub admitted: IntGauge,
    /// Bumped by every API request and job: tells the memory releaser whether the server has been quiet.
    pub activity: std::sync::atomic::AtomicU64,
    pub image_cache_hits: prometheus::IntCounter,
    pub image_cache_misses: prometheus::IntCounter,
    pub prefix_cache_hits: prometheus::IntCounter,
    pub prefix_cache_misses: prometheus::IntCounter,
    pub prefix_cache_reused_tokens: prometheus::IntCounter,
    pub prefix_cache_bytes: IntGauge,
    pub prefix_cache_entries: IntGauge,
    /// The pipeline's counters; `kv_active_tokens` is read at each scrape.
    stats: Arc<CacheStats>,
    kv: KvBudget,
    vllm_waiting: IntGaugeVec,
    vllm_running: IntGaugeVec,
    vllm_kv_usage: GaugeVec,
    model_name: String,
}

fn counter(name: &str, help: &str) -> prometheus::IntCounter {
    prometheus::IntCounter::new(name, help).expect("valid counter")
}

fn seconds(name: &str, help: &str) -> Histogram {
    let buckets = vec![
        0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0,
    ];
    Histogram::with_opts(HistogramOpts::new(name, help).buckets(buckets)).expect("valid histogram")
}

fn tokens(name: &str, help: &str) -> Histogram {
    let buckets = prometheus::exponential_buckets(1.0, 2.0, 16).expect("valid buckets");
    Histogram::with_opts(HistogramOpts::new(name, help).buckets(buckets)).expect("valid histogram")
}

impl Metrics {
    /// The metrics of a server for `model_name` (the `model_name` label of the vLLM names) whose KV memory is
    /// `kv`.
    pub fn new(model_name: &str, kv: KvBudget, stats: Arc<CacheStats>) -> Self {
        let registry = Registry::new();
        let requests = IntCounterVec::new(
            Opts::new(
                "gta1_requests_total",
                "HTTP requests by endpoint and status",
            ),
            &["endpoint", "status"],
        )
        .expect("valid counter");
        let request_seconds = prometheus::HistogramVec::new(
            HistogramOpts::new(
                "gta1_request_duration_seconds",
                "HTTP request duration by endpoint",
            )
            .buckets(vec![
                0.01, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0,
            ]),
            &["endpoint"],
        )
        .expect("valid histogram");
        let m = Self {
            requests,
            request_seconds,
            queue_seconds: seconds(
                "gta1_queue_duration_seconds",
                "Time a job waited for the model",
            ),
            preprocess_seconds: seconds(
                "gta1_preprocess_duration_seconds",
                "Image decoding and preprocessing",
            ),
            vision_seconds: seconds("gta1_vision_duration_seconds", "Vision tower"),
            prefill_seconds: seconds("gta1_prefill_duration_seconds", "Decoder prefill"),
            decode_seconds: seconds("gta1_decode_duration_seconds", "Token generation"),
            prompt_tokens: tokens(
                "gta1_prompt_tokens",
                "Prompt tokens per request (images included)",
            ),
            generated_tokens: tokens("gta1_generated_tokens", "Generated tokens per completion"),
            queue_depth: IntGauge::new("gta1_queue_size", "Jobs waiting for the model")
                .expect("valid gauge"),
            running: IntGauge::new("gta1_in_flight", "Jobs running on the model")
                .expect("valid gauge"),
            admitted: IntGauge::new(
                "gta1_admitted_requests",
                "Requests admitted and not finished: queued, fetching images or running",
            )
            .expect("valid gauge"),
            activity: Default::default(),
            image_cache_hits: counter(
                "gta1_image_cache_hits_total",
                "Screenshots whose vision encoding was reused",
            ),
            image_cache_misses: counter("gta1_image_cache_misses_total", "Screenshots encoded"),
            prefix_cache_hits: counter(
                "gta1_prefix_cache_hits_total",
                "Prefills that reused the keys and values of a cached prompt prefix",
            ),
            prefix_cache_misses: counter(
                "gta1_prefix_cache_misses_total",
                "Prefills that found no cached prefix",
            ),
            prefix_cache_reused_tokens: counter(
                "gta1_prefix_cache_reused_tokens_total",
                "Prompt tokens whose prefill was skipped thanks to the prefix cache",
            ),
            prefix_cache_bytes: IntGauge::new(
                "gta1_prefix_cache_bytes",
                "Memory held by the prefix cache",
            )
            .expect("valid gauge"),
            prefix_cache_entries: IntGauge::new(
                "gta1_prefix_cache_entries",
                "Prompt prefixes in the prefix cache",
            )
            .expect("valid gauge"),
            stats,
            vllm_waiting: IntGaugeVec::new(
                Opts::new(
                    "vllm:num_requests_waiting",
                    "Requests admitted and not yet running on the model (queued, or fetching and decoding \
                     their images)",
                ),
                &["model_name"],
            )
            .expect("valid gauge"),
            vllm_running: IntGaugeVec::new(
                Opts::new(
                    "vllm:num_requests_running",
                    "Requests running on the model",
                ),
                &["model_name"],
            )
            .expect("valid gauge"),
            vllm_kv_usage: GaugeVec::new(
                Opts::new(
                    "vllm:kv_cache_usage_perc",
                    "KV-cache usage, 0 to 1: keys and values held by running requests over the KV budget \
                     (evictable prefix-cache entries count as free)",
                ),
                &["model_name"],
            )
            .expect("valid gauge"),
            model_name: model_name.to_string(),
            kv,
            registry,
        };
        let r = &m.registry;
        r.register(Box::new(m.requests.clone())).unwrap();
        r.register(Box::new(m.request_seconds.clone())).unwrap();
        for h in [
            &m.queue_seconds,
            &m.preprocess_seconds,
            &m.vision_seconds,
            &m.prefill_seconds,
            &m.decode_seconds,
            &m.prompt_tokens,
            &m.generated_tokens,
        ] {
            r.register(Box::new(h.clone())).unwrap();
        }
        r.register(Box::new(m.queue_depth.clone())).unwrap();
        r.register(Box::new(m.running.clone())).unwrap();
        r.register(Box::new(m.admitted.clone())).unwrap();
        for c in [
            &m.image_cache_hits,
            &m.image_cache_misses,
            &m.prefix_cache_hits,
            &m.prefix_cache_misses,
            &m.prefix_cache_reused_tokens,
        ] {
            r.register(Box::new(c.clone())).unwrap();
        }
        r.register(Box::new(m.prefix_cache_bytes.clone())).unwrap();
        r.register(Box::new(m.prefix_cache_entries.clone()))
            .unwrap();
        r.register(Box::new(m.vllm_waiting.clone())).unwrap();
        r.register(Box::new(m.vllm_running.clone())).unwrap();
        r.register(Box::new(m.vllm_kv_usage.clone())).unwrap();
        // vLLM's info gauge: value 1, the configuration in its labels.
        let blocks = m.kv.blocks().to_string();
        let info = Gauge::with_opts(
            Opts::new(
                "vllm:cache_config_info",
                "Information of the KV cache configuration (value 1; the labels carry it)",
            )
            .const_label("block_size", KV_BLOCK_SIZE.to_string())
            .const_label("num_gpu_blocks", blocks)
            .const_label("cache_dtype", m.kv.dtype.clone())
            .const_label("enable_prefix_caching", m.kv.prefix_caching.to_string()),
        )
        .expect("valid gauge");
        info.set(1.0);
        r.register(Box::new(info)).unwrap();
        m
    }

    /// The gauge of TCP connections held open (bounded by `--max-connections`): the listener owns it from
    /// before the model loads; [`Metrics::track_connections`] adds it to `/metrics`.
    pub fn open_connections_gauge() -> IntGauge {
        IntGauge::new(
            "gta1_open_connections",
            "TCP connections held open by the server",
        )
        .expect("valid gauge")
    }

    /// Exports the listener's connection gauge (once; a second call is ignored).
    pub fn track_connections(&self, open: &IntGauge) {
        let _ = self.registry.register(Box::new(open.clone()));
    }

    /// Sets the vLLM gauges from the engine's own counts, at each scrape.
    fn update_vllm(&self) {
        let running = self.running.get().max(0);
        // Admitted requests hold their place until their job ends, so the running one is among them.
        let waiting = (self.admitted.get() - running)
            .max(self.queue_depth.get())
            .max(0);
        let held =
            self.stats.kv_active_tokens.load(Relaxed) as f64 * self.kv.bytes_per_token as f64;
        let usage = if self.kv.budget_bytes == 0 {
            0.0
        } else {
            (held / self.kv.budget_bytes as f64).clamp(0.0, 1.0)
        };
        let name = [self.model_name.as_str()];
        self.vllm_running.with_label_values(&name).set(running);
        self.vllm_waiting.with_label_values(&name).set(waiting);
        self.vllm_kv_usage.with_label_values(&name).set(usage);
    }

    /// Brings the cache counters up to the pipeline's own counts (they only grow).
    pub fn sync_caches(&self, p: &crate::pipeline::Pipeline) {
        let up = |c: &prometheus::IntCounter, v: u64| {
            let now = c.get();
            if v > now {
                c.inc_by(v - now);
            }
        };
        up(&self.image_cache_hits, p.stats.image_hits.load(Relaxed));
        up(&self.image_cache_misses, p.stats.image_misses.load(Relaxed));
        up(&self.prefix_cache_hits, p.stats.prefix_hits.load(Relaxed));
        up(
            &self.prefix_cache_misses,
            p.stats.prefix_misses.load(Relaxed),
        );
        up(
            &self.prefix_cache_reused_tokens,
            p.stats.prefix_reused_tokens.load(Relaxed),
        );
        let (entries, bytes) = p.prefix_cache_usage();
        self.prefix_cache_entries.set(entries as i64);
        self.prefix_cache_bytes.set(bytes as i64);
    }

    /// The Prometheus text exposition of every metric.
    pub fn render(&self) -> String {
        self.update_vllm();
        let mut buf = Vec::new();
        TextEncoder::new()
            .encode(&self.registry.gather(), &mut buf)
            .expect("encode metrics");
        String::from_utf8(buf).unwrap_or_default()
    }
}
