//! Finding and opening checkpoint weights (spec §5): single or sharded safetensors, read tensor by tensor, in either
//! tensor-name scheme, exposed to the model under the legacy hub names (`visual.*`, `model.*`, `lm_head.*`).

use super::files;
use crate::error::{Error, Result};
use candle_core::{DType, Device, Shape, Tensor};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::VarBuilder;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The `.safetensors` files of a checkpoint directory: `model.safetensors.index.json`'s shards if present, else
/// `model.safetensors`, else every `*.safetensors` file. Shard names from the index must be plain names in
/// the folder (see [`files::check_plain_name`]); the files themselves are checked when opened.
pub fn weight_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let index = dir.join("model.safetensors.index.json");
    if files::present(&index) {
        let v = super::config::read_json(&index)?;
        let files = shard_names(&v, &index)?;
        let mut paths = Vec::with_capacity(files.len());
        for f in &files {
            paths.push(files::join_plain(
                dir,
                f,
                &format!("{}'s weight_map", index.display()),
            )?);
        }
        if let Some(missing) = paths.iter().find(|p| !files::present(p)) {
            return Err(Error::Weights(format!(
                "shard {} listed in {} is missing",
                missing.display(),
                index.display()
            )));
        }
        return Ok(paths);
    }
    let single = dir.join("model.safetensors");
    if files::present(&single) {
        return Ok(vec![single]);
    }
    let mut all: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .collect();
    all.sort();
    if all.is_empty() {
        return Err(Error::Weights(format!(
            "no model.safetensors, model.safetensors.index.json or *.safetensors in {}",
            dir.display()
        )));
    }
    Ok(all)
}

/// Shards an index may name: a bound on the files a hub download fetches and a load opens.
pub const MAX_SHARDS: usize = 1000;

/// The distinct shard names of an index's `weight_map` (sorted), every entry a string.
pub fn shard_names(index: &serde_json::Value, path: &Path) -> Result<Vec<String>> {
    let map = index
        .get("weight_map")
        .and_then(|m| m.as_object())
        .ok_or_else(|| Error::Config {
            path: path.to_path_buf(),
            message: "no `weight_map` object (it maps each tensor name to its shard file)".into(),
        })?;
    let mut files = Vec::new();
    for (tensor, f) in map {
        let f = f.as_str().ok_or_else(|| Error::Config {
            path: path.to_path_buf(),
            message: format!("`weight_map` entry {tensor:?} must be a shard file name, got {f}"),
        })?;
        files.push(f.to_string());
    }
    files.sort();
    files.dedup();
    if files.len() > MAX_SHARDS {
        return Err(Error::Config {
            path: path.to_path_buf(),
            message: format!(
                "`weight_map` names {} shard files; gta1 accepts at most {MAX_SHARDS} (the largest released \
                 checkpoints have under 100)",
                files.len()
            ),
        });
    }
    if files.is_empty() {
        return Err(Error::Config {
            path: path.to_path_buf(),
            message: "`weight_map` is empty".into(),
        });
    }
    Ok(files)
}

/// Maps a stored tensor name to the legacy name the model asks for (spec §5.2, loader rule).
pub fn canonical_name(stored: &str) -> String {
    if let Some(rest) = stored
        .strip_prefix("model.visual.")
        .or_else(|| stored.strip_prefix("vision_tower."))
        .or_else(|| stored.strip_prefix("model.vision_tower."))
    {
        format!("visual.{rest}")
    } else if let Some(rest) = stored.strip_prefix("model.language_model.") {
        format!("model.{rest}")
    } else if let Some(rest) = stored.strip_prefix("language_model.model.") {
        format!("model.{rest}")
    } else if let Some(rest) = stored.strip_prefix("language_model.lm_head.") {
        format!("lm_head.{rest}")
    } else {
        stored.to_string()
    }
}

/// Opens the weights for reading tensor by tensor, converting to `dtype` as each tensor is fetched.
pub fn var_builder(
    files: &[PathBuf],
    dtype: DType,
    device: &Device,
) -> Result<VarBuilder<'static>> {
    let reader = ShardReader::open(files)?;
    let vb = VarBuilder::from_backend(Box::new(reader), dtype, device.clone());
    Ok(vb)
}

/// Shape and dtype of every stored tensor, from the shards' headers alone (no tensor data is read): what
/// [`super::footprint`] sizes the model from before loading it.
pub fn tensor_infos(files: &[PathBuf]) -> Result<Vec<super::footprint::TensorInfo>> {
    let reader = ShardReader::open(files)?;
    Ok(reader
        .tensors
        .into_iter()
        .map(|(name, t)| super::footprint::TensorInfo {
            name,
            shape: t.shape,
            dtype: t.dtype,
        })
        .collect())
}

/// Where one stored tensor lives.
struct StoredTensor {
    file: usize,
    dtype: DType,
    shape: Vec<usize>,
    /// Absolute byte range in the file.
    start: u64,
    len: usize,
}

