//! Helpers shared by the integration tests: fixture paths, reference tensors, comparisons.
#![allow(dead_code)]

pub mod server;

use candle_core::{Device, Tensor};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::path::PathBuf;

/// The repository the tests read: where they were built, or `GTA1_REPO` (test executables built here and run
/// on another machine, as benches/gpu_check.sh does).
fn repo() -> PathBuf {
    std::env::var_os("GTA1_REPO")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// A loopback port that was free a moment ago (for a process to listen on, or to find nothing there).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// An outside tool: the file `env` names, else `name` in the active virtualenv's `bin`, on PATH or in
/// /usr/sbin.
#[allow(dead_code)]
pub fn find_tool(env: &str, name: &str) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(env) {
        return Some(PathBuf::from(p));
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        dirs.push(PathBuf::from(v).join("bin"));
    }
    dirs.extend(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    ));
    dirs.push("/usr/sbin".into());
    dirs.into_iter().map(|d| d.join(name)).find(|p| p.is_file())
}

/// `GTA1_PYTHON` when it can import `module` (the MCP tests' `mcp`), else None.
pub fn python_with(module: &str) -> Option<String> {
    std::env::var("GTA1_PYTHON").ok().filter(|p| {
        std::process::Command::new(p)
            .args(["-c", &format!("import {module}")])
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

pub fn fixtures() -> PathBuf {
    repo().join("tests/fixtures")
}

/// Real third-party files the tests read (tokenizer, screenshots, configs): `tests/data`, see its README.
pub fn test_data() -> PathBuf {
    repo().join("tests/data")
}

pub fn load_refs(path: &std::path::Path) -> HashMap<String, Tensor> {
    candle_core::safetensors::load(path, &Device::Cpu)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

pub fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims(), "shape mismatch");
    let cpu = candle_core::Device::Cpu;
    let a = a
        .to_dtype(candle_core::DType::F32)
        .unwrap()
        .to_device(&cpu)
        .unwrap();
    let b = b
        .to_dtype(candle_core::DType::F32)
        .unwrap()
        .to_device(&cpu)
        .unwrap();
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar()
        .unwrap()
}

pub fn to_i64(t: &Tensor) -> Vec<i64> {
    t.flatten_all()
        .unwrap()
        .to_dtype(candle_core::DType::I64)
        .unwrap()
        .to_vec1::<i64>()
        .unwrap()
}

pub fn to_usize(t: &Tensor) -> Vec<usize> {
    to_i64(t).into_iter().map(|x| x as usize).collect()
}

pub fn sha256_f32(v: &[f32]) -> String {
    let mut h = Sha256::new();
    for x in v {
        h.update(x.to_le_bytes());
    }
    format!("{:x}", h.finalize())
}

/// Minimum over rows of the cosine similarity between two `[rows, n]` tensors.
pub fn min_row_cosine(a: &Tensor, b: &Tensor) -> f32 {
    let a = a
        .to_dtype(candle_core::DType::F32)
        .unwrap()
        .to_vec2::<f32>()
        .unwrap();
    let b = b
        .to_dtype(candle_core::DType::F32)
        .unwrap()
        .to_vec2::<f32>()
        .unwrap();
    a.iter()
        .zip(&b)
        .map(|(x, y)| {
            let dot: f64 = x.iter().zip(y).map(|(p, q)| *p as f64 * *q as f64).sum();
            let nx: f64 = x.iter().map(|p| (*p as f64).powi(2)).sum::<f64>().sqrt();
            let ny: f64 = y.iter().map(|p| (*p as f64).powi(2)).sum::<f64>().sqrt();
            (dot / (nx * ny)) as f32
        })
        .fold(1.0, f32::min)
}

/// Converts HF-style JSON messages into ours.
pub fn messages_from_json(v: &serde_json::Value) -> Vec<gta1::prompt::Message> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let role = m["role"].as_str().unwrap();
            match &m["content"] {
                serde_json::Value::String(s) => gta1::prompt::Message::text(role, s),
                serde_json::Value::Array(parts) => gta1::prompt::Message::parts(
                    role,
                    parts
                        .iter()
                        .map(|p| match p["type"].as_str().unwrap() {
                            "image" => gta1::prompt::ContentPart::Image,
                            _ => gta1::prompt::ContentPart::Text {
                                text: p["text"].as_str().unwrap().into(),
                            },
                        })
                        .collect(),
                ),
                other => panic!("bad content {other}"),
            }
        })
        .collect()
}
