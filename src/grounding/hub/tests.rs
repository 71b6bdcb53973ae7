//! The hub client against a fake hub on loopback: an honest one (standard cache layout, offline reuse) and
//! hostile ones (names and headers that try to leave the cache, sizes that lie, answers that never come).

use super::*;
use std::net::TcpListener;
use std::sync::Arc;

const COMMIT: &str = "0123456789abcdef0123456789abcdef01234567";

enum Reply {
    /// Status line + headers (without the blank line) and a body.
    Full(String, Vec<u8>),
    /// Headers, then the body one byte a second.
    Drip(String, Vec<u8>),
    /// Accept the request and never answer.
    Silent,
    /// Status line and headers a byte every 200 ms, never ending them.
    HeaderDrip,
}

fn ok(headers: &str, body: &[u8]) -> Reply {
    Reply::Full(
        format!(
            "HTTP/1.1 200 OK\r\ncontent-length: {}\r\n{headers}",
            body.len()
        ),
        body.to_vec(),
    )
}

fn json_info(siblings: &[&str], sha: &str) -> Reply {
    let s: Vec<serde_json::Value> = siblings
        .iter()
        .map(|n| serde_json::json!({ "rfilename": n }))
        .collect();
    ok(
        "content-type: application/json\r\n",
        serde_json::json!({"sha": sha, "siblings": s})
            .to_string()
            .as_bytes(),
    )
}

/// Serves `handler(path)` on a loopback port; returns the endpoint URL.
fn fake_hub(handler: impl Fn(&str) -> Reply + Send + Sync + 'static) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let handler = Arc::new(handler);
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(mut conn) = conn else { continue };
            let handler = handler.clone();
            std::thread::spawn(move || {
                let mut req = Vec::new();
                let mut b = [0u8; 1];
                while !req.ends_with(b"\r\n\r\n") {
                    match conn.read(&mut b) {
                        Ok(1) => req.push(b[0]),
                        _ => return,
                    }
                }
                let line = String::from_utf8_lossy(&req).to_string();
                let path = line.split(' ').nth(1).unwrap_or("/").to_string();
                match handler(&path) {
                    Reply::Full(head, body) => {
                        let _ =
                            conn.write_all(format!("{head}connection: close\r\n\r\n").as_bytes());
                        let _ = conn.write_all(&body);
                    }
                    Reply::Drip(head, body) => {
                        let _ =
                            conn.write_all(format!("{head}connection: close\r\n\r\n").as_bytes());
                        for byte in body {
                            if conn.write_all(&[byte]).is_err() {
                                return;
                            }
                            std::thread::sleep(Duration::from_secs(1));
                        }
                    }
                    Reply::Silent => std::thread::sleep(Duration::from_secs(30)),
                    Reply::HeaderDrip => {
                        let head = b"HTTP/1.1 200 OK\r\n";
                        for i in 0.. {
                            let b = if i < head.len() { head[i] } else { b'x' };
                            if conn.write_all(&[b]).is_err() {
                                return;
                            }
                            std::thread::sleep(Duration::from_millis(200));
                        }
                    }
                }
            });
        }
    });
    format!("http://{addr}")
}

/// A hub listing `config.json` and `model.safetensors` at COMMIT, with `file(path)` answering every other
/// request.
fn two_file_hub(file: impl Fn(&str) -> Reply + Send + Sync + 'static) -> String {
    fake_hub(move |path| {
        if path.starts_with("/api/") {
            json_info(&["config.json", "model.safetensors"], COMMIT)
        } else {
            file(path)
        }
    })
}

fn scratch(tag: &str) -> crate::test_util::ScratchDir {
    let d = crate::test_util::ScratchDir::new("gta1-hub", tag);
    std::fs::create_dir_all(d.join("home/hub")).unwrap();
    d
}

