//! Checkpoints as untrusted input (issue 26): copies of the tiny fixtures, edited as an attacker or a broken
//! export would, loaded by `gta1 ground` under a 3 GiB address-space limit. Each must end within seconds
//! with exit 2 and a message naming the file and the field, never a panic, an abort, a hang or a byte of a
//! foreign file.

mod common;

use common::server::*;
use common::*;
use serde_json::{json, Value};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A copy of fixture `name` in a fresh folder.
fn copy_fixture(name: &str, tag: &str) -> PathBuf {
    let dst = std::env::temp_dir().join(format!("gta1-hostile-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dst);
    std::fs::create_dir_all(&dst).unwrap();
    for e in std::fs::read_dir(fixtures().join(name)).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
    }
    dst
}

fn edit_json(path: &Path, f: impl FnOnce(&mut Value)) {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(path, v.to_string()).unwrap();
}

struct Outcome {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

/// `gta1 ARGS` under `prlimit --as=3G`, killed after 60 s.
fn run_limited(args: &[&str]) -> Outcome {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_gta1"));
    cmd.args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe; it only limits the child.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 3 << 30,
                rlim_max: 3 << 30,
            };
            libc::setrlimit(libc::RLIMIT_AS, &lim);
            Ok(())
        });
    }
    let start = Instant::now();
    let mut child = cmd.spawn().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).ok();
        s
    });
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Outcome {
        code: status.and_then(|s| s.code()),
        stderr: reader.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

fn ground(dir: &Path, extra: &[&str]) -> Outcome {
    let image = fixtures().join("image_a.png");
    let mut args = vec![
        "ground",
        "--profile",
        "gta1-7b",
        "--max-new-tokens",
        "4",
        "--model",
        dir.to_str().unwrap(),
        "--image",
        image.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args.push("click the save button");
    run_limited(&args)
}

/// Exit 2 within seconds, every `needles` in the message, no panic and no foreign bytes.
#[track_caller]
fn assert_refused(what: &str, o: &Outcome, needles: &[&str]) {
    assert_eq!(
        o.code,
        Some(2),
        "{what}: exit {:?}, stderr:\n{}",
        o.code,
        o.stderr
    );
    assert!(
        o.elapsed < Duration::from_secs(30),
        "{what}: took {:?}",
        o.elapsed
    );
    for n in needles {
        assert!(o.stderr.contains(n), "{what}: no {n:?} in:\n{}", o.stderr);
    }
    for bad in ["panicked", "root:x", "memory allocation of"] {
        assert!(!o.stderr.contains(bad), "{what}: {bad:?} in:\n{}", o.stderr);
    }
}

#[test]
fn config_values_out_of_range_are_refused_naming_the_field() {
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(&str, &str, Edit, &str)> = vec![
        (
            "mrope-wrap",
            "config.json",
            Box::new(|v| v["rope_scaling"]["mrope_section"] = json!([1u64 << 63, 1u64 << 63, 8])),
            "mrope_section",
        ),
        (
            "list",
            "config.json",
            Box::new(|v| *v = json!([1, 2, 3])),
            "must be a JSON object",
        ),
        (
            "null",
            "config.json",
            Box::new(|v| *v = Value::Null),
            "must be a JSON object",
        ),
        (
            "text-config-string",
            "config.json",
            Box::new(|v| v["text_config"] = json!("x")),
            "`text_config` must be an object",
        ),
        (
            "model-type-number",
            "config.json",
            Box::new(|v| v["model_type"] = json!(5)),
            "model_type",
        ),
        (
            "layers-1e9",
            "config.json",
            Box::new(|v| v["num_hidden_layers"] = json!(1_000_000_000u64)),
            "num_hidden_layers",
        ),
        (
            "image-token-u32-wrap",
            "config.json",
            Box::new(|v| v["image_token_id"] = json!((1u64 << 32) + 497)),
            "image_token_id",
        ),
        (
            "eos-2^40",
            "config.json",
            Box::new(|v| v["eos_token_id"] = json!(1u64 << 40)),
            "eos_token_id",
        ),
        (
            "eps-negative",
            "config.json",
            Box::new(|v| v["rms_norm_eps"] = json!(-1.0)),
            "rms_norm_eps",
        ),
        (
            "heads-zero",
            "config.json",
            Box::new(|v| v["vision_config"]["num_heads"] = json!(0)),
            "num_heads",
        ),
        (
            "fullatt-beyond-depth",
            "config.json",
            Box::new(|v| v["vision_config"]["fullatt_block_indexes"] = json!([1, 99])),
            "fullatt_block_indexes",
        ),
        (
            "patch-zero",
            "preprocessor_config.json",
            Box::new(|v| v["patch_size"] = json!(0)),
            "patch_size",
        ),
        (
            "temporal-zero",
            "preprocessor_config.json",
            Box::new(|v| v["temporal_patch_size"] = json!(0)),
            "temporal_patch_size",
        ),
        (
            "temporal-1e6",
            "preprocessor_config.json",
            Box::new(|v| v["temporal_patch_size"] = json!(1_000_000)),
            "temporal_patch_size",
        ),
        (
            "patch-2^40",
            "preprocessor_config.json",
            Box::new(|v| v["patch_size"] = json!(1u64 << 40)),
            "patch_size",
        ),
        (
            "patch-7-for-14",
            "preprocessor_config.json",
            Box::new(|v| v["patch_size"] = json!(7)),
            "patch_size",
        ),
        (
            "temporal-1",
            "preprocessor_config.json",
            Box::new(|v| v["temporal_patch_size"] = json!(1)),
            "temporal_patch_size",
        ),
        (
            "merge-1",
            "preprocessor_config.json",
            Box::new(|v| v["merge_size"] = json!(1)),
            "merge_size",
        ),
        (
            "merge-0",
            "preprocessor_config.json",
            Box::new(|v| v["merge_size"] = json!(0)),
            "merge_size",
        ),
        (
            "std-zero",
            "preprocessor_config.json",
            Box::new(|v| v["image_std"] = json!([0.0, 0.0, 0.0])),
            "image_std",
        ),
        (
            "min-pixels-1e12",
            "preprocessor_config.json",
            Box::new(|v| v["min_pixels"] = json!(1_000_000_000_000u64)),
            "min_pixels",
        ),
        (
            "gen-eos-2^40",
            "generation_config.json",
            Box::new(|v| v["eos_token_id"] = json!([1u64 << 40])),
            "eos_token_id",
        ),
        (
            "gen-top-p",
            "generation_config.json",
            Box::new(|v| v["top_p"] = json!(7.0)),
            "top_p",
        ),
    ];
    for (tag, file, edit, field) in cases {
        let dir = copy_fixture("tiny-scripted", tag);
        edit_json(&dir.join(file), |v| edit(v));
        let o = ground(&dir, &[]);
        assert_refused(tag, &o, &[file, field]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn special_files_and_files_outside_the_checkpoint_are_refused_at_once() {
    for file in [
        "config.json",
        "preprocessor_config.json",
        "tokenizer.json",
        "chat_template.jinja",
        "model.safetensors",
    ] {
        let dir = copy_fixture("tiny-scripted", &format!("fifo-{file}"));
        let p = dir.join(file);
        std::fs::remove_file(&p).unwrap();
        let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert_refused(&format!("FIFO {file}"), &ground(&dir, &[]), &[file, "FIFO"]);
        let _ = std::fs::remove_dir_all(&dir);

        let dir = copy_fixture("tiny-scripted", &format!("zero-{file}"));
        std::fs::remove_file(dir.join(file)).unwrap();
        std::os::unix::fs::symlink("/dev/zero", dir.join(file)).unwrap();
        assert_refused(
            &format!("/dev/zero as {file}"),
            &ground(&dir, &[]),
            &[file, "outside the checkpoint folder"],
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    // An index naming a file outside, and a shard symlinked outside.
    for (tag, shard) in [
        ("passwd", "/etc/passwd"),
        ("environ", "/proc/self/environ"),
        ("dotdot", "../x.safetensors"),
    ] {
        let dir = copy_fixture("tiny-scripted", &format!("index-{tag}"));
        std::fs::write(
            dir.join("model.safetensors.index.json"),
            json!({"weight_map": {"lm_head.weight": shard}}).to_string(),
        )
        .unwrap();
        assert_refused(
            tag,
            &ground(&dir, &[]),
            &["model.safetensors.index.json", "plain names"],
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    let dir = copy_fixture("tiny-scripted", "shard-link");
    std::fs::remove_file(dir.join("model.safetensors")).unwrap();
    std::os::unix::fs::symlink("/etc/passwd", dir.join("model.safetensors")).unwrap();
    assert_refused(
        "shard symlink",
        &ground(&dir, &[]),
        &["model.safetensors", "outside"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A safetensors file from a header (JSON) and a data length.
fn safetensors(header: &Value, data_len: usize) -> Vec<u8> {
    let h = header.to_string();
    let mut v = (h.len() as u64).to_le_bytes().to_vec();
    v.extend_from_slice(h.as_bytes());
    v.resize(v.len() + data_len, 0);
    v
}

#[test]
fn safetensors_headers_are_checked_strictly() {
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "offsets-wrap",
            safetensors(
                &json!({"w": {"dtype": "F32", "shape": [2], "data_offsets": [u64::MAX - 3, 4]}}),
                8,
            ),
        ),
        (
            "overlap",
            safetensors(
                &json!({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]},
                        "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}}),
                12,
            ),
        ),
        (
            "negative-shape",
            safetensors(
                &json!({"w": {"dtype": "F32", "shape": [-1024, 64], "data_offsets": [0, 256]}}),
                256,
            ),
        ),
        (
            "unused-overflowing-shape",
            safetensors(
                &json!({"w": {"dtype": "F32", "shape": [1u64 << 62, 1u64 << 62], "data_offsets": [0, 16]}}),
                16,
            ),
        ),
        (
            "truncated",
            safetensors(
                &json!({"w": {"dtype": "F32", "shape": [64], "data_offsets": [0, 256]}}),
                100,
            ),
        ),
        ("header-too-long", {
            let mut v = (1u64 << 40).to_le_bytes().to_vec();
            v.extend_from_slice(b"root:x:0:0");
            v
        }),
    ];
    for (tag, bytes) in cases {
        let dir = copy_fixture("tiny-scripted", &format!("st-{tag}"));
        std::fs::write(dir.join("model.safetensors"), bytes).unwrap();
        assert_refused(tag, &ground(&dir, &[]), &["model.safetensors"]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn hostile_chat_templates_are_stopped_in_bounded_time_and_memory() {
    for (tag, template, needle) in [
        (
            "nested-ranges",
            "{% for i in range(100000) %}{% for j in range(100000) %}{% endfor %}{% endfor %}x",
            "instructions",
        ),
        (
            "doubling",
            "{% set s = namespace(v='ab') %}{% for i in range(40) %}{% set s.v = s.v ~ s.v %}{% endfor %}{{ s.v|length }}",
            "memory",
        ),
        (
            "loop-on-user-text",
            "{% for m in messages %}{% for c in (m.content|string) %}{% for i in range(100000) %}{% endfor %}{% endfor %}{% endfor %}",
            "instructions",
        ),
    ] {
        let dir = copy_fixture("tiny-scripted", &format!("tpl-{tag}"));
        std::fs::write(dir.join("chat_template.jinja"), template).unwrap();
        let o = ground(&dir, &[]);
        assert_refused(tag, &o, &["chat template", needle]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_tokenizer_normalizer_that_multiplies_text_is_refused_at_load() {
    let dir = copy_fixture("tiny-scripted", "normalizer");
    edit_json(&dir.join("tokenizer.json"), |v| {
        let grow =
            json!({"type": "Replace", "pattern": {"String": "e"}, "content": "e".repeat(1000)});
        v["normalizer"] =
            json!({"type": "Sequence", "normalizers": [grow.clone(), grow.clone(), grow]});
    });
    assert_refused("normalizer", &ground(&dir, &[]), &["tokenizer", "Replace"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rule the probe text never triggers (`Z`) is refused from the rule itself, before any request.
#[test]
fn a_normalizer_rule_the_probe_lacks_is_refused_from_the_rule() {
    let dir = copy_fixture("tiny-scripted", "normalizer-z");
    edit_json(&dir.join("tokenizer.json"), |v| {
        v["normalizer"] =
            json!({"type": "Replace", "pattern": {"String": "Z"}, "content": "y".repeat(200_000)});
    });
    assert_refused(
        "normalizer Z",
        &ground(&dir, &[]),
        &["tokenizer", "Replace \"Z\"", "200000 bytes"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The load probe fails closed when SIGCHLD is ignored (children reaped by the kernel, `waitpid` gives
/// ECHILD): an ignored disposition survives exec, so the shell's `trap '' CHLD` hands it to gta1.
#[test]
fn the_probe_fails_closed_with_sigchld_ignored() {
    let dir = copy_fixture("tiny-scripted", "sigchld");
    std::fs::write(
        dir.join("chat_template.jinja"),
        "{% set s = namespace(v='ab') %}{% for i in range(40) %}{% set s.v = s.v ~ s.v %}{% endfor %}{{ s.v|length }}",
    )
    .unwrap();
    let image = fixtures().join("image_a.png");
    let script = format!(
        "trap '' CHLD; exec {} ground --profile gta1-7b --max-new-tokens 4 --model {} --image {} 'click save'",
        env!("CARGO_BIN_EXE_gta1"),
        dir.display(),
        image.display()
    );
    let start = Instant::now();
    let out = Command::new("sh")
        .args(["-c", &script])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    let o = Outcome {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        elapsed: start.elapsed(),
    };
    assert_refused("sigchld ignored", &o, &["chat template", "memory"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Operator chains under the 4 MiB template cap used to overflow the stack while compiling (exit 134):
/// refused by the tag-length check, naming the line; a long but legal chain still compiles.
#[test]
fn deep_operator_chains_are_refused_not_a_stack_overflow() {
    for (tag, body) in [
        ("concat", "1 ~ ".repeat(500_000)),
        ("attrs", "x".to_string() + &".a".repeat(1_000_000)),
        ("filters", "1".to_string() + &"|abs".repeat(500_000)),
    ] {
        let dir = copy_fixture("tiny-scripted", &format!("chain-{tag}"));
        let template = format!("hello\n{{{{ {body} 1 }}}}");
        std::fs::write(dir.join("chat_template.jinja"), template).unwrap();
        let o = ground(&dir, &[]);
        assert_refused(tag, &o, &["chat template", "line 2", "tokens"]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The template of `tiny-scripted` with a bomb in front that only `trigger` (a Jinja condition on `text`,
/// each message's content) sets off.
fn template_with_bomb(dir: &Path, trigger: &str) {
    let own = std::fs::read_to_string(dir.join("chat_template.jinja")).unwrap();
    let bomb = format!(
        "{{% for m in messages %}}{{% set text = m.content|string %}}{{% if {trigger} %}}{{% set s = namespace(v='ab') %}}\
         {{% for i in range(40) %}}{{% set s.v = s.v ~ s.v %}}{{% endfor %}}{{{{ s.v|length }}}}{{% endif %}}{{% endfor %}}"
    );
    std::fs::write(dir.join("chat_template.jinja"), bomb + &own).unwrap();
}

/// A template that explodes only on long or particular user text passes the load probe; the request that
/// sets it off gets a 500 naming the chat template, and the server goes on serving the others.
#[test]
fn a_template_bomb_in_a_request_costs_that_request_not_the_server() {
    for (tag, trigger, text) in [
        // Long, but short enough to pass the context's byte bound (4096 tokens × the longest entry of this
        // tokenizer's vocabulary, 20 bytes).
        ("long", "text|length > 50000", "x".repeat(60_000)),
        ("word", "'KABOOM' in text", "click KABOOM now".to_string()),
    ] {
        let dir = copy_fixture("tiny-scripted", &format!("bomb-{tag}"));
        template_with_bomb(&dir, trigger);
        let s = Server::start_model(dir.to_str().unwrap(), &["--max-body-bytes", "8000000"]);
        let ok = gta1_request(&image_a());
        let (status, body) = s.post("/v1/chat/completions", &ok);
        assert_eq!(status, 200, "{tag}: {body}");
        let mut bad = ok.clone();
        bad["messages"][1]["content"][0]["text"] = json!(text);
        let start = Instant::now();
        let (status, body) = s.post("/v1/chat/completions", &bad);
        assert_eq!(status, 500, "{tag}: {body}");
        let msg = body["error"]["message"].as_str().unwrap();
        assert!(
            msg.contains("chat template") && msg.contains("memory"),
            "{tag}: {msg}"
        );
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{tag}: {:?}",
            start.elapsed()
        );
        // Alive, and a fresh sandbox renders the next request.
        for _ in 0..2 {
            let (status, body) = s.post("/v1/chat/completions", &ok);
            assert_eq!(status, 200, "{tag} after the bomb: {body}");
        }
        drop(s);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn non_ascii_in_a_tiktoken_split_pattern_does_not_crash() {
    let dir = copy_fixture("tiny-opencua", "pat-str");
    let py = dir.join("tokenization_opencua.py");
    let src = std::fs::read_to_string(&py).unwrap();
    // A non-ASCII character right after an escape: where a byte-indexed scan would cut a character.
    let src = src.replacen(
        "pat_str = \"|\".join(",
        "pat_str = \"|\".join([r\"\\é|ü\"] + ",
        1,
    );
    std::fs::write(&py, src).unwrap();
    let image = fixtures().join("image_a.png");
    let o = run_limited(&[
        "ground",
        "--profile",
        "opencua",
        "--max-new-tokens",
        "2",
        "--model",
        dir.to_str().unwrap(),
        "--image",
        image.to_str().unwrap(),
        "click",
    ]);
    assert!(!o.stderr.contains("panicked"), "{}", o.stderr);
    assert!(
        matches!(o.code, Some(0..=3)),
        "exit {:?}: {}",
        o.code,
        o.stderr
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Overwrites tensor `name` of a safetensors file with NaN (f32 or bf16).
fn poison(path: &Path, name: &str, value: f32) {
    let mut b = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
    let h: Value = serde_json::from_slice(&b[8..8 + n]).unwrap();
    let t = &h[name];
    let (s, e) = (
        t["data_offsets"][0].as_u64().unwrap() as usize,
        t["data_offsets"][1].as_u64().unwrap() as usize,
    );
    let bytes: Vec<u8> = match t["dtype"].as_str().unwrap() {
        "F32" => value.to_le_bytes().to_vec(),
        "BF16" => half::bf16::from_f32(value).to_le_bytes().to_vec(),
        other => panic!("{other}"),
    };
    for chunk in b[8 + n + s..8 + n + e].chunks_mut(bytes.len()) {
        chunk.copy_from_slice(&bytes);
    }
    std::fs::write(path, b).unwrap();
}

#[test]
fn non_finite_logits_are_an_error_not_an_answer() {
    for (tag, tensor, value) in [
        ("nan-head", "lm_head.weight", f32::NAN),
        ("inf-embeddings", "model.embed_tokens.weight", f32::INFINITY),
    ] {
        let dir = copy_fixture("tiny-scripted", tag);
        poison(&dir.join("model.safetensors"), tensor, value);
        let o = ground(&dir, &["--backend", "candle"]);
        assert_ne!(o.code, Some(0), "{tag}: {}", o.stderr);
        assert_ne!(o.code, Some(3), "{tag}: {}", o.stderr);
        assert!(
            o.stderr.contains("NaN or infinite logits"),
            "{tag}: {}",
            o.stderr
        );
        assert!(!o.stderr.contains("panicked"), "{tag}: {}", o.stderr);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_server_whose_warm_up_fails_exits_with_the_reason() {
    let dir = copy_fixture("tiny-scripted", "warm-up");
    poison(&dir.join("model.safetensors"), "lm_head.weight", f32::NAN);
    let o = run_limited(&[
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        "0",
        "--profile",
        "gta1-7b",
        "--backend",
        "candle",
        "--model",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(o.stderr.contains("warm-up failed"), "{}", o.stderr);
    assert!(o.stderr.contains("NaN or infinite logits"), "{}", o.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn numeric_flags_out_of_range_are_usage_errors() {
    let model = fixtures().join("tiny-scripted");
    let model = model.to_str().unwrap();
    for (args, needle) in [
        (
            vec![
                "serve",
                "--model",
                model,
                "--max-concurrent-requests",
                "2305843009213693952",
            ],
            "--max-concurrent-requests",
        ),
        (
            vec![
                "serve",
                "--model",
                model,
                "--image-cache-size",
                "18446744073709551615",
            ],
            "--image-cache-size",
        ),
        (
            vec!["serve", "--model", model, "--request-timeout", "inf"],
            "--request-timeout",
        ),
        (
            vec![
                "ground",
                "--model",
                model,
                "--image",
                "x.png",
                "--min-pixels",
                "1000000000000",
                "x",
            ],
            "--min-pixels",
        ),
        (
            vec![
                "ground",
                "--model",
                model,
                "--image",
                "x.png",
                "--threads",
                "0",
                "x",
            ],
            "--threads",
        ),
    ] {
        let o = run_limited(&args);
        assert_refused(needle, &o, &[needle]);
    }
    // min_pixels above max_pixels is refused, not silently swapped.
    let o = ground(
        Path::new(model),
        &["--min-pixels", "500000", "--max-pixels", "100000"],
    );
    assert_refused("min > max", &o, &["min_pixels 500000", "max_pixels 100000"]);
    // --threads above the cores is clamped with a warning and the call goes on.
    let o = ground(Path::new(model), &["--threads", "3000"]);
    assert!(matches!(o.code, Some(0) | Some(3)), "{}", o.stderr);
    assert!(o.stderr.contains("cores available"), "{}", o.stderr);
}
