//! Integration tests of `gta1 serve`: the real binary on an ephemeral loopback port with the scripted tiny
//! checkpoint (which always answers "(12,34)").

mod common;

use common::server::*;
use common::*;
use serde_json::{json, Value};
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn every_endpoint() {
    let s = Server::start(&[]);
    let (st, v) = s.post("/v1/chat/completions", &gta1_request(&image_a()));
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["object"], "chat.completion");
    assert_eq!(v["choices"][0]["message"]["content"], "(12,34)");
    assert_eq!(v["choices"][0]["finish_reason"], "stop");
    assert_eq!(v["model"], "sk-some-client-sends-its-key-here");
    let u = &v["usage"];
    assert_eq!(
        u["completion_tokens"].as_u64().unwrap() + u["prompt_tokens"].as_u64().unwrap(),
        u["total_tokens"].as_u64().unwrap()
    );
    // n = 2 and max_completion_tokens; a stop string cuts the answer.
    let mut r = gta1_request(&image_a());
    r["n"] = json!(2);
    r["stop"] = json!(",");
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["choices"].as_array().unwrap().len(), 2);
    assert_eq!(v["choices"][1]["message"]["content"], "(12");
    r["n"] = json!(1);
    r["stop"] = Value::Null;
    r["max_completion_tokens"] = json!(3);
    let (_, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(v["choices"][0]["finish_reason"], "length");
    assert_eq!(v["usage"]["completion_tokens"], 3);

    // Native grounding: one image, two instructions, native pixels back.
    let (st, v) = s.post(
        "/v1/ground",
        &json!({"image": image_a(), "instructions": ["the Save button", "the menu"]}),
    );
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["resized"], json!({"width": 224, "height": 140}));
    assert_eq!(v["original"], json!({"width": 230, "height": 150}));
    let res = v["results"].as_array().unwrap();
    assert_eq!(res.len(), 2);
    assert!((res[0]["x"].as_f64().unwrap() - 12.0 * 230.0 / 224.0).abs() < 1e-9);
    assert_eq!(res[1]["point_resized"], json!({"x": 12.0, "y": 34.0}));

    // GTA1's OpenCUA-style client.
    let (st, v) = s.post(
        "/call_llm",
        &json!({"messages": [{"role": "user", "content": [{"type": "image", "image": image_a()}, {"type": "text", "text": "the Save button"}]}],
                "max_new_tokens": 100, "temperature": 0.0, "top_p": 0.9}),
    );
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["response"], "(12,34)");
    assert_eq!(v["error"], "");

    let models: Value = ureq::get(&s.url("/v1/models"))
        .call()
        .unwrap()
        .into_json()
        .unwrap();
    assert_eq!(models["object"], "list");
    // A local checkpoint is shown by its directory's name, not its path on the server.
    assert_eq!(models["data"][0]["id"], "tiny-scripted");
    // Where and how it computes: device, backend, compute and weight dtypes (here and in /health).
    let compute = &models["data"][0]["compute"];
    assert_eq!(compute["device"], "cpu", "{compute}");
    assert!(compute["backend"].is_string(), "{compute}");
    assert!(
        ["f32", "bf16"].contains(&compute["dtype"].as_str().unwrap()),
        "{compute}"
    );
    assert!(compute["weights_dtype"].is_string(), "{compute}");
    let health: Value = ureq::get(&s.url("/health"))
        .call()
        .unwrap()
        .into_json()
        .unwrap();
    assert_eq!(&health["compute"], compute);
    let spec: Value = ureq::get(&s.url("/openapi.json"))
        .call()
        .unwrap()
        .into_json()
        .unwrap();
    assert!(spec["paths"]["/v1/chat/completions"].is_object());
    let metrics = ureq::get(&s.url("/metrics"))
        .call()
        .unwrap()
        .into_string()
        .unwrap();
    for name in [
        "gta1_requests_total{endpoint=\"/v1/chat/completions\",status=\"200\"}",
        "gta1_vision_duration_seconds_count",
        "gta1_prefill_duration_seconds",
        "gta1_decode_duration_seconds",
        "gta1_queue_duration_seconds",
        "gta1_prompt_tokens",
        "gta1_generated_tokens",
        "gta1_queue_size",
        "gta1_in_flight",
        "gta1_request_duration_seconds",
    ] {
        assert!(metrics.contains(name), "{name} missing from /metrics");
    }
    let (st, _, body) = s.post_raw("/v1/nope", b"{}", None);
    assert_eq!(st, 404);
    assert!(body.contains("\"error\""));
}

