//! Where the matrix products run: candle's own gemm, or oneDNN loaded at run time (docs/performance.md).
//!
//! The model reaches the backend only through [`crate::model::layers::Linear`] and
//! [`crate::model::attention::attention`]; everything else stays plain candle, so the model code has one shape
//! whatever computes its products.

pub mod device;
pub mod int8;
pub mod onednn;
pub mod widening;

use candle_core::{DType, Device, Result, Tensor};
use onednn::OneDnn;

/// `--backend`: which library computes the matrix products.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum BackendKind {
    /// oneDNN when its library can be loaded, else candle (with a warning).
    #[default]
    Auto,
    /// oneDNN, or an error saying how to install it.
    Onednn,
    /// candle's gemm (any device candle supports).
    Candle,
}

/// `--dtype`: the compute dtype.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum DTypeChoice {
    /// bf16 on the oneDNN backend when the CPU computes bf16 natively (AMX or AVX-512 BF16), else f32.
    #[default]
    Auto,
    Bf16,
    F32,
    F16,
}

/// `--weights-dtype`: the dtype the product weights (and token embeddings) are kept in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum WeightsChoice {
    /// The checkpoint's bf16/f16 when the products are f32 (widened at each product), else the compute
    /// dtype; checked against the memory available before loading.
    #[default]
    Auto,
    Bf16,
    F16,
    F32,
}

impl WeightsChoice {
    /// The explicit choice that names `d` (f32 for any dtype other than bf16 and f16).
    pub fn of(d: DType) -> Self {
        match d {
            DType::BF16 => WeightsChoice::Bf16,
            DType::F16 => WeightsChoice::F16,
            _ => WeightsChoice::F32,
        }
    }

    pub fn dtype(self) -> Option<DType> {
        match self {
            WeightsChoice::Auto => None,
            WeightsChoice::Bf16 => Some(DType::BF16),
            WeightsChoice::F16 => Some(DType::F16),
            WeightsChoice::F32 => Some(DType::F32),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            WeightsChoice::Auto => "auto",
            WeightsChoice::Bf16 => "bf16",
            WeightsChoice::F16 => "f16",
            WeightsChoice::F32 => "f32",
        }
    }
}

/// The chosen backend. Cheap to copy; the oneDNN variant points at the process-wide library.
#[derive(Clone, Copy)]
pub enum Backend {
    Candle,
    OneDnn(&'static OneDnn),
}

impl std::fmt::Debug for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe())
    }
}

impl Backend {
    /// Resolves `--backend`. `Auto` without the library logs one warning (with the install hint) and runs on
    /// candle; `Onednn` without it is an error carrying the same hint.
    pub fn select(kind: BackendKind) -> std::result::Result<Backend, String> {
        match kind {
            BackendKind::Candle => Ok(Backend::Candle),
            BackendKind::Onednn => OneDnn::get().map(Backend::OneDnn),
            BackendKind::Auto => match OneDnn::get() {
                Ok(lib) => Ok(Backend::OneDnn(lib)),
                Err(e) => {
                    static WARNED: std::sync::Once = std::sync::Once::new();
                    WARNED.call_once(|| {
                        tracing::warn!("{e}; running the matrix products on candle (slower)")
                    });
                    Ok(Backend::Candle)
                }
            },
        }
    }

    /// `--backend` for a model on `device`: on a GPU the products run on candle's CUDA backend (cuBLAS), and
    /// oneDNN, a CPU library, is refused if named.
    pub fn select_for(kind: BackendKind, device: &Device) -> std::result::Result<Backend, String> {
        if device.is_cpu() {
            return Self::select(kind);
        }
        match kind {
            BackendKind::Onednn => Err(format!(
                "--backend onednn: oneDNN computes on the CPU only; on --device {} the products run on \
                 cuBLAS (use --backend auto or candle)",
                device::label(device)
            )),
            BackendKind::Auto | BackendKind::Candle => Ok(Backend::Candle),
        }
    }

    /// `--dtype` for a model on `device`: on a GPU, auto is bf16 where the GPU computes it (compute capability
    /// 8.0 and later: A100, H100, ...), else f32; every explicit dtype is taken as asked. On the CPU,
    /// [`Self::compute_dtype`].
    pub fn compute_dtype_for(
        &self,
        choice: DTypeChoice,
        device: &Device,
    ) -> std::result::Result<DType, String> {
        if device.is_cpu() {
            return self.compute_dtype(choice);
        }
        Ok(match choice {
            DTypeChoice::Auto if device::gpu_computes_bf16(device) => DType::BF16,
            other => self.dtype(other),
        })
    }

    /// The backend the environment asks for (`GTA1_BACKEND`, default auto), for tests and benches.
    pub fn from_env() -> std::result::Result<Backend, String> {
        let kind = match std::env::var("GTA1_BACKEND").as_deref() {
            Ok("candle") => BackendKind::Candle,
            Ok("onednn") => BackendKind::Onednn,
            Ok("auto") | Ok("") | Err(_) => BackendKind::Auto,
            Ok(other) => return Err(format!("GTA1_BACKEND={other}: use auto, onednn or candle")),
        };
        Self::select(kind)
    }

