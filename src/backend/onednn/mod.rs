//! oneDNN matrix products, loaded at run time (docs/performance.md).
//!
//! Two kinds of product:
//! - [`PackedLinear`]: a checkpoint weight converted once, at load, into the blocked layout oneDNN's matmul
//!   prefers on this CPU (`format_tag any`, queried from a primitive built for a prefill-sized M), with the
//!   checkpoint tensor then dropped. Primitives are built lazily per row count M and cached, all reading the
//!   same packed weight, so prefill, decode and the vision tower share one copy.
//! - [`OneDnn::matmul`]: a batched product of two candle tensors in whatever strides they have (attention's
//!   `Q·Kᵀ` and `P·V`), primitives cached by shape and strides.
//!
//! oneDNN picks its kernel (AMX, AVX-512 BF16, AVX-512, AVX2) on the CPU it runs on.

pub mod ffi;

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, DType, Device, Layout, Result, Storage, Tensor, WithDType};
use ffi::*;
use std::collections::HashMap;
use std::ffi::{c_int, c_void, CStr};
use std::sync::{Arc, Mutex, OnceLock};

/// Row count the weights' layout is chosen for: prefill and the vision tower (hundreds to thousands of rows)
/// dominate a grounding call, and decode (M = 1) runs on the same layout at memory speed.
const PACK_FOR_ROWS: i64 = 1024;

/// Primitives per row count (or row count and tile width) kept for one weight: prefill lengths vary per
/// request, so beyond this many the cache keeps only decode's.
const ROWS_CACHE_LIMIT: usize = 64;

/// The cached primitive for `key`, or the one `build` makes, cached; a full cache keeps only the entries
/// of one row (decode's), whose row count is what `rows` reads from a key.
fn cached_by_rows<K: std::hash::Hash + Eq + Copy>(
    cache: &Mutex<HashMap<K, Arc<Primitive>>>,
    key: K,
    rows: fn(&K) -> usize,
    build: impl FnOnce() -> Result<Primitive>,
) -> Result<Arc<Primitive>> {
    if let Some(p) = cache.lock().expect("primitive cache").get(&key) {
        return Ok(p.clone());
    }
    let p = Arc::new(build()?);
    let mut cache = cache.lock().expect("primitive cache");
    if cache.len() >= ROWS_CACHE_LIMIT {
        cache.retain(|k, _| rows(k) == 1);
    }
    cache.insert(key, p.clone());
    Ok(p)
}

/// Rows of the small product that [`Int8Products::supports`] builds a primitive for.
const EPILOGUE_PROBE_ROWS: usize = 64;

/// Cached primitives for [`OneDnn::matmul`] beyond which the cache is emptied (each is a few KB).
const MATMUL_CACHE_LIMIT: usize = 4096;

fn err(msg: impl Into<String>) -> candle_core::Error {
    candle_core::Error::Msg(msg.into())
}

/// The loaded library, one CPU engine and the shape-keyed primitive cache.
pub struct OneDnn {
    api: Api,
    engine: dnnl_engine_t,
    /// "3.2.0 (hash …)".
    pub version: String,
    /// Where the library was found.
    pub path: String,
    isa: c_int,
    matmuls: Mutex<HashMap<MatmulKey, Arc<Primitive>>>,
}

// SAFETY: a oneDNN CPU engine may be shared between threads (primitive creation and execution are thread-safe
// in oneDNN v3); streams, which are not, are per thread (see `STREAMS`).
unsafe impl Send for OneDnn {}
unsafe impl Sync for OneDnn {}

static LIBRARY: OnceLock<std::result::Result<OneDnn, String>> = OnceLock::new();

/// How a user gets the library; appended to every "not found" message.
pub const INSTALL_HINT: &str = "install oneDNN v3 with `pip install onednn-cpu-gomp` (found without \
further setup in the active virtualenv or conda environment, ~/.local, or beside a python3 on PATH; or set \
GTA1_ONEDNN_LIBRARY=<prefix>/lib/libdnnl.so.3), or on Debian trixie `apt install libdnnl3.6`; or pass \
--backend candle";

/// The library file names oneDNN v3 installs.
const LIBRARY_NAMES: [&str; 2] = ["libdnnl.so.3", "libdnnl.so"];

/// Where to look for the library, in order: `GTA1_ONEDNN_LIBRARY` alone when set; else the active
/// virtualenv's and conda environment's `lib/` (where `pip install onednn-cpu-gomp` puts it), the system's
/// library search path (bare names, for `dlopen`), the user base `~/.local/lib` (`pip install --user`), and
/// the `lib/` of the prefix of every `python3` on PATH (the executable's directory's parent, and that of the
/// file it links to), found without running Python. `var` reads an environment variable.
/// Where distributions put shared libraries (searched for versioned oneDNN names).
const SYSTEM_LIBRARY_DIRS: [&str; 7] = [
    "/usr/local/lib",
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib64",
    "/usr/lib",
    "/lib/x86_64-linux-gnu",
    "/lib64",
];

/// The `libdnnl.so.3.N[.M]` files of `dir`, newest version first.
fn versioned_in(dir: &std::path::Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut found: Vec<(Vec<u64>, String)> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix("libdnnl.so.3.")?;
            let version: Vec<u64> = rest
                .split('.')
                .map(|p| p.parse().ok())
                .collect::<Option<_>>()?;
            Some((version, e.path().to_string_lossy().into_owned()))
        })
        .collect();
    found.sort_by(|a, b| b.0.cmp(&a.0));
    found.into_iter().map(|(_, p)| p).collect()
}

pub fn library_candidates(var: &dyn Fn(&str) -> Option<String>) -> Vec<String> {
    if let Some(p) = var("GTA1_ONEDNN_LIBRARY").filter(|p| !p.is_empty()) {
        return vec![p];
    }
    use std::path::{Path, PathBuf};
    let mut prefixes: Vec<PathBuf> = Vec::new();
    let mut later: Vec<PathBuf> = Vec::new();
    for v in ["VIRTUAL_ENV", "CONDA_PREFIX"] {
        if let Some(p) = var(v).filter(|p| !p.is_empty()) {
            prefixes.push(PathBuf::from(p));
        }
    }
    if let Some(home) = var("HOME").filter(|h| !h.is_empty()) {
        later.push(Path::new(&home).join(".local"));
    }
    for dir in var("PATH")
        .unwrap_or_default()
        .split(':')
        .filter(|d| !d.is_empty())
    {
        let exe = Path::new(dir).join("python3");
        if !exe.exists() {
            continue;
        }
        if let Some(prefix) = Path::new(dir).parent() {
            later.push(prefix.to_path_buf());
        }
        if let Some(prefix) = std::fs::canonicalize(&exe)
            .ok()
            .and_then(|real| real.parent()?.parent().map(Path::to_path_buf))
        {
            later.push(prefix);
        }
    }
    let in_prefix = |prefix: &Path| -> Vec<String> {
        LIBRARY_NAMES
            .iter()
            .map(|n| prefix.join("lib").join(n))
            .filter(|p| p.exists())
            .map(|p| p.to_string_lossy().into_owned())
            .collect()
    };
    let mut out: Vec<String> = prefixes.iter().flat_map(|p| in_prefix(p)).collect();
    out.extend(LIBRARY_NAMES.iter().map(|n| n.to_string()));
    out.extend(later.iter().flat_map(|p| in_prefix(p)));
    // Distributions install only versioned names (Debian trixie's libdnnl3.6: libdnnl.so.3.6 and .so.3.7,
    // no libdnnl.so.3): every libdnnl.so.3.N in the loader's path and the standard library folders,
    // newest first.
    let mut dirs: Vec<PathBuf> = var("LD_LIBRARY_PATH")
        .unwrap_or_default()
        .split(':')
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
        .collect();
    dirs.extend(SYSTEM_LIBRARY_DIRS.iter().map(PathBuf::from));
    for dir in dirs {
        out.extend(versioned_in(&dir));
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|c| seen.insert(c.clone()));
    out
}

