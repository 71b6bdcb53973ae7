//! `gta1 ground --model owner/name` through the hub client, end to end: a fake hub on loopback serves the
//! tiny scripted checkpoint (`HF_ENDPOINT`), the CLI downloads it into `HF_HOME` in the standard cache layout
//! and grounds; then, with the hub gone, the cached snapshot is used offline.

mod common;

use common::*;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

const COMMIT: &str = "89abcdef0123456789abcdef0123456789abcdef";

fn sha256(b: &[u8]) -> String {
    use sha2::Digest;
    format!("{:x}", sha2::Sha256::digest(b))
}

/// Serves `dir`'s files as hub repository `o/tiny` at COMMIT (each file's sha256 as its etag, as LFS files
/// have); returns the endpoint and a counter of requests.
fn fake_hub(dir: &Path) -> (String, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
    let open = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    fake_hub_gated(dir, open)
}

/// [`fake_hub`] whose listing waits until `gate` is set: a download that takes as long as a test needs.
fn fake_hub_gated(
    dir: &Path,
    gate: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> (String, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
    let files = repo_files(dir);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("http://{}", listener.local_addr().unwrap());
    let count = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let seen = count.clone();
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(mut conn) = conn else { continue };
            seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let req = read_head(&mut conn).unwrap_or_default();
            let line = String::from_utf8_lossy(&req).to_string();
            let path = line.split(' ').nth(1).unwrap_or("/").to_string();
            let (head, body) = if path.starts_with("/api/models/o/tiny/revision/main") {
                while !gate.load(std::sync::atomic::Ordering::Acquire) {
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                let siblings: Vec<serde_json::Value> = files
                    .iter()
                    .map(|(n, _)| serde_json::json!({ "rfilename": n }))
                    .collect();
                let body = serde_json::json!({"sha": COMMIT, "siblings": siblings}).to_string();
                ("HTTP/1.1 200 OK\r\n".to_string(), body.into_bytes())
            } else if let Some((_, data)) = files
                .iter()
                .find(|(n, _)| path == format!("/o/tiny/resolve/{COMMIT}/{n}"))
            {
                (
                    format!("HTTP/1.1 200 OK\r\nx-linked-etag: \"{}\"\r\n", sha256(data)),
                    data.clone(),
                )
            } else {
                ("HTTP/1.1 404 Not Found\r\n".to_string(), vec![])
            };
            let _ = conn.write_all(
                format!(
                    "{head}content-length: {}\r\nconnection: close\r\n\r\n",
                    body.len()
                )
                .as_bytes(),
            );
            let _ = conn.write_all(&body);
        }
    });
    (endpoint, count)
}

/// The files of a checkpoint folder, by name: what the fake hubs serve.
fn repo_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().into_string().unwrap(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// `gta1 ground --model o/tiny` on image_a from the hub at `endpoint` into `home` (no token).
fn ground_command(endpoint: &str, home: &Path, instruction: &str) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_gta1"));
    cmd.args(["ground", "--model", "o/tiny", "--profile", "gta1-7b"])
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .arg(instruction)
        .env("HF_ENDPOINT", endpoint)
        .env("HF_HOME", home)
        .env_remove("HF_TOKEN");
    cmd
}

