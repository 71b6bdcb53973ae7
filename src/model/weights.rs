//! Finding and opening checkpoint weights (spec §5): single or sharded safetensors, memory-mapped, in either
//! tensor-name scheme, exposed to the model under the legacy hub names (`visual.*`, `model.*`, `lm_head.*`).

use crate::error::{Error, Result};
use candle_core::{DType, Device};
use candle_nn::VarBuilder;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The `.safetensors` files of a checkpoint directory: `model.safetensors.index.json`'s shards if present, else
/// `model.safetensors`, else every `*.safetensors` file.
pub fn weight_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let index = dir.join("model.safetensors.index.json");
    if index.exists() {
        let v = super::config::read_json(&index)?;
        let map = v
            .get("weight_map")
            .and_then(|m| m.as_object())
            .ok_or_else(|| Error::Config {
                path: index.clone(),
                message: "no `weight_map` object".into(),
            })?;
        let mut files: Vec<String> = map
            .values()
            .filter_map(|f| f.as_str().map(String::from))
            .collect();
        files.sort();
        files.dedup();
        let paths: Vec<PathBuf> = files.iter().map(|f| dir.join(f)).collect();
        if let Some(missing) = paths.iter().find(|p| !p.exists()) {
            return Err(Error::Weights(format!(
                "shard {} listed in {} is missing",
                missing.display(),
                index.display()
            )));
        }
        return Ok(paths);
    }
    let single = dir.join("model.safetensors");
    if single.exists() {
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

/// Maps a stored tensor name to the legacy name the model asks for (spec §5.2, loader rule).
pub fn canonical_name(stored: &str) -> String {
    if let Some(rest) = stored.strip_prefix("model.visual.") {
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

/// Opens the weights memory-mapped, converting to `dtype` as each tensor is fetched.
pub fn var_builder(
    files: &[PathBuf],
    dtype: DType,
    device: &Device,
) -> Result<VarBuilder<'static>> {
    // SAFETY: the files are mapped read-only; the checkpoint must not be modified while the model is loaded,
    // the same contract as every mmap-based loader (transformers, candle).
    let st = unsafe { candle_core::safetensors::MmapedSafetensors::multi(files) }
        .map_err(|e| Error::Weights(format!("cannot open the safetensors files {files:?}: {e}")))?;
    let mut rename: HashMap<String, String> = HashMap::new();
    for (name, view) in st.tensors() {
        if !matches!(
            view.dtype(),
            safetensors::Dtype::BF16
                | safetensors::Dtype::F16
                | safetensors::Dtype::F32
                | safetensors::Dtype::F64
        ) {
            return Err(Error::Weights(format!(
                "tensor {name} is stored as {:?}; supported: bf16, f16, f32",
                view.dtype()
            )));
        }
        let canon = canonical_name(&name);
        if canon != name {
            rename.insert(canon, name);
        }
    }
    let vb = VarBuilder::from_backend(Box::new(st), dtype, device.clone());
    Ok(vb.rename_f(move |name: &str| {
        rename
            .get(name)
            .cloned()
            .unwrap_or_else(|| name.to_string())
    }))
}

#[cfg(test)]
mod tests {
    use super::canonical_name;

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
            ("model.embed_tokens.weight", "model.embed_tokens.weight"),
            ("lm_head.weight", "lm_head.weight"),
        ] {
            assert_eq!(canonical_name(stored), canon);
        }
    }
}