impl OneDnn {
    /// The process-wide instance, loaded on first use from `GTA1_ONEDNN_LIBRARY` or the library search path.
    pub fn get() -> std::result::Result<&'static OneDnn, String> {
        LIBRARY
            .get_or_init(Self::load)
            .as_ref()
            .map_err(Clone::clone)
    }

    fn load() -> std::result::Result<OneDnn, String> {
        let candidates = library_candidates(&|v| std::env::var(v).ok());
        let mut tried = Vec::new();
        let (lib, path) = candidates
            .iter()
            .find_map(|c| {
                // SAFETY: loading a shared library runs its initialisers; oneDNN's are benign.
                match unsafe { libloading::Library::new(c) } {
                    Ok(l) => Some((l, c.clone())),
                    Err(e) => {
                        tried.push(format!("{c}: {e}"));
                        None
                    }
                }
            })
            .ok_or_else(|| {
                format!(
                    "oneDNN library not found ({}); {INSTALL_HINT}",
                    tried.join("; ")
                )
            })?;
        // SAFETY: the library exports the oneDNN v3 C API, whose signatures `ffi` declares.
        let api = unsafe { Api::new(lib) }
            .map_err(|e| format!("{path} is not a oneDNN v3 library ({e}); {INSTALL_HINT}"))?;
        let v = unsafe { &*(api.dnnl_version)() };
        if v.major != 3 {
            return Err(format!(
                "{path} is oneDNN {}.{}; gta1 needs v3; {INSTALL_HINT}",
                v.major, v.minor
            ));
        }
        let hash = if v.hash.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(v.hash) }
                .to_string_lossy()
                .into_owned()
        };
        let mut engine = std::ptr::null_mut();
        check(
            unsafe { (api.dnnl_engine_create)(&mut engine, DNNL_CPU, 0) },
            "engine_create",
        )
        .map_err(|e| e.to_string())?;
        let isa = unsafe { (api.dnnl_get_effective_cpu_isa)() };
        Ok(OneDnn {
            version: format!("{}.{}.{} ({hash})", v.major, v.minor, v.patch),
            path,
            isa,
            api,
            engine,
            matmuls: Mutex::new(HashMap::new()),
        })
    }

    /// The instruction set oneDNN's kernels use on this CPU.
    pub fn isa_name(&self) -> &'static str {
        let has = |bits: c_int| self.isa & bits == bits;
        if has(DNNL_CPU_ISA_AVX512_CORE_AMX) {
            "avx512_core_amx"
        } else if has(DNNL_CPU_ISA_AVX512_CORE_BF16) {
            "avx512_core_bf16"
        } else if has(DNNL_CPU_ISA_AVX512_CORE) {
            "avx512_core"
        } else if has(DNNL_CPU_ISA_AVX2) {
            "avx2"
        } else {
            "sse4.1"
        }
    }

    /// Whether oneDNN's int8 products sum `u8 × s8` pairs straight into 32 bits (VNNI: AVX2-VNNI, AVX-512
    /// VNNI and everything above it, AMX included), rather than through 16 bits (`vpmaddubsw`), which
    /// saturates for `u8` above 127. Decided by the ISA oneDNN runs (which `ONEDNN_MAX_CPU_ISA` may hold below
    /// the CPU's), not by the CPU.
    pub fn int8_sums_in_32_bits(&self) -> bool {
        self.isa & (DNNL_CPU_ISA_AVX2_VNNI_BIT | DNNL_CPU_ISA_AVX512_VNNI_BIT) != 0
    }

    /// Whether the CPU computes bf16 products natively (AMX or AVX-512 BF16), i.e. bf16 is the fast dtype.
    pub fn native_bf16(&self) -> bool {
        self.isa & DNNL_CPU_ISA_AVX512_CORE_BF16 == DNNL_CPU_ISA_AVX512_CORE_BF16
    }

    /// Whether this CPU has matmul kernels for `dtype` (asked of oneDNN with a small product, once per dtype).
    pub fn computes(&self, dtype: DType) -> bool {
        static CACHE: Mutex<Vec<(DType, bool)>> = Mutex::new(Vec::new());
        if let Some(&(_, ok)) = CACHE
            .lock()
            .expect("dtype cache")
            .iter()
            .find(|(d, _)| *d == dtype)
        {
            return ok;
        }
        let ok = (|| -> Result<()> {
            let d = dt(dtype)?;
            let src = self.md_tag(&[64, 64], d, DNNL_AB)?;
            let wei = self.md_tag(&[64, 64], d, DNNL_FORMAT_TAG_ANY)?;
            let dst = self.md_tag(&[64, 64], d, DNNL_AB)?;
            self.matmul_primitive(&src, wei.md, None, &dst, false)
                .map(|_| ())
        })()
        .is_ok();
        CACHE.lock().expect("dtype cache").push((dtype, ok));
        ok
    }

    fn md_tag(&self, dims: &[i64], dt: c_int, tag: c_int) -> Result<Md<'_>> {
        let mut md = std::ptr::null_mut();
        check(
            unsafe {
                (self.api.dnnl_memory_desc_create_with_tag)(
                    &mut md,
                    dims.len() as c_int,
                    dims.as_ptr(),
                    dt,
                    tag,
                )
            },
            "memory_desc_create_with_tag",
        )?;
        Ok(Md { api: &self.api, md })
    }

    fn md_strides(&self, dims: &[i64], dt: c_int, strides: &[i64]) -> Result<Md<'_>> {
        let mut md = std::ptr::null_mut();
        check(
            unsafe {
                (self.api.dnnl_memory_desc_create_with_strides)(
                    &mut md,
                    dims.len() as c_int,
                    dims.as_ptr(),
                    dt,
                    strides.as_ptr(),
                )
            },
            "memory_desc_create_with_strides",
        )?;
        Ok(Md { api: &self.api, md })
    }

    /// The blocked layout oneDNN's matmul prefers for a `K × N` weight in dtype `d` (`format_tag any`,
    /// queried from a primitive built for [`PACK_FOR_ROWS`] rows, never hard-coded: it differs between AMX,
    /// AVX-512 BF16 and AVX-512).
    fn preferred_weights(&self, k: i64, n: i64, d: c_int) -> Result<Md<'_>> {
        self.preferred_weights_for(k, n, [d, d, d])
    }

    fn preferred_weights_for(&self, k: i64, n: i64, dts: [c_int; 3]) -> Result<Md<'_>> {
        let any = self.md_tag(&[k, n], dts[1], DNNL_FORMAT_TAG_ANY)?;
        let src = self.md_tag(&[PACK_FOR_ROWS, k], dts[0], DNNL_AB)?;
        let dst = self.md_tag(&[PACK_FOR_ROWS, n], dts[2], DNNL_AB)?;
        let mut pd = std::ptr::null_mut();
        check(
            unsafe {
                (self.api.dnnl_matmul_primitive_desc_create)(
                    &mut pd,
                    self.engine,
                    src.md,
                    any.md,
                    std::ptr::null(),
                    dst.md,
                    std::ptr::null_mut(),
                )
            },
            "matmul_primitive_desc_create (packing)",
        )?;
        let mut md = std::ptr::null_mut();
        let cloned = check(
            unsafe {
                (self.api.dnnl_memory_desc_clone)(
                    &mut md,
                    (self.api.dnnl_primitive_desc_query_md)(pd, DNNL_QUERY_WEIGHTS_MD, 0),
                )
            },
            "memory_desc_clone",
        );
        unsafe { (self.api.dnnl_primitive_desc_destroy)(pd) };
        cloned?;
        Ok(Md { api: &self.api, md })
    }

    /// A reorder from memory laid out as `from` to memory laid out as `to` (with a dtype conversion when
    /// they differ).
    fn reorder_primitive(
        &self,
        from: const_dnnl_memory_desc_t,
        to: const_dnnl_memory_desc_t,
    ) -> Result<Primitive> {
        let mut rpd = std::ptr::null_mut();
        check(
            unsafe {
                (self.api.dnnl_reorder_primitive_desc_create)(
                    &mut rpd,
                    from,
                    self.engine,
                    to,
                    self.engine,
                    std::ptr::null_mut(),
                )
            },
            "reorder_primitive_desc_create",
        )?;
        let r = Primitive::from_pd(&self.api, rpd);
        unsafe { (self.api.dnnl_primitive_desc_destroy)(rpd) };
        r
    }

    fn matmul_primitive(
        &self,
        src: &Md,
        wei: const_dnnl_memory_desc_t,
        bias: Option<&Md>,
        dst: &Md,
        gelu: bool,
    ) -> Result<Primitive> {
        let chain = [PostOp::Eltwise(DNNL_ELTWISE_GELU_ERF)];
        let post_ops: &[PostOp] = if gelu { &chain } else { &[] };
        self.matmul_primitive_with(src, wei, bias, dst, None, post_ops)
    }

    /// A matmul primitive with `weight_scales_mask` (per-channel weight scales given at execution, as
    /// `DNNL_ARG_ATTR_SCALES | DNNL_ARG_WEIGHTS`) and `post_ops` in order (binary operands given at execution
    /// as `dnnl_arg_post_op(index) | DNNL_ARG_SRC_1`).
    fn matmul_primitive_with(
        &self,
        src: &Md,
        wei: const_dnnl_memory_desc_t,
        bias: Option<&Md>,
        dst: &Md,
        weight_scales_mask: Option<c_int>,
        post_ops: &[PostOp],
    ) -> Result<Primitive> {
        let mut attr = std::ptr::null_mut();
        check(
            unsafe { (self.api.dnnl_primitive_attr_create)(&mut attr) },
            "attr_create",
        )?;
        let attr = Attr {
            api: &self.api,
            attr,
        };
        // User-managed scratchpad: library-managed scratch is shared by every execution of a primitive, so
        // one primitive run on two threads at once (the shared shape cache) would corrupt its results.
        check(
            unsafe {
                (self.api.dnnl_primitive_attr_set_scratchpad_mode)(
                    attr.attr,
                    DNNL_SCRATCHPAD_MODE_USER,
                )
            },
            "set_scratchpad_mode",
        )?;
        if let Some(mask) = weight_scales_mask {
            check(
                unsafe {
                    (self.api.dnnl_primitive_attr_set_scales_mask)(
                        attr.attr,
                        DNNL_ARG_WEIGHTS,
                        mask,
                    )
                },
                "set_scales_mask",
            )?;
        }
        if !post_ops.is_empty() {
            let mut chain = std::ptr::null_mut();
            check(
                unsafe { (self.api.dnnl_post_ops_create)(&mut chain) },
                "post_ops_create",
            )?;
            let appended = post_ops
                .iter()
                .try_for_each(|op| {
                    let s = unsafe {
                        match op {
                            PostOp::Eltwise(alg) => {
                                (self.api.dnnl_post_ops_append_eltwise)(chain, *alg, 0.0, 0.0)
                            }
                            PostOp::Binary(alg, operand) => {
                                (self.api.dnnl_post_ops_append_binary)(chain, *alg, operand.md)
                            }
                            PostOp::Sum => (self.api.dnnl_post_ops_append_sum)(chain, 1.0, 0, 0),
                        }
                    };
                    check(s, "post_ops_append")
                })
                .and_then(|_| {
                    check(
                        unsafe { (self.api.dnnl_primitive_attr_set_post_ops)(attr.attr, chain) },
                        "set_post_ops",
                    )
                });
            unsafe { (self.api.dnnl_post_ops_destroy)(chain) };
            appended?;
        }
        let mut pd = std::ptr::null_mut();
        check(
            unsafe {
                (self.api.dnnl_matmul_primitive_desc_create)(
                    &mut pd,
                    self.engine,
                    src.md,
                    wei,
                    bias.map_or(std::ptr::null(), |b| b.md as *const c_void),
                    dst.md,
                    attr.attr,
                )
            },
            "matmul_primitive_desc_create",
        )?;
        let prim = Primitive::from_pd(&self.api, pd);
        unsafe { (self.api.dnnl_primitive_desc_destroy)(pd) };
        prim
    }

    /// Runs `prim` on this thread's stream with `args` (argument id, descriptor, buffer) and waits.
    fn execute(
        &self,
        prim: &Primitive,
        args: &[(c_int, const_dnnl_memory_desc_t, *mut c_void)],
        persistent: &[(c_int, dnnl_memory_t)],
    ) -> Result<()> {
        let mut mems = Vec::with_capacity(args.len());
        let mut exec = Vec::with_capacity(args.len() + persistent.len());
        let mut result = Ok(());
        for &(arg, md, ptr) in args {
            let mut m = std::ptr::null_mut();
            let s = unsafe { (self.api.dnnl_memory_create)(&mut m, md, self.engine, ptr) };
            if let Err(e) = check(s, "memory_create") {
                result = Err(e);
                break;
            }
            mems.push(m);
            exec.push(dnnl_exec_arg_t { arg, memory: m });
        }
        if result.is_ok() && !prim.scratchpad.is_null() {
            let ptr = SCRATCH.with(|s| {
                let mut s = s.borrow_mut();
                if s.len() < prim.scratchpad_bytes {
                    // 64-byte aligned: u64 elements keep 8, and oneDNN aligns inside its scratchpad.
                    s.resize(prim.scratchpad_bytes.div_ceil(8) + 8, 0);
                }
                s.as_mut_ptr() as *mut c_void
            });
            let mut m = std::ptr::null_mut();
            let st =
                unsafe { (self.api.dnnl_memory_create)(&mut m, prim.scratchpad, self.engine, ptr) };
            match check(st, "memory_create (scratchpad)") {
                Ok(()) => {
                    mems.push(m);
                    exec.push(dnnl_exec_arg_t {
                        arg: DNNL_ARG_SCRATCHPAD,
                        memory: m,
                    });
                }
                Err(e) => result = Err(e),
            }
        }
        if result.is_ok() {
            exec.extend(
                persistent
                    .iter()
                    .map(|&(arg, memory)| dnnl_exec_arg_t { arg, memory }),
            );
            result = self.with_stream(|stream| {
                check(
                    unsafe {
                        (self.api.dnnl_primitive_execute)(
                            prim.prim,
                            stream,
                            exec.len() as c_int,
                            exec.as_ptr(),
                        )
                    },
                    "primitive_execute",
                )?;
                check(
                    unsafe { (self.api.dnnl_stream_wait)(stream) },
                    "stream_wait",
                )
            });
        }
        for m in mems {
            unsafe { (self.api.dnnl_memory_destroy)(m) };
        }
        result
    }

    fn with_stream<T>(&self, f: impl FnOnce(dnnl_stream_t) -> Result<T>) -> Result<T> {
        STREAM.with(|cell| {
            let mut slot = cell.borrow_mut();
            if slot.is_none() {
                let mut s = std::ptr::null_mut();
                check(
                    unsafe {
                        (self.api.dnnl_stream_create)(
                            &mut s,
                            self.engine,
                            DNNL_STREAM_DEFAULT_FLAGS,
                        )
                    },
                    "stream_create",
                )?;
                *slot = Some(ThreadStream {
                    stream: s,
                    destroy: self.api.dnnl_stream_destroy,
                });
            }
            f(slot.as_ref().expect("stream just created").stream)
        })
    }

    /// `a · b` for `a: [.., M, K]`, `b: [.., K, N]` (rank 2 to 4, equal batch), any strides with a unit stride
    /// in one of the two last dimensions (others are made contiguous first); the result is contiguous in
    /// `out` dtype, accumulated in f32.
    pub fn matmul(&self, a: &Tensor, b: &Tensor, out: DType) -> Result<Tensor> {
        let a = strided_operand(a)?;
        let b = strided_operand(b)?;
        if a.dtype() != b.dtype() {
            return Err(err(format!(
                "matmul operands differ in dtype: {:?} and {:?}",
                a.dtype(),
                b.dtype()
            )));
        }
        let (ad, bd) = (a.dims(), b.dims());
        let r = ad.len();
        if r != bd.len()
            || !(2..=4).contains(&r)
            || ad[r - 1] != bd[r - 2]
            || ad[..r - 2] != bd[..r - 2]
        {
            return Err(err(format!("matmul shapes do not match: {ad:?} · {bd:?}")));
        }
        let mut od = ad.to_vec();
        od[r - 1] = bd[r - 1];
        let key = MatmulKey {
            dtypes: [dt(a.dtype())?, dt(b.dtype())?, dt(out)?],
            a: dims_strides(&a),
            b: dims_strides(&b),
            out: od.iter().map(|&d| d as i64).collect(),
        };
        let n_out: usize = od.iter().product();
        if n_out == 0 || ad[r - 1] == 0 {
            return Tensor::zeros(od, out, &Device::Cpu);
        }
        let a_md = self.md_strides(&key.a.0, key.dtypes[0], &key.a.1)?;
        let b_md = self.md_strides(&key.b.0, key.dtypes[1], &key.b.1)?;
        let o_md = self.md_tag(&key.out, key.dtypes[2], contiguous_tag(r))?;
        let prim = {
            let cached = self
                .matmuls
                .lock()
                .expect("matmul cache")
                .get(&key)
                .cloned();
            match cached {
                Some(p) => p,
                None => {
                    let p = Arc::new(self.matmul_primitive(&a_md, b_md.md, None, &o_md, false)?);
                    let mut cache = self.matmuls.lock().expect("matmul cache");
                    if cache.len() >= MATMUL_CACHE_LIMIT {
                        cache.clear();
                    }
                    cache.insert(key, p.clone());
                    p
                }
            }
        };
        let (sa, la) = a.storage_and_layout();
        let (sb, lb) = b.storage_and_layout();
        let pa = data_ptr(&sa, la)?;
        let pb = data_ptr(&sb, lb)?;
        with_output(out, n_out, od, |po| {
            self.execute(
                &prim,
                &[
                    (DNNL_ARG_SRC, a_md.md, pa),
                    (DNNL_ARG_WEIGHTS, b_md.md, pb),
                    (DNNL_ARG_DST, o_md.md, po),
                ],
                &[],
            )
        })
    }
}

