//! Where the model runs: `--device auto|cpu|cuda[:N]` (env `GTA1_DEVICE`). The one place that knows whether
//! this build has CUDA (the `cuda` cargo feature) and asks the driver about its devices.
//!
//! On a GPU every op runs through candle's CUDA backend: products on cuBLAS, element-wise passes on
//! candle-nn's kernels, attention in [`crate::model::attention`]'s device path. Preprocessing stays on the CPU
//! and `pixel_values` are uploaded once per image.

use candle_core::Device;
use std::str::FromStr;

/// Whether this binary was built with the `cuda` feature.
pub const CUDA_BUILT: bool = cfg!(feature = "cuda");

/// What to say when a GPU is asked of a build without one.
const BUILD_HINT: &str = "this gta1 was built without GPU support: build it with `cargo build --release \
     --features cuda` (the CUDA toolkit must be installed; tools/cuda-toolchain.sh sets one up from PyPI), or \
     use --device cpu";

/// `--device`, parsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeviceChoice {
    /// The first CUDA device when this build has CUDA and the driver shows one, else the CPU.
    #[default]
    Auto,
    Cpu,
    /// CUDA device `N` (`cuda` alone is `cuda:0`).
    Cuda(usize),
}

impl FromStr for DeviceChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad =
            || format!("--device {s}: use auto, cpu, cuda or cuda:N (N the GPU's index, from 0)");
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" | "" => Ok(Self::Auto),
            "cpu" => Ok(Self::Cpu),
            "cuda" | "gpu" => Ok(Self::Cuda(0)),
            other => match other.strip_prefix("cuda:") {
                Some(n) => n.parse().map(Self::Cuda).map_err(|_| bad()),
                None if other.starts_with("metal") => Err(format!(
                    "--device {s}: gta1 supports CUDA GPUs only (use auto, cpu, cuda or cuda:N)"
                )),
                None => Err(bad()),
            },
        }
    }
}

impl std::fmt::Display for DeviceChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Auto => f.write_str("auto"),
            Self::Cpu => f.write_str("cpu"),
            Self::Cuda(n) => write!(f, "cuda:{n}"),
        }
    }
}

impl DeviceChoice {
    /// Opens the device. `cuda` on a build without CUDA, or where the driver shows no such device, is an error
    /// saying so and what to do; `auto` falls back to the CPU (logged).
    pub fn open(self) -> Result<Device, String> {
        match self {
            Self::Cpu => Ok(Device::Cpu),
            Self::Cuda(_) if !CUDA_BUILT => Err(format!("--device {self}: {BUILD_HINT}")),
            Self::Cuda(n) => open_cuda(n).map_err(|e| {
                format!(
                    "--device {self}: no CUDA device {n} ({e}). Check that the NVIDIA driver is loaded \
                     (nvidia-smi) and CUDA_VISIBLE_DEVICES, or use --device cpu"
                )
            }),
            Self::Auto if !CUDA_BUILT => Ok(Device::Cpu),
            Self::Auto => match open_cuda(0) {
                Ok(d) => Ok(d),
                Err(e) => {
                    tracing::info!("no CUDA device ({e}): running on the CPU");
                    Ok(Device::Cpu)
                }
            },
        }
    }
}

/// The CUDA device `n`: candle's error when the driver is missing (a stub library answers
/// `CUDA_ERROR_STUB_LIBRARY`) or shows no such device.
fn open_cuda(n: usize) -> Result<Device, String> {
    // candle panics inside cudarc on some driver errors rather than returning them: keep those an error too.
    match std::panic::catch_unwind(|| Device::new_cuda(n)) {
        Ok(Ok(d)) => Ok(d),
        Ok(Err(e)) => Err(first_line(&e.to_string())),
        Err(p) => Err(p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .map_or_else(|| "the CUDA driver failed".into(), |s| first_line(&s))),
    }
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or(s).trim().to_string()
}

thread_local! {
    static DEVICE_PATH_ON_CPU: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether the model's code takes the GPU's path on `device`: candle ops for every element-wise pass and
/// attention, sampling where the logits lie. True on a GPU; on the CPU only inside [`with_device_path`].
pub fn device_path(device: &Device) -> bool {
    !device.is_cpu() || DEVICE_PATH_ON_CPU.with(|c| c.get())
}

/// Runs `f` with the CPU taking the GPU's code path (no CPU kernel, no oneDNN: give the model
/// `Backend::Candle`), on this thread: so that every line a GPU runs, but for the CUDA kernels themselves, is
/// checked against the reference on a machine without one (`tests/parity_model.rs`).
pub fn with_device_path<R>(f: impl FnOnce() -> R) -> R {
    struct Reset(bool);
    impl Drop for Reset {
        fn drop(&mut self) {
            DEVICE_PATH_ON_CPU.with(|c| c.set(self.0));
        }
    }
    let _reset = Reset(DEVICE_PATH_ON_CPU.with(|c| c.replace(true)));
    f()
}

/// What the log, `/health` and `/v1/models` say about a device.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct DeviceInfo {
    /// `cpu` or `cuda:N`.
    pub device: String,
    /// The GPU's name (e.g. "NVIDIA H100 80GB HBM3"); absent on the CPU.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The GPU's memory in bytes, and what is free of it now; absent on the CPU.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory_total: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory_free: Option<u64>,
}

