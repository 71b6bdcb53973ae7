//! gta1 as one replica of many: the model-server protocol an endpoint picker reads (`vllm:*` metrics), the
//! routing headers, and the life cycle Kubernetes and gateways expect (readiness, liveness, drain).

mod common;

use common::fixtures;
use common::server::{data_url, gta1_request, image_a, metric, noise_png, scrape, x_cache, Server};
use serde_json::{json, Value};
use std::time::{Duration, Instant};

/// A sample of `name` from a scrape, labels or none (`None` when absent).
fn sample(text: &str, name: &str) -> Option<f64> {
    text.lines()
        .find(|l| {
            l.strip_prefix(name)
                .is_some_and(|r| r.starts_with(' ') || r.starts_with('{'))
        })
        .and_then(|l| l.rsplit(' ').next())
        .and_then(|v| v.parse().ok())
}

/// The chat request of `image` (a data URL) with the image before the text, the order whose prefix covers
/// the screenshot.
fn image_first(image: &str, text: &str, max_pixels: usize) -> Value {
    json!({
        "messages": [{"role": "user", "content": [
            {"type": "image_url", "image_url": {"url": image}},
            {"type": "text", "text": text}]}],
        "max_tokens": 100, "temperature": 0, "max_pixels": max_pixels,
    })
}