fn hub(endpoint: String, root: &Path) -> Hub {
    Hub {
        endpoint,
        userinfo: None,
        token: None,
        cache: root.join("home/hub"),
        limits: HubLimits {
            connect: Duration::from_secs(2),
            headers: Duration::from_secs(2),
            read: Duration::from_secs(2),
            grace: Duration::from_secs(2),
            min_rate: 1024,
        },
        progress: false,
    }
}

/// Every path under `root`, relative, sorted: to show that nothing was written outside the cache.
fn tree(root: &Path) -> Vec<String> {
    fn walk(d: &Path, root: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let p = e.path();
            out.push(p.strip_prefix(root).unwrap().display().to_string());
            if e.file_type().unwrap().is_dir() {
                walk(&p, root, out);
            }
        }
    }
    let mut out = vec![];
    walk(root, root, &mut out);
    out.sort();
    out
}

fn outside_cache(root: &Path) -> Vec<String> {
    tree(root)
        .into_iter()
        .filter(|p| p != "home" && !p.starts_with("home/hub"))
        .collect()
}

const CONFIG: &[u8] = br#"{"model_type": "qwen2_5_vl"}"#;

/// A minimal valid safetensors file: one f32 tensor of shape [1].
fn shard() -> Vec<u8> {
    let header = br#"{"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}}"#;
    let mut v = (header.len() as u64).to_le_bytes().to_vec();
    v.extend_from_slice(header);
    v.extend_from_slice(&1f32.to_le_bytes());
    v
}

fn sha256(b: &[u8]) -> String {
    use sha2::Digest;
    format!("{:x}", sha2::Sha256::digest(b))
}

#[test]
fn an_honest_hub_fills_the_standard_layout_and_the_cache_serves_offline() {
    let root = scratch("honest");
    let weights = shard();
    let lfs = sha256(&weights);
    let endpoint = fake_hub(move |path| {
        if path.starts_with("/api/models/o/n/revision/main") {
            json_info(&["config.json", "model.safetensors", "sub/x.json"], COMMIT)
        } else if path.ends_with("/config.json") {
            ok("etag: \"e1a2\"\r\n", CONFIG)
        } else if path.ends_with("/model.safetensors") {
            // An LFS file: a redirect to storage, its sha256 as the linked etag.
            Reply::Full(
                format!(
                    "HTTP/1.1 302 Found\r\nx-linked-etag: \"{lfs}\"\r\nx-linked-size: {}\r\nlocation: /storage/blob\r\ncontent-length: 0\r\n",
                    shard().len()
                ),
                vec![],
            )
        } else if path == "/storage/blob" {
            ok("", &shard())
        } else {
            Reply::Full(
                "HTTP/1.1 404 Not Found\r\ncontent-length: 0\r\n".into(),
                vec![],
            )
        }
    });
    let h = hub(endpoint, &root);
    let snap = h.snapshot("o/n", "main").unwrap();
    let repo = root.join("home/hub/models--o--n");
    assert_eq!(snap, repo.join("snapshots").join(COMMIT));
    assert_eq!(std::fs::read(snap.join("config.json")).unwrap(), CONFIG);
    assert_eq!(
        std::fs::read_link(snap.join("model.safetensors")).unwrap(),
        Path::new("../../blobs").join(sha256(&weights))
    );
    assert_eq!(
        std::fs::read_to_string(repo.join("refs/main")).unwrap(),
        COMMIT
    );
    assert!(
        tree(&root).iter().all(|p| !p.ends_with(".part")),
        "{:?}",
        tree(&root)
    );
    // The hub gone: the cached snapshot of `main` is used.
    let down = hub("http://127.0.0.1:9".into(), &root);
    assert_eq!(down.snapshot("o/n", "main").unwrap(), snap);
    // A revision never fetched is an offline error that says what to do.
    let e = down.snapshot("o/n", "v2").unwrap_err().to_string();
    assert!(e.contains("--model /path/to/checkpoint"), "{e}");
}