/// The `data:` payloads of a server-sent-events body, in order.
fn sse_events(body: &str) -> Vec<&str> {
    body.lines()
        .filter_map(|l| l.strip_prefix("data: "))
        .collect()
}

#[test]
fn streaming_sends_chunks_then_done() {
    let s = Server::start(&[]);
    let mut r = gta1_request(&image_a());
    r["stream"] = json!(true);
    let (st, _, body) = s.post_raw("/v1/chat/completions", r.to_string().as_bytes(), None);
    assert_eq!(st, 200);
    let events = sse_events(&body);
    assert_eq!(events.last(), Some(&"[DONE]"));
    let mut text = String::new();
    let mut finish = None;
    for e in &events[..events.len() - 1] {
        let v: Value = serde_json::from_str(e).unwrap();
        assert_eq!(v["object"], "chat.completion.chunk");
        if let Some(t) = v["choices"][0]["delta"]["content"].as_str() {
            text.push_str(t);
        }
        if let Some(f) = v["choices"][0]["finish_reason"].as_str() {
            finish = Some(f.to_string());
        }
    }
    assert_eq!(text, "(12,34)");
    assert_eq!(finish.as_deref(), Some("stop"));
    assert!(events.len() >= 4, "expected several chunks, got {events:?}");
    // Without stream_options no chunk carries usage.
    assert!(events.iter().all(|e| !e.contains("\"usage\"")));

    // stream_options.include_usage: the last chunk before [DONE] has empty choices and the usage, equal to the
    // non-streaming answer's.
    r["stream_options"] = json!({"include_usage": true});
    let (st, _, body) = s.post_raw("/v1/chat/completions", r.to_string().as_bytes(), None);
    assert_eq!(st, 200);
    let events = sse_events(&body);
    assert_eq!(events.last(), Some(&"[DONE]"));
    let last: Value = serde_json::from_str(events[events.len() - 2]).unwrap();
    assert_eq!(last["choices"], json!([]));
    let mut plain = gta1_request(&image_a());
    plain["stream"] = json!(false);
    let (_, v) = s.post("/v1/chat/completions", &plain);
    assert_eq!(last["usage"], v["usage"]);
    assert_eq!(last["object"], "chat.completion.chunk");
}

