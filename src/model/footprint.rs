//! How much memory a model will need, decided before any weight is read: the weights in the dtype they are
//! kept in, plus the working set of the largest image a call may send (docs/performance.md, "Memory").
//!
//! `--dtype auto` on a CPU without native bf16 computes in f32; f32 copies of a bf16 checkpoint would double
//! its memory (GTA1-7B: 33 GB), so the weights are kept as stored and widened at each product
//! ([`crate::backend::widening`]). This module checks the choice against the memory there is (the cgroup
//! limit or MemAvailable) and refuses, with what to try, when it cannot fit, instead of letting the kernel
//! kill the process half-way through loading.

use super::config::ModelConfig;
use crate::backend::int8::Quantize;
use crate::backend::WeightsChoice;
use crate::error::{Error, Result};
use candle_core::DType;

const GIB: f64 = (1u64 << 30) as f64;

/// `1.5 GiB`, `320 MiB`: sizes in messages.
pub fn human(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{:.1} GiB", bytes as f64 / GIB)
    } else {
        format!("{} MiB", bytes.div_ceil(1 << 20))
    }
}

/// `8,847,360`.
fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// One stored tensor: its shape and dtype.
#[derive(Debug, Clone)]
pub struct TensorInfo {
    /// The canonical name ([`super::weights::canonical_name`]).
    pub name: String,
    pub shape: Vec<usize>,
    pub dtype: DType,
}

/// Bytes a configuration needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Footprint {
    /// The weights as kept in memory.
    pub weights: u64,
    /// The largest of: loading (one tensor read, converted and packed beside the weights loaded so far), the
    /// vision tower and the prefill of a prompt with the largest image, plus the process itself.
    pub working: u64,
}

impl Footprint {
    pub fn total(&self) -> u64 {
        self.weights + self.working
    }
}

/// Memory the process may use, and where the figure comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Available {
    pub bytes: u64,
    pub source: String,
}

/// The chosen configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The dtype the product weights and token embeddings are kept in.
    pub storage: DType,
    pub footprint: Footprint,
    pub available: Option<Available>,
}

/// The checkpoint's dtype: that of most of its matrix elements.
pub fn checkpoint_dtype(tensors: &[TensorInfo]) -> DType {
    let mut by: Vec<(DType, usize)> = Vec::new();
    for t in tensors.iter().filter(|t| t.shape.len() >= 2) {
        let n: usize = t.shape.iter().product();
        match by.iter_mut().find(|(d, _)| *d == t.dtype) {
            Some((_, c)) => *c += n,
            None => by.push((t.dtype, n)),
        }
    }
    by.into_iter()
        .max_by_key(|&(_, n)| n)
        .map_or(DType::F32, |(d, _)| d)
}

/// The storage dtypes `choice` allows for products in `compute`, best first.
///
/// Auto keeps a half-precision checkpoint as it is when the products are f32: widening costs a pass over
/// each weight per product, which is small beside the product for prefill and the vision tower, and decode,
/// which is bound by reading the weights, reads half the bytes (measured in docs/performance.md); f32 weights
/// would only double the memory. Otherwise the weights are kept in the compute dtype.
pub fn storage_candidates(
    choice: WeightsChoice,
    checkpoint: DType,
    compute: DType,
) -> std::result::Result<Vec<DType>, String> {
    let half = |d: DType| matches!(d, DType::BF16 | DType::F16);
    match choice {
        WeightsChoice::Auto if compute == DType::F32 && half(checkpoint) => Ok(vec![checkpoint]),
        WeightsChoice::Auto => Ok(vec![compute]),
        explicit => {
            let d = explicit.dtype().expect("explicit choice");
            if d == compute || (compute == DType::F32 && half(d)) {
                Ok(vec![d])
            } else {
                Err(format!(
                    "--weights-dtype {}: weights are kept in the compute dtype ({compute:?}) or, for f32 \
                     products, in bf16 or f16; use --weights-dtype auto",
                    explicit.name()
                ))
            }
        }
    }
}

/// Bytes of the weights: matrices (rank ≥ 2: every product weight, the patch embedding, the token
/// embeddings) in `storage`, vectors (norms, biases) in `compute`.
pub fn weight_bytes(tensors: &[TensorInfo], storage: DType, compute: DType) -> u64 {
    tensors
        .iter()
        .map(|t| {
            let n: usize = t.shape.iter().product();
            let d = if t.shape.len() >= 2 { storage } else { compute };
            (n * d.size_in_bytes()) as u64
        })
        .sum()
}