thread_local! {
    /// This thread's scratch buffer for user-mode scratchpads, grown to the largest need seen.
    static SCRATCH: std::cell::RefCell<Vec<u64>> = const { std::cell::RefCell::new(Vec::new()) };
    /// oneDNN streams are not thread-safe: one per thread that runs products, destroyed with the thread.
    static STREAM: std::cell::RefCell<Option<ThreadStream>> = const { std::cell::RefCell::new(None) };
}

struct ThreadStream {
    stream: dnnl_stream_t,
    destroy: unsafe extern "C" fn(dnnl_stream_t) -> dnnl_status_t,
}

impl Drop for ThreadStream {
    fn drop(&mut self) {
        unsafe { (self.destroy)(self.stream) };
    }
}

fn check(status: dnnl_status_t, what: &str) -> Result<()> {
    if status == DNNL_SUCCESS {
        Ok(())
    } else {
        Err(err(format!(
            "oneDNN {what} failed: {} ({status})",
            status_name(status)
        )))
    }
}

/// An owned memory descriptor.
struct Md<'a> {
    api: &'a Api,
    md: dnnl_memory_desc_t,
}

impl Drop for Md<'_> {
    fn drop(&mut self) {
        unsafe { (self.api.dnnl_memory_desc_destroy)(self.md) };
    }
}