#[test]
fn bad_inputs_get_clear_errors_and_the_server_keeps_working() {
    let s = Server::start(&["--max-body-bytes", "2000000"]);
    let chat = |image: &str| gta1_request(image).to_string();
    let wide = png(100_000, 1);
    let not_png = data_url(b"\x89PNG\r\n\x1a\nthis is not really a png", "image/png");
    let truncated = {
        let u = image_a();
        u[..u.len() / 2 + 1].to_string()
    };
    let big = format!(
        "{{\"messages\": [{{\"role\": \"user\", \"content\": \"{}\"}}]}}",
        "a".repeat(2_100_000)
    );
    let cases: Vec<(&str, &str, String, u16, &str)> = vec![
        (
            "malformed JSON",
            "/v1/chat/completions",
            "{\"messages\": [".into(),
            400,
            "invalid JSON",
        ),
        (
            "wrong JSON type",
            "/v1/chat/completions",
            "{\"messages\": 3}".into(),
            422,
            "invalid JSON",
        ),
        (
            "no messages",
            "/v1/chat/completions",
            "{\"messages\": []}".into(),
            400,
            "messages",
        ),
        (
            "truncated base64",
            "/v1/chat/completions",
            chat(&truncated),
            400,
            "image",
        ),
        (
            "a PNG that is not a PNG",
            "/v1/chat/completions",
            chat(&not_png),
            400,
            "image",
        ),
        (
            "100,000-pixel-wide image",
            "/v1/chat/completions",
            chat(&data_url(&wide, "image/png")),
            400,
            "aspect ratio",
        ),
        (
            "remote URL while disabled",
            "/v1/chat/completions",
            chat("http://169.254.169.254/latest"),
            400,
            "--allow-remote-images",
        ),
        (
            "local path while disabled",
            "/v1/chat/completions",
            chat("file:///etc/passwd"),
            400,
            "--allowed-local-media-path",
        ),
        (
            "temperature out of range",
            "/v1/chat/completions",
            json!({"messages": [{"role": "user", "content": "x"}], "temperature": 9}).to_string(),
            400,
            "temperature",
        ),
        (
            "max_tokens too large",
            "/v1/chat/completions",
            json!({"messages": [{"role": "user", "content": "x"}], "max_tokens": 1_000_000})
                .to_string(),
            400,
            "max_tokens",
        ),
        (
            // Special tokens in user text parse as special tokens (as in transformers and vLLM); an image
            // placeholder would desynchronise the image tokens, so it is refused.
            "image placeholder in the text",
            "/v1/chat/completions",
            json!({"messages": [{"role": "user", "content": [
                {"type": "image_url", "image_url": {"url": image_a()}},
                {"type": "text", "text": "click <|image_pad|> here"}]}]})
            .to_string(),
            400,
            "image placeholders",
        ),
        (
            // 2^64-1 once wrapped the context check (prompt + max_tokens) into a pass.
            "max_tokens at u64::MAX",
            "/v1/chat/completions",
            json!({"messages": [{"role": "user", "content": "x"}], "max_tokens": u64::MAX})
                .to_string(),
            400,
            "max_tokens",
        ),
        (
            "n = 0",
            "/v1/chat/completions",
            json!({"messages": [{"role": "user", "content": "x"}], "n": 0}).to_string(),
            400,
            "n must be",
        ),
        (
            "bad role",
            "/v1/chat/completions",
            json!({"messages": [{"role": "robot", "content": "x"}]}).to_string(),
            400,
            "role",
        ),
        (
            "image count vs placeholders",
            "/v1/chat/completions",
            json!({"messages": [{"role": "user", "content": [{"type": "audio_url"}]}]}).to_string(),
            400,
            "unsupported",
        ),
        (
            "body too large",
            "/v1/chat/completions",
            big,
            413,
            "larger than",
        ),
        (
            "empty instruction",
            "/v1/ground",
            json!({"image": image_a(), "instruction": "  "}).to_string(),
            400,
            "instruction",
        ),
        (
            "ground without image",
            "/v1/ground",
            json!({"instruction": "x"}).to_string(),
            422,
            "image",
        ),
        (
            "call_llm bad body",
            "/call_llm",
            "[]".into(),
            422,
            "invalid JSON",
        ),
    ];
    for (name, path, body, want, needle) in &cases {
        let (st, _, text) = s.post_raw(path, body.as_bytes(), None);
        assert_eq!(st, *want, "{name}: {text}");
        assert!(
            text.contains(needle),
            "{name}: message should mention {needle:?}: {text}"
        );
        let v: Value =
            serde_json::from_str(&text).unwrap_or_else(|_| panic!("{name}: not JSON: {text}"));
        assert!(v.get("error").is_some(), "{name}: {text}");
    }
    // Odd but valid: a 1×1 image and a unicode instruction.
    let mut r = gta1_request(&data_url(&png(1, 1), "image/png"));
    r["messages"][1]["content"][0]["text"] = json!("le bouton « Enregistrer » ✓ 保存");
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 200, "{v}");
    // And a good request still works after all of that.
    let (st, v) = s.post("/v1/chat/completions", &gta1_request(&image_a()));
    assert_eq!(st, 200);
    assert_eq!(v["choices"][0]["message"]["content"], "(12,34)");
}

#[test]
fn api_key_is_enforced() {
    let s = Server::start(&["--api-key", "secret"]);
    let body = gta1_request(&image_a()).to_string();
    let (st, _, text) = s.post_raw("/v1/chat/completions", body.as_bytes(), None);
    assert_eq!(st, 401, "{text}");
    let (st, _, _) = s.post_raw(
        "/v1/chat/completions",
        body.as_bytes(),
        Some("Bearer wrong"),
    );
    assert_eq!(st, 401);
    let (st, _, text) = s.post_raw(
        "/v1/chat/completions",
        body.as_bytes(),
        Some("Bearer secret"),
    );
    assert_eq!(st, 200, "{text}");
    // The scheme is case-insensitive (RFC 7235); a key that is only a prefix is wrong.
    for (auth, want) in [
        ("bearer secret", 200),
        ("BEARER  secret", 200),
        ("Bearer secre", 401),
        ("secret", 401),
    ] {
        let (st, _, text) = s.post_raw("/v1/chat/completions", body.as_bytes(), Some(auth));
        assert_eq!(st, want, "{auth}: {text}");
    }
    // Health and metrics stay open for orchestrators.
    assert_eq!(ureq::get(&s.url("/health")).call().unwrap().status(), 200);
}