/// Reads safetensors shards with positioned reads, one tensor at a time, instead of mapping them.
///
/// Every weight ends up in a buffer of its own anyway (converted to the compute dtype, or packed for oneDNN),
/// so a mapping would only add the file's pages to the resident set while the model loads: with a mapping,
/// peak RSS was the checkpoint plus the model (9.9 GB for a 4.5 GB bf16 checkpoint); with reads it is the
/// model plus one tensor.
struct ShardReader {
    files: Vec<std::fs::File>,
    paths: Vec<PathBuf>,
    /// Keyed by the legacy name the model asks for (see [`canonical_name`]).
    tensors: HashMap<String, StoredTensor>,
}

impl ShardReader {
    fn open(paths: &[PathBuf]) -> Result<Self> {
        let mut files = Vec::new();
        let mut tensors = HashMap::new();
        for (i, path) in paths.iter().enumerate() {
            let (f, size) = files::open(path, files::Kind::Shard)?;
            for (name, t) in read_header(&f, size, path, i)? {
                if let Some(old) = tensors.insert(canonical_name(&name), t) {
                    if old.file != i {
                        return Err(Error::Weights(format!(
                            "tensor {name} is stored twice: in {} and in {}",
                            paths[old.file].display(),
                            path.display()
                        )));
                    }
                }
            }
            files.push(f);
        }
        Ok(Self {
            files,
            paths: paths.to_vec(),
            tensors,
        })
    }

    fn read(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        use std::os::unix::fs::FileExt;
        let t = self.tensors.get(name).ok_or_else(|| {
            candle_core::Error::Msg(format!("cannot find tensor {name} in the checkpoint"))
        })?;
        // Read straight into the tensor's own buffer: no byte copy beside it (the embeddings and head of a
        // 7B model are 1.1 GB each).
        fn read_as<T: candle_core::WithDType + Default + Clone>(
            file: &std::fs::File,
            t: &StoredTensor,
            dev: &Device,
        ) -> std::io::Result<candle_core::Result<Tensor>> {
            let mut v = vec![T::default(); t.len / std::mem::size_of::<T>()];
            // SAFETY: `v` owns exactly `t.len` initialised bytes; every bit pattern is a valid value of
            // these float types, and the file stores them little-endian, as this target does.
            let bytes = unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut u8, t.len) };
            file.read_exact_at(bytes, t.start)?;
            Ok(Tensor::from_vec(v, t.shape.as_slice(), dev))
        }
        let file = &self.files[t.file];
        let read = match t.dtype {
            DType::BF16 => read_as::<half::bf16>(file, t, dev),
            DType::F16 => read_as::<half::f16>(file, t, dev),
            DType::F32 => read_as::<f32>(file, t, dev),
            _ => read_as::<f64>(file, t, dev),
        };
        let x = read.map_err(|e| {
            candle_core::Error::Msg(format!(
                "cannot read tensor {name} from {}: {e}",
                self.paths[t.file].display()
            ))
        })??;
        x.to_dtype(dtype)
    }
}