/// Bytes of the weights with `--quantize int8`: every matrix (the token embeddings included) one byte per
/// element plus a scale and a sum per row (and room for the f32 columns of its exact inputs); vectors in
/// `compute`. The q/k/v weights are counted at the larger of that and `storage`: they stay unquantized where
/// the norm before them has outlier gains ([`crate::model::layers::Products::attention_input`]), which only
/// the gains' values tell, and the plan reads no tensor data.
pub fn int8_weight_bytes(tensors: &[TensorInfo], compute: DType, storage: DType) -> u64 {
    tensors
        .iter()
        .map(|t| {
            let n: usize = t.shape.iter().product();
            if t.shape.len() < 2 {
                return (n * compute.size_in_bytes()) as u64;
            }
            // int8 plus a scale and a sum per channel, and at most `ExactInputs::MAX` f32 columns.
            let int8 = (n + (8 + 4 * crate::backend::int8::ExactInputs::MAX) * t.shape[0]) as u64;
            if is_attention_input(&t.name) {
                int8.max((n * storage.size_in_bytes()) as u64)
            } else {
                int8
            }
        })
        .sum()
}

/// Whether a stored weight is a q/k/v projection (the decoder's `q_proj`/`k_proj`/`v_proj`, the vision
/// blocks' fused `attn.qkv`).
fn is_attention_input(name: &str) -> bool {
    [
        "q_proj.weight",
        "k_proj.weight",
        "v_proj.weight",
        "attn.qkv.weight",
    ]
    .iter()
    .any(|s| name.ends_with(s))
}

/// The process without the model (code, tokenizer, thread stacks, allocator slack).
const BASE_BYTES: u64 = 400 << 20;

/// Working set beyond the weights for images up to `max_pixels`, computing in `compute`.
///
/// Counted from the shapes: the tensors alive at the widest point of a vision block (its MLP: input,
/// normed input, gate|up, the product, the residual), of a decoder layer over the whole prompt, the KV
/// cache, and a widened tile when weights are widened; times 1.25 for the allocator's reuse of freed blocks
/// of other sizes. Measured against peak RSS (docs/performance.md): 1.26 GB above the weights for a 1080p
/// call on the 7B shapes with 2 decoder layers, where this gives 1.6 GB.
pub fn working_bytes(
    cfg: &ModelConfig,
    tensors: &[TensorInfo],
    max_pixels: usize,
    compute: DType,
    storage: DType,
) -> u64 {
    let v = &cfg.vision;
    let t = &cfg.text;
    let c = compute.size_in_bytes() as u64;
    let patch_side = v.patch_size.max(1) as u64;
    let patches = (max_pixels as u64 / (patch_side * patch_side)).max(1);
    let merge = (v.spatial_merge_size * v.spatial_merge_size).max(1) as u64;
    let (vh, vi) = (v.hidden_size as u64, v.intermediate_size as u64);
    // Per patch: pixel row (f32), x, normed, residual, gate|up, product, rotary tables (f32).
    let vision = patches * (v.patch_dim() as u64 * 4 + (3 * vh + 3 * vi) * c + vh * 4);
    let tokens = patches / merge + 512;
    let (th, ti) = (t.hidden_size as u64, t.intermediate_size as u64);
    let kv = (t.num_key_value_heads * t.head_dim()) as u64;
    let layer = tokens * ((3 * th + 2 * kv + 3 * ti) * c);
    let cache = tokens * t.kv_values_per_token() as u64 * c;
    let tile = if storage != compute {
        (crate::backend::widening::TILE_ELEMENTS * 4) as u64
    } else {
        0
    };
    let run = (vision.max(layer + cache) + tile) * 5 / 4;
    // Loading: beside the weights loaded so far, the tensor as read and its converted or packed copy (or the
    // parts of a fused product and their join).
    let largest = tensors
        .iter()
        .map(|t| {
            let n: usize = t.shape.iter().product();
            (n * t.dtype.size_in_bytes().max(storage.size_in_bytes())) as u64
        })
        .max()
        .unwrap_or(0);
    // A tensor kept as read is itself the weight; a converted one has its read copy beside it.
    let copies = if tensors.iter().any(|t| t.dtype != storage) {
        2
    } else {
        1
    };
    BASE_BYTES + run.max(copies * largest)
}