#[test]
fn more_requests_than_the_limit_get_429_and_none_is_lost() {
    let s = Server::start(&["--max-concurrent-requests", "2"]);
    // A large screenshot keeps the worker busy long enough for the requests to overlap.
    let shot = std::fs::read(test_data().join(
        "screenspot-v2-sample/screenspotv2_image/web_6f93090a-81f6-489e-bb35-1a2838b18c01.png",
    ))
    .unwrap();
    let mut req = gta1_request(&data_url(&shot, "image/png"));
    req["max_pixels"] = json!(1_500_000);
    let body = std::sync::Arc::new(req.to_string());
    let base = std::sync::Arc::new(s.base.clone());
    let handles: Vec<_> = (0..8)
        .map(|_| {
            let (body, base) = (body.clone(), base.clone());
            std::thread::spawn(move || {
                match ureq::post(&format!("{base}/v1/chat/completions"))
                    .set("content-type", "application/json")
                    .send_string(&body)
                {
                    Ok(r) => (200u16, None, r.into_json::<Value>().unwrap()),
                    Err(ureq::Error::Status(c, r)) => (
                        c,
                        r.header("retry-after").map(String::from),
                        r.into_json::<Value>().unwrap(),
                    ),
                    Err(e) => panic!("{e}"),
                }
            })
        })
        .collect();
    let results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    let ok = results.iter().filter(|r| r.0 == 200).count();
    let busy = results.iter().filter(|r| r.0 == 429).count();
    assert_eq!(ok + busy, 8, "{results:?}");
    assert!(busy >= 1 && ok >= 1, "ok {ok}, 429 {busy}");
    for (code, retry, v) in &results {
        if *code == 200 {
            assert_eq!(v["choices"][0]["message"]["content"], "(12,34)");
        } else {
            assert_eq!(retry.as_deref(), Some("1"));
            assert_eq!(v["error"]["type"], "overloaded");
        }
    }
    // Capacity comes back.
    let (st, _) = s.post("/v1/chat/completions", &gta1_request(&image_a()));
    assert_eq!(st, 200);
}

#[test]
fn sigterm_finishes_in_flight_requests() {
    let mut s = Server::start(&[]);
    let shot = std::fs::read(test_data().join(
        "screenspot-v2-sample/screenspotv2_image/web_dfacd48d-d2c2-492f-b94c-41e6a34ea99f.png",
    ))
    .unwrap();
    let mut req = gta1_request(&data_url(&shot, "image/png"));
    req["max_pixels"] = json!(2_000_000);
    let url = s.url("/v1/chat/completions");
    let h = std::thread::spawn(move || {
        ureq::post(&url)
            .set("content-type", "application/json")
            .send_string(&req.to_string())
            .map(|r| r.into_json::<Value>().unwrap())
            .map_err(|e| e.to_string())
    });
    std::thread::sleep(Duration::from_millis(400));
    let pid = s.child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let v = h.join().unwrap().expect("the in-flight request completes");
    assert_eq!(v["choices"][0]["message"]["content"], "(12,34)");
    let status = s.child.wait().unwrap();
    assert!(status.success(), "exit status {status:?}");
}

#[test]
fn a_client_that_disconnects_cancels_its_generation() {
    // tiny-f32 never emits a stop token, so only cancellation can end this early.
    let s = Server::start_model("tiny-f32", &["--max-new-tokens-limit", "4000"]);
    let mut r = gta1_request(&image_a());
    r["stream"] = json!(true);
    r["max_tokens"] = json!(3900);
    let addr = s.base.trim_start_matches("http://").to_string();
    {
        use std::io::{Read, Write};
        let mut c = std::net::TcpStream::connect(&addr).unwrap();
        let body = r.to_string();
        write!(c, "POST /v1/chat/completions HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n{body}", body.len()).unwrap();
        let mut buf = [0u8; 2048];
        let mut got = 0;
        while got < 600 {
            got += c.read(&mut buf).unwrap();
        }
    } // dropped: the client is gone
    let t = Instant::now();
    while metric(&s, "gta1_generated_tokens_count") < 1.0 {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the generation was not cancelled"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(metric(&s, "gta1_generated_tokens_sum") < 3900.0);
    // The worker is free again.
    let (st, _) = s.post(
        "/v1/chat/completions",
        &json!({"messages": [{"role": "user", "content": "hi"}], "max_tokens": 2}),
    );
    assert_eq!(st, 200);
}

#[test]
fn the_same_screenshot_is_encoded_once() {
    // `--cache-scope shared`: requests without x-session-id share the caches (a single-user machine).
    let s = Server::start(&["--cache-scope", "shared"]);
    let (_, a) = s.post("/v1/chat/completions", &gta1_request(&image_a()));
    let (_, b) = s.post(
        "/v1/ground",
        &json!({"image": image_a(), "instruction": "the Save button", "max_pixels": 8847360}),
    );
    let (_, c) = s.post("/v1/chat/completions", &gta1_request(&image_a()));
    assert_eq!(a["choices"], c["choices"]);
    assert_eq!(b["results"][0]["raw"], "(12,34)");
    // Encoded once: the ground request (image after its instruction-free prefix) took the encoding from the
    // image cache; the repeated chat request found its whole prompt in the prefix cache and needed no image.
    // Both reused the screenshot, and both count as image-cache hits, as their responses say.
    assert_eq!(metric(&s, "gta1_image_cache_misses_total"), 1.0);
    assert_eq!(metric(&s, "gta1_image_cache_hits_total"), 2.0);
    assert_eq!(metric(&s, "gta1_prefix_cache_misses_total"), 1.0);
    assert_eq!(metric(&s, "gta1_prefix_cache_hits_total"), 2.0);
    assert!(metric(&s, "gta1_prefix_cache_reused_tokens_total") > 100.0);
    assert_eq!(b["results"][0]["timings_ms"]["vision"], 0.0);
    assert_eq!(b["results"][0]["timings_ms"]["cache"]["images_cached"], 1);
    // A different pixel budget is a different encoding.
    let mut r = gta1_request(&image_a());
    r["max_pixels"] = json!(3136);
    let (st, _) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 200);
    assert_eq!(metric(&s, "gta1_image_cache_misses_total"), 2.0);
}

