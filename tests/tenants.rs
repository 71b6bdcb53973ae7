//! Who can learn what through the caches (docs/security.md), and the request limits that keep one client from
//! holding the model worker: cache domains by API key, `cache_salt` and `x-session-id`; the prefix-length
//! extraction that the domains stop; `stop` limits; text far over the context; a repeated session header;
//! the loopback default of `gta1 serve`.

mod common;

use common::server::*;
use common::*;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

/// A POST with headers; (status, `x-cache` as (images_cached, images_encoded, prefix_tokens), body).
fn post(
    s: &Server,
    path: &str,
    body: &Value,
    headers: &[(&str, &str)],
) -> (u16, Option<(u64, u64, u64)>, Value) {
    let mut req = ureq::post(&s.url(path)).set("content-type", "application/json");
    for (k, v) in headers {
        req = req.set(k, v);
    }
    let resp = match req.send_string(&body.to_string()) {
        Ok(r) => r,
        Err(ureq::Error::Status(_, r)) => r,
        Err(e) => panic!("{path}: {e}"),
    };
    let cache = resp.header("x-cache").map(x_cache);
    let status = resp.status();
    let text = resp.into_string().unwrap();
    (
        status,
        cache,
        serde_json::from_str(&text).unwrap_or(Value::Null),
    )
}

fn ground_body(shot: &str, instruction: &str) -> Value {
    json!({"image": shot, "instruction": instruction})
}

/// Within one domain a screenshot is encoded once and its prefix reused; across API keys, salts and
/// sessions nothing is reused, and the request's own `x-cache` says so.
#[test]
fn caches_are_isolated_by_key_salt_and_session() {
    let s = Server::start_with_env("tiny-scripted", &[], &[("GTA1_API_KEY", "key-a,key-b")]);
    let shot = data_url(&noise_png(224, 140, 41), "image/png");
    let a = ("authorization", "Bearer key-a");
    let b = ("authorization", "Bearer key-b");
    let sess = |id: &'static str| ("x-session-id", id);
    // Tenant A, session 1: encoded, then reused by its second instruction.
    let (st, c, _) = post(
        &s,
        "/v1/ground",
        &ground_body(&shot, "Save"),
        &[a, sess("s1")],
    );
    assert_eq!((st, c.unwrap().1), (200, 1));
    let (_, c, _) = post(
        &s,
        "/v1/ground",
        &ground_body(&shot, "Open"),
        &[a, sess("s1")],
    );
    let (cached, encoded, prefix) = c.unwrap();
    assert_eq!(
        (cached, encoded),
        (1, 0),
        "the same session reuses its screenshot"
    );
    assert!(prefix > 50, "the same session reuses its prefix: {prefix}");
    // Each other domain encodes it again and reuses no prefix token.
    for (what, headers, body) in [
        (
            "another key",
            vec![b, sess("s1")],
            ground_body(&shot, "Open"),
        ),
        (
            "another session",
            vec![a, sess("s2")],
            ground_body(&shot, "Open"),
        ),
        ("no session", vec![a], ground_body(&shot, "Open")),
        ("a salt", vec![a, sess("s1")], {
            let mut v = ground_body(&shot, "Open");
            v["cache_salt"] = json!("tenant-42");
            v
        }),
    ] {
        let (st, c, body) = post(&s, "/v1/ground", &body, &headers);
        assert_eq!(st, 200, "{what}: {body}");
        assert_eq!(c.unwrap(), (0, 1, 0), "{what}");
    }
    // The salted domain is a domain of its own: its second request reuses its first.
    let mut salted = ground_body(&shot, "Open");
    salted["cache_salt"] = json!("tenant-42");
    let (_, c, _) = post(&s, "/v1/ground", &salted, &[a, sess("s1")]);
    assert_eq!(c.unwrap().0, 1);
    // Chat completions follow the same domains.
    let chat = gta1_request(&shot);
    let (st, c, _) = post(&s, "/v1/chat/completions", &chat, &[a, sess("chat")]);
    assert_eq!((st, c.unwrap().1), (200, 1));
    let (_, c, _) = post(&s, "/v1/chat/completions", &chat, &[a, sess("chat")]);
    assert_eq!(
        c.unwrap().1,
        0,
        "the same session's repeat is served from its caches"
    );
    let (_, c, _) = post(&s, "/v1/chat/completions", &chat, &[b, sess("chat")]);
    assert_eq!(c.unwrap(), (0, 1, 0), "another key sees nothing");
    // Without a session, a request still reuses its own work: a second instruction of one /v1/ground.
    let two = json!({"image": shot, "instructions": ["Save", "Open"]});
    let (_, c, _) = post(&s, "/v1/ground", &two, &[b]);
    let (cached, encoded, _) = c.unwrap();
    assert_eq!((cached, encoded), (1, 1));
    // A bad salt is a 400 naming the field.
    let mut bad = ground_body(&shot, "Open");
    bad["cache_salt"] = json!("");
    let (st, _, body) = post(&s, "/v1/ground", &bad, &[a]);
    assert_eq!(st, 400);
    assert_eq!(body["error"]["param"], "cache_salt", "{body}");
}