/// Picks the first candidate storage whose footprint fits `available`; with none fitting, an error that
/// says how much is needed, how much there is and what to try. `available: None` (unknown) accepts the
/// first candidate.
pub fn plan(
    cfg: &ModelConfig,
    tensors: &[TensorInfo],
    candidates: &[DType],
    compute: DType,
    max_pixels: usize,
    available: Option<Available>,
    quantize: Quantize,
) -> Result<Plan> {
    let footprint = |storage: DType, pixels: usize| Footprint {
        weights: match quantize {
            Quantize::Int8 => int8_weight_bytes(tensors, compute, storage),
            Quantize::None => weight_bytes(tensors, storage, compute),
        },
        working: working_bytes(cfg, tensors, pixels, compute, storage),
    };
    let Some(avail) = available else {
        let storage = candidates[0];
        return Ok(Plan {
            storage,
            footprint: footprint(storage, max_pixels),
            available: None,
        });
    };
    for &storage in candidates {
        let f = footprint(storage, max_pixels);
        if f.total() <= avail.bytes {
            return Ok(Plan {
                storage,
                footprint: f,
                available: Some(avail),
            });
        }
    }
    // Nothing fits: report the smallest candidate, and the largest image budget that would fit with it.
    let storage = *candidates
        .iter()
        .min_by_key(|&&s| footprint(s, max_pixels).total())
        .expect("at least one candidate");
    let f = footprint(storage, max_pixels);
    let mut hint = String::new();
    let floor = 28 * 28 * 64;
    if footprint(storage, floor).total() <= avail.bytes {
        // The working set grows with the pixels: halve until it fits, then report that budget.
        let mut p = max_pixels;
        while p > floor && footprint(storage, p).total() > avail.bytes {
            p /= 2;
        }
        hint = format!(
            "--max-pixels {p} (needs {}), or ",
            human(footprint(storage, p).total())
        );
    }
    if quantize == Quantize::None {
        let int8 = int8_weight_bytes(tensors, compute, storage)
            + working_bytes(cfg, tensors, max_pixels, compute, storage);
        if int8 <= avail.bytes {
            hint = format!(
                "{hint}--quantize int8 (needs {}, int8 weights), or ",
                human(int8)
            );
        }
    }
    // With --quantize int8 the product weights are int8 (only norms and biases stay in `storage`).
    let storage = match quantize {
        Quantize::Int8 => "int8".to_string(),
        Quantize::None => format!("{storage:?}").to_lowercase(),
    };
    Err(Error::Memory(format!(
        "the model needs about {} ({} of {storage} weights + {} working set for images up to {} pixels), but {} \
         is available ({}); try {hint}a smaller model (e.g. Qwen/Qwen2.5-VL-3B-Instruct), or a machine with \
         more memory",
        human(f.total()),
        human(f.weights),
        human(f.working),
        thousands(max_pixels),
        human(avail.bytes),
        avail.source,
    )))
}

/// The memory this process may use: `GTA1_MEMORY_AVAILABLE` when set (bytes, or with a K/M/G suffix), else
/// the smaller of the cgroup's room (limit − usage) and the system's MemAvailable; None when neither can be
/// read.
pub fn available_memory() -> Option<Available> {
    if let Ok(v) = std::env::var("GTA1_MEMORY_AVAILABLE") {
        if let Some(bytes) = parse_size(&v) {
            return Some(Available {
                bytes,
                source: "GTA1_MEMORY_AVAILABLE".into(),
            });
        }
        tracing::warn!("GTA1_MEMORY_AVAILABLE={v} is not a size (e.g. 20G); ignored");
    }
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let system = meminfo
        .as_deref()
        .and_then(mem_available)
        .map(|bytes| Available {
            bytes,
            source: "MemAvailable".into(),
        });
    let cgroup = std::fs::read_to_string("/proc/self/cgroup")
        .ok()
        .and_then(|c| cgroup_room(&c, &|p| std::fs::read_to_string(p).ok()));
    match (system, cgroup) {
        (Some(s), Some(c)) if c.bytes < s.bytes => Some(c),
        (Some(s), _) => Some(s),
        (None, c) => c,
    }
}

/// Device memory a GPU keeps for itself beyond weights and working set: the CUDA context and cuBLAS's
/// workspace (about 0.5 GiB on an H100), and the attention's score blocks in flight
/// ([`crate::model::attention::DEVICE_SCORE_BUDGET`] in f32, its softmax, and the weights in the model dtype).
pub const GPU_RESERVE: u64 =
    (512 << 20) + (crate::model::attention::DEVICE_SCORE_BUDGET as u64) * (4 + 4 + 2);