#[test]
fn slow_requests_time_out_with_504() {
    // 50 ms: far less than eight prefills of a 3,090-token prompt on any backend.
    let s = Server::start(&["--request-timeout", "0.05"]);
    let shot = std::fs::read(test_data().join(
        "screenspot-v2-sample/screenspotv2_image/web_6f93090a-81f6-489e-bb35-1a2838b18c01.png",
    ))
    .unwrap();
    let mut r = gta1_request(&data_url(&shot, "image/png"));
    r["max_pixels"] = json!(2_400_000);
    r["n"] = json!(8);
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 504, "{v}");
    assert_eq!(v["error"]["type"], "timeout");
}

/// The official `openai` Python client, sending GTA1's exact agent request. `.ci/run` installs it and sets
/// GTA1_PYTHON; elsewhere the test is skipped unless GTA1_REQUIRE_PYTHON is set.
#[test]
fn official_openai_python_client() {
    let Ok(python) = std::env::var("GTA1_PYTHON") else {
        assert!(
            std::env::var("GTA1_REQUIRE_PYTHON").is_err(),
            "GTA1_PYTHON is required but not set"
        );
        eprintln!("skipped: set GTA1_PYTHON to a python with the `openai` package");
        return;
    };
    let s = Server::start(&[]);
    let out = Command::new(python)
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/openai_client.py"
        ))
        .arg(format!("{}/v1", s.base))
        .arg(fixtures().join("image_a.png"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("content=(12,34)"), "{stdout}");
    assert!(stdout.contains("stream=(12,34)"), "{stdout}");
}

/// `n > 1` runs the prompt once: choices 2..n reuse its keys and values, and the answers equal those of a
/// server without the prefix cache.
#[test]
fn n_choices_reuse_the_prompt_and_match_an_uncached_server() {
    // Shared caches: the second request (no x-session-id) reuses the first's prefix.
    let warm = Server::start_model("tiny-f32", &["--cache-scope", "shared"]);
    let cold = Server::start_model(
        "tiny-f32",
        &["--prefix-cache-mb", "0", "--image-cache-size", "0"],
    );
    let mut r = gta1_request(&image_a());
    r["n"] = json!(3);
    r["max_tokens"] = json!(6);
    let (st, a) = warm.post("/v1/chat/completions", &r);
    assert_eq!(st, 200, "{a}");
    let (st, b) = cold.post("/v1/chat/completions", &r);
    assert_eq!(st, 200, "{b}");
    assert_eq!(a["choices"], b["choices"]);
    assert_eq!(metric(&warm, "gta1_prefix_cache_misses_total"), 1.0);
    assert_eq!(metric(&warm, "gta1_prefix_cache_hits_total"), 2.0);
    let prompt = a["usage"]["prompt_tokens"].as_f64().unwrap();
    assert_eq!(
        metric(&warm, "gta1_prefix_cache_reused_tokens_total"),
        2.0 * (prompt - 1.0)
    );
    assert_eq!(metric(&cold, "gta1_prefix_cache_hits_total"), 0.0);
    // A second request with a new instruction on the same screenshot reuses the system prompt at least.
    let mut r2 = r.clone();
    r2["messages"][1]["content"][0]["text"] = json!("the language menu");
    let (_, c) = warm.post("/v1/chat/completions", &r2);
    let (_, d) = cold.post("/v1/chat/completions", &r2);
    assert_eq!(c["choices"], d["choices"]);
    assert_eq!(metric(&warm, "gta1_prefix_cache_hits_total"), 5.0);
}