/// The red team's extraction: a victim's instruction holds a secret digit; an attacker sends the same
/// screenshot with each possible digit and reads `prefix_tokens` (the reused prefix is one token longer for
/// the right digit). With shared caches (`--cache-scope shared`, no keys) the right digit stands out, which
/// shows the probe works; across keys, salts and sessions every guess looks the same.
#[test]
fn the_prefix_length_channel_tells_nothing_across_domains() {
    let secret = 7;
    let instruction = |d: u32| format!("the field that holds the one-time code 83{d}");
    let shot = data_url(&noise_png(224, 140, 43), "image/png");
    // The victim sends its instruction in its domain, the attacker each guess in its own; the reused prefix
    // length of each guess.
    let probe = |s: &Server,
                 victim: &[(&str, &str)],
                 victim_salt: Option<&str>,
                 attacker: &[(&str, &str)],
                 attacker_salt: Option<&str>| {
        let salted = |mut v: Value, salt: Option<&str>| {
            if let Some(salt) = salt {
                v["cache_salt"] = json!(salt);
            }
            v
        };
        let v = salted(ground_body(&shot, &instruction(secret)), victim_salt);
        assert_eq!(post(s, "/v1/ground", &v, victim).0, 200);
        (0..10)
            .map(|d| {
                let g = salted(ground_body(&shot, &instruction(d)), attacker_salt);
                let (st, c, body) = post(s, "/v1/ground", &g, attacker);
                assert_eq!(st, 200, "{body}");
                c.unwrap().2
            })
            .collect::<Vec<u64>>()
    };
    let shared = Server::start(&["--cache-scope", "shared"]);
    let seen = probe(&shared, &[], None, &[], None);
    let best = *seen.iter().max().unwrap();
    assert_eq!(
        seen.iter().position(|&p| p == best),
        Some(secret as usize),
        "{seen:?}"
    );
    assert!(seen.iter().filter(|&&p| p == best).count() == 1, "{seen:?}");
    drop(shared);

    let s = Server::start_with_env("tiny-scripted", &[], &[("GTA1_API_KEY", "victim,attacker")]);
    let (v, a) = ("Bearer victim", "Bearer attacker");
    // Each case has a victim session of its own, so that no earlier case's entries are in play.
    /// (what, the victim's headers and salt, the attacker's headers and salt).
    type Side<'a> = (Vec<(&'a str, &'a str)>, Option<&'a str>);
    let cases: [(&str, Side, Side); 4] = [
        (
            "another key",
            (vec![("authorization", v), ("x-session-id", "v1")], None),
            (vec![("authorization", a), ("x-session-id", "v1")], None),
        ),
        (
            "another session",
            (vec![("authorization", v), ("x-session-id", "v2")], None),
            (vec![("authorization", v), ("x-session-id", "a2")], None),
        ),
        (
            "no session",
            (vec![("authorization", v), ("x-session-id", "v3")], None),
            (vec![("authorization", v)], None),
        ),
        (
            "another salt",
            (
                vec![("authorization", v), ("x-session-id", "v4")],
                Some("victim-salt"),
            ),
            (
                vec![("authorization", v), ("x-session-id", "v4")],
                Some("attacker-salt"),
            ),
        ),
    ];
    for (what, (victim, victim_salt), (attacker, attacker_salt)) in cases {
        let seen = probe(&s, &victim, victim_salt, &attacker, attacker_salt);
        let like_secret = seen.iter().filter(|&&p| p == seen[secret as usize]).count();
        assert!(
            like_secret > 1,
            "{what}: the secret digit stands out: {seen:?}"
        );
        if what != "no session" {
            // The attacker's own guesses fill its own domain: every guess after the first reuses the same
            // prefix (the screenshot and the text before the digit), whatever the victim sent.
            assert!(seen[1..].iter().all(|&p| p == seen[1]), "{what}: {seen:?}");
        } else {
            // Without a session nothing is reused at all.
            assert!(seen.iter().all(|&p| p == 0), "{what}: {seen:?}");
        }
    }
}

/// `stop` is bounded (16 strings of at most 256 bytes): a million of them is a 400, answered at once.
#[test]
fn stop_strings_are_bounded() {
    let s = Server::start(&[]);
    let shot = image_a();
    let with_stop = |stop: Value| {
        let mut r = gta1_request(&shot);
        r["stop"] = stop;
        r
    };
    let (st, _, body) = post(
        &s,
        "/v1/chat/completions",
        &with_stop(json!(vec!["x"; 16])),
        &[],
    );
    assert_eq!(st, 200, "{body}");
    let (st, _, body) = post(
        &s,
        "/v1/chat/completions",
        &with_stop(json!(vec!["x"; 17])),
        &[],
    );
    assert_eq!(st, 400);
    assert_eq!(body["error"]["param"], "stop");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("at most 16"),
        "{body}"
    );
    let (st, _, _) = post(
        &s,
        "/v1/chat/completions",
        &with_stop(json!("y".repeat(257))),
        &[],
    );
    assert_eq!(st, 400);
    let t = std::time::Instant::now();
    let many: Vec<String> = (0..1_000_000).map(|i| format!("{i:x}")).collect();
    let (st, _, _) = post(&s, "/v1/chat/completions", &with_stop(json!(many)), &[]);
    assert_eq!(st, 400);
    assert!(
        t.elapsed() < std::time::Duration::from_secs(10),
        "{:?}",
        t.elapsed()
    );
}

