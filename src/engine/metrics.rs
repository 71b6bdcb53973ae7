//! Prometheus metrics of the engine and the HTTP layer (`GET /metrics`).

use prometheus::{
    Encoder, Histogram, HistogramOpts, IntCounterVec, IntGauge, Opts, Registry, TextEncoder,
};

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
    /// TCP connections the server holds open (bounded by `--max-connections`).
    pub open_connections: IntGauge,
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

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    pub fn new() -> Self {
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
            open_connections: IntGauge::new(
                "gta1_open_connections",
                "TCP connections held open by the server",
            )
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
        r.register(Box::new(m.open_connections.clone())).unwrap();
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
        m
    }

    /// Brings the cache counters up to the pipeline's own counts (they only grow).
    pub fn sync_caches(&self, p: &crate::pipeline::Pipeline) {
        use std::sync::atomic::Ordering::Relaxed;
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
        let mut buf = Vec::new();
        TextEncoder::new()
            .encode(&self.registry.gather(), &mut buf)
            .expect("encode metrics");
        String::from_utf8(buf).unwrap_or_default()
    }
}
