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
    pub image_cache_hits: prometheus::IntCounter,
    pub image_cache_misses: prometheus::IntCounter,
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
            image_cache_hits: prometheus::IntCounter::new(
                "gta1_image_cache_hits_total",
                "Screenshots whose vision encoding was reused",
            )
            .expect("valid counter"),
            image_cache_misses: prometheus::IntCounter::new(
                "gta1_image_cache_misses_total",
                "Screenshots encoded",
            )
            .expect("valid counter"),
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
        r.register(Box::new(m.image_cache_hits.clone())).unwrap();
        r.register(Box::new(m.image_cache_misses.clone())).unwrap();
        m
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