/// Reads and checks one shard's header (safetensors format): the header length fits the file, the JSON parses
/// under the `safetensors` crate's own rules (integer shapes, offsets contiguous from 0 without overlap, each
/// tensor's byte length its shape's product times its dtype's size, no overflow), and the data ends exactly at
/// the end of the file. The file's bytes are never echoed: a foreign file gets "not a safetensors file".
/// `file` is the shard's index in the reader.
fn read_header(
    f: &std::fs::File,
    size: u64,
    path: &Path,
    file: usize,
) -> Result<Vec<(String, StoredTensor)>> {
    use std::os::unix::fs::FileExt;
    let bad = |m: String| Error::Weights(format!("{}: {m}", path.display()));
    let mut n = [0u8; 8];
    f.read_exact_at(&mut n, 0)
        .map_err(|_| bad(format!("not a safetensors file (only {size} bytes long)")))?;
    let n = u64::from_le_bytes(n);
    // The safetensors crate's own bound on a header (100 MB).
    const MAX_HEADER: u64 = 100_000_000;
    if n > MAX_HEADER || n.checked_add(8).is_none_or(|end| end > size) {
        return Err(bad(format!(
            "not a safetensors file (its first 8 bytes do not give a header length that fits a file of \
             {size} bytes)"
        )));
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact_at(&mut header, 8)
        .map_err(|e| Error::io(path, e))?;
    let meta: safetensors::tensor::Metadata = serde_json::from_slice(&header)
        .map_err(|e| bad(format!("not a valid safetensors header: {e}")))?;
    let data_len = meta.data_len() as u64;
    if 8 + n + data_len != size {
        return Err(bad(format!(
            "the header describes {data_len} bytes of tensor data, but the file holds {} after its \
             header (truncated or padded)",
            size - 8 - n
        )));
    }
    let mut out = Vec::new();
    for (name, info) in meta.tensors() {
        use safetensors::Dtype as D;
        let dtype = match info.dtype {
            D::BF16 => DType::BF16,
            D::F16 => DType::F16,
            D::F32 => DType::F32,
            D::F64 => DType::F64,
            other => {
                return Err(bad(format!(
                    "tensor {name} is stored as {other:?}; supported: bf16, f16, f32, f64"
                )))
            }
        };
        let (a, b) = info.data_offsets;
        out.push((
            name,
            StoredTensor {
                file,
                dtype,
                shape: info.shape.clone(),
                start: 8 + n + a as u64,
                len: b - a,
            },
        ));
    }
    Ok(out)
}

impl SimpleBackend for ShardReader {
    fn get(
        &self,
        s: Shape,
        name: &str,
        _: candle_nn::Init,
        dtype: DType,
        dev: &Device,
    ) -> candle_core::Result<Tensor> {
        if let Some(t) = self.tensors.get(name) {
            if t.shape != s.dims() {
                return Err(candle_core::Error::UnexpectedShape {
                    msg: format!("shape mismatch for {name}"),
                    expected: s,
                    got: t.shape.clone().into(),
                });
            }
        }
        self.read(name, dtype, dev)
    }

    fn get_unchecked(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        self.read(name, dtype, dev)
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }
}

#[cfg(test)]
mod tests {
    use super::canonical_name;
    use super::{tensor_infos, weight_files};

    fn scratch(tag: &str) -> crate::test_util::ScratchDir {
        crate::test_util::ScratchDir::new("gta1-weights", tag)
    }

    proptest::proptest! {
        /// What `fuzz/fuzz_targets/load_checkpoint.rs` fuzzes, as a property test that runs with every `cargo
        /// test`: a shard built from a header of arbitrary tensors (any dtype name, shape, offsets, including
        /// overflowing ones) and arbitrary data, or arbitrary bytes, is read or refused, never a panic; what is
        /// accepted lies inside the file.
        #[test]
        fn any_shard_is_read_or_refused(
            tensors in proptest::collection::vec(
                (0usize..6, proptest::collection::vec(0u64..5, 0..3), 0u64..64, 0u64..64, proptest::bool::ANY),
                0..4),
            data in 0usize..80,
            raw in proptest::collection::vec(proptest::num::u8::ANY, 0..64),
            use_raw in proptest::bool::ANY,
        ) {
            const DTYPES: [&str; 6] = ["F32", "BF16", "F16", "I8", "X", "F64"];
            let mut header = serde_json::Map::new();
            for (i, (dt, shape, a, b, huge)) in tensors.iter().enumerate() {
                let shape: Vec<u64> = if *huge { vec![1 << 62, 1 << 62] } else { shape.clone() };
                header.insert(format!("t{i}"), serde_json::json!({
                    "dtype": DTYPES[*dt], "shape": shape, "data_offsets": [a, if *huge { u64::MAX } else { *b }]}));
            }
            let bytes = if use_raw {
                raw.clone()
            } else {
                let h = serde_json::Value::Object(header).to_string();
                let mut v = (h.len() as u64).to_le_bytes().to_vec();
                v.extend_from_slice(h.as_bytes());
                v.resize(v.len() + data, 0);
                v
            };
            let dir = scratch("prop");
            std::fs::write(dir.join("model.safetensors"), &bytes).unwrap();
            let files = weight_files(&dir).unwrap();
            if let Ok(infos) = tensor_infos(&files) {
                let total: usize = infos
                    .iter()
                    .map(|t| t.shape.iter().product::<usize>() * t.dtype.size_in_bytes())
                    .sum();
                proptest::prop_assert!(total <= bytes.len());
            }
        }
    }

    #[test]
    fn both_name_schemes_map_to_legacy_names() {
        for (stored, canon) in [
            (
                "model.visual.blocks.0.attn.qkv.weight",
                "visual.blocks.0.attn.qkv.weight",
            ),
            (
                "model.language_model.layers.3.self_attn.q_proj.weight",
                "model.layers.3.self_attn.q_proj.weight",
            ),
            ("language_model.model.norm.weight", "model.norm.weight"),
            ("language_model.lm_head.weight", "lm_head.weight"),
            ("visual.merger.mlp.0.bias", "visual.merger.mlp.0.bias"),
            // OpenCUA's layout (vLLM's opencua.py maps these to the same modules).
            (
                "vision_tower.blocks.1.mlp.up_proj.weight",
                "visual.blocks.1.mlp.up_proj.weight",
            ),
            (
                "vision_tower.merger.ln_q.weight",
                "visual.merger.ln_q.weight",
            ),
            ("model.embed_tokens.weight", "model.embed_tokens.weight"),
            ("lm_head.weight", "lm_head.weight"),
        ] {
            assert_eq!(canonical_name(stored), canon);
        }
    }
}
