//! A `gta1 serve` child process on an ephemeral loopback port, for the integration tests.
#![allow(dead_code)]

use super::fixtures;
use base64::Engine as _;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub struct Server {
    pub child: Child,
    pub base: String,
}

impl Server {
    pub fn start(extra: &[&str]) -> Server {
        Self::start_model("tiny-scripted", extra)
    }

    pub fn start_model(model: &str, extra: &[&str]) -> Server {
        Self::start_with_env(model, extra, &[])
    }

    pub fn start_with_env(model: &str, extra: &[&str], env: &[(&str, &str)]) -> Server {
        Self::start_profile(model, "gta1-7b", extra, env)
    }

    pub fn start_profile(
        model: &str,
        profile: &str,
        extra: &[&str],
        env: &[(&str, &str)],
    ) -> Server {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_gta1"));
        cmd.args([
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--profile",
            profile,
        ])
        .arg("--model")
        .arg(fixtures().join(model))
        .args(extra)
        .envs(env.iter().copied());
        let (child, base) = spawn_listening(cmd);
        let s = Server { child, base };
        let t = Instant::now();
        loop {
            if let Ok(r) = ureq::get(&s.url("/health")).call() {
                if r.status() == 200 {
                    break;
                }
            }
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "server never became healthy"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        s
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// POSTs a raw body; returns status, headers we care about, and the body.
    pub fn post_raw(
        &self,
        path: &str,
        body: &[u8],
        auth: Option<&str>,
    ) -> (u16, Option<String>, String) {
        let mut req = ureq::post(&self.url(path)).set("content-type", "application/json");
        if let Some(a) = auth {
            req = req.set("authorization", a);
        }
        let resp = match req.send_bytes(body) {
            Ok(r) => r,
            Err(ureq::Error::Status(_, r)) => r,
            Err(e) => panic!("{path}: {e}"),
        };
        let status = resp.status();
        let retry = resp.header("retry-after").map(String::from);
        (status, retry, resp.into_string().unwrap())
    }

    pub fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        let (status, _, text) = self.post_raw(path, body.to_string().as_bytes(), None);
        (
            status,
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}: {text}")),
        )
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Spawns a `gta1 serve` command (stderr piped, `RUST_LOG=warn` unless set) and waits for its
/// `gta1 listening on URL` line: the child and the URL. The rest of stderr is drained in the background.
pub fn spawn_listening(mut cmd: Command) -> (Child, String) {
    if !cmd.get_envs().any(|(k, _)| k == "RUST_LOG") {
        cmd.env("RUST_LOG", "warn");
    }
    let mut child = cmd.stderr(Stdio::piped()).spawn().unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let base = loop {
        let line = lines
            .next()
            .expect("server exited before listening")
            .unwrap();
        if let Some(rest) = line.strip_prefix("gta1 listening on ") {
            break rest.trim().to_string();
        }
    };
    std::thread::spawn(move || for _ in lines {});
    (child, base)
}

pub fn data_url(bytes: &[u8], mime: &str) -> String {
    format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

pub fn image_a() -> String {
    data_url(
        &std::fs::read(fixtures().join("image_a.png")).unwrap(),
        "image/png",
    )
}

pub fn png(w: u32, h: u32) -> Vec<u8> {
    let mut out = Vec::new();
    image::RgbImage::from_pixel(w, h, image::Rgb([200, 30, 60]))
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

/// A noisy PNG of `w`×`h` (noise keeps it from compressing to nothing; `seed` makes screenshots distinct).
pub fn noise_png(w: u32, h: u32, seed: u32) -> Vec<u8> {
    let mut x = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    let img = image::RgbImage::from_fn(w, h, |_, _| {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        image::Rgb([x as u8, (x >> 8) as u8, (x >> 16) as u8])
    });
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

pub const LOCATOR_140X224: &str = "You are an expert UI element locator. Given a GUI image and a user's element description, provide the coordinates of the specified element as a single (x,y) point. The image resolution is height 140 and width 224. For elements with area, return the center point.\n\nOutput the coordinate pair exactly:\n(x,y)";

/// Exactly what GTA1's agent sends: system prompt with the resized size, text then image_url.
pub fn gta1_request(image: &str) -> Value {
    json!({
        "model": "sk-some-client-sends-its-key-here",
        "messages": [
            {"role": "system", "content": LOCATOR_140X224},
            {"role": "user", "content": [
                {"type": "text", "text": "the Save button"},
                {"type": "image_url", "image_url": {"url": image}}]}],
        "max_tokens": 100, "temperature": 0, "n": 1,
    })
}

/// The server's `/metrics` text.
pub fn scrape(s: &Server) -> String {
    ureq::get(&s.url("/metrics"))
        .call()
        .unwrap()
        .into_string()
        .unwrap()
}

/// A metric's value from /metrics (0 when absent).
pub fn metric(s: &Server, name: &str) -> f64 {
    scrape(s)
        .lines()
        .find(|l| l.starts_with(name) && l[name.len()..].starts_with(' '))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0)
}

/// What an `x-cache` response header says the caches served the request: (images_cached, images_encoded,
/// prefix_tokens).
pub fn x_cache(header: &str) -> (u64, u64, u64) {
    let field = |k: &str| -> u64 {
        header
            .split(';')
            .map(str::trim)
            .find_map(|p| p.strip_prefix(k))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {k} in x-cache: {header:?}"))
    };
    (
        field("images_cached="),
        field("images_encoded="),
        field("prefix_tokens="),
    )
}