impl DeviceInfo {
    pub fn of(device: &Device) -> Self {
        let (name, memory) = gpu_facts(device);
        Self {
            device: label(device),
            name,
            memory_total: memory.map(|(_, t)| t),
            memory_free: memory.map(|(f, _)| f),
        }
    }
}

/// `cpu` or `cuda:N`.
pub fn label(device: &Device) -> String {
    match device {
        Device::Cpu => "cpu".into(),
        Device::Cuda(_) => format!("cuda:{}", cuda_ordinal(device)),
        other => format!("{other:?}").to_lowercase(),
    }
}

/// Whether `device` is a GPU (so oneDNN and the CPU kernels do not apply).
pub fn is_gpu(device: &Device) -> bool {
    !device.is_cpu()
}

/// Free and total bytes of a GPU's memory (None on the CPU, or when the driver cannot say).
pub fn gpu_memory(device: &Device) -> Option<(u64, u64)> {
    gpu_facts(device).1
}

/// Whether the GPU has bf16 products (compute capability 8.0 or later); false on the CPU.
#[cfg(feature = "cuda")]
pub fn gpu_computes_bf16(device: &Device) -> bool {
    device
        .as_cuda_device()
        .ok()
        .and_then(|d| d.cuda_stream().context().compute_capability().ok())
        .is_some_and(|(major, _)| major >= 8)
}

#[cfg(not(feature = "cuda"))]
pub fn gpu_computes_bf16(_: &Device) -> bool {
    false
}

#[cfg(feature = "cuda")]
fn cuda_ordinal(device: &Device) -> usize {
    device
        .as_cuda_device()
        .map(|d| d.cuda_stream().context().ordinal())
        .unwrap_or(0)
}

#[cfg(not(feature = "cuda"))]
fn cuda_ordinal(_: &Device) -> usize {
    0
}

#[cfg(feature = "cuda")]
fn gpu_facts(device: &Device) -> (Option<String>, Option<(u64, u64)>) {
    let Ok(d) = device.as_cuda_device() else {
        return (None, None);
    };
    let stream = d.cuda_stream();
    let ctx = stream.context();
    let memory = ctx
        .mem_get_info()
        .ok()
        .map(|(free, total)| (free as u64, total as u64));
    (ctx.name().ok(), memory)
}

#[cfg(not(feature = "cuda"))]
fn gpu_facts(_: &Device) -> (Option<String>, Option<(u64, u64)>) {
    (None, None)
}

/// The CUDA devices the tests run on besides the CPU: device 0 when this build has CUDA and the driver shows
/// it. With `GTA1_REQUIRE_CUDA=1` (the GPU check) a missing one is an error instead of being skipped, so a GPU
/// run cannot silently cover the CPU alone.
pub fn test_gpus() -> Vec<Device> {
    let required = std::env::var("GTA1_REQUIRE_CUDA").is_ok_and(|v| v == "1");
    match DeviceChoice::Cuda(0).open() {
        Ok(d) => vec![d],
        Err(e) if required => panic!("GTA1_REQUIRE_CUDA=1 but {e}"),
        Err(_) => vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn device_names_parse() {
        for (s, want) in [
            ("auto", DeviceChoice::Auto),
            ("cpu", DeviceChoice::Cpu),
            ("CPU", DeviceChoice::Cpu),
            ("cuda", DeviceChoice::Cuda(0)),
            ("cuda:1", DeviceChoice::Cuda(1)),
        ] {
            assert_eq!(s.parse::<DeviceChoice>().unwrap(), want, "{s}");
        }
        for bad in ["cuda:", "cuda:x", "tpu", "metal", "cuda:-1"] {
            let e = bad.parse::<DeviceChoice>().unwrap_err();
            assert!(e.contains(bad) && e.contains("cpu"), "{bad}: {e}");
        }
        assert_eq!(DeviceChoice::Cuda(3).to_string(), "cuda:3");
    }

    #[test]
    fn cpu_opens_and_says_so() {
        let d = DeviceChoice::Cpu.open().unwrap();
        assert!(d.is_cpu() && !is_gpu(&d));
        let info = DeviceInfo::of(&d);
        assert_eq!(info.device, "cpu");
        assert!(info.name.is_none() && info.memory_free.is_none());
        assert_eq!(
            serde_json::to_value(&info).unwrap(),
            serde_json::json!({"device": "cpu"})
        );
    }

    #[test]
    fn a_gpu_asked_of_a_build_without_cuda_says_how_to_get_one() {
        if CUDA_BUILT {
            return; // covered by the GPU check's `no CUDA device` case
        }
        let e = DeviceChoice::Cuda(0).open().unwrap_err();
        assert!(
            e.contains("--features cuda") && e.contains("--device cpu"),
            "{e}"
        );
        assert!(DeviceChoice::Auto.open().unwrap().is_cpu());
    }
}
