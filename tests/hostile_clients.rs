//! Clients that try to freeze, starve or exhaust `gta1 serve`: streams that are never read, slow or stalled
//! uploads, idle connections, unauthenticated uploads, oversized budgets, many or large images, hostile
//! redirects, FIFOs. Each test drives the real binary over loopback sockets.

mod common;

use common::server::*;
use serde_json::json;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

fn connect(s: &Server) -> TcpStream {
    TcpStream::connect(s.base.trim_start_matches("http://")).unwrap()
}

/// Request line and headers of a JSON POST with a declared length.
fn head(path: &str, length: usize, extra: &str) -> String {
    format!(
        "POST {path} HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\ncontent-length: {length}\r\n{extra}\r\n"
    )
}

/// Reads until the server closes the connection (EOF or reset) or `limit` passes; returns what arrived and
/// when the connection closed.
fn read_until_closed(c: &mut TcpStream, limit: Duration) -> (String, Option<Duration>) {
    let start = Instant::now();
    c.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 65536];
    while start.elapsed() < limit {
        match c.read(&mut buf) {
            Ok(0) => return (String::from_utf8_lossy(&got).into(), Some(start.elapsed())),
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => return (String::from_utf8_lossy(&got).into(), Some(start.elapsed())),
        }
    }
    (String::from_utf8_lossy(&got).into(), None)
}

fn rss_kib(s: &Server) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{}/status", s.child.id())).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

fn chat(s: &Server, max_tokens: usize) -> (u16, serde_json::Value) {
    s.post(
        "/v1/chat/completions",
        &json!({"messages": [{"role": "user", "content": "hi"}], "max_tokens": max_tokens}),
    )
}

/// Item 1: a stream whose client never reads must not hold the model worker: the worker never waits on a
/// client (text it cannot hand over is merged into later deltas), the connection's unsent bytes are bounded,
/// so its writes soon wait, the write timeout closes it and its job is cancelled, and other requests are
/// served meanwhile. `listen`'s unit test covers the write timeout on its own.
/// The tests that keep a model worker busy for seconds, or measure time or memory, run one at a time: on a
/// 2-core machine, two of them side by side starve each other's servers and their time bounds measure the
/// neighbour, not the server.
static ONE_HEAVY_TEST_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn heavy() -> std::sync::MutexGuard<'static, ()> {
    ONE_HEAVY_TEST_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[test]