    /// Every backend this machine can run: candle, and oneDNN when its library loads. With
    /// `GTA1_REQUIRE_ONEDNN=1` (CI) a missing oneDNN is an error instead of being skipped, so a test run cannot
    /// silently cover only one backend.
    pub fn available() -> Vec<Backend> {
        let mut v = vec![Backend::Candle];
        match OneDnn::get() {
            Ok(lib) => v.push(Backend::OneDnn(lib)),
            Err(e) if std::env::var("GTA1_REQUIRE_ONEDNN").is_ok_and(|v| v == "1") => {
                panic!("GTA1_REQUIRE_ONEDNN=1 but {e}")
            }
            Err(_) => {}
        }
        v
    }

    /// `--dtype auto|…` on this backend.
    pub fn dtype(&self, choice: DTypeChoice) -> DType {
        match choice {
            DTypeChoice::F32 => DType::F32,
            DTypeChoice::Bf16 => DType::BF16,
            DTypeChoice::F16 => DType::F16,
            DTypeChoice::Auto => match self {
                Backend::OneDnn(lib) if lib.native_bf16() => DType::BF16,
                _ => DType::F32,
            },
        }
    }

    /// Whether this backend has products in `dtype` on this CPU (candle emulates every dtype it knows).
    pub fn computes(&self, dtype: DType) -> bool {
        match self {
            Backend::Candle => true,
            Backend::OneDnn(lib) => lib.computes(dtype),
        }
    }

    /// `--dtype` resolved, or a message saying why this CPU cannot compute in it and what works here
    /// (oneDNN has no bf16 or f16 products on CPUs without the instructions for them).
    pub fn compute_dtype(&self, choice: DTypeChoice) -> std::result::Result<DType, String> {
        let dtype = self.dtype(choice);
        match self {
            Backend::OneDnn(lib) if !self.computes(dtype) => {
                let needs = match dtype {
                    DType::F16 => "AVX-512 FP16 or AMX-FP16",
                    _ => "AVX-512 BF16 or AMX",
                };
                let name = format!("{dtype:?}").to_lowercase();
                Err(format!(
                    "--dtype {name}: oneDNN has no {name} products on this CPU (instruction set {}): they \
                     need {needs}. Use --dtype auto, which keeps bf16/f16 weights as stored and computes in \
                     f32 (the f32 results, half the weight memory), or --backend candle to emulate {name} (slow)",
                    lib.isa_name()
                ))
            }
            _ => Ok(dtype),
        }
    }

    /// [`Self::describe`] for a model on `device` (on a GPU: candle's CUDA backend, cuBLAS).
    pub fn describe_on(&self, device: &Device) -> String {
        match self {
            Backend::Candle if device::is_gpu(device) => "candle (CUDA, cuBLAS)".into(),
            _ => self.describe(),
        }
    }

    /// One line for the log: backend, library version and instruction set.
    pub fn describe(&self) -> String {
        match self {
            Backend::Candle => "candle".into(),
            Backend::OneDnn(lib) => format!(
                "oneDNN {} ({}, isa {})",
                lib.version,
                lib.path,
                lib.isa_name()
            ),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Backend::Candle => "candle",
            Backend::OneDnn(_) => "onednn",
        }
    }

    /// `a · b` (rank 2 to 4, equal batch dimensions, any strides) with the result, contiguous, in `out`: the
    /// products of attention. oneDNN reads strided views in place; candle reads rank 2 and 3 views with
    /// strided rows itself and gets contiguous copies of rank-4 ones (whose batch strides it cannot follow).
    pub fn matmul(&self, a: &Tensor, b: &Tensor, out: DType) -> Result<Tensor> {
        match self {
            Backend::OneDnn(lib) if a.device().is_cpu() => lib.matmul(a, b, out),
            _ if a.rank() > 3 => a.contiguous()?.matmul(&b.contiguous()?)?.to_dtype(out),
            _ => a.matmul(b)?.to_dtype(out),
        }
    }
}

/// Sets the worker threads of both pools, once, before any product runs: candle's rayon pool and oneDNN's
/// OpenMP team (through `OMP_NUM_THREADS`, read when the library loads). Idle OpenMP threads sleep at once
/// (`OMP_WAIT_POLICY=PASSIVE`) instead of spinning against the rayon threads that run the element-wise ops
/// between products. Variables the user set are left alone.
///
/// Must run before [`Backend::select`] and before other threads read the environment (call it first in main).
pub fn configure_threads(threads: Option<usize>) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // More threads than cores only adds contention (3,000 threads left a 0.1 s call unfinished after 20 s).
    let n = match threads.filter(|&n| n > 0) {
        Some(n) if n > cores => {
            tracing::warn!("--threads {n} is more than the {cores} cores available; using {cores}");
            cores
        }
        Some(n) => n,
        None => cores,
    };
    // SAFETY (set_var): called at start-up, before the program starts threads that read the environment.
    let threads = threads.map(|_| n);
    if threads.is_some() || std::env::var_os("OMP_NUM_THREADS").is_none() {
        std::env::set_var("OMP_NUM_THREADS", n.to_string());
    }
    if threads.is_some() || std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // candle sizes its gemm's parallelism from this variable, not from the rayon pool.
        std::env::set_var("RAYON_NUM_THREADS", n.to_string());
    }
    if std::env::var_os("OMP_WAIT_POLICY").is_none() {
        std::env::set_var("OMP_WAIT_POLICY", "PASSIVE");
    }
    // Fails only when the global pool already exists (a second call); its size then stays.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global();
    n
}