/// The memory a model on `device` may use, less `reserve` (what else must fit beside it, e.g. the prefix
/// cache's bound): on the CPU [`available_memory`]; on a GPU its free device memory less [`GPU_RESERVE`].
/// `GTA1_MEMORY_AVAILABLE` overrides both.
pub fn available_on(device: &candle_core::Device, reserve: u64) -> Option<Available> {
    let gpu = (!device.is_cpu() && std::env::var_os("GTA1_MEMORY_AVAILABLE").is_none())
        .then(|| crate::backend::device::DeviceInfo::of(device));
    let (bytes, source, reserve) = match gpu {
        Some(info) => {
            let free = info.memory_free?;
            let name = info.name.unwrap_or_else(|| "GPU".into());
            let source = format!("free memory of {} ({name})", info.device);
            (free, source, reserve + GPU_RESERVE)
        }
        None => {
            let a = available_memory()?;
            (a.bytes, a.source, reserve)
        }
    };
    Some(Available {
        bytes: bytes.saturating_sub(reserve),
        source: if reserve > 0 {
            format!(
                "{source}, less {} kept for caches and the device",
                human(reserve)
            )
        } else {
            source
        },
    })
}

/// `20G`, `512M`, `1.5G`, `123456` (bytes).
pub fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, mult) = match s.char_indices().last()? {
        (i, 'K' | 'k') => (&s[..i], 1u64 << 10),
        (i, 'M' | 'm') => (&s[..i], 1 << 20),
        (i, 'G' | 'g') => (&s[..i], 1 << 30),
        (i, 'T' | 't') => (&s[..i], 1 << 40),
        _ => (s, 1),
    };
    let v: f64 = num.trim().parse().ok()?;
    (v.is_finite() && v >= 0.0).then_some((v * mult as f64) as u64)
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Room left under this process's cgroup memory limit (v2 `memory.max − memory.current`, or v1
/// `memory.limit_in_bytes − memory.usage_in_bytes`); None without a limit. `read` reads a file.
fn cgroup_room(proc_cgroup: &str, read: &dyn Fn(&str) -> Option<String>) -> Option<Available> {
    let num = |p: &str| read(p).and_then(|s| s.trim().parse::<u64>().ok());
    for line in proc_cgroup.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        if controllers.is_empty() {
            let base = format!("/sys/fs/cgroup{}", path.trim_end_matches('/'));
            let Some(limit) = num(&format!("{base}/memory.max")) else {
                continue; // "max": no limit
            };
            let used = num(&format!("{base}/memory.current")).unwrap_or(0);
            return Some(Available {
                bytes: limit.saturating_sub(used),
                source: format!("cgroup limit {base}/memory.max"),
            });
        }
        if controllers.split(',').any(|c| c == "memory") {
            let base = format!("/sys/fs/cgroup/memory{}", path.trim_end_matches('/'));
            let limit = num(&format!("{base}/memory.limit_in_bytes"))?;
            if limit >= 1 << 60 {
                return None; // v1 writes "no limit" as a huge number
            }
            let used = num(&format!("{base}/memory.usage_in_bytes")).unwrap_or(0);
            return Some(Available {
                bytes: limit.saturating_sub(used),
                source: format!("cgroup limit {base}/memory.limit_in_bytes"),
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The real Qwen2.5-VL-7B config and the tensors of its checkpoint (bf16), from the shapes.
    fn seven_b() -> (ModelConfig, Vec<TensorInfo>) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/configs/qwen2.5-vl-7b");
        let cfg = ModelConfig::from_file(dir.join("config.json")).expect("7B config");
        let (t, v) = (&cfg.text, &cfg.vision);
        let bf = |name: &str, shape: Vec<usize>| TensorInfo {
            name: name.into(),
            shape,
            dtype: DType::BF16,
        };
        let kv = t.num_key_value_heads * t.head_dim();
        let mut ts = vec![
            bf(
                "model.embed_tokens.weight",
                vec![t.vocab_size, t.hidden_size],
            ),
            bf("lm_head.weight", vec![t.vocab_size, t.hidden_size]),
            bf(
                "visual.patch_embed.proj.weight",
                vec![v.hidden_size, v.patch_dim()],
            ),
        ];
        for l in 0..t.num_hidden_layers {
            let p = format!("model.layers.{l}.");
            ts.push(bf(
                &format!("{p}self_attn.q_proj.weight"),
                vec![t.hidden_size, t.hidden_size],
            ));
            for kv_proj in ["k_proj", "v_proj"] {
                ts.push(bf(
                    &format!("{p}self_attn.{kv_proj}.weight"),
                    vec![kv, t.hidden_size],
                ));
            }
            ts.push(bf(
                &format!("{p}self_attn.o_proj.weight"),
                vec![t.hidden_size, t.hidden_size],
            ));
            for mlp in ["gate_proj", "up_proj"] {
                ts.push(bf(
                    &format!("{p}mlp.{mlp}.weight"),
                    vec![t.intermediate_size, t.hidden_size],
                ));
            }
            ts.push(bf(
                &format!("{p}mlp.down_proj.weight"),
                vec![t.hidden_size, t.intermediate_size],
            ));
            ts.push(bf(
                &format!("{p}input_layernorm.weight"),
                vec![t.hidden_size],
            ));
        }
        for b in 0..v.depth {
            let p = format!("visual.blocks.{b}.");
            ts.push(bf(
                &format!("{p}attn.qkv.weight"),
                vec![3 * v.hidden_size, v.hidden_size],
            ));
            ts.push(bf(
                &format!("{p}attn.proj.weight"),
                vec![v.hidden_size, v.hidden_size],
            ));
            for mlp in ["gate_proj", "up_proj"] {
                ts.push(bf(
                    &format!("{p}mlp.{mlp}.weight"),
                    vec![v.intermediate_size, v.hidden_size],
                ));
            }
            ts.push(bf(
                &format!("{p}mlp.down_proj.weight"),
                vec![v.hidden_size, v.intermediate_size],
            ));
        }
        let m = v.hidden_size * 4;
        ts.push(bf("visual.merger.mlp.0.weight", vec![m, m]));
        ts.push(bf("visual.merger.mlp.2.weight", vec![v.out_hidden_size, m]));
        (cfg, ts)
    }

    fn gib(g: f64) -> Option<Available> {
        Some(Available {
            bytes: (g * GIB) as u64,
            source: "test".into(),
        })
    }

    #[test]
    fn a_bf16_checkpoint_computed_in_f32_stays_bf16() {
        let (cfg, ts) = seven_b();
        assert_eq!(checkpoint_dtype(&ts), DType::BF16);
        let c = storage_candidates(WeightsChoice::Auto, DType::BF16, DType::F32).unwrap();
        assert_eq!(c, vec![DType::BF16]);
        assert_eq!(
            storage_candidates(WeightsChoice::Auto, DType::BF16, DType::BF16).unwrap(),
            vec![DType::BF16]
        );
        assert_eq!(
            storage_candidates(WeightsChoice::Auto, DType::F32, DType::F32).unwrap(),
            vec![DType::F32]
        );
        assert!(storage_candidates(WeightsChoice::F16, DType::BF16, DType::BF16).is_err());
        // 7B: about 15.5 GiB of bf16 weights, twice that in f32.
        let w16 = weight_bytes(&ts, DType::BF16, DType::F32) as f64 / GIB;
        let w32 = weight_bytes(&ts, DType::F32, DType::F32) as f64 / GIB;
        assert!((15.0..16.5).contains(&w16), "{w16}");
        assert!((w32 / w16 - 2.0).abs() < 0.01);
        // GTA1's budget (4096·2160) fits 24 GiB with bf16 weights.
        let p = plan(
            &cfg,
            &ts,
            &c,
            DType::F32,
            4096 * 2160,
            gib(22.0),
            Quantize::None,
        )
        .unwrap();
        assert_eq!(p.storage, DType::BF16);
        assert!(p.footprint.total() as f64 / GIB <= 22.0);
    }

    /// Under int8 every matrix is one byte per weight but the q/k/v projections, counted at the storage dtype
    /// (they may stay unquantized); the 7B's int8 weights then take about half its bf16 ones.
    #[test]
    fn int8_weights_count_the_attention_inputs_unquantized() {
        let (_, ts) = seven_b();
        let int8 = int8_weight_bytes(&ts, DType::F32, DType::BF16);
        let renamed: Vec<TensorInfo> = ts
            .iter()
            .map(|t| TensorInfo {
                name: "other.weight".into(),
                ..t.clone()
            })
            .collect();
        let all_int8 = int8_weight_bytes(&renamed, DType::F32, DType::BF16);
        let attention: Vec<&TensorInfo> =
            ts.iter().filter(|t| is_attention_input(&t.name)).collect();
        // 28 layers × q, k, v and 32 vision blocks' fused qkv.
        assert_eq!(attention.len(), 28 * 3 + 32);
        let extra: u64 = attention
            .iter()
            .map(|t| {
                let n = (t.shape[0] * t.shape[1]) as u64;
                2 * n - (n + 72 * t.shape[0] as u64)
            })
            .sum();
        assert_eq!(int8 - all_int8, extra);
        let bf16 = weight_bytes(&ts, DType::BF16, DType::F32) as f64;
        let ratio = int8 as f64 / bf16;
        assert!((0.5..0.6).contains(&ratio), "{ratio}");
        // Stored in f32, the same weights count four bytes each.
        assert!(int8_weight_bytes(&ts, DType::F32, DType::F32) > int8);
    }

    #[test]
    fn the_first_candidate_that_fits_is_chosen() {
        let (cfg, ts) = seven_b();
        let both = [DType::F32, DType::BF16];
        let p = plan(
            &cfg,
            &ts,
            &both,
            DType::F32,
            1920 * 1080,
            gib(64.0),
            Quantize::None,
        )
        .unwrap();
        assert_eq!(p.storage, DType::F32);
        let p = plan(
            &cfg,
            &ts,
            &both,
            DType::F32,
            1920 * 1080,
            gib(22.0),
            Quantize::None,
        )
        .unwrap();
        assert_eq!(p.storage, DType::BF16);
        // Unknown memory: the first.
        let p = plan(
            &cfg,
            &ts,
            &both,
            DType::F32,
            1920 * 1080,
            None,
            Quantize::None,
        )
        .unwrap();
        assert_eq!(p.storage, DType::F32);
    }

    #[test]
    fn a_model_that_cannot_fit_is_refused_with_what_to_try() {
        let (cfg, ts) = seven_b();
        let c = [DType::BF16];
        // Too little for the weights alone: no pixel budget helps.
        let e = plan(
            &cfg,
            &ts,
            &c,
            DType::F32,
            4096 * 2160,
            gib(8.0),
            Quantize::None,
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Memory(_)));
        assert!(
            msg.contains("needs about") && msg.contains("8.0 GiB is available (test)"),
            "{msg}"
        );
        assert!(msg.contains("bf16 weights"), "{msg}");
        assert!(msg.contains("8,847,360 pixels"), "{msg}");
        assert!(
            msg.contains("smaller model") && !msg.contains("--max-pixels"),
            "{msg}"
        );
        // Enough for the weights but not for the largest images: a smaller --max-pixels that fits is named.
        let weights = weight_bytes(&ts, DType::BF16, DType::F32) as f64 / GIB;
        let e = plan(
            &cfg,
            &ts,
            &c,
            DType::F32,
            12_845_056,
            gib(weights + 2.0),
            Quantize::None,
        )
        .unwrap_err();
        let msg = e.to_string();
        let p: usize = msg
            .split("--max-pixels ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no --max-pixels in {msg}"));
        assert!(p < 12_845_056);
        assert!(plan(
            &cfg,
            &ts,
            &c,
            DType::F32,
            p,
            gib(weights + 2.0),
            Quantize::None
        )
        .is_ok());
    }

    #[test]
    fn memory_sizes_and_cgroup_limits_are_read() {
        assert_eq!(parse_size("20G"), Some(20 << 30));
        assert_eq!(parse_size("512m"), Some(512 << 20));
        assert_eq!(parse_size("1.5G"), Some(3 << 29));
        assert_eq!(parse_size("1234"), Some(1234));
        assert_eq!(parse_size("lots"), None);
        assert_eq!(parse_size("-1G"), None);
        assert_eq!(
            mem_available("MemTotal: 100 kB\nMemAvailable:   2048 kB\n"),
            Some(2 << 20)
        );
        let files = |f: &str| match f {
            "/sys/fs/cgroup/app/memory.max" => Some("1073741824\n".to_string()),
            "/sys/fs/cgroup/app/memory.current" => Some("73741824\n".to_string()),
            "/sys/fs/cgroup/free/memory.max" => Some("max\n".to_string()),
            "/sys/fs/cgroup/memory/job/memory.limit_in_bytes" => Some("2147483648".to_string()),
            "/sys/fs/cgroup/memory/job/memory.usage_in_bytes" => Some("1073741824".to_string()),
            _ => None,
        };
        let v2 = cgroup_room("0::/app\n", &files).unwrap();
        assert_eq!(v2.bytes, 1_000_000_000);
        assert!(cgroup_room("0::/free\n", &files).is_none());
        let v1 = cgroup_room("4:cpu:/x\n3:memory:/job\n", &files).unwrap();
        assert_eq!(v1.bytes, 1 << 30);
    }
}