/// One step of a product's post-op chain, applied in order to the scaled sums before they are written.
enum PostOp<'a> {
    /// An element-wise function (`dnnl_alg_kind_t`).
    Eltwise(c_int),
    /// Add or multiply (`DNNL_BINARY_*`) by a second tensor broadcast to the output (`[1, N]` per column,
    /// `[M, 1]` per row, `[M, N]` whole).
    Binary(c_int, &'a Md<'a>),
    /// Add what the output buffer held before the product.
    Sum,
}

/// An owned primitive attribute.
struct Attr<'a> {
    api: &'a Api,
    attr: dnnl_primitive_attr_t,
}

impl Drop for Attr<'_> {
    fn drop(&mut self) {
        unsafe { (self.api.dnnl_primitive_attr_destroy)(self.attr) };
    }
}

/// An owned primitive (with the implementation name oneDNN chose, for logs and tests).
pub struct Primitive {
    prim: dnnl_primitive_t,
    /// Its scratchpad (user mode), or null when it needs none.
    scratchpad: dnnl_memory_desc_t,
    scratchpad_bytes: usize,
    implementation: String,
    destroy: unsafe extern "C" fn(dnnl_primitive_t) -> dnnl_status_t,
    destroy_md: unsafe extern "C" fn(dnnl_memory_desc_t) -> dnnl_status_t,
}

// SAFETY: oneDNN primitives are immutable after creation and may be executed from several threads at once.
unsafe impl Send for Primitive {}
unsafe impl Sync for Primitive {}

impl Primitive {
    fn from_pd(api: &Api, pd: dnnl_primitive_desc_t) -> Result<Self> {
        let mut impl_name: *const std::ffi::c_char = std::ptr::null();
        unsafe {
            (api.dnnl_primitive_desc_query)(
                pd,
                DNNL_QUERY_IMPL_INFO_STR,
                0,
                &mut impl_name as *mut _ as *mut c_void,
            )
        };
        let name = if impl_name.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(impl_name) }
                .to_string_lossy()
                .into_owned()
        };
        let mut scratchpad = std::ptr::null_mut();
        let md = unsafe { (api.dnnl_primitive_desc_query_md)(pd, DNNL_QUERY_SCRATCHPAD_MD, 0) };
        let mut scratchpad_bytes = 0;
        if !md.is_null() {
            scratchpad_bytes = unsafe { (api.dnnl_memory_desc_get_size)(md) };
            if scratchpad_bytes > 0 {
                check(
                    unsafe { (api.dnnl_memory_desc_clone)(&mut scratchpad, md) },
                    "memory_desc_clone (scratchpad)",
                )?;
            }
        }
        let mut p = std::ptr::null_mut();
        let created = check(
            unsafe { (api.dnnl_primitive_create)(&mut p, pd) },
            "primitive_create",
        );
        let this = Self {
            prim: p,
            scratchpad,
            scratchpad_bytes,
            implementation: name,
            destroy: api.dnnl_primitive_destroy,
            destroy_md: api.dnnl_memory_desc_destroy,
        };
        created.map(|_| this)
    }
}

impl Drop for Primitive {
    fn drop(&mut self) {
        unsafe {
            if !self.prim.is_null() {
                (self.destroy)(self.prim);
            }
            if !self.scratchpad.is_null() {
                (self.destroy_md)(self.scratchpad);
            }
        }
    }
}

#[derive(Clone, PartialEq, Eq, Hash)]
struct MatmulKey {
    dtypes: [c_int; 3],
    a: (Vec<i64>, Vec<i64>),
    b: (Vec<i64>, Vec<i64>),
    out: Vec<i64>,
}

fn dt(d: DType) -> Result<c_int> {
    match d {
        DType::F32 => Ok(DNNL_F32),
        DType::BF16 => Ok(DNNL_BF16),
        DType::F16 => Ok(DNNL_F16),
        other => Err(err(format!(
            "the oneDNN backend computes in f32, bf16 or f16, not {other:?}"
        ))),
    }
}

fn contiguous_tag(rank: usize) -> c_int {
    // dnnl_ab (2-D), dnnl_abc (3-D) and dnnl_abcd (4-D) are consecutive.
    DNNL_AB + rank as c_int - 2
}

fn dims_strides(t: &Tensor) -> (Vec<i64>, Vec<i64>) {
    let l = t.layout();
    (
        l.dims().iter().map(|&d| d as i64).collect(),
        l.stride().iter().map(|&s| s as i64).collect(),
    )
}

/// `t` itself when oneDNN can read its strides (a unit stride in one of the two inner dimensions, none zero),
/// else a contiguous copy.
fn strided_operand(t: &Tensor) -> Result<Tensor> {
    let l = t.layout();
    let r = l.dims().len();
    let st = l.stride();
    let ok = r >= 2
        && (st[r - 1] == 1 || st[r - 2] == 1)
        && st.iter().zip(l.dims()).all(|(&s, &d)| s > 0 || d == 1);
    if ok {
        Ok(t.clone())
    } else {
        t.contiguous()
    }
}

/// Address of the first element of `layout` in a CPU storage.
fn data_ptr(storage: &Storage, layout: &Layout) -> Result<*mut c_void> {
    let Storage::Cpu(cpu) = storage else {
        return Err(err(
            "the oneDNN backend runs on the CPU only: use --backend candle for other devices",
        ));
    };
    let off = layout.start_offset();
    let p = match cpu {
        CpuStorage::F32(v) => v[off..].as_ptr() as *const c_void,
        CpuStorage::BF16(v) => v[off..].as_ptr() as *const c_void,
        CpuStorage::F16(v) => v[off..].as_ptr() as *const c_void,
        other => {
            return Err(err(format!(
                "oneDNN products take f32, bf16 or f16 tensors, not {:?}",
                other.dtype()
            )))
        }
    };
    // oneDNN takes `void *` for every buffer; it only writes to destinations.
    Ok(p as *mut c_void)
}

/// Allocates a `dtype` output of `n` elements, lets `fill` write all of it through the pointer, and wraps it.
fn with_output(
    dtype: DType,
    n: usize,
    shape: Vec<usize>,
    fill: impl FnOnce(*mut c_void) -> Result<()>,
) -> Result<Tensor> {
    fn run<T: WithDType>(
        n: usize,
        shape: Vec<usize>,
        fill: impl FnOnce(*mut c_void) -> Result<()>,
    ) -> Result<Tensor> {
        let mut v: Vec<T> = Vec::with_capacity(n);
        fill(v.as_mut_ptr() as *mut c_void)?;
        // SAFETY: the primitive wrote all n elements of the destination (a dense buffer of exactly n).
        unsafe { v.set_len(n) };
        Tensor::from_vec(v, shape, &Device::Cpu)
    }
    match dtype {
        DType::F32 => run::<f32>(n, shape, fill),
        DType::BF16 => run::<half::bf16>(n, shape, fill),
        DType::F16 => run::<half::f16>(n, shape, fill),
        other => Err(err(format!("no oneDNN output in {other:?}"))),
    }
}

/// A weight `[out, in]` packed for `y = x Wᵀ + b` (optionally followed by exact GELU, fused as a post-op).
pub struct PackedLinear {
    lib: &'static OneDnn,
    weights: dnnl_memory_t,
    weights_md: dnnl_memory_desc_t,
    bias: Option<Tensor>,
    dtype: DType,
    in_dim: usize,
    out_dim: usize,
    gelu: bool,
    by_rows: Mutex<HashMap<usize, Arc<Primitive>>>,
}

// SAFETY: the packed weight memory is written once in `new` and only read afterwards.
unsafe impl Send for PackedLinear {}
unsafe impl Sync for PackedLinear {}

impl std::fmt::Debug for PackedLinear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PackedLinear")
            .field("in", &self.in_dim)
            .field("out", &self.out_dim)
            .field("dtype", &self.dtype)
            .field("gelu", &self.gelu)
            .finish()
    }
}