fn ground(endpoint: &str, home: &Path) -> std::process::Output {
    ground_command(endpoint, home, "click the save button")
        .args(["--max-new-tokens", "8"])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

#[test]
fn a_hub_id_downloads_into_the_standard_cache_and_works_offline_after() {
    let home = std::env::temp_dir().join(format!("gta1-hub-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    let model = fixtures().join("tiny-scripted");
    let (endpoint, requests) = fake_hub(&model);
    let o = ground(&endpoint, &home);
    let code = o.status.code();
    assert!(
        matches!(code, Some(0) | Some(3)),
        "exit {code:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let online = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(requests.load(std::sync::atomic::Ordering::Relaxed) > 3);
    let repo = home.join("hub/models--o--tiny");
    let snap = repo.join("snapshots").join(COMMIT);
    assert_eq!(
        std::fs::read_to_string(repo.join("refs/main")).unwrap(),
        COMMIT
    );
    for name in [
        "config.json",
        "model.safetensors",
        "tokenizer.json",
        "chat_template.jinja",
    ] {
        let data = std::fs::read(model.join(name)).unwrap();
        assert_eq!(
            std::fs::read_link(snap.join(name)).unwrap(),
            Path::new("../../blobs").join(sha256(&data)),
            "{name}"
        );
        assert_eq!(std::fs::read(snap.join(name)).unwrap(), data, "{name}");
    }
    // Nothing else in HF_HOME but the hub cache, and no partial file.
    let entries: Vec<_> = std::fs::read_dir(repo.join("blobs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(entries.iter().all(|n| !n.ends_with(".part")), "{entries:?}");
    // The hub gone: the cached snapshot answers the same.
    let o = ground("http://127.0.0.1:9", &home);
    assert!(
        matches!(o.status.code(), Some(0) | Some(3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The same answer (the line ends with the call's time, which varies).
    let answer = |s: &str| s.split(';').next().unwrap_or_default().to_string();
    assert_eq!(answer(&String::from_utf8_lossy(&o.stdout)), answer(&online));
    // Offline with an empty cache: exit 2 and how to pass a folder instead.
    let empty = home.join("empty");
    let o = ground("http://127.0.0.1:9", &empty);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--model /path/to/checkpoint"), "{e}");
    let _ = std::fs::remove_dir_all(&home);
}

/// A hub that stalls in each way it can (never answering, dripping its headers, dripping a body), for the
/// listing and for a file: the CLI exits 2 within 45 s with `GTA1_HUB_TIMEOUT=3` (the bound), and
/// within 90 s with the defaults, leaving no partial file in the cache.
#[test]
fn every_hub_stall_ends_the_cli_in_bounded_time() {
    #[derive(Clone, Copy, Debug)]
    enum Stall {
        Silent,
        HeaderDrip,
        BodyDrip,
    }
    let stalled = |stall: Stall, on_listing: bool| {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let endpoint = format!("http://{}", listener.local_addr().unwrap());
        std::thread::spawn(move || {
            for conn in listener.incoming() {
                let Ok(mut conn) = conn else { continue };
                std::thread::spawn(move || {
                    let Some(req) = read_head(&mut conn) else {
                        return;
                    };
                    let listing = String::from_utf8_lossy(&req).contains("/api/models/");
                    if listing && !on_listing {
                        let body = serde_json::json!({"sha": COMMIT, "siblings": [{"rfilename": "config.json"}, {"rfilename": "model.safetensors"}]}).to_string();
                        let _ = conn.write_all(
                            format!("HTTP/1.1 200 OK\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}", body.len())
                                .as_bytes(),
                        );
                        return;
                    }
                    let drip = |conn: &mut std::net::TcpStream, bytes: &[u8]| {
                        for b in bytes.iter().chain(std::iter::repeat(&b'x')) {
                            if conn.write_all(&[*b]).is_err() {
                                return;
                            }
                            std::thread::sleep(Duration::from_millis(500));
                        }
                    };
                    match stall {
                        Stall::Silent => std::thread::sleep(Duration::from_secs(120)),
                        Stall::HeaderDrip => drip(&mut conn, b"HTTP/1.1 200 OK\r\n"),
                        Stall::BodyDrip => {
                            let _ = conn.write_all(
                                b"HTTP/1.1 200 OK\r\ncontent-length: 100000\r\netag: \"e1\"\r\n\r\n",
                            );
                            drip(&mut conn, b"{");
                        }
                    }
                });
            }
        });
        endpoint
    };
    let mut cases = vec![];
    for (timeout, bound) in [(Some("3"), 45), (None, 90)] {
        for stall in [Stall::Silent, Stall::HeaderDrip, Stall::BodyDrip] {
            for on_listing in [true, false] {
                // The defaults are timed on the file requests alone (the listing's stall is the same).
                if timeout.is_some() || !on_listing {
                    cases.push((timeout, bound, stall, on_listing));
                }
            }
        }
    }
    // In parallel: the default deadlines take a minute each.
    std::thread::scope(|scope| {
        for (timeout, bound, stall, on_listing) in cases {
            let stalled = &stalled;
            scope.spawn(move || {
                let home = std::env::temp_dir().join(format!(
                    "gta1-hub-stall-{}-{stall:?}-{on_listing}-{}",
                    std::process::id(),
                    timeout.is_some()
                ));
                let _ = std::fs::remove_dir_all(&home);
                let endpoint = stalled(stall, on_listing);
                let mut cmd = ground_command(&endpoint, &home, "click");
                cmd.env_remove("GTA1_HUB_TIMEOUT").env("RUST_LOG", "warn");
                if let Some(t) = timeout {
                    cmd.env("GTA1_HUB_TIMEOUT", t);
                }
                let start = std::time::Instant::now();
                let out = cmd.output().unwrap();
                let took = start.elapsed();
                let what = format!(
                    "{stall:?} on {} (GTA1_HUB_TIMEOUT {timeout:?})",
                    if on_listing { "the listing" } else { "a file" }
                );
                assert_eq!(
                    out.status.code(),
                    Some(2),
                    "{what}: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
                assert!(took < Duration::from_secs(bound), "{what}: took {took:?}");
                eprintln!("{what}: exit 2 after {took:.1?}");
                let leftovers: Vec<_> = walk(&home)
                    .into_iter()
                    .filter(|p| p.ends_with(".part"))
                    .collect();
                assert!(leftovers.is_empty(), "{what}: {leftovers:?}");
                let _ = std::fs::remove_dir_all(&home);
            });
        }
    });
}

/// While the model downloads and loads, `gta1 serve` already answers: `/live` 200 (a liveness probe never
/// kills a loading pod), `/health` 503 (not ready), the API 503 with `Retry-After`; once loaded, `/health` is
/// 200. A SIGTERM while loading stops the server at once.
#[test]
fn the_server_answers_probes_while_the_model_loads() {
    let gate = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (endpoint, _) = fake_hub_gated(&fixtures().join("tiny-scripted"), gate.clone());
    let home = std::env::temp_dir().join(format!("gta1-hub-loading-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    let start_server = || {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_gta1"));
        cmd.args(["serve", "--host", "127.0.0.1", "--port", "0"])
            .args(["--model", "o/tiny", "--profile", "gta1-7b"])
            .env("HF_ENDPOINT", &endpoint)
            .env("HF_HOME", &home)
            .env_remove("HF_TOKEN");
        common::server::spawn_listening(cmd)
    };
    let status = |url: String| match ureq::get(&url).call() {
        Ok(r) => (r.status(), r.header("retry-after").map(String::from)),
        Err(ureq::Error::Status(c, r)) => (c, r.header("retry-after").map(String::from)),
        Err(e) => panic!("{url}: {e}"),
    };
    let (mut child, base) = start_server();
    for _ in 0..3 {
        assert_eq!(status(format!("{base}/live")).0, 200);
        assert_eq!(status(format!("{base}/health")).0, 503);
        let (code, retry) = status(format!("{base}/v1/models"));
        assert_eq!((code, retry.as_deref()), (503, Some("5")));
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    // SIGTERM while loading: gone at once, without waiting for the download.
    // SAFETY: a signal to our own child.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let t = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            t.elapsed() < std::time::Duration::from_secs(5),
            "still running"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // Again, and this time the download completes: ready.
    let (mut child, base) = start_server();
    assert_eq!(status(format!("{base}/health")).0, 503);
    gate.store(true, std::sync::atomic::Ordering::Release);
    let t = std::time::Instant::now();
    while status(format!("{base}/health")).0 != 200 {
        assert!(
            t.elapsed() < std::time::Duration::from_secs(60),
            "never ready"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert_eq!(status(format!("{base}/live")).0, 200);
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&home);
}

/// A request's line and headers, up to the blank line; `None` when the client left before it.
fn read_head(conn: &mut std::net::TcpStream) -> Option<Vec<u8>> {
    let mut req = Vec::new();
    let mut b = [0u8; 1];
    while !req.ends_with(b"\r\n\r\n") {
        if conn.read(&mut b).unwrap_or(0) == 0 {
            return None;
        }
        req.push(b[0]);
    }
    Some(req)
}

fn walk(d: &Path) -> Vec<String> {
    let mut out = vec![];
    for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
        out.push(e.path().display().to_string());
        if e.file_type().unwrap().is_dir() {
            out.extend(walk(&e.path()));
        }
    }
    out
}

/// Serves `dir` as `o/tiny` like [`fake_hub`], but drips `model.safetensors` a byte every 50 ms: a download
/// that is in progress for as long as a test needs.
fn dripping_hub(dir: &Path) -> String {
    let files = repo_files(dir);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("http://{}", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(mut conn) = conn else { continue };
            let files = files.clone();
            std::thread::spawn(move || {
                let Some(req) = read_head(&mut conn) else {
                    return;
                };
                let line = String::from_utf8_lossy(&req).to_string();
                let path = line.split(' ').nth(1).unwrap_or("/").to_string();
                if path.starts_with("/api/models/o/tiny/revision/main") {
                    let siblings: Vec<_> = files
                        .iter()
                        .map(|(n, _)| serde_json::json!({ "rfilename": n }))
                        .collect();
                    let body = serde_json::json!({"sha": COMMIT, "siblings": siblings}).to_string();
                    let _ = conn.write_all(
                        format!("HTTP/1.1 200 OK\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}", body.len())
                            .as_bytes(),
                    );
                    return;
                }
                let Some((name, data)) = files
                    .iter()
                    .find(|(n, _)| path == format!("/o/tiny/resolve/{COMMIT}/{n}"))
                else {
                    let _ = conn.write_all(b"HTTP/1.1 404 Not Found\r\ncontent-length: 0\r\n\r\n");
                    return;
                };
                let _ = conn.write_all(
                    format!(
                        "HTTP/1.1 200 OK\r\nx-linked-etag: \"{}\"\r\ncontent-length: {}\r\nconnection: close\r\n\r\n",
                        sha256(data),
                        data.len()
                    )
                    .as_bytes(),
                );
                if name != "model.safetensors" {
                    let _ = conn.write_all(data);
                    return;
                }
                for b in data {
                    if conn.write_all(&[*b]).is_err() {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
            });
        }
    });
    endpoint
}

/// A SIGTERM while the weights download leaves no partial file, and the next start downloads again; as PID 1
/// of a PID namespace (as in a container) when this runs as root with `unshare`, where the pid and the
/// download counter repeat from one start to the next. A partial file that a killed process left long ago is
/// removed when a download starts beside it.
#[test]
fn a_stop_during_the_download_leaves_no_partial_file() {
    let endpoint = dripping_hub(&fixtures().join("tiny-scripted"));
    let home = std::env::temp_dir().join(format!("gta1-hub-partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    let blobs = home.join("hub/models--o--tiny/blobs");
    let as_pid1 = unsafe { libc::geteuid() } == 0
        && Command::new("unshare")
            .args(["--pid", "--fork", "--mount-proc", "true"])
            .status()
            .is_ok_and(|s| s.success());
    let partials = || -> Vec<String> {
        walk(&home)
            .into_iter()
            .filter(|p| p.ends_with(".part"))
            .collect()
    };
    for round in 0..3 {
        let mut cmd = if as_pid1 {
            let mut c = Command::new("unshare");
            c.args(["--pid", "--fork", "--mount-proc", "--kill-child"])
                .arg(env!("CARGO_BIN_EXE_gta1"));
            c
        } else {
            Command::new(env!("CARGO_BIN_EXE_gta1"))
        };
        cmd.args(["serve", "--host", "127.0.0.1", "--port", "0"])
            .args(["--model", "o/tiny", "--profile", "gta1-7b"])
            .env("HF_ENDPOINT", &endpoint)
            .env("HF_HOME", &home)
            .env_remove("HF_TOKEN");
        if round == 1 {
            // What a process killed long ago left: the old naming, and an old time.
            std::fs::create_dir_all(&blobs).unwrap();
            let stale = blobs.join(".model.safetensors.1.0.part");
            std::fs::write(&stale, b"partial").unwrap();
            let old = std::fs::File::options().write(true).open(&stale).unwrap();
            old.set_modified(std::time::SystemTime::now() - Duration::from_secs(3600))
                .unwrap();
        }
        // stderr to a file, shown if the round fails.
        let log = home.with_extension(format!("round{round}.log"));
        cmd.env("RUST_LOG", "info")
            .stderr(std::fs::File::create(&log).unwrap());
        let mut child = cmd.spawn().unwrap();
        let said = || std::fs::read_to_string(&log).unwrap_or_default();
        let t = std::time::Instant::now();
        // The download is under way: one partial file of this process.
        loop {
            let p = partials();
            if p.len() == 1 && !p[0].ends_with(".1.0.part") {
                break;
            }
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "round {round}: no download started: {p:?}\n{}",
                said()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        // The server itself: PID 1 of the namespace is unshare's child.
        let pid = if as_pid1 {
            let t = std::time::Instant::now();
            loop {
                let kids = std::fs::read_to_string(format!(
                    "/proc/{}/task/{}/children",
                    child.id(),
                    child.id()
                ))
                .unwrap_or_default();
                if let Some(k) = kids.split_whitespace().next() {
                    break k.parse::<i32>().unwrap();
                }
                assert!(t.elapsed() < Duration::from_secs(5));
                std::thread::sleep(Duration::from_millis(10));
            }
        } else {
            child.id() as i32
        };
        // SAFETY: a signal to our own (grand)child.
        assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
        let t = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(
                t.elapsed() < Duration::from_secs(10),
                "round {round}: still running"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        assert!(status.success(), "round {round}: {status:?}\n{}", said());
        let _ = std::fs::remove_file(&log);
        assert_eq!(
            partials(),
            Vec::<String>::new(),
            "round {round} (PID 1: {as_pid1})"
        );
    }
    eprintln!("three stops during the download, as PID 1 of a PID namespace: {as_pid1}");
    if std::env::var_os("GTA1_REQUIRE_PID_NAMESPACE").is_some() {
        assert!(
            as_pid1,
            "GTA1_REQUIRE_PID_NAMESPACE is set but unshare --pid did not run"
        );
    }
    let _ = std::fs::remove_dir_all(&home);
}

/// Without a terminal (here stderr is a pipe, as under Docker, Kubernetes or nohup) a weights download logs
/// its progress every few seconds: bytes, the share done, the rate and the time left.
#[test]
fn a_download_without_a_terminal_logs_its_progress() {
    let endpoint = dripping_hub(&fixtures().join("tiny-scripted"));
    let home = std::env::temp_dir().join(format!("gta1-hub-progress-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    let mut child = ground_command(&endpoint, &home, "click")
        .env_remove("RUST_LOG")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(child.stderr.take().unwrap()));
    let t = std::time::Instant::now();
    let line = loop {
        let line = lines
            .next()
            .expect("gta1 ended without a progress line")
            .unwrap();
        if line.contains("downloading model.safetensors") {
            break line;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "no progress line");
    };
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        t.elapsed() >= Duration::from_secs(4),
        "a line before the first interval: {line}"
    );
    for part in [" of ", " %), about ", " left, ", "/s"] {
        assert!(line.contains(part), "{part:?} missing: {line}");
    }
    eprintln!("{line}");
    let _ = std::fs::remove_dir_all(&home);
}