#[test]
fn names_and_headers_from_a_hostile_hub_never_leave_the_cache() {
    for (tag, commit, config_headers, index) in [
        ("etag", COMMIT, "etag: \"../../../../pwned\"\r\n", None),
        ("etag-slash", COMMIT, "x-linked-etag: /tmp/abs\r\n", None),
        ("sha", "../../../../pwned", "etag: e1\r\n", None),
        (
            "index",
            COMMIT,
            "etag: e1\r\n",
            Some(r#"{"weight_map": {"w": "../../../../pwned.safetensors"}}"#),
        ),
        (
            "index-abs",
            COMMIT,
            "etag: e1\r\n",
            Some(r#"{"weight_map": {"w": "/tmp/pwned.safetensors"}}"#),
        ),
    ] {
        let root = scratch(tag);
        let (ch, idx) = (config_headers.to_string(), index.map(String::from));
        let commit = commit.to_string();
        let endpoint = fake_hub(move |path| {
            if path.starts_with("/api/") {
                let mut s = vec!["config.json", "../escape.json", "/etc/x.json"];
                s.push(if idx.is_some() {
                    "model.safetensors.index.json"
                } else {
                    "model.safetensors"
                });
                json_info(&s, &commit)
            } else if path.ends_with("/config.json") {
                ok(&ch, CONFIG)
            } else if path.ends_with(".index.json") {
                ok("etag: e2\r\n", idx.as_deref().unwrap().as_bytes())
            } else {
                ok("etag: e3\r\n", &shard())
            }
        });
        let e = hub(endpoint, &root)
            .snapshot("o/n", "main")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("etag") || e.contains("commit") || e.contains("plain names"),
            "{tag}: {e}"
        );
        assert_eq!(outside_cache(&root), Vec::<String>::new(), "{tag}");
        assert!(
            tree(&root)
                .iter()
                .all(|p| !p.contains("pwned") && !p.contains("escape")),
            "{tag}: {:?}",
            tree(&root)
        );
    }
}

#[test]
fn bad_ids_and_revisions_are_refused_before_any_request() {
    for id in [
        "a/b\nc", "a/../b", "a/b/c", "a", "-a/b", "a/b.", "a/b--c", "a b/c",
    ] {
        let e = resolve_model(id, None).unwrap_err().to_string();
        assert!(e.contains("owner/name"), "{id:?}: {e}");
    }
    for rev in [
        "", "/tmp/x", "../../x", "a/../b", "main\n", "a//b", ".hidden",
    ] {
        let e = check_revision(rev).unwrap_err().to_string();
        assert!(e.contains("not a branch, tag or commit"), "{rev:?}: {e}");
    }
    for rev in ["main", "v1.0", "refs/pr/3", COMMIT] {
        check_revision(rev).unwrap();
    }
}

#[test]
fn lying_sizes_are_refused_and_leave_no_partial_file() {
    let root = scratch("size");
    let endpoint = two_file_hub(|_| {
        // Claims 10^12 bytes, sends a few.
        Reply::Full(
            "HTTP/1.1 200 OK\r\netag: e1\r\ncontent-length: 1000000000000\r\n".into(),
            b"{}".to_vec(),
        )
    });
    let t = Instant::now();
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("1000000000000 bytes"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(5));
    assert!(tree(&root).iter().all(|p| !p.ends_with(".part")));
    // A body longer than its declared size is cut off too, and its partial file removed.
    let root = scratch("size-long");
    let endpoint = two_file_hub(|_| {
        Reply::Full(
            "HTTP/1.1 200 OK\r\netag: e1\r\nx-linked-size: 2\r\ncontent-length: 9\r\n".into(),
            b"123456789".to_vec(),
        )
    });
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than 2 bytes"), "{e}");
    assert!(tree(&root).iter().all(|p| !p.ends_with(".part")));
}

#[test]
fn a_silent_or_dripping_hub_times_out() {
    let root = scratch("silent");
    let endpoint = fake_hub(|_| Reply::Silent);
    let t = Instant::now();
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot download"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());

    let root = scratch("drip");
    let endpoint = two_file_hub(|_| {
        Reply::Drip(
            "HTTP/1.1 200 OK\r\netag: e1\r\ncontent-length: 100\r\n".into(),
            vec![b' '; 100],
        )
    });
    let t = Instant::now();
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("too slowly") || e.contains("timed out") || e.contains("cannot download"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    assert!(tree(&root).iter().all(|p| !p.ends_with(".part")));
}

#[test]
fn local_directories_pass_through_and_bad_specs_are_explained() {
    let d = std::env::temp_dir();
    assert_eq!(resolve_model(d.to_str().unwrap(), None).unwrap(), d);
    let e = resolve_model("./no/such/dir", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a checkpoint directory"), "{e}");
    let e = resolve_model("just-a-name", None).unwrap_err().to_string();
    assert!(e.contains("owner/name"), "{e}");
}

#[test]
fn unreachable_hub_says_how_to_pass_a_directory() {
    let root = scratch("closed");
    let e = hub("http://127.0.0.1:9".into(), &root)
        .snapshot("HelloKKMe/GTA1-7B", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("--model /path/to/checkpoint"), "{e}");
}

/// Headers dripped a byte at a time, for the listing and for a shard: each call ends at the header
/// deadline, and nothing is left in the cache.
#[test]
fn a_hub_dripping_headers_is_cut_off_at_the_header_deadline() {
    for target in ["/api/", "/model.safetensors"] {
        let root = scratch("header-drip");
        let endpoint = fake_hub(move |path| {
            if path.contains(target) {
                Reply::HeaderDrip
            } else if path.starts_with("/api/") {
                json_info(&["config.json", "model.safetensors"], COMMIT)
            } else {
                ok("etag: \"e1a2\"\r\n", CONFIG)
            }
        });
        let t = Instant::now();
        let e = hub(endpoint, &root)
            .snapshot("o/n", "main")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no complete answer within"), "{target}: {e}");
        assert!(
            t.elapsed() < Duration::from_secs(6),
            "{target}: {:?}",
            t.elapsed()
        );
        assert!(tree(&root).iter().all(|p| !p.ends_with(".part")));
    }
}

/// A gzip body is refused before it is read (asked for identity): no blob is kept.
#[test]
fn a_compressed_body_is_refused_and_leaves_nothing() {
    let root = scratch("gzip");
    let endpoint = two_file_hub(|_| {
        ok(
            "etag: \"e1a2\"\r\ncontent-encoding: gzip\r\n",
            b"\x1f\x8b junk",
        )
    });
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("content-encoding"), "{e}");
    assert!(
        tree(&root).iter().all(|p| !p.contains("/blobs/")),
        "{:?}",
        tree(&root)
    );
}

/// A pinned commit must be the one answered; a shard must declare its size; a listing is capped.
#[test]
fn pinned_commits_declared_sizes_and_listing_caps_are_enforced() {
    let root = scratch("pin");
    let endpoint = two_file_hub(|_| ok("etag: \"e1a2\"\r\n", CONFIG));
    let other = "f".repeat(40);
    let e = hub(endpoint.clone(), &root)
        .snapshot("o/n", &other)
        .unwrap_err()
        .to_string();
    assert!(e.contains("pins a commit") && e.contains(COMMIT), "{e}");

    let root = scratch("no-size");
    let endpoint = two_file_hub(|path| {
        if path.ends_with("/config.json") {
            ok("etag: \"e1a2\"\r\n", CONFIG)
        } else {
            // Chunked, no size.
            Reply::Full(
                "HTTP/1.1 200 OK\r\ntransfer-encoding: chunked\r\n".into(),
                b"4\r\nabcd\r\n0\r\n\r\n".to_vec(),
            )
        }
    });
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no size"), "{e}");

    let root = scratch("listing");
    let endpoint = fake_hub(|path| {
        if path.starts_with("/api/") {
            let names: Vec<String> = (0..MAX_SIBLINGS + 1).map(|i| format!("f{i}")).collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            json_info(&refs, COMMIT)
        } else {
            Reply::Silent
        }
    });
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than 100000 files"), "{e}");
}

/// A small file whose git-sha1 etag does not match its bytes (truncated) is refused; one damaged in the
/// cache afterwards is fetched again.
#[test]
fn git_sha1_etags_are_verified_and_damaged_cache_files_healed() {
    use sha1::Digest;
    let git = |b: &[u8]| {
        let mut h = sha1::Sha1::new();
        h.update(format!("blob {}\0", b.len()).as_bytes());
        h.update(b);
        format!("{:x}", h.finalize())
    };
    let weights = shard();
    let lfs = sha256(&weights);
    let good = git(CONFIG);
    let truncated = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let t2 = truncated.clone();
    let endpoint = two_file_hub(move |path| {
        if path.ends_with("/config.json") {
            let body = if t2.load(std::sync::atomic::Ordering::SeqCst) {
                &CONFIG[..CONFIG.len() / 2]
            } else {
                CONFIG
            };
            ok(&format!("etag: \"{good}\"\r\n"), body)
        } else {
            ok(&format!("x-linked-etag: \"{lfs}\"\r\n"), &weights)
        }
    });
    let root = scratch("sha1");
    let e = hub(endpoint.clone(), &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not match its digest"), "{e}");
    assert!(tree(&root)
        .iter()
        .all(|p| !p.contains("/blobs/") || p.ends_with("blobs")));
    truncated.store(false, std::sync::atomic::Ordering::SeqCst);
    let snap = hub(endpoint.clone(), &root)
        .snapshot("o/n", "main")
        .unwrap();
    // Damage the cached config: the next snapshot fetches it again.
    let blob = std::fs::canonicalize(snap.join("config.json")).unwrap();
    std::fs::write(&blob, b"{").unwrap();
    let snap = hub(endpoint, &root).snapshot("o/n", "main").unwrap();
    assert_eq!(std::fs::read(snap.join("config.json")).unwrap(), CONFIG);
}

/// Credentials in HF_ENDPOINT never appear in a message; cache folders that are symbolic links are not
/// written through.
#[test]
fn endpoint_credentials_are_hidden_and_linked_cache_folders_refused() {
    let endpoint = fake_hub(|_| Reply::Silent);
    let root = scratch("creds");
    let mut h = hub(endpoint.replace("http://", "http://alice:s3cret@"), &root);
    h.userinfo = Some("alice:s3cret@".into());
    let e = h.snapshot("o/n", "main").unwrap_err().to_string();
    assert!(!e.contains("s3cret") && !e.contains("alice"), "{e}");

    let root = scratch("linked");
    let outside = root.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    let repo = root.join("home/hub/models--o--n");
    std::fs::create_dir_all(&repo).unwrap();
    std::os::unix::fs::symlink(&outside, repo.join("blobs")).unwrap();
    let endpoint = two_file_hub(|_| ok("etag: \"e1a2\"\r\n", CONFIG));
    let e = hub(endpoint, &root)
        .snapshot("o/n", "main")
        .unwrap_err()
        .to_string();
    assert!(e.contains("symbolic link"), "{e}");
    assert_eq!(std::fs::read_dir(&outside).unwrap().count(), 0);
}

#[test]
fn only_the_auto_map_tokenizer_source_is_fetched() {
    let root = scratch("auto-map");
    let snap = root.join("snap");
    std::fs::create_dir_all(&snap).unwrap();
    let listed: Vec<String> = (0..150)
        .map(|i| format!("tokenization_{i}.py"))
        .chain(["tokenization_opencua.py".to_string()])
        .collect();
    let e = tokenizer_sources(&snap, &listed).unwrap_err().to_string();
    assert!(e.contains("151 tokenization_*.py"), "{e}");
    std::fs::write(
        snap.join("tokenizer_config.json"),
        r#"{"auto_map": {"AutoTokenizer": ["tokenization_opencua.TikTokenV3", null]}}"#,
    )
    .unwrap();
    assert_eq!(
        tokenizer_sources(&snap, &listed).unwrap(),
        vec!["tokenization_opencua.py".to_string()]
    );
}