impl PackedLinear {
    /// Reorders `weight` (`[out, in]`, row-major as in the checkpoint) into oneDNN's preferred layout; the
    /// caller drops `weight` afterwards, so memory holds only the packed copy.
    pub fn new(
        lib: &'static OneDnn,
        weight: &Tensor,
        bias: Option<Tensor>,
        gelu: bool,
    ) -> Result<Self> {
        let (out_dim, in_dim) = weight.dims2()?;
        let dtype = weight.dtype();
        let d = dt(dtype)?;
        let weight = weight.contiguous()?;
        let (k, n) = (in_dim as i64, out_dim as i64);
        // Logical K×N; the checkpoint's [N, K] rows are the `ba` layout of it.
        let plain = lib.md_tag(&[k, n], d, DNNL_BA)?;
        let packed_md = lib.preferred_weights(k, n, d)?;
        let mut weights = std::ptr::null_mut();
        check(
            unsafe {
                (lib.api.dnnl_memory_create)(
                    &mut weights,
                    packed_md.md,
                    lib.engine,
                    DNNL_MEMORY_ALLOCATE,
                )
            },
            "memory_create (packed weights)",
        )?;
        let this = Self {
            lib,
            weights,
            weights_md: packed_md.md,
            bias: match bias {
                Some(b) => Some(b.to_dtype(dtype)?.reshape((1, out_dim))?.contiguous()?),
                None => None,
            },
            dtype,
            in_dim,
            out_dim,
            gelu,
            by_rows: Mutex::new(HashMap::new()),
        };
        std::mem::forget(packed_md); // owned by `this` now, destroyed in its Drop
        let reorder = lib.reorder_primitive(plain.md, this.weights_md)?;
        let (s, l) = weight.storage_and_layout();
        let p = data_ptr(&s, l)?;
        lib.execute(
            &reorder,
            &[(DNNL_ARG_FROM, plain.md, p)],
            &[(DNNL_ARG_TO, this.weights)],
        )?;
        Ok(this)
    }

    pub fn dtype(&self) -> DType {
        self.dtype
    }

    /// The oneDNN implementation used for `rows` rows (e.g. "brg:avx512_core_amx"), for logs and tests.
    pub fn implementation(&self, rows: usize) -> Result<String> {
        Ok(self.primitive(rows)?.implementation.clone())
    }

    fn primitive(&self, rows: usize) -> Result<Arc<Primitive>> {
        cached_by_rows(
            &self.by_rows,
            rows,
            |&r| r,
            || {
                let d = dt(self.dtype)?;
                let src = self
                    .lib
                    .md_tag(&[rows as i64, self.in_dim as i64], d, DNNL_AB)?;
                let dst = self
                    .lib
                    .md_tag(&[rows as i64, self.out_dim as i64], d, DNNL_AB)?;
                let bias = match self.bias {
                    Some(_) => Some(self.lib.md_tag(&[1, self.out_dim as i64], d, DNNL_AB)?),
                    None => None,
                };
                self.lib
                    .matmul_primitive(&src, self.weights_md, bias.as_ref(), &dst, self.gelu)
            },
        )
    }

    /// `x: [rows, in]` → `[rows, out]` in the weight's dtype (`x` is converted to it when it differs).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (rows, k) = x.dims2()?;
        if k != self.in_dim {
            return Err(err(format!(
                "linear expects {} input features, got {k}",
                self.in_dim
            )));
        }
        if rows == 0 {
            return Tensor::zeros((0, self.out_dim), self.dtype, &Device::Cpu);
        }
        let x = x.to_dtype(self.dtype)?.contiguous()?;
        let prim = self.primitive(rows)?;
        let d = dt(self.dtype)?;
        let src = self.lib.md_tag(&[rows as i64, k as i64], d, DNNL_AB)?;
        let dst = self
            .lib
            .md_tag(&[rows as i64, self.out_dim as i64], d, DNNL_AB)?;
        let bias_md = match self.bias {
            Some(_) => Some(self.lib.md_tag(&[1, self.out_dim as i64], d, DNNL_AB)?),
            None => None,
        };
        let (sx, lx) = x.storage_and_layout();
        let px = data_ptr(&sx, lx)?;
        let bias_guard = self.bias.as_ref().map(|b| b.storage_and_layout());
        let mut args = vec![(DNNL_ARG_SRC, src.md as const_dnnl_memory_desc_t, px)];
        if let (Some((sb, lb)), Some(md)) = (&bias_guard, &bias_md) {
            args.push((DNNL_ARG_BIAS, md.md, data_ptr(sb, lb)?));
        }
        with_output(
            self.dtype,
            rows * self.out_dim,
            vec![rows, self.out_dim],
            |po| {
                args.push((DNNL_ARG_DST, dst.md, po));
                self.lib
                    .execute(&prim, &args, &[(DNNL_ARG_WEIGHTS, self.weights)])
            },
        )
    }
}

/// The integer products of int8 weights ([`super::int8`]): `u8` activations `[rows, in]` times the `s8`
/// weights `[out, in]` (row-major, as quantized from the checkpoint's rows, read in place: the caller keeps
/// the one copy, which it also reads for outlier channels), summed exactly in `s32` `[rows, out]`. The caller
/// quantizes the activations and turns the sums back into real numbers (scales, zero point, bias).
pub struct Int8Products {
    lib: &'static OneDnn,
    in_dim: usize,
    out_dim: usize,
    by_rows: Mutex<HashMap<usize, Arc<Primitive>>>,
    scaled: Mutex<HashMap<(usize, Int8Epilogue), Arc<Primitive>>>,
    /// Epilogues this library has no fast kernel for (asked once each).
    unsupported: Mutex<Vec<Int8Epilogue>>,
    in_kernel: OnceLock<bool>,
}

/// What an int8 product does with its exact sums inside the one oneDNN call ([`Int8Products::forward_scaled`]):
/// `y = act(rs[m] · (ws[n] · Σ[m, n] + y₀[m, n] + zs[n]) + b[n])`, written in `dst`'s dtype, where `rs` is
/// each row's activation scale, `ws` each output channel's weight scale, `zs` the zero point's share
/// (already scaled by `ws`) and `y₀` what the output held (when `prefilled`; a share to add, divided by its
/// row's scale).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Int8Epilogue {
    pub dst: DType,
    /// `+ b[n]`.
    pub bias: bool,
    /// `+ y₀`: the output buffer holds a share to add.
    pub prefilled: bool,
    pub gelu: bool,
}

/// The per-call operands of [`Int8Products::forward_scaled`], named as in [`Int8Epilogue`].
pub struct Int8Scales<'a> {
    pub weight: &'a [f32],
    pub zero_share: &'a [f32],
    pub row: &'a [f32],
    pub bias: Option<&'a [f32]>,
}

impl Int8Products {
    pub fn new(lib: &'static OneDnn, out_dim: usize, in_dim: usize) -> Self {
        Self {
            lib,
            in_dim,
            out_dim,
            by_rows: Mutex::new(HashMap::new()),
            scaled: Mutex::new(HashMap::new()),
            unsupported: Mutex::new(Vec::new()),
            in_kernel: OnceLock::new(),
        }
    }

    /// Whether `epi` has a kernel here other than oneDNN's reference one (built once for a small product and
    /// remembered): where it has not, the caller turns the sums into numbers itself.
    pub fn supports(&self, epi: Int8Epilogue) -> bool {
        if self
            .unsupported
            .lock()
            .expect("epilogue list")
            .contains(&epi)
        {
            return false;
        }
        let ok = self.scaled_primitive(EPILOGUE_PROBE_ROWS, epi).is_ok();
        if !ok {
            self.unsupported.lock().expect("epilogue list").push(epi);
        }
        ok
    }

    /// The descriptors of a product with an epilogue: the source, weights and output, and the operands of its
    /// post-ops (per output column, per row). Written as a batch of one (`[1, M, ·]`): oneDNN 3.2's gemm-based
    /// int8 kernel takes a per-row operand only in that form (`[M, 1]` on a 2-D output sends it to the
    /// reference kernel).
    fn scaled_mds(&self, rows: usize, dst: DType) -> Result<[Md<'_>; 5]> {
        let (m, k, n) = (rows as i64, self.in_dim as i64, self.out_dim as i64);
        Ok([
            self.lib.md_tag(&[1, m, k], DNNL_U8, DNNL_ABC)?,
            // Logical K×N; the [N, K] rows are its transposed layout.
            self.lib.md_strides(&[1, k, n], DNNL_S8, &[k * n, 1, k])?,
            self.lib.md_tag(&[1, m, n], dt(dst)?, DNNL_ABC)?,
            self.lib.md_tag(&[1, 1, n], DNNL_F32, DNNL_ABC)?,
            self.lib.md_tag(&[1, m, 1], DNNL_F32, DNNL_ABC)?,
        ])
    }