#[test]
fn a_ground_request_whose_client_left_stops_between_instructions() {
    // tiny-f32 never emits a stop token: 64 instructions × 1000 tokens would keep the worker busy for long.
    let s = Server::start_model("tiny-f32", &["--max-new-tokens-limit", "1000"]);
    let body = json!({"image": image_a(), "instructions": vec!["the Save button"; 64], "max_new_tokens": 1000})
        .to_string();
    let addr = s.base.trim_start_matches("http://").to_string();
    {
        use std::io::Write;
        let mut c = std::net::TcpStream::connect(&addr).unwrap();
        write!(c, "POST /v1/ground HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n{body}", body.len()).unwrap();
        c.flush().unwrap();
        // Wait until the job runs, then leave.
        let t = Instant::now();
        while metric(&s, "gta1_in_flight") < 1.0 {
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "the job never started"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let t = Instant::now();
    while metric(&s, "gta1_in_flight") > 0.0 {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "the ground job went on after its client left"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        metric(&s, "gta1_decode_duration_seconds_count") < 64.0,
        "all 64 instructions ran"
    );
    // The worker is free again.
    let (st, _) = s.post(
        "/v1/ground",
        &json!({"image": image_a(), "instruction": "the Save button", "max_new_tokens": 2}),
    );
    assert_eq!(st, 200);
}

/// Limits known from the request are checked before any expensive step: ten 1000×1000 screenshots are more
/// image tokens than the context holds, refused at once without a vision pass; an instruction longer than
/// the context is a 400 on /v1/ground too.
#[test]
fn over_the_context_is_refused_before_any_vision_pass() {
    let s = Server::start(&["--max-images-per-request", "16"]);
    let big = data_url(&png(1000, 1000), "image/png");
    let mut parts = vec![json!({"type": "text", "text": "the Save button"})];
    for _ in 0..10 {
        parts.push(json!({"type": "image_url", "image_url": {"url": big}}));
    }
    let r = json!({"messages": [{"role": "user", "content": parts}], "max_tokens": 8, "max_pixels": 1_000_000});
    let t = Instant::now();
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 400, "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("context length"),
        "{v}"
    );
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    assert_eq!(metric(&s, "gta1_vision_duration_seconds_count"), 0.0);
    assert_eq!(metric(&s, "gta1_image_cache_misses_total"), 0.0);
    let long = "the Save button ".repeat(2000);
    let (st, v) = s.post(
        "/v1/ground",
        &json!({"image": image_a(), "instruction": long}),
    );
    assert_eq!(st, 400, "{v}");
    assert!(v["error"]["message"]
        .as_str()
        .unwrap()
        .contains("context length"));
    assert_eq!(metric(&s, "gta1_vision_duration_seconds_count"), 0.0);
}

/// Third-party GTA1 loops send `max_tokens` 2056 (vLLM accepts anything that fits the context), and clients add
/// fields of their own: both must work; only what cannot fit is refused, with the numbers.
#[test]
fn max_tokens_up_to_the_context_and_unknown_fields_are_accepted() {
    let s = Server::start(&[]);
    let mut r = gta1_request(&image_a());
    r["max_tokens"] = json!(2056);
    // Fields the openai client, litellm and others add.
    r["metadata"] = json!({"user": "agent-7"});
    r["store"] = json!(false);
    r["parallel_tool_calls"] = json!(false);
    r["some_future_field"] = json!([1, 2, 3]);
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["choices"][0]["message"]["content"], "(12,34)");
    r["max_tokens"] = json!(5000); // the tiny model's context is 4096
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 400, "{v}");
    let m = v["error"]["message"].as_str().unwrap();
    assert!(
        m.contains("5000") && m.contains("4096") && m.contains("at most"),
        "{m}"
    );
    let (st, v) = s.post(
        "/v1/ground",
        &json!({"image": image_a(), "instruction": "the Save button", "max_new_tokens": 2056}),
    );
    assert_eq!(st, 200, "{v}");
    // An operator's cap still applies, and says which flag set it.
    let capped = Server::start(&["--max-new-tokens-limit", "50"]);
    r["max_tokens"] = json!(100);
    let (st, v) = capped.post("/v1/chat/completions", &r);
    assert_eq!(st, 400, "{v}");
    assert!(v["error"]["message"]
        .as_str()
        .unwrap()
        .contains("--max-new-tokens-limit"));
}

