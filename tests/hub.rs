//! `gta1 ground --model owner/name` through the hub client, end to end: a fake hub on loopback serves the
//! tiny scripted checkpoint (`HF_ENDPOINT`), the CLI downloads it into `HF_HOME` in the standard cache layout
//! and grounds; then, with the hub gone, the cached snapshot is used offline.

mod common;

use common::*;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::Path;
use std::process::Command;

const COMMIT: &str = "89abcdef0123456789abcdef0123456789abcdef";

fn sha256(b: &[u8]) -> String {
    use sha2::Digest;
    format!("{:x}", sha2::Sha256::digest(b))
}

/// Serves `dir`'s files as hub repository `o/tiny` at COMMIT (each file's sha256 as its etag, as LFS files
/// have); returns the endpoint and a counter of requests.
fn fake_hub(dir: &Path) -> (String, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
    let files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().into_string().unwrap(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("http://{}", listener.local_addr().unwrap());
    let count = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let seen = count.clone();
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(mut conn) = conn else { continue };
            seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let mut req = Vec::new();
            let mut b = [0u8; 1];
            while !req.ends_with(b"\r\n\r\n") {
                if conn.read(&mut b).unwrap_or(0) == 0 {
                    break;
                }
                req.push(b[0]);
            }
            let line = String::from_utf8_lossy(&req).to_string();
            let path = line.split(' ').nth(1).unwrap_or("/").to_string();
            let (head, body) = if path.starts_with("/api/models/o/tiny/revision/main") {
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

fn ground(endpoint: &str, home: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gta1"))
        .args([
            "ground",
            "--model",
            "o/tiny",
            "--profile",
            "gta1-7b",
            "--max-new-tokens",
            "8",
        ])
        .arg("--image")
        .arg(fixtures().join("image_a.png"))
        .arg("click the save button")
        .env("HF_ENDPOINT", endpoint)
        .env("HF_HOME", home)
        .env_remove("HF_TOKEN")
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