    /// Whether oneDNN applies this product's post-ops inside its kernel (brgemm: in registers, as each block
    /// of sums is made) rather than in a pass of its own after the product (its gemm-based kernel); asked once.
    pub fn epilogue_in_kernel(&self) -> bool {
        *self.in_kernel.get_or_init(|| {
            let epi = Int8Epilogue {
                dst: DType::F32,
                bias: true,
                prefilled: false,
                gelu: false,
            };
            self.supports(epi)
                && self
                    .scaled_implementation(EPILOGUE_PROBE_ROWS, epi)
                    .is_ok_and(|i| i.starts_with("brg"))
        })
    }

    fn scaled_primitive(&self, rows: usize, epi: Int8Epilogue) -> Result<Arc<Primitive>> {
        cached_by_rows(
            &self.scaled,
            (rows, epi),
            |k| k.0,
            || {
                let [src, wei, dst, per_column, per_row] = self.scaled_mds(rows, epi.dst)?;
                // The sum comes first: oneDNN 3.2's gemm-based kernel takes it nowhere else (hence `y₀ / rs`).
                let mut chain = Vec::new();
                if epi.prefilled {
                    chain.push(PostOp::Sum);
                }
                chain.push(PostOp::Binary(DNNL_BINARY_ADD, &per_column));
                chain.push(PostOp::Binary(DNNL_BINARY_MUL, &per_row));
                if epi.bias {
                    chain.push(PostOp::Binary(DNNL_BINARY_ADD, &per_column));
                }
                if epi.gelu {
                    chain.push(PostOp::Eltwise(DNNL_ELTWISE_GELU_ERF));
                }
                // Weight scales per output channel: bit 2 of the `[1, K, N]` weight's dimensions.
                let p = self.lib.matmul_primitive_with(
                    &src,
                    wei.md,
                    None,
                    &dst,
                    Some(1 << 2),
                    &chain,
                )?;
                if p.implementation.starts_with("ref") {
                    return Err(err(format!(
                        "oneDNN has only its reference kernel ({}) for {epi:?}",
                        p.implementation
                    )));
                }
                Ok(p)
            },
        )
    }

    /// `xq: [rows, in]` (u8) times `q: [out, in]` (s8), turned into numbers as `epi` says, into `out`
    /// (`[rows, out]`, initialised when `epi.prefilled`, written whole otherwise).
    pub fn forward_scaled<T: WithDType>(
        &self,
        xq: &[u8],
        q: &[i8],
        rows: usize,
        epi: Int8Epilogue,
        scales: &Int8Scales,
        out: &mut [std::mem::MaybeUninit<T>],
    ) -> Result<()> {
        let n = self.out_dim;
        if xq.len() != rows * self.in_dim
            || q.len() != n * self.in_dim
            || out.len() != rows * n
            || T::DTYPE != epi.dst
            || scales.weight.len() != n
            || scales.zero_share.len() != n
            || scales.row.len() != rows
            || scales.bias.map_or(epi.bias, |b| b.len() != n || !epi.bias)
        {
            return Err(err("int8 operands of the wrong size"));
        }
        if rows == 0 {
            return Ok(());
        }
        let prim = self.scaled_primitive(rows, epi)?;
        let [src, wei, dst, per_column, per_row] = self.scaled_mds(rows, epi.dst)?;
        let per_channel = self.lib.md_tag(&[n as i64], DNNL_F32, DNNL_A)?;
        let ptr = |s: &[f32]| s.as_ptr() as *mut c_void;
        let mut args = vec![
            (
                DNNL_ARG_SRC,
                src.md as const_dnnl_memory_desc_t,
                xq.as_ptr() as *mut c_void,
            ),
            (DNNL_ARG_WEIGHTS, wei.md, q.as_ptr() as *mut c_void),
            (DNNL_ARG_DST, dst.md, out.as_mut_ptr() as *mut c_void),
            (
                DNNL_ARG_ATTR_SCALES | DNNL_ARG_WEIGHTS,
                per_channel.md,
                ptr(scales.weight),
            ),
        ];
        let first = usize::from(epi.prefilled);
        args.push((
            dnnl_arg_post_op(first) | DNNL_ARG_SRC_1,
            per_column.md,
            ptr(scales.zero_share),
        ));
        args.push((
            dnnl_arg_post_op(first + 1) | DNNL_ARG_SRC_1,
            per_row.md,
            ptr(scales.row),
        ));
        if let Some(b) = scales.bias {
            args.push((
                dnnl_arg_post_op(first + 2) | DNNL_ARG_SRC_1,
                per_column.md,
                ptr(b),
            ));
        }
        self.lib.execute(&prim, &args, &[])
    }

    /// The oneDNN implementation used for `rows` rows, for logs and tests.
    pub fn implementation(&self, rows: usize) -> Result<String> {
        Ok(self.primitive(rows)?.implementation.clone())
    }

    /// The same for the product with an epilogue.
    pub fn scaled_implementation(&self, rows: usize, epi: Int8Epilogue) -> Result<String> {
        Ok(self.scaled_primitive(rows, epi)?.implementation.clone())
    }

    fn mds(&self, rows: usize) -> Result<[Md<'_>; 3]> {
        let (k, n) = (self.in_dim as i64, self.out_dim as i64);
        Ok([
            self.lib.md_tag(&[rows as i64, k], DNNL_U8, DNNL_AB)?,
            // Logical K×N; the [N, K] rows are its `ba` layout.
            self.lib.md_tag(&[k, n], DNNL_S8, DNNL_BA)?,
            self.lib.md_tag(&[rows as i64, n], DNNL_S32, DNNL_AB)?,
        ])
    }

    fn primitive(&self, rows: usize) -> Result<Arc<Primitive>> {
        cached_by_rows(
            &self.by_rows,
            rows,
            |&r| r,
            || {
                let [src, wei, dst] = self.mds(rows)?;
                self.lib.matmul_primitive(&src, wei.md, None, &dst, false)
            },
        )
    }

    /// `xq: [rows, in]` (u8) times `q: [out, in]` (s8) → the exact sums `[rows, out]` (s32).
    pub fn forward(&self, xq: &[u8], q: &[i8], rows: usize) -> Result<Vec<i32>> {
        if xq.len() != rows * self.in_dim || q.len() != self.out_dim * self.in_dim {
            return Err(err("int8 operands of the wrong size"));
        }
        let mut out = vec![0i32; rows * self.out_dim];
        if rows == 0 {
            return Ok(out);
        }
        let prim = self.primitive(rows)?;
        let [src, wei, dst] = self.mds(rows)?;
        self.lib.execute(
            &prim,
            &[
                (DNNL_ARG_SRC, src.md, xq.as_ptr() as *mut c_void),
                (DNNL_ARG_WEIGHTS, wei.md, q.as_ptr() as *mut c_void),
                (DNNL_ARG_DST, dst.md, out.as_mut_ptr() as *mut c_void),
            ],
            &[],
        )?;
        Ok(out)
    }
}

/// The f32 products of half-precision weight tiles ([`super::widening`]): `act(x · tileᵀ + b)` as a dense
/// `[rows, nb]` block (a strided destination would make oneDNN fall back to its reference matmul).
///
/// Each tile is widened and packed in one oneDNN reorder (bf16/f16 rows → f32 in the blocked layout the f32
/// matmul prefers, into a per-thread buffer), so the product runs on packed weights as [`PackedLinear`]'s do:
/// one pass over the tile instead of a widening pass plus the matmul's own repacking of unpacked weights. Where
/// oneDNN has no such reorder, the tile is widened first and reordered from f32.
pub struct TileProducts {
    lib: &'static OneDnn,
    in_dim: usize,
    bias: bool,
    gelu: bool,
    /// Per (tile width, source dtype): the layout the product reads and how the tile gets there.
    packings: Mutex<HashMap<(usize, DType), Arc<TilePacking>>>,
    /// Per (rows, tile width, whether the product reads the widened rows as they are).
    by_shape: Mutex<HashMap<(usize, usize, bool), Arc<Primitive>>>,
}

/// The f32 layout a tile's product reads and the reorder that fills it from the tile's rows, or none: where
/// oneDNN has only its generic (`simple`) reorder from half precision, which on AVX2 took 0.9 s for a
/// 3,584 × 4,681 bf16 tile (the product itself 1.1 s), the tile is widened by [`crate::kernels::widen`]
/// and the product reads its f32 rows as they are.
struct TilePacking {
    /// The f32 layout the product reads the tile in.
    weights: Md<'static>,
    /// oneDNN's reorder from the tile's rows into `weights`, or none: the tile is widened by gta1 and the
    /// product reads its rows.
    reorder: Option<TileReorder>,
}

/// A reorder from a tile's rows (`rows`: logical K × nb in the tile's dtype) into a per-thread buffer of
/// `bytes`.
struct TileReorder {
    rows: Md<'static>,
    reorder: Primitive,
    bytes: usize,
}

