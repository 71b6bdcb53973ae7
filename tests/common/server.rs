//! A `gta1 serve` child process on an ephemeral loopback port, for the integration tests.
#![allow(dead_code)]

use super::fixtures;
use serde_json::Value;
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
        let mut child = Command::new(env!("CARGO_BIN_EXE_gta1"))
            .args([
                "serve",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--profile",
                "gta1-7b",
            ])
            .arg("--model")
            .arg(fixtures().join(model))
            .args(extra)
            .env("RUST_LOG", "warn")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = child.stderr.take().unwrap();
        let mut lines = BufReader::new(stderr).lines();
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