/// A text that cannot fit the context whatever its tokens is a 400 that says so, before it is tokenised (it
/// was a 500 blaming the checkpoint's tokenizer).
#[test]
fn text_far_over_the_context_is_a_400() {
    let s = Server::start(&["--max-body-bytes", "40000000"]);
    let mut r = gta1_request(&image_a());
    r["messages"][1]["content"][0]["text"] = json!("lorem ipsum ".repeat((30 << 20) / 12));
    let (st, _, body) = post(&s, "/v1/chat/completions", &r, &[]);
    assert_eq!(st, 400, "{body}");
    let m = body["error"]["message"].as_str().unwrap();
    assert!(
        m.contains("context length") && m.contains("shorten the text"),
        "{m}"
    );
}

/// One `x-session-id`: two are a 400 (only the first was checked and echoed).
#[test]
fn a_repeated_session_header_is_a_400() {
    let s = Server::start(&[]);
    let (st, _, body) = post(
        &s,
        "/v1/ground",
        &ground_body(&image_a(), "Save"),
        &[("x-session-id", "one"), ("x-session-id", "two")],
    );
    assert_eq!(st, 400, "{body}");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("more than once"),
        "{body}"
    );
}

/// Started as the README says, without `--host`, `gta1 serve` listens on loopback only; told to listen on
/// every interface without a key, it warns in one line.
#[test]
fn serve_listens_on_loopback_unless_told_and_warns_without_a_key() {
    let start = |extra: &[&str]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gta1"))
            .args(["serve", "--port", "0", "--profile", "gta1-7b"])
            .arg("--model")
            .arg(fixtures().join("tiny-scripted"))
            .args(extra)
            .env_remove("GTA1_HOST")
            .env_remove("GTA1_API_KEY")
            .env("RUST_LOG", "warn")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut before = Vec::new();
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let url = loop {
            let line = lines.next().expect("exited before listening").unwrap();
            if let Some(u) = line.strip_prefix("gta1 listening on ") {
                break u.trim().to_string();
            }
            before.push(line);
        };
        let _ = child.kill();
        let _ = child.wait();
        (url, before.join("\n"))
    };
    let (url, log) = start(&[]);
    assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    assert!(!log.contains("without an API key"), "{log}");
    let (url, log) = start(&["--host", "0.0.0.0"]);
    assert!(url.starts_with("http://0.0.0.0:"), "{url}");
    assert!(log.contains("without an API key"), "{log}");
    let (_, log) = start(&["--host", "0.0.0.0", "--api-key", "k"]);
    assert!(!log.contains("without an API key"), "{log}");
}

/// A remote image that drips a byte at a time cannot hold the server: the request ends at its deadline
/// (504) and the process stops within --drain-delay + --request-timeout + 5 s of a SIGTERM, however long the
/// image server keeps sending.
#[test]
fn a_dripping_remote_image_cannot_hold_the_server_or_its_shutdown() {
    use std::io::{Read, Write};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let image_url = format!("http://{}/shot.png", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(mut c) = conn else { continue };
            std::thread::spawn(move || {
                let mut req = [0u8; 2048];
                let _ = c.read(&mut req);
                let _ = c.write_all(
                    b"HTTP/1.1 200 OK\r\ncontent-type: image/png\r\ncontent-length: 10000000\r\n\r\n",
                );
                for _ in 0..100_000 {
                    if c.write_all(b"x").is_err() {
                        return;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
            });
        }
    });
    let mut s = Server::start(&[
        "--allow-remote-images",
        "--allow-private-image-hosts",
        "--request-timeout",
        "3",
    ]);
    let url = s.url("/v1/ground");
    let body = json!({"image": image_url, "instruction": "Save"}).to_string();
    let t = std::time::Instant::now();
    let request = std::thread::spawn(move || {
        match ureq::post(&url)
            .set("content-type", "application/json")
            .send_string(&body)
        {
            Ok(r) => r.status(),
            Err(ureq::Error::Status(c, _)) => c,
            Err(_) => 0,
        }
    });
    std::thread::sleep(std::time::Duration::from_millis(500));
    // SAFETY: a signal to our own child.
    assert_eq!(unsafe { libc::kill(s.child.id() as i32, libc::SIGTERM) }, 0);
    let status = loop {
        if let Some(st) = s.child.try_wait().unwrap() {
            break st;
        }
        assert!(
            t.elapsed() < std::time::Duration::from_secs(3 + 5 + 2),
            "still running {:?} after the SIGTERM",
            t.elapsed()
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    let code = request.join().unwrap();
    assert!(matches!(code, 504 | 0), "{code}");
    eprintln!(
        "stopped {:.1?} after the request began (its image still dripping)",
        t.elapsed()
    );
}