/// The names, types and labels of the model-server protocol, with vLLM's meanings: `cache_config_info` from
/// the real prefix-cache size (in the tiny model 3 layers × K,V × 2 heads × 16 values per token: 768 bytes in
/// f32, 384 in bf16, whichever the CPU computes in), and while a long request runs: running 1, the second request waiting, KV usage
/// exactly its tokens over the budget; `/metrics` answers within 100 ms (p99) meanwhile; all back to 0 after.
#[test]
fn vllm_metrics_follow_the_model_server_protocol() {
    let s = Server::start(&["--prefix-cache-mb", "12"]);
    let text = scrape(&s);
    for name in [
        "vllm:num_requests_waiting",
        "vllm:num_requests_running",
        "vllm:kv_cache_usage_perc",
        "vllm:cache_config_info",
    ] {
        assert!(
            text.contains(&format!("# TYPE {name} gauge")),
            "{name} is not a gauge:\n{text}"
        );
    }
    // The activation dtype the server chose (bf16 on a CPU with native bf16 and oneDNN, else f32).
    let models: Value = ureq::get(&s.url("/v1/models"))
        .call()
        .unwrap()
        .into_json()
        .unwrap();
    let dtype = models["data"][0]["compute"]["dtype"]
        .as_str()
        .unwrap()
        .to_string();
    let per_token = 3.0 * 2.0 * 2.0 * 16.0 * if dtype == "f32" { 4.0 } else { 2.0 };
    let blocks = (12usize << 20) / (16 * per_token as usize);
    assert!(
        text.contains(&format!(
            "vllm:cache_config_info{{block_size=\"16\",cache_dtype=\"{dtype}\",enable_prefix_caching=\"true\",\
             num_gpu_blocks=\"{blocks}\"}} 1"
        )),
        "{text}"
    );
    assert!(text.contains("vllm:num_requests_running{model_name=\"tiny-scripted\"} 0"));

    // A ~1-megapixel screenshot: seconds of vision and prefill on the tiny model.
    let big = data_url(&noise_png(1200, 840, 1), "image/png");
    let (done_tx, done_rx) = std::sync::mpsc::channel::<Value>();
    let mut jobs = Vec::new();
    for k in 0..2 {
        let (url, tx) = (s.url("/v1/chat/completions"), done_tx.clone());
        let body = image_first(&big, &format!("the save button {k}"), 1_000_000);
        jobs.push(std::thread::spawn(move || {
            let v: Value = ureq::post(&url)
                .set("content-type", "application/json")
                .send_string(&body.to_string())
                .unwrap()
                .into_json()
                .unwrap();
            tx.send(v).unwrap();
        }));
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(done_tx);
    let (mut latencies, mut usage, mut max_running, mut max_waiting) = (vec![], vec![], 0.0, 0.0);
    let start = Instant::now();
    let mut answers = Vec::new();
    while answers.len() < 2 {
        assert!(start.elapsed() < Duration::from_secs(240), "requests hung");
        let t = Instant::now();
        let text = scrape(&s);
        latencies.push(t.elapsed());
        let u = sample(&text, "vllm:kv_cache_usage_perc").unwrap();
        assert!((0.0..=1.0).contains(&u), "{u}");
        if u > 0.0 {
            usage.push(u);
        }
        max_running = f64::max(
            max_running,
            sample(&text, "vllm:num_requests_running").unwrap(),
        );
        max_waiting = f64::max(
            max_waiting,
            sample(&text, "vllm:num_requests_waiting").unwrap(),
        );
        while let Ok(v) = done_rx.try_recv() {
            answers.push(v);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    for j in jobs {
        j.join().unwrap();
    }
    latencies.sort();
    let p99 = latencies[(latencies.len() * 99 / 100).min(latencies.len() - 1)];
    eprintln!(
        "/metrics during two ~1 MP requests: {} scrapes in {:.1} s, p50 {:?}, p99 {:?}, max {:?}",
        latencies.len(),
        start.elapsed().as_secs_f64(),
        latencies[latencies.len() / 2],
        p99,
        latencies.last().unwrap()
    );
    assert!(latencies.len() >= 20, "too few scrapes to measure a p99");
    assert!(p99 <= Duration::from_millis(100), "p99 {p99:?}");
    assert_eq!(max_running, 1.0);
    assert!(
        max_waiting >= 1.0,
        "the second request was never seen waiting"
    );
    // Each request holds its prompt and 100 new tokens of keys and values while it runs.
    let want: Vec<f64> = answers
        .iter()
        .map(|v| {
            let prompt = v["usage"]["prompt_tokens"].as_f64().unwrap();
            (prompt + 100.0) * per_token / (12u64 << 20) as f64
        })
        .collect();
    assert!(!usage.is_empty(), "KV usage never seen above 0");
    for u in &usage {
        assert!(
            want.iter().any(|w| (u - w).abs() < 1e-9),
            "usage {u}, expected one of {want:?}"
        );
    }
    let text = scrape(&s);
    assert_eq!(sample(&text, "vllm:kv_cache_usage_perc"), Some(0.0));
    assert_eq!(sample(&text, "vllm:num_requests_running"), Some(0.0));
    assert_eq!(sample(&text, "vllm:num_requests_waiting"), Some(0.0));
}

/// `x-cache` of a response, as (images_cached, images_encoded).
fn cache_use(resp: &ureq::Response) -> (u64, u64) {
    let (cached, encoded, _) = x_cache(resp.header("x-cache").expect("x-cache header"));
    (cached, encoded)
}

fn post(s: &Server, path: &str, body: &Value, headers: &[(&str, &str)]) -> ureq::Response {
    let mut req = ureq::post(&s.url(path)).set("content-type", "application/json");
    for (k, v) in headers {
        req = req.set(k, v);
    }
    match req.send_string(&body.to_string()) {
        Ok(r) => r,
        Err(ureq::Error::Status(_, r)) => r,
        Err(e) => panic!("{path}: {e}"),
    }
}

/// A screenshot reused through the image cache (text before image) or through the prefix cache (image
/// first: the whole screenshot is in the reused prefix) counts as an image-cache hit, as the response says;
/// the counters equal the sums of the responses' `x-cache`.
#[test]
fn image_cache_counters_agree_with_the_responses() {
    let s = Server::start(&[]);
    let (mut cached, mut encoded) = (0, 0);
    let mut seen = Vec::new();
    let shots = [
        data_url(&noise_png(224, 140, 7), "image/png"),
        data_url(&noise_png(224, 140, 8), "image/png"),
    ];
    for shot in &shots {
        for k in 0..3 {
            let text_first = gta1_request(shot);
            let first = image_first(shot, &format!("item {k}"), 1_000_000);
            for body in [text_first, first] {
                // One agent's session: its requests share the caches (docs/security.md).
                let r = post(
                    &s,
                    "/v1/chat/completions",
                    &body,
                    &[("x-session-id", "agent-1")],
                );
                assert_eq!(r.status(), 200);
                let (c, e) = cache_use(&r);
                seen.push((c, e));
                cached += c;
                encoded += e;
            }
        }
        let r = post(
            &s,
            "/v1/ground",
            &json!({"image": shot, "instructions": ["a", "b"]}),
            &[("x-session-id", "agent-1")],
        );
        let (c, e) = cache_use(&r);
        cached += c;
        encoded += e;
    }
    // Every screenshot is encoded once per pixel budget (the profile's, and 1,000,000); the rest is reused.
    assert_eq!(encoded, 4, "{seen:?}");
    assert!(cached >= 10, "{seen:?}");
    assert_eq!(metric(&s, "gta1_image_cache_hits_total"), cached as f64);
    assert_eq!(metric(&s, "gta1_image_cache_misses_total"), encoded as f64);
}

/// `x-session-id` is echoed (a gateway hashed it; a client can check it); a malformed one is a 400 naming the
/// header. `x-gta1-screenshot-key` is the image cache's key: hex SHA-256 of the pixel budget and the bytes.
#[test]
fn routing_headers() {
    use sha2::Digest;
    let s = Server::start(&[]);
    let bytes = std::fs::read(fixtures().join("image_a.png")).unwrap();
    let body = json!({"image": image_a(), "instruction": "the save button", "max_pixels": 500_000});
    let r = post(
        &s,
        "/v1/ground",
        &body,
        &[("x-session-id", "agent-7/shot-1")],
    );
    assert_eq!(r.status(), 200);
    assert_eq!(r.header("x-session-id"), Some("agent-7/shot-1"));
    let min = gta1::grounding::profile::Profile::load("gta1-7b")
        .unwrap()
        .min_pixels;
    let mut h = sha2::Sha256::new();
    h.update(min.to_le_bytes());
    h.update(500_000usize.to_le_bytes());
    h.update(&bytes);
    let want = format!("{:x}", h.finalize());
    assert_eq!(r.header("x-gta1-screenshot-key"), Some(want.as_str()));
    // The chat endpoint gives the same key for the same screenshot and budget.
    let r = post(
        &s,
        "/v1/chat/completions",
        &image_first(&image_a(), "x", 500_000),
        &[],
    );
    assert_eq!(r.header("x-gta1-screenshot-key"), Some(want.as_str()));
    assert!(r.header("x-session-id").is_none());
    // Bad ids: too long, and with a space.
    for bad in ["x".repeat(300), "two words".to_string()] {
        let r = post(&s, "/v1/ground", &body, &[("x-session-id", &bad)]);
        assert_eq!(r.status(), 400);
        let text = r.into_string().unwrap();
        assert!(text.contains("x-session-id"), "{text}");
    }
}

/// SIGTERM with `--drain-delay`: `/health` is 503 at once and `/live` stays 200; requests are still served
/// during the delay (marked `Connection: close`); a request in flight when the listener closes finishes with
/// its answer; then the process exits 0. The delay is sized from a timed request on this machine, so that the
/// slow request outlasts it on a fast CPU as on a slow one.
#[test]
fn a_drain_keeps_serving_then_finishes_in_flight() {
    // ~2 megapixels: a second or more of vision on the tiny model.
    let slow_request = |seed: u32| {
        image_first(
            &data_url(&noise_png(1600, 1200, seed), "image/png"),
            "long",
            2_000_000,
        )
    };
    let took = {
        let probe = Server::start(&[]);
        let t = Instant::now();
        assert_eq!(
            post(&probe, "/v1/chat/completions", &slow_request(4), &[]).status(),
            200
        );
        t.elapsed()
    };
    let delay = (took.mul_f64(0.4)).clamp(Duration::from_millis(500), Duration::from_secs(3));
    let mut s = Server::start(&["--drain-delay", &format!("{:.3}", delay.as_secs_f64())]);
    let url = s.url("/v1/chat/completions");
    let body = slow_request(3).to_string();
    let sent = Instant::now();
    let slow = std::thread::spawn(move || {
        let r = ureq::post(&url)
            .set("content-type", "application/json")
            .send_string(&body);
        r.map(|r| (r.status(), sent.elapsed()))
            .map_err(|e| e.to_string())
    });
    std::thread::sleep(Duration::from_millis(200));
    let pid = s.child.id() as libc::pid_t;
    // SAFETY: a signal to our own child.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let signalled = Instant::now();
    std::thread::sleep(Duration::from_millis(50));
    match ureq::get(&s.url("/health")).call() {
        Err(ureq::Error::Status(503, r)) => {
            assert!(r.into_string().unwrap().contains("draining"))
        }
        other => panic!("/health while draining: {other:?}"),
    }
    assert_eq!(ureq::get(&s.url("/live")).call().unwrap().status(), 200);
    // A request sent during the delay is served (after the slow one: one model worker), marked to close.
    let url = s.url("/v1/ground");
    let during = std::thread::spawn(move || {
        let r = ureq::post(&url)
            .set("content-type", "application/json")
            .send_string(&json!({"image": image_a(), "instruction": "x"}).to_string())
            .unwrap();
        (r.status(), r.header("connection").map(String::from))
    });
    std::thread::sleep(Duration::from_millis(50));
    assert!(
        signalled.elapsed() < delay,
        "the checks during the drain took longer than the delay ({delay:?}); the test cannot tell"
    );
    // After the delay the listener is closed.
    while signalled.elapsed() < delay + Duration::from_millis(500) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        ureq::get(&s.url("/live")).call().is_err(),
        "still accepting"
    );
    let closed_after = sent.elapsed() - signalled.elapsed() + delay;
    let (code, took) = slow
        .join()
        .unwrap()
        .expect("the request in flight was lost");
    assert_eq!(code, 200);
    assert_eq!(during.join().unwrap(), (200, Some("close".to_string())));
    assert!(
        took > closed_after,
        "the slow request ({took:?}) ended before the listener closed ({closed_after:?} after it was sent)"
    );
    let start = Instant::now();
    let status = loop {
        if let Some(st) = s.child.try_wait().unwrap() {
            break st;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "never exited");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
}