fn a_stream_that_is_never_read_does_not_freeze_the_server() {
    let _one = heavy();
    let s = Server::start_model(
        "tiny-f32",
        &[
            "--max-new-tokens-limit",
            "4000",
            "--write-timeout",
            "2",
            "--header-read-timeout",
            "3",
            "--request-timeout",
            "60",
        ],
    );
    // 8 choices of 3,900 tokens each (`ignore_eos`): megabytes of events, more than socket buffers hold.
    let mut r = gta1_request(&image_a());
    r["stream"] = json!(true);
    r["n"] = json!(8);
    r["max_tokens"] = json!(3900);
    r["ignore_eos"] = json!(true);
    let body = r.to_string();
    // A client that asks for a tiny receive window and then never reads.
    let sock = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
    sock.set_recv_buffer_size(4096).unwrap();
    let addr: std::net::SocketAddr = s.base.trim_start_matches("http://").parse().unwrap();
    sock.connect(&addr.into()).unwrap();
    let mut stalled: TcpStream = sock.into();
    write!(
        stalled,
        "{}{body}",
        head("/v1/chat/completions", body.len(), "")
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    // Another client is served while the first one sits there, well before its request timeout (60 s), which
    // is when a worker frozen by the stalled client would let it go. (2.6 s on a Zen 4; up to 16 s on a 2 GHz
    // Skylake with the rest of this file's tests running beside it: filling the stalled socket takes longer
    // where decoding is slower.)
    let t = Instant::now();
    let (st, v) = chat(&s, 2);
    assert_eq!(st, 200, "{v}");
    assert!(t.elapsed() < Duration::from_secs(30), "{:?}", t.elapsed());
    let t = Instant::now();
    while metric(&s, "gta1_admitted_requests") > 0.0 {
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "the stalled job never ended"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // The stalled connection is closed by the server, not held open for the client.
    std::thread::sleep(Duration::from_secs(4));
    let (_, closed) = read_until_closed(&mut stalled, Duration::from_secs(20));
    assert!(
        closed.is_some(),
        "the server kept the stalled connection open"
    );
}

/// Item 8: a streaming job whose client left while it waited in the queue never runs.
#[test]
fn a_stream_whose_client_left_while_queued_never_runs() {
    let _one = heavy();
    let s = Server::start_model("tiny-f32", &["--max-new-tokens-limit", "4000"]);
    // Occupy the worker with a long generation.
    let base = s.base.clone();
    let long = std::thread::spawn(move || {
        let r = json!({"messages": [{"role": "user", "content": "hi"}], "max_tokens": 3000});
        match ureq::post(&format!("{base}/v1/chat/completions")).send_json(r) {
            Ok(r) => r.status(),
            Err(e) => panic!("{e}"),
        }
    });
    let t = Instant::now();
    while metric(&s, "gta1_in_flight") < 1.0 {
        assert!(t.elapsed() < Duration::from_secs(10));
        std::thread::sleep(Duration::from_millis(10));
    }
    {
        let mut r = gta1_request(&image_a());
        r["stream"] = json!(true);
        r["max_tokens"] = json!(3000);
        let body = r.to_string();
        let mut c = connect(&s);
        write!(c, "{}{body}", head("/v1/chat/completions", body.len(), "")).unwrap();
        // Wait for the role chunk, then leave while the job is still queued.
        let mut buf = [0u8; 1024];
        let _ = c.read(&mut buf).unwrap();
    }
    assert_eq!(long.join().unwrap(), 200);
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(
        metric(&s, "gta1_generated_tokens_count"),
        1.0,
        "the abandoned job ran"
    );
    assert_eq!(metric(&s, "gta1_admitted_requests"), 0.0);
}

/// Item 2: a pixel budget above the server's ceiling is refused at once, with the limit in the message.
#[test]
fn max_pixels_above_the_ceiling_is_refused_at_once() {
    let s = Server::start(&["--max-pixels-limit", "500000"]);
    for (path, body) in [
        ("/v1/chat/completions", {
            let mut r = gta1_request(&image_a());
            r["max_pixels"] = json!(100_000_000u64);
            r
        }),
        (
            "/v1/ground",
            json!({"image": image_a(), "instruction": "Save", "max_pixels": 100_000_000u64}),
        ),
    ] {
        let t = Instant::now();
        let (st, v) = s.post(path, &body);
        assert_eq!(st, 400, "{v}");
        assert!(t.elapsed() < Duration::from_secs(1));
        let m = v["error"]["message"].as_str().unwrap();
        assert!(
            m.contains("500000") && m.contains("--max-pixels-limit"),
            "{m}"
        );
        assert_eq!(v["error"]["param"], "max_pixels");
    }
    let mut r = gta1_request(&image_a());
    r["max_pixels"] = json!(10);
    assert_eq!(s.post("/v1/chat/completions", &r).0, 400);
    r["max_pixels"] = json!(400_000);
    assert_eq!(s.post("/v1/chat/completions", &r).0, 200);
    assert_eq!(metric(&s, "gta1_vision_duration_seconds_count"), 1.0);
}

/// Item 3: headers that never finish, an idle keep-alive connection and a body that stalls are all closed
/// within the configured times.
#[test]
fn slow_headers_idle_connections_and_stalled_bodies_are_cut_off() {
    let s = Server::start(&["--header-read-timeout", "1", "--body-read-timeout", "1"]);
    // Slowloris: half a header, then silence.
    let mut c = connect(&s);
    c.write_all(b"POST /v1/chat/completions HTTP/1.1\r\nhost: 127.0.0.1\r\n")
        .unwrap();
    let (_, closed) = read_until_closed(&mut c, Duration::from_secs(5));
    let closed = closed.expect("slow headers kept the connection open");
    assert!(closed < Duration::from_secs(3), "{closed:?}");
    // Idle keep-alive: one request answered, then nothing.
    let mut c = connect(&s);
    c.write_all(b"GET /health HTTP/1.1\r\nhost: 127.0.0.1\r\n\r\n")
        .unwrap();
    let (got, closed) = read_until_closed(&mut c, Duration::from_secs(5));
    assert!(got.starts_with("HTTP/1.1 200"), "{got}");
    let closed = closed.expect("an idle connection stayed open");
    assert!(closed < Duration::from_secs(3), "{closed:?}");
    // A 30 MB body that stalls after 1 MB: 408, connection closed.
    let mut c = connect(&s);
    c.write_all(head("/v1/chat/completions", 30 << 20, "").as_bytes())
        .unwrap();
    c.write_all(&vec![b' '; 1 << 20]).unwrap();
    let (got, closed) = read_until_closed(&mut c, Duration::from_secs(5));
    assert!(got.starts_with("HTTP/1.1 408"), "{got}");
    assert!(got.contains("--body-read-timeout"), "{got}");
    let closed = closed.expect("a stalled upload kept its connection");
    assert!(closed < Duration::from_secs(3), "{closed:?}");
    // The server is fine.
    assert_eq!(
        s.post("/v1/chat/completions", &gta1_request(&image_a())).0,
        200
    );
}

/// Item 3: with an API key, a client without it gets its 401 before any of its body is read, and
/// unauthenticated uploads cost no memory.
#[test]
fn the_api_key_is_checked_before_the_body_is_read() {
    let s = Server::start(&["--api-key", "k"]);
    // Headers that announce 30 MB, and no body at all: the answer comes anyway.
    let mut c = connect(&s);
    c.write_all(
        head(
            "/v1/chat/completions",
            30 << 20,
            "authorization: Bearer nope\r\n",
        )
        .as_bytes(),
    )
    .unwrap();
    let t = Instant::now();
    c.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut buf = [0u8; 512];
    let n = c.read(&mut buf).expect("no answer before the body");
    assert!(String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 401"));
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    // Twenty unauthenticated 30 MB uploads at once: each is answered 401 and dropped, not buffered.
    let idle = rss_kib(&s);
    let addr = s.base.clone();
    let uploads: Vec<_> = (0..20)
        .map(|_| {
            let url = format!("{addr}/v1/chat/completions");
            std::thread::spawn(move || {
                let body = vec![b' '; 30 << 20];
                match ureq::post(&url)
                    .set("authorization", "Bearer nope")
                    .send_bytes(&body)
                {
                    Err(ureq::Error::Status(code, _)) => code,
                    Ok(r) => r.status(),
                    Err(e) => panic!("{e}"),
                }
            })
        })
        .collect();
    for u in uploads {
        assert_eq!(u.join().unwrap(), 401);
    }
    let grown = rss_kib(&s).saturating_sub(idle);
    assert!(grown < 100 << 10, "RSS grew by {grown} KiB");
}

/// Item 3: connections beyond `--max-connections` wait; idle ones are closed, so the waiting ones get in.
#[test]
fn connections_beyond_the_limit_wait_for_idle_ones_to_close() {
    let s = Server::start(&["--max-connections", "8", "--header-read-timeout", "0.5"]);
    let idle: Vec<TcpStream> = (0..50).map(|_| connect(&s)).collect();
    std::thread::sleep(Duration::from_millis(100));
    let t = Instant::now();
    assert_eq!(
        s.post("/v1/chat/completions", &gta1_request(&image_a())).0,
        200
    );
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    drop(idle);
}

/// Item 4: every limit the request shows is checked before any image is decoded or fetched: the image
/// count, their total bytes.
#[test]
fn image_count_and_total_bytes_are_checked_before_any_work() {
    let s = Server::start(&["--max-total-image-bytes", "100000"]);
    let one = json!({"type": "image_url", "image_url": {"url": image_a()}});
    let mut parts = vec![json!({"type": "text", "text": "Save"})];
    parts.extend(std::iter::repeat_n(one, 9));
    let t = Instant::now();
    let (st, v) = s.post(
        "/v1/chat/completions",
        &json!({"messages": [{"role": "user", "content": parts}], "max_tokens": 4}),
    );
    assert_eq!(st, 400, "{v}");
    assert!(t.elapsed() < Duration::from_secs(1));
    let m = v["error"]["message"].as_str().unwrap();
    assert!(
        m.contains("9 images") && m.contains("--max-images-per-request"),
        "{m}"
    );
    // Two 60 KB images pass 100,000 bytes together.
    let big = data_url(&incompressible_png(160, 120), "image/png");
    let pic = json!({"type": "image_url", "image_url": {"url": big}});
    let (st, v) = s.post(
        "/v1/chat/completions",
        &json!({"messages": [{"role": "user", "content": [pic.clone(), pic]}], "max_tokens": 4}),
    );
    assert_eq!(st, 400, "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("--max-total-image-bytes"),
        "{v}"
    );
    assert_eq!(metric(&s, "gta1_vision_duration_seconds_count"), 0.0);
    assert_eq!(metric(&s, "gta1_image_cache_misses_total"), 0.0);
}

/// A PNG of random pixels (incompressible: about 3 bytes a pixel), from the shared noise generator.
fn incompressible_png(w: u32, h: u32) -> Vec<u8> {
    let out = noise_png(w, h, 0x2545_F491);
    assert!(out.len() > 55_000, "{}", out.len());
    out
}

/// A loopback HTTP server for image URLs: `answer(path)` gives the status line + headers + body for each
/// request. Counts the connections it saw.
struct ImageHost {
    base: String,
    connections: std::sync::Arc<std::sync::atomic::AtomicUsize>,
}

impl ImageHost {
    fn start(answer: fn(&str) -> (Duration, Vec<u8>)) -> ImageHost {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let base = format!("http://{}", l.local_addr().unwrap());
        let connections = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let seen = connections.clone();
        std::thread::spawn(move || {
            for c in l.incoming() {
                let Ok(mut c) = c else { continue };
                seen.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                std::thread::spawn(move || {
                    let mut buf = [0u8; 4096];
                    let n = c.read(&mut buf).unwrap_or(0);
                    let req = String::from_utf8_lossy(&buf[..n]).to_string();
                    let path = req.split_whitespace().nth(1).unwrap_or("/").to_string();
                    let (delay, resp) = answer(&path);
                    std::thread::sleep(delay);
                    let _ = c.write_all(&resp);
                });
            }
        });
        ImageHost { base, connections }
    }
}

fn png_response() -> Vec<u8> {
    let body = std::fs::read(common::fixtures().join("image_a.png")).unwrap();
    let mut r = format!(
        "HTTP/1.1 200 OK\r\ncontent-type: image/png\r\ncontent-length: {}\r\nconnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    r.extend(body);
    r
}

fn redirect(to: &str) -> Vec<u8> {
    format!(
        "HTTP/1.1 302 Found\r\nlocation: {to}\r\ncontent-length: 0\r\nconnection: close\r\n\r\n"
    )
    .into_bytes()
}

fn url_request(url: &str) -> serde_json::Value {
    let mut r = gta1_request(url);
    r["max_tokens"] = json!(8);
    r
}

/// Items 6 and 8: every redirect target is judged like the first URL; `file://` and other schemes are a 400
/// (not a panic); three redirects are followed, a fourth is refused.
#[test]
fn redirects_are_checked_hop_by_hop() {
    let host = ImageHost::start(|path| {
        let hop = |n: u32| (Duration::ZERO, redirect(&format!("/hop{n}")));
        match path {
            "/to-file" => (Duration::ZERO, redirect("file:///etc/passwd")),
            "/to-gopher" => (Duration::ZERO, redirect("gopher://example.com/")),
            "/hop1" => hop(2),
            "/hop2" => hop(3),
            "/hop3" => (Duration::ZERO, png_response()),
            "/hop0" => hop(1),
            "/three" => hop(1),
            "/four" => hop(0),
            _ => (
                Duration::ZERO,
                b"HTTP/1.1 404 Not Found\r\ncontent-length: 0\r\n\r\n".to_vec(),
            ),
        }
    });
    let s = Server::start(&["--allow-remote-images", "--allow-private-image-hosts"]);
    for path in ["/to-file", "/to-gopher"] {
        let (st, v) = s.post(
            "/v1/chat/completions",
            &url_request(&format!("{}{path}", host.base)),
        );
        assert_eq!(st, 400, "{path}: {v}");
        assert!(
            v["error"]["message"]
                .as_str()
                .unwrap()
                .contains("only http and https"),
            "{v}"
        );
    }
    let (st, v) = s.post(
        "/v1/chat/completions",
        &url_request(&format!("{}/three", host.base)),
    );
    assert_eq!(st, 200, "{v}");
    let (st, v) = s.post(
        "/v1/chat/completions",
        &url_request(&format!("{}/four", host.base)),
    );
    assert_eq!(st, 400, "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("more than 3"),
        "{v}"
    );
    // Without --allow-private-image-hosts the same loopback host is refused before any connection.
    let strict = Server::start(&["--allow-remote-images"]);
    let before = host.connections.load(std::sync::atomic::Ordering::SeqCst);
    let (st, _) = strict.post(
        "/v1/chat/completions",
        &url_request(&format!("{}/three", host.base)),
    );
    assert_eq!(st, 400);
    assert_eq!(
        host.connections.load(std::sync::atomic::Ordering::SeqCst),
        before
    );
}

/// Item 4: requests are admitted before their images are fetched, so a burst of slow image URLs gets 429s
/// instead of opening a connection each.
#[test]
fn admission_comes_before_fetching() {
    let host = ImageHost::start(|_| (Duration::from_secs(2), png_response()));
    let s = Server::start(&[
        "--allow-remote-images",
        "--allow-private-image-hosts",
        "--max-concurrent-requests",
        "2",
    ]);
    let url = format!("{}/slow.png", host.base);
    let clients: Vec<_> = (0..12)
        .map(|_| {
            let base = s.base.clone();
            let body = url_request(&url);
            std::thread::spawn(move || {
                let t = Instant::now();
                let code = match ureq::post(&format!("{base}/v1/chat/completions")).send_json(body)
                {
                    Ok(r) => r.status(),
                    Err(ureq::Error::Status(c, _)) => c,
                    Err(e) => panic!("{e}"),
                };
                (code, t.elapsed())
            })
        })
        .collect();
    let results: Vec<(u16, Duration)> = clients.into_iter().map(|c| c.join().unwrap()).collect();
    let ok = results.iter().filter(|r| r.0 == 200).count();
    let refused: Vec<_> = results.iter().filter(|r| r.0 == 429).collect();
    assert_eq!(ok + refused.len(), 12, "{results:?}");
    assert!(ok >= 2, "{results:?}");
    assert!(
        refused.iter().all(|r| r.1 < Duration::from_secs(1)),
        "{results:?}"
    );
    assert!(
        host.connections.load(std::sync::atomic::Ordering::SeqCst) <= ok,
        "one fetch per admitted request"
    );
}

/// Item 8: local media: a FIFO inside the allowed folder is refused at once; a missing file and one
/// outside the folder get the same message.
#[test]
fn local_media_is_regular_files_under_the_folder_only() {
    let dir = std::env::temp_dir().join(format!("gta1-media-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("pipe.png");
    let _ = std::fs::remove_file(&fifo);
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    std::fs::copy(common::fixtures().join("image_a.png"), dir.join("a.png")).unwrap();
    let s = Server::start(&[
        "--allowed-local-media-path",
        dir.to_str().unwrap(),
        "--request-timeout",
        "5",
    ]);
    let t = Instant::now();
    let (st, v) = s.post("/v1/chat/completions", &url_request(fifo.to_str().unwrap()));
    assert_eq!(st, 400, "{v}");
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("not a regular file"),
        "{v}"
    );
    let message = |path: &str| {
        let (st, v) = s.post("/v1/chat/completions", &url_request(path));
        assert_eq!(st, 400, "{v}");
        v["error"]["message"]
            .as_str()
            .unwrap()
            .replace(path, "PATH")
    };
    let missing = dir.join("missing.png");
    assert_eq!(message("/etc/hostname"), message(missing.to_str().unwrap()));
    let ok = dir.join("a.png");
    assert_eq!(
        s.post("/v1/chat/completions", &url_request(ok.to_str().unwrap()))
            .0,
        200
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// 64 mixed requests at once (chat, ground, streams), each with a 200 KB screenshot; their statuses.
fn burst(s: &Server, shot: &str) -> Vec<u16> {
    let ground = json!({"image": shot, "instructions": ["Save", "Open"]});
    let clients: Vec<_> = (0..64)
        .map(|i| {
            let base = s.base.clone();
            let ground = ground.clone();
            let shot = shot.to_string();
            std::thread::spawn(move || {
                let (path, body) = match i % 3 {
                    0 => ("/v1/chat/completions", gta1_request(&shot)),
                    1 => ("/v1/ground", ground),
                    _ => {
                        let mut r = gta1_request(&shot);
                        r["stream"] = json!(true);
                        ("/v1/chat/completions", r)
                    }
                };
                match ureq::post(&format!("{base}{path}")).send_json(body) {
                    Ok(r) => {
                        let status = r.status();
                        let _ = r.into_string();
                        status
                    }
                    Err(ureq::Error::Status(c, _)) => c,
                    Err(e) => panic!("{e}"),
                }
            })
        })
        .collect();
    clients.into_iter().map(|c| c.join().unwrap()).collect()
}

/// Waits for every gauge of work and connections to come back to 0 (the /metrics request itself holds one
/// connection).
fn wait_until_idle(s: &Server) {
    let t = Instant::now();
    loop {
        let busy: f64 = [
            "gta1_admitted_requests",
            "gta1_in_flight",
            "gta1_queue_size",
        ]
        .iter()
        .map(|m| metric(s, m))
        .sum();
        if busy == 0.0 && metric(s, "gta1_open_connections") <= 1.0 {
            // Quiet for a second: the server hands free memory back (`release_memory_when_quiet`).
            std::thread::sleep(Duration::from_millis(3000));
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "gauges did not return to 0"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// After everything above, bursts of mixed requests: only 200 and 429, every gauge back to 0, and memory
/// back within 10 % of idle (taken after three bursts have sized thread stacks, the allocator heap and caches)
/// once five more bursts (320 requests of 270 KB, every body read) are over and the server has handed free
/// memory back. `MALLOC_ARENA_MAX=2` in the environment must not undo the server's one-heap policy
/// (`memory::one_heap_for_all_threads`: with two arenas and freed memory kept, this failed 1 run in 4).
#[test]
fn a_burst_leaves_nothing_behind() {
    let _one = heavy();
    let s = Server::start_with_env(
        "tiny-scripted",
        &["--max-concurrent-requests", "4"],
        &[("MALLOC_ARENA_MAX", "2")],
    );
    let shot = data_url(&incompressible_png(256, 256), "image/png");
    let check = |codes: &[u16]| {
        assert!(codes.iter().all(|&c| c == 200 || c == 429), "{codes:?}");
        assert!(codes.contains(&200) && codes.contains(&429), "{codes:?}");
    };
    for _ in 0..3 {
        check(&burst(&s, &shot));
        wait_until_idle(&s);
    }
    let idle = rss_kib(&s);
    for _ in 0..5 {
        check(&burst(&s, &shot));
    }
    wait_until_idle(&s);
    let after = rss_kib(&s);
    assert!(
        after as f64 <= idle as f64 * 1.10,
        "RSS {after} KiB after the bursts vs {idle} KiB idle"
    );
}

/// Item 4: a 504 frees the worker: the timed-out job stops at its next layer or token, so the next request
/// starts at once (the layer-level stop is tested in `tests/pipeline.rs`).
#[test]
fn a_timed_out_request_frees_the_worker() {
    let _one = heavy();
    let s = Server::start_model(
        "tiny-f32",
        &["--max-new-tokens-limit", "4000", "--request-timeout", "1"],
    );
    // Eight choices of 3,900 tokens: several seconds of work.
    let mut r = gta1_request(&image_a());
    r["n"] = json!(8);
    r["max_tokens"] = json!(3900);
    r["ignore_eos"] = json!(true);
    let (st, v) = s.post("/v1/chat/completions", &r);
    assert_eq!(st, 504, "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("--request-timeout"),
        "{v}"
    );
    let t = Instant::now();
    let (st, v) = chat(&s, 2);
    assert_eq!(st, 200, "{v}");
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    assert!(metric(&s, "gta1_generated_tokens_sum") < 8.0 * 3900.0);
}