// SAFETY: descriptors and primitives are immutable after creation (see `Primitive`).
unsafe impl Send for TilePacking {}
unsafe impl Sync for TilePacking {}

thread_local! {
    /// This thread's buffer for packed tiles, grown to the largest seen.
    static TILE_BUFFER: std::cell::RefCell<Vec<u64>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl TileProducts {
    pub fn new(lib: &'static OneDnn, in_dim: usize, bias: bool, gelu: bool) -> Self {
        Self {
            lib,
            in_dim,
            bias,
            gelu,
            packings: Mutex::new(HashMap::new()),
            by_shape: Mutex::new(HashMap::new()),
        }
    }

    fn packing(&self, nb: usize, src: DType) -> Result<Arc<TilePacking>> {
        if let Some(p) = self.packings.lock().expect("packings").get(&(nb, src)) {
            return Ok(p.clone());
        }
        let lib = self.lib;
        let (k, n) = (self.in_dim as i64, nb as i64);
        let packed = lib.preferred_weights(k, n, DNNL_F32)?;
        // Logical K × nb over the tile's [nb, K] rows.
        let rows = lib.md_strides(&[k, n], dt(src)?, &[1, k])?;
        let p = match lib.reorder_primitive(rows.md, packed.md) {
            Ok(r) if !r.implementation.starts_with("simple") || src == DType::F32 => TilePacking {
                reorder: Some(TileReorder {
                    bytes: unsafe { (lib.api.dnnl_memory_desc_get_size)(packed.md) },
                    rows,
                    reorder: r,
                }),
                weights: packed,
            },
            _ => TilePacking {
                weights: lib.md_strides(&[k, n], DNNL_F32, &[1, k])?,
                reorder: None,
            },
        };
        let p = Arc::new(p);
        self.packings
            .lock()
            .expect("packings")
            .insert((nb, src), p.clone());
        Ok(p)
    }

    fn primitive(&self, rows: usize, nb: usize, packing: &TilePacking) -> Result<Arc<Primitive>> {
        cached_by_rows(
            &self.by_shape,
            (rows, nb, packing.reorder.is_none()),
            |&(r, _, _)| r,
            || {
                let lib = self.lib;
                let (k, m, n) = (self.in_dim as i64, rows as i64, nb as i64);
                let src = lib.md_tag(&[m, k], DNNL_F32, DNNL_AB)?;
                let bias = lib.md_tag(&[1, n], DNNL_F32, DNNL_AB)?;
                let dst = lib.md_tag(&[m, n], DNNL_F32, DNNL_AB)?;
                lib.matmul_primitive(
                    &src,
                    packing.weights.md,
                    self.bias.then_some(&bias),
                    &dst,
                    self.gelu,
                )
            },
        )
    }

    /// The oneDNN implementation of the product of a `rows`-row input with an `nb`-channel tile, for logs
    /// and tests.
    pub fn implementation(&self, rows: usize, nb: usize) -> Result<String> {
        let packing = self.packing(nb, DType::BF16)?;
        Ok(self.primitive(rows, nb, &packing)?.implementation.clone())
    }

    /// Runs one tile: `x` `[rows, in]` f32 contiguous, `tile` `[nb, in]` bf16/f16 (or f32) contiguous, `bias`
    /// `[nb]` f32.
    ///
    /// # Safety
    /// `out` must point at `rows · nb` writable f32 elements that nobody else reads while this runs.
    pub unsafe fn run_into(
        &self,
        x: &Tensor,
        tile: &Tensor,
        bias: Option<&Tensor>,
        out: *mut f32,
    ) -> Result<()> {
        let (rows, k) = x.dims2()?;
        let (nb, kt) = tile.dims2()?;
        if k != self.in_dim || kt != k || bias.is_some() != self.bias {
            return Err(err(format!(
                "weight tile shapes do not match: x {:?}, tile {:?}",
                x.dims(),
                tile.dims()
            )));
        }
        let packing = self.packing(nb, tile.dtype())?;
        let prim = self.primitive(rows, nb, &packing)?;
        let tile = if packing.reorder.is_none() {
            crate::kernels::widen(tile)?
        } else {
            tile.contiguous()?
        };
        let lib = self.lib;
        let (m, n) = (rows as i64, nb as i64);
        let src = lib.md_tag(&[m, k as i64], DNNL_F32, DNNL_AB)?;
        let bias_md = lib.md_tag(&[1, n], DNNL_F32, DNNL_AB)?;
        let dst = lib.md_tag(&[m, n], DNNL_F32, DNNL_AB)?;
        TILE_BUFFER.with(|buf| {
            let (st, lt) = tile.storage_and_layout();
            let rows_of_tile = data_ptr(&st, lt)?;
            let mut buf = buf.borrow_mut();
            let weights = match &packing.reorder {
                Some(r) => {
                    if buf.len() * 8 < r.bytes {
                        buf.resize(r.bytes.div_ceil(8), 0);
                    }
                    let packed = buf.as_mut_ptr() as *mut c_void;
                    lib.execute(
                        &r.reorder,
                        &[
                            (DNNL_ARG_FROM, r.rows.md, rows_of_tile),
                            (DNNL_ARG_TO, packing.weights.md, packed),
                        ],
                        &[],
                    )?;
                    packed
                }
                None => rows_of_tile,
            };
            let (sx, lx) = x.storage_and_layout();
            let mut args = vec![
                (
                    DNNL_ARG_SRC,
                    src.md as const_dnnl_memory_desc_t,
                    data_ptr(&sx, lx)?,
                ),
                (DNNL_ARG_WEIGHTS, packing.weights.md, weights),
                (DNNL_ARG_DST, dst.md, out as *mut c_void),
            ];
            let bias_guard = bias.map(|b| b.storage_and_layout());
            if let Some((sb, lb)) = &bias_guard {
                args.push((DNNL_ARG_BIAS, bias_md.md, data_ptr(sb, lb)?));
            }
            lib.execute(&prim, &args, &[])
        })
    }
}

impl Drop for PackedLinear {
    fn drop(&mut self) {
        unsafe {
            (self.lib.api.dnnl_memory_destroy)(self.weights);
            (self.lib.api.dnnl_memory_desc_destroy)(self.weights_md);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::Backend;
    use crate::model::layers::{Epilogue, Linear, Products};
    use candle_core::Module;

    /// The library, or None where it is not installed (then `GTA1_REQUIRE_ONEDNN=1` makes it a failure).
    fn lib() -> Option<&'static OneDnn> {
        Backend::available().into_iter().find_map(|b| match b {
            Backend::OneDnn(l) => Some(l),
            Backend::Candle => None,
        })
    }

    fn rand(shape: &[usize], seed: u64) -> Tensor {
        crate::test_util::rand(shape, seed, 1)
    }

    /// max |a − b| / max |b|.
    fn rel_diff(a: &Tensor, b: &Tensor) -> f32 {
        crate::test_util::max_diff(a, b) / crate::test_util::max_abs(b).max(1e-12)
    }

    #[test]
    fn packed_linear_matches_candle_for_every_row_count() {
        let Some(lib) = lib() else { return };
        let (out, inp) = (70, 45);
        let w = rand(&[out, inp], 1);
        let b = rand(&[out], 2);
        for epilogue in [Epilogue::None, Epilogue::GeluErf] {
            let want = Linear::new(
                w.clone(),
                Some(b.clone()),
                epilogue,
                Products::new(Backend::Candle, DType::F32),
            )
            .unwrap();
            let got = Linear::new(
                w.clone(),
                Some(b.clone()),
                epilogue,
                Products::new(Backend::OneDnn(lib), DType::F32),
            )
            .unwrap();
            // Decode (1), odd sizes, one beyond the packing size, and a 3-D input.
            for rows in [1usize, 3, 17, 1025] {
                let x = rand(&[rows, inp], rows as u64);
                let d = rel_diff(&got.forward(&x).unwrap(), &want.forward(&x).unwrap());
                assert!(d < 1e-5, "{epilogue:?} rows {rows}: {d}");
            }
            let x = rand(&[2, 5, inp], 9);
            assert_eq!(got.forward(&x).unwrap().dims(), &[2, 5, out]);
            assert!(rel_diff(&got.forward(&x).unwrap(), &want.forward(&x).unwrap()) < 1e-5);
            // Zero rows is an empty result, not an error.
            let empty = got
                .forward(&Tensor::zeros((0, inp), DType::F32, &Device::Cpu).unwrap())
                .unwrap();
            assert_eq!(empty.dims(), &[0, out]);
        }
        // bf16 weights and inputs: within bf16 rounding of the f32 product (where this CPU has bf16 products).
        if !lib.computes(DType::BF16) {
            return;
        }
        let want = Linear::new(
            w.clone(),
            Some(b.clone()),
            Epilogue::None,
            Products::new(Backend::Candle, DType::F32),
        )
        .unwrap();
        let wb = w.to_dtype(DType::BF16).unwrap();
        let got = Linear::new(
            wb,
            Some(b.clone()),
            Epilogue::None,
            Products::new(Backend::OneDnn(lib), DType::BF16),
        )
        .unwrap();
        let x = rand(&[33, inp], 5);
        let y = got.forward(&x.to_dtype(DType::BF16).unwrap()).unwrap();
        assert_eq!(y.dtype(), DType::BF16);
        let d = rel_diff(&y, &want.forward(&x).unwrap());
        assert!(d < 2e-2, "bf16: {d}");
        assert!(got.implementation(33).unwrap().len() > 2);
    }

    #[test]
    fn strided_and_batched_products_match_candle() {
        let Some(lib) = lib() else { return };
        let a = rand(&[3, 7, 16], 1);
        let b = rand(&[3, 11, 16], 2); // used transposed: [3, 16, 11] with a unit stride in the middle dim
        let want = a.matmul(&b.t().unwrap()).unwrap();
        let got = lib.matmul(&a, &b.t().unwrap(), DType::F32).unwrap();
        assert!(rel_diff(&got, &want) < 1e-6);
        // A narrowed view (offset into the storage) and 2-D operands.
        let a2 = a.get(1).unwrap().narrow(0, 2, 4).unwrap();
        let b2 = b.get(2).unwrap().t().unwrap();
        let got = lib.matmul(&a2, &b2, DType::F32).unwrap();
        assert!(rel_diff(&got, &a2.matmul(&b2).unwrap()) < 1e-6);
        // A broadcast operand (stride 0) is made contiguous, not misread.
        let row = rand(&[1, 16], 3).broadcast_as((5, 16)).unwrap();
        let got = lib.matmul(&row, &b2, DType::F32).unwrap();
        assert!(rel_diff(&got, &row.contiguous().unwrap().matmul(&b2).unwrap()) < 1e-6);
        // bf16 in, f32 out (where this CPU has bf16 products).
        if lib.computes(DType::BF16) {
            let (ab, bb) = (
                a.to_dtype(DType::BF16).unwrap(),
                b.to_dtype(DType::BF16).unwrap(),
            );
            let got = lib.matmul(&ab, &bb.t().unwrap(), DType::F32).unwrap();
            assert_eq!(got.dtype(), DType::F32);
            assert!(rel_diff(&got, &want) < 1e-2);
        }
        // Rank 4 through permuted views, as the windowed attention reads token-major rows: [r, H, len, D]
        // from [r, len, H, D] storage, and the keys transposed in place.
        let rows = rand(&[2, 5, 3, 8], 4);
        let keys = rand(&[2, 5, 3, 8], 5);
        let q4 = rows.permute((0, 2, 1, 3)).unwrap();
        let kt4 = keys.permute((0, 2, 3, 1)).unwrap();
        let got = lib.matmul(&q4, &kt4, DType::F32).unwrap();
        assert_eq!(got.dims(), &[2, 3, 5, 5]);
        let want4 = q4
            .contiguous()
            .unwrap()
            .matmul(&kt4.contiguous().unwrap())
            .unwrap();
        assert!(rel_diff(&got, &want4) < 1e-6);
        // Mismatched shapes are an error.
        assert!(lib.matmul(&a, &b, DType::F32).is_err());
    }

    #[test]
    fn one_primitive_on_several_threads_at_once_gives_the_same_results() {
        let Some(lib) = lib() else { return };
        let a = rand(&[8, 64, 96], 1);
        let b = rand(&[8, 96, 80], 2);
        let want = lib.matmul(&a, &b, DType::F32).unwrap();
        std::thread::scope(|s| {
            let hs: Vec<_> = (0..4)
                .map(|_| {
                    s.spawn(|| {
                        for _ in 0..20 {
                            let got = lib.matmul(&a, &b, DType::F32).unwrap();
                            assert_eq!(rel_diff(&got, &want), 0.0);
                        }
                    })
                })
                .collect();
            for h in hs {
                h.join().unwrap();
            }
        });
    }

    /// A distribution's versioned names (no `libdnnl.so.3` link): found in the loader's path, the newest
    /// 3.x first, after every unversioned candidate.
    #[test]
    fn versioned_library_names_are_found_newest_first() {
        let dir =
            std::env::temp_dir().join(format!("gta1-onednn-versioned-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in [
            "libdnnl.so.3.6",
            "libdnnl.so.3.7",
            "libdnnl.so.3.10.1",
            "libdnnl.so.2.7",
            "libdnnl.so.3.x",
        ] {
            std::fs::write(dir.join(n), b"").unwrap();
        }
        let d = dir.to_string_lossy().into_owned();
        let found = library_candidates(&|v: &str| (v == "LD_LIBRARY_PATH").then(|| d.clone()));
        let mine: Vec<&String> = found.iter().filter(|c| c.starts_with(&d)).collect();
        let names: Vec<String> = mine
            .iter()
            .map(|p| p.rsplit('/').next().unwrap().to_string())
            .collect();
        assert_eq!(
            names,
            ["libdnnl.so.3.10.1", "libdnnl.so.3.7", "libdnnl.so.3.6"],
            "{found:?}"
        );
        let first_versioned = found.iter().position(|c| c.starts_with(&d)).unwrap();
        assert!(
            found[..first_versioned].iter().any(|c| c == "libdnnl.so.3"),
            "{found:?}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_library_is_found_where_pip_puts_it() {
        let root = std::env::temp_dir().join(format!("gta1-onednn-find-{}", std::process::id()));
        let venv = root.join("venv");
        let user = root.join("home");
        let py = root.join("python");
        for d in [
            venv.join("lib"),
            user.join(".local/lib"),
            py.join("lib"),
            py.join("bin"),
        ] {
            std::fs::create_dir_all(d).unwrap();
        }
        for lib in [
            venv.join("lib/libdnnl.so.3"),
            user.join(".local/lib/libdnnl.so.3"),
            py.join("lib/libdnnl.so.3"),
        ] {
            std::fs::write(lib, b"").unwrap();
        }
        std::fs::write(py.join("bin/python3"), b"").unwrap();
        let env = |venv_set: bool| {
            let (venv, user, py) = (venv.clone(), user.clone(), py.clone());
            move |v: &str| match v {
                "VIRTUAL_ENV" if venv_set => Some(venv.to_string_lossy().into_owned()),
                "HOME" => Some(user.to_string_lossy().into_owned()),
                "PATH" => Some(format!("/nonexistent:{}", py.join("bin").display())),
                _ => None,
            }
        };
        let found = library_candidates(&env(true));
        let at = |p: &std::path::Path| found.iter().position(|c| c == &p.to_string_lossy());
        // The active virtualenv first, then the system's search path, then ~/.local and python3's prefix.
        assert_eq!(at(&venv.join("lib/libdnnl.so.3")), Some(0), "{found:?}");
        assert_eq!(found[1], "libdnnl.so.3");
        assert!(
            at(&user.join(".local/lib/libdnnl.so.3")).unwrap() > 1,
            "{found:?}"
        );
        assert!(at(&py.join("lib/libdnnl.so.3")).is_some(), "{found:?}");
        // Without a virtualenv the python3 on PATH still finds its prefix's copy.
        let found = library_candidates(&env(false));
        assert!(found
            .iter()
            .any(|c| c == &py.join("lib/libdnnl.so.3").to_string_lossy()));
        // An explicit path is the only candidate.
        let only =
            library_candidates(&|v| (v == "GTA1_ONEDNN_LIBRARY").then(|| "/x/libdnnl.so.3".into()));
        assert_eq!(only, vec!["/x/libdnnl.so.3".to_string()]);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn weight_tiles_run_on_optimised_kernels() {
        let Some(lib) = lib() else { return };
        let t = TileProducts::new(lib, 256, true, false);
        for (rows, nb) in [(64, 128), (1000, 96), (5, 4681)] {
            let name = t.implementation(rows, nb).unwrap();
            assert!(!name.starts_with("ref"), "rows {rows} nb {nb}: {name}");
            // Nor is a half-precision tile reordered by oneDNN's generic loop (it cost as much as the
            // product on AVX2): widened by gta1 instead.
            for dtype in [DType::BF16, DType::F16] {
                let packing = t.packing(nb, dtype).unwrap();
                if let Some(r) = &packing.reorder {
                    assert!(
                        !r.reorder.implementation.starts_with("simple"),
                        "{dtype:?} tile of {nb}: reorder {}",
                        r.reorder.implementation
                    );
                }
            }
        }
    }

    #[test]
    fn isa_and_version_are_reported() {
        let Some(lib) = lib() else { return };
        assert!(lib.version.starts_with("3."), "{}", lib.version);
        assert!(!lib.isa_name().is_empty());
        assert!(Backend::OneDnn(lib).describe().contains(lib.isa_name()));
    }
}