/// Tiny temperatures and top_p are valid and behave as greedy: 200 with the greedy answer, never a 500.
#[test]
fn tiny_temperature_and_top_p_are_greedy() {
    let s = Server::start(&[]);
    for (t, p) in [(1e-300, 1.0), (5e-324, 1.0), (0.7, 1e-300), (1e-7, 1e-9)] {
        let mut r = gta1_request(&image_a());
        r["temperature"] = json!(t);
        r["top_p"] = json!(p);
        let (st, v) = s.post("/v1/chat/completions", &r);
        assert_eq!(st, 200, "temperature {t} top_p {p}: {v}");
        assert_eq!(v["choices"][0]["message"]["content"], "(12,34)");
    }
}

/// `logprobs`/`top_logprobs` in the OpenAI shape; `/v1/ground`'s `confidence` is the probability of the
/// point's tokens (here the whole answer "(12,34)"), i.e. exp of the sum of the chat logprobs.
#[test]
fn logprobs_and_confidence() {
    let s = Server::start(&[]);
    let mut r = gta1_request(&image_a());
    r["logprobs"] = json!(true);
    r["top_logprobs"] = json!(3);
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 200, "{v}");
    let content = v["choices"][0]["logprobs"]["content"].as_array().unwrap();
    assert_eq!(
        content.len() as u64,
        v["usage"]["completion_tokens"].as_u64().unwrap()
    );
    let text: String = content
        .iter()
        .map(|e| e["token"].as_str().unwrap())
        .collect();
    assert_eq!(text, "(12,34)");
    let mut sum = 0.0;
    for e in content {
        let lp = e["logprob"].as_f64().unwrap();
        assert!(lp <= 0.0);
        let top = e["top_logprobs"].as_array().unwrap();
        assert_eq!(top.len(), 3);
        // Greedy: the chosen token is the most likely.
        assert_eq!(top[0]["token"], e["token"]);
        assert!((top[0]["logprob"].as_f64().unwrap() - lp).abs() < 1e-6);
        assert!(top[1]["logprob"].as_f64().unwrap() <= lp);
        assert_eq!(
            e["bytes"].as_array().unwrap().len(),
            e["token"].as_str().unwrap().len()
        );
        sum += lp;
    }
    let (st, g) = s.post(
        "/v1/ground",
        &json!({"image": image_a(), "instruction": "the Save button", "max_pixels": 8847360}),
    );
    assert_eq!(st, 200, "{g}");
    let c = g["results"][0]["confidence"].as_f64().unwrap();
    assert!(c > 0.0 && c <= 1.0);
    assert!((c - f64::exp(sum)).abs() < 1e-4, "{c} vs {}", f64::exp(sum));
    // Without logprobs the field stays null; out-of-range and streaming requests are refused.
    let (_, v) = s.post("/v1/chat/completions", &gta1_request(&image_a()));
    assert!(v["choices"][0]["logprobs"].is_null());
    r["top_logprobs"] = json!(21);
    assert_eq!(s.post("/v1/chat/completions", &r).0, 400);
    r["top_logprobs"] = json!(2);
    r["stream"] = json!(true);
    let (st, _, _) = s.post_raw("/v1/chat/completions", r.to_string().as_bytes(), None);
    assert_eq!(st, 400);
}

/// A JPEG with an EXIF orientation tag is served upright, as transformers' `load_image` loads it: sizes and
/// the returned point are in the rotated (displayed) image's pixels.
#[test]
fn jpeg_screenshots_are_served_upright() {
    let s = Server::start(&[]);
    let jpg = std::fs::read(fixtures().join("jpeg/exif_orientation_6.jpg")).unwrap();
    let (st, v) = s.post(
        "/v1/ground",
        &json!({"image": data_url(&jpg, "image/jpeg"), "instruction": "the Save button"}),
    );
    assert_eq!(st, 200, "{v}");
    // Stored 203x117, tagged "rotate 90°": the image the model sees is 117 wide, 203 high.
    assert_eq!(v["original"], json!({"width": 117, "height": 203}), "{v}");
    assert_eq!(v["results"][0]["raw"], "(12,34)");
    let (w, h) = (
        v["resized"]["width"].as_f64().unwrap(),
        v["resized"]["height"].as_f64().unwrap(),
    );
    assert!(h > w, "{v}");
    let x = v["results"][0]["x"].as_f64().unwrap();
    assert!((x - 12.0 * 117.0 / w).abs() < 1e-6, "{v}");
}

/// A raw HTTP/1.1 request; returns the status and the whole response text.
fn raw(s: &Server, request: &str) -> (u16, String) {
    use std::io::{Read, Write};
    let addr = s.base.trim_start_matches("http://");
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(std::time::Duration::from_secs(60)))
        .unwrap();
    c.write_all(request.as_bytes()).unwrap();
    let mut out = Vec::new();
    let _ = c.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (status, text)
}

/// The DNS-rebinding guard: a `Host` that is not an IP address, localhost or a listed name gets a 403 that
/// names --allowed-host, on every route; listed names and `*` are answered.
#[test]
fn hosts_the_server_does_not_answer_to_are_refused() {
    let s = Server::start(&["--allowed-host", "gta1.internal,.corp.example"]);
    let get = |host: &str, path: &str| {
        raw(
            &s,
            &format!("GET {path} HTTP/1.1\r\nhost: {host}\r\nconnection: close\r\n\r\n"),
        )
    };
    for path in ["/health", "/metrics", "/v1/models", "/", "/openapi.json"] {
        let (status, text) = get("evil.example:8000", path);
        assert_eq!(status, 403, "{path}: {text}");
        assert!(text.contains("--allowed-host"), "{path}: {text}");
        assert!(!text.contains("gta1_requests"), "{path}: {text}");
    }
    for host in [
        "127.0.0.1:1",
        "localhost",
        "[::1]:8000",
        "gta1.internal:8000",
        "a.corp.example",
    ] {
        assert_eq!(get(host, "/health").0, 200, "{host}");
    }
    let body = gta1_request(&image_a()).to_string();
    let (status, text) = raw(
        &s,
        &format!(
            "POST /v1/chat/completions HTTP/1.1\r\nhost: rebound.example\r\ncontent-type: application/json\r\n\
             content-length: {}\r\nconnection: close\r\n\r\n{body}",
            body.len()
        ),
    );
    assert_eq!(status, 403, "{text}");
    let open = Server::start(&["--allowed-host", "*"]);
    let (status, _) = raw(
        &open,
        "GET /health HTTP/1.1\r\nhost: anything.example\r\nconnection: close\r\n\r\n",
    );
    assert_eq!(status, 200);
}

/// The CSRF guard: POST bodies must say they are JSON (a cross-site form or text/plain fetch is sent
/// without a preflight); every response says nosniff and API answers carry a deny-all CSP.
#[test]
fn only_json_posts_are_run_and_responses_are_hardened() {
    let s = Server::start(&[]);
    let body = gta1_request(&image_a()).to_string();
    let post = |path: &str, ct: Option<&str>| {
        let ct = ct
            .map(|c| format!("content-type: {c}\r\n"))
            .unwrap_or_default();
        raw(
            &s,
            &format!(
                "POST {path} HTTP/1.1\r\nhost: 127.0.0.1\r\n{ct}content-length: {}\r\nconnection: close\r\n\r\n{body}",
                body.len()
            ),
        )
    };
    for path in ["/v1/chat/completions", "/v1/ground", "/call_llm"] {
        for ct in [
            Some("text/plain"),
            Some("application/x-www-form-urlencoded"),
            Some("multipart/form-data; boundary=x"),
            None,
        ] {
            let (status, text) = post(path, ct);
            assert_eq!(status, 415, "{path} {ct:?}: {text}");
            assert!(text.contains("application/json"), "{path} {ct:?}: {text}");
        }
    }
    let (status, text) = post(
        "/v1/chat/completions",
        Some("application/json; charset=utf-8"),
    );
    assert_eq!(status, 200, "{text}");
    let lower = text.to_ascii_lowercase();
    assert!(lower.contains("x-content-type-options: nosniff"), "{text}");
    assert!(
        lower.contains("content-security-policy: default-src 'none'"),
        "{text}"
    );
    let (status, text) = raw(
        &s,
        "GET /nowhere HTTP/1.1\r\nhost: localhost\r\nconnection: close\r\n\r\n",
    );
    assert_eq!(status, 404);
    assert!(text
        .to_ascii_lowercase()
        .contains("x-content-type-options: nosniff"));
}

/// `/metrics` follows --api-key unless --public-metrics; /health stays open for probes.
#[test]
fn metrics_follow_the_api_key_unless_public() {
    let s = Server::start(&["--api-key", "k"]);
    let get = |s: &Server, path: &str, auth: &str| {
        raw(
            s,
            &format!("GET {path} HTTP/1.1\r\nhost: 127.0.0.1\r\n{auth}connection: close\r\n\r\n"),
        )
        .0
    };
    assert_eq!(get(&s, "/metrics", ""), 401);
    assert_eq!(get(&s, "/metrics", "authorization: Bearer k\r\n"), 200);
    assert_eq!(get(&s, "/health", ""), 200);
    let p = Server::start(&["--api-key", "k", "--public-metrics"]);
    assert_eq!(get(&p, "/metrics", ""), 200);
}
