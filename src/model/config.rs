//! Checkpoint configuration: `config.json` in its three dialects, `preprocessor_config.json` and
//! `generation_config.json` (spec §6.2, §1.1, §2.4).
//!
//! Fields are looked up by name rather than through one serde struct because the same field lives in different
//! places depending on who saved the checkpoint: flat at the top level (hub), under `text_config` (transformers
//! 4.5x), with rope settings in `rope_scaling` or `rope_parameters` (v5). Absent keys take the transformers class
//! defaults, which differ from the released checkpoints' values (spec §6.2, last paragraph).

use super::files;
use crate::error::{Error, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The Qwen2 decoder ("text model") hyper-parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct TextConfig {
    pub vocab_size: usize,
    pub hidden_size: usize,
    pub intermediate_size: usize,
    pub num_hidden_layers: usize,
    pub num_attention_heads: usize,
    pub num_key_value_heads: usize,
    pub rms_norm_eps: f64,
    pub rope_theta: f64,
    /// How token positions are numbered: M-RoPE's three axes, or one axis (OpenCUA-based checkpoints).
    pub positions: Positions,
    /// Split of the rotary half-dimension between the T, H and W axes (spec §4.3); with 1-D positions all of
    /// it on T (every axis then carries the same position, which is 1-D RoPE).
    pub mrope_section: Vec<usize>,
    pub max_position_embeddings: usize,
}

impl TextConfig {
    pub fn head_dim(&self) -> usize {
        self.hidden_size / self.num_attention_heads
    }
    /// Key and value numbers one token keeps in the KV cache: every layer, K and V, every KV head.
    pub fn kv_values_per_token(&self) -> usize {
        self.num_hidden_layers * 2 * self.num_key_value_heads * self.head_dim()
    }
}

/// Position numbering of the decoder (spec §4.4), chosen as vLLM chooses it: M-RoPE exactly when the
/// checkpoint's rope settings carry an `mrope_section`, else 1-D positions `0..L` over the expanded sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Positions {
    /// Three axes (T, H, W): image tokens take their grid coordinates (Qwen2.5-VL).
    MRope,
    /// One axis: token i is at position i, image tokens included (OpenCUA; Salesforce's OpenCUA-based GTA1
    /// checkpoints, which declare `qwen2_5_vl` without `mrope_section`).
    Linear,
}

/// The model families gta1 loads, by `model_type` of `config.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// `qwen2_5_vl` (or no `model_type`, as in some hub configs): Qwen2.5-VL and its fine-tunes.
    Qwen25VL,
    /// `opencua`: Qwen2.5-VL's vision tower under `vision_config`, a Qwen2 decoder under `text_config`, the
    /// image token named by `media_placeholder_token_id` (xlang-ai/OpenCUA, `configuration_opencua.py`).
    OpenCua,
}

/// The vision tower hyper-parameters (spec §3).
#[derive(Debug, Clone, PartialEq)]
pub struct VisionConfig {
    pub depth: usize,
    pub hidden_size: usize,
    pub intermediate_size: usize,
    pub num_heads: usize,
    pub in_channels: usize,
    pub out_hidden_size: usize,
    pub patch_size: usize,
    pub spatial_merge_size: usize,
    pub temporal_patch_size: usize,
    pub window_size: usize,
    pub fullatt_block_indexes: Vec<usize>,
    pub tokens_per_second: usize,
}

impl VisionConfig {
    pub fn head_dim(&self) -> usize {
        self.hidden_size / self.num_heads
    }
    /// Length of one flattened patch row: C·T·P·P (1176 for the released models).
    pub fn patch_dim(&self) -> usize {
        self.in_channels * self.temporal_patch_size * self.patch_size * self.patch_size
    }
    /// Window side in merged tokens (spec §3.3): 112 / 2 / 14 = 4.
    pub fn window_merged(&self) -> usize {
        self.window_size / self.spatial_merge_size / self.patch_size
    }
}

/// Everything in `config.json` the model needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelConfig {
    pub text: TextConfig,
    pub vision: VisionConfig,
    pub image_token_id: u32,
    pub video_token_id: u32,
    pub vision_start_token_id: u32,
    pub vision_end_token_id: u32,
    pub eos_token_ids: Vec<u32>,
    /// Informational: the loader ties the head exactly when `lm_head.weight` is absent (spec §4.6).
    pub tie_word_embeddings: bool,
    /// `architectures` of `config.json` (e.g. `Qwen2_5_VLForConditionalGeneration`); empty when absent.
    pub architectures: Vec<String>,
    /// `model_type` of `config.json` (e.g. `qwen2_5_vl`); empty when absent.
    pub model_type: String,
    pub family: Family,
}

/// `preprocessor_config.json` (spec §1.1).
#[derive(Debug, Clone, PartialEq)]
pub struct PreprocessorConfig {
    pub min_pixels: usize,
    pub max_pixels: usize,
    pub patch_size: usize,
    pub temporal_patch_size: usize,
    pub merge_size: usize,
    pub image_mean: [f32; 3],
    pub image_std: [f32; 3],
}

impl Default for PreprocessorConfig {
    /// The class defaults of `Qwen2VLImageProcessor` (not the checkpoints' values). The literals are the
    /// reference's OPENAI_CLIP_MEAN/STD as written there, rounded to f32 the same way.
    #[allow(clippy::excessive_precision)]
    fn default() -> Self {
        Self {
            min_pixels: 56 * 56,
            max_pixels: 28 * 28 * 1280,
            patch_size: 14,
            temporal_patch_size: 2,
            merge_size: 2,
            image_mean: [0.481_454_66, 0.457_827_5, 0.408_210_73],
            image_std: [0.268_629_54, 0.261_302_58, 0.275_777_11],
        }
    }
}

impl PreprocessorConfig {
    /// Resize factor: patch · merge = 28.
    pub fn factor(&self) -> usize {
        self.patch_size * self.merge_size
    }
}

/// `generation_config.json` (spec §2.4). Only what decoding needs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GenerationDefaults {
    pub eos_token_ids: Vec<u32>,
    pub pad_token_id: Option<u32>,
    pub do_sample: bool,
    pub temperature: Option<f64>,
    pub top_p: Option<f64>,
    pub top_k: Option<usize>,
    pub repetition_penalty: Option<f64>,
}

/// Reads a checkpoint's JSON file into a [`Value`] (a regular file inside the checkpoint, at most
/// [`files::Kind::Json`]'s cap: see [`files::open`]).
pub(crate) fn read_json(path: &Path) -> Result<Value> {
    let text = files::read(path, files::Kind::Json)?;
    serde_json::from_slice(&text).map_err(|e| Error::Config {
        path: path.into(),
        message: format!("not valid JSON: {e}"),
    })
}

/// "an object", "a list", ... for error messages (configs and request bodies).
pub(crate) fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

/// Looks a key up in a sequence of JSON objects, first hit wins, with a typed conversion and a clear error.
struct Lookup<'a> {
    path: &'a Path,
    scopes: Vec<&'a Value>,
}

impl<'a> Lookup<'a> {
    fn raw(&self, key: &str) -> Option<&'a Value> {
        self.scopes
            .iter()
            .filter_map(|s| s.get(key))
            .find(|v| !v.is_null())
    }

    fn err(&self, key: &str, want: &str, got: &Value) -> Error {
        Error::Config {
            path: self.path.into(),
            message: format!("`{key}` must be {want}, got {got}"),
        }
    }

    fn usize_or(&self, key: &str, default: usize) -> Result<usize> {
        match self.raw(key) {
            None => Ok(default),
            Some(v) => v
                .as_u64()
                .and_then(|x| usize::try_from(x).ok())
                .ok_or_else(|| self.err(key, "a non-negative integer", v)),
        }
    }

    /// A size or count in `lo..=hi`: the bounds keep every product and sum the model computes from sizes
    /// within `usize` (the largest released checkpoint's values are far inside them).
    fn count_or(&self, key: &str, default: usize, lo: usize, hi: usize) -> Result<usize> {
        let x = self.usize_or(key, default)?;
        if !(lo..=hi).contains(&x) {
            return Err(self.err(key, &format!("an integer from {lo} to {hi}"), &x.into()));
        }
        Ok(x)
    }

    fn f64_or(&self, key: &str, default: f64) -> Result<f64> {
        match self.raw(key) {
            None => Ok(default),
            Some(v) => v.as_f64().ok_or_else(|| self.err(key, "a number", v)),
        }
    }

    /// A finite number in the open interval `(lo, hi)`.
    fn f64_in(&self, key: &str, default: f64, lo: f64, hi: f64) -> Result<f64> {
        let x = self.f64_or(key, default)?;
        if !(x.is_finite() && x > lo && x < hi) {
            let got = self.raw(key).cloned().unwrap_or(Value::Null);
            return Err(self.err(
                key,
                &format!("a finite number greater than {lo:e} and less than {hi:e}"),
                &got,
            ));
        }
        Ok(x)
    }

    fn bool_or(&self, key: &str, default: bool) -> Result<bool> {
        match self.raw(key) {
            None => Ok(default),
            Some(v) => v.as_bool().ok_or_else(|| self.err(key, "true or false", v)),
        }
    }

    fn usize_list_or(&self, key: &str, default: &[usize]) -> Result<Vec<usize>> {
        match self.raw(key) {
            None => Ok(default.to_vec()),
            Some(v) => usize_list(v).ok_or_else(|| self.err(key, "a list of integers", v)),
        }
    }

    /// A token id list that may be written as one number or a list (`eos_token_id`).
    fn ids(&self, key: &str) -> Result<Vec<u32>> {
        match self.raw(key) {
            None => Ok(vec![]),
            Some(v) => {
                token_ids(v).ok_or_else(|| self.err(key, "an integer or a list of integers", v))
            }
        }
    }
}

fn usize_list(v: &Value) -> Option<Vec<usize>> {
    v.as_array()?
        .iter()
        .map(|x| x.as_u64().and_then(|x| usize::try_from(x).ok()))
        .collect()
}

/// Token ids: integers that fit `u32` (a larger one is an error, never truncated).
fn token_ids(v: &Value) -> Option<Vec<u32>> {
    let id = |x: &Value| x.as_u64().and_then(|x| u32::try_from(x).ok());
    match v {
        Value::Number(_) => Some(vec![id(v)?]),
        Value::Array(a) => a.iter().map(id).collect(),
        _ => None,
    }
}

/// The first of `ids` that is not a token of a vocabulary of `vocab` tokens.
fn outside_vocabulary<'a>(ids: impl IntoIterator<Item = &'a u32>, vocab: usize) -> Option<u32> {
    ids.into_iter().copied().find(|&id| id as usize >= vocab)
}

/// Bounds on sizes read from configs (see [`Lookup::count_or`]). A dimension times a dimension times a
/// layer count stays below 2^56, so no size arithmetic downstream can overflow `usize`.
pub mod bounds {
    /// Hidden sizes and head dimensions.
    pub const DIM: usize = 1 << 16;
    /// MLP widths.
    pub const WIDE: usize = 1 << 18;
    /// Layers, heads, blocks.
    pub const COUNT: usize = 1 << 10;
    /// Vocabulary and context lengths.
    pub const VOCAB: usize = 1 << 24;
    /// Patch sizes, merge sizes, temporal patches.
    pub const PATCH: usize = 1 << 8;
    /// `min_pixels`/`max_pixels`: 134 megapixels, ten times Qwen2.5-VL's 12,845,056.
    pub const PIXELS: usize = 1 << 27;
}

impl ModelConfig {
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_value(&read_json(path)?, path)
    }

    /// Parses any of the three dialects of spec §6.2.
    pub fn from_value(root: &Value, path: &Path) -> Result<Self> {
        let fail = |message: String| Error::Config {
            path: path.into(),
            message,
        };
        if !root.is_object() {
            return Err(fail(format!(
                "must be a JSON object of model settings, got {}",
                json_kind(root)
            )));
        }
        for key in [
            "text_config",
            "vision_config",
            "rope_scaling",
            "rope_parameters",
        ] {
            for scope in [Some(root), root.get("text_config")].into_iter().flatten() {
                match scope.get(key) {
                    None | Some(Value::Null) | Some(Value::Object(_)) => {}
                    Some(v) => {
                        return Err(fail(format!(
                            "`{key}` must be an object, got {}",
                            json_kind(v)
                        )))
                    }
                }
            }
        }
        let empty = Value::Object(Default::default());
        let text_scope = root.get("text_config").unwrap_or(&empty);
        let vision_scope = root.get("vision_config").unwrap_or(&empty);
        let text = Lookup {
            path,
            scopes: vec![text_scope, root],
        };
        // Rope settings: `rope_scaling` (4.x) or `rope_parameters` (v5), in text_config or at the top level.
        let rope_scopes: Vec<&Value> = [text_scope, root]
            .iter()
            .flat_map(|s| [s.get("rope_parameters"), s.get("rope_scaling")])
            .flatten()
            .filter(|v| v.is_object())
            .collect();
        let rope = Lookup {
            path,
            scopes: rope_scopes
                .iter()
                .copied()
                .chain([text_scope, root])
                .collect(),
        };
        let model_type = match root.get("model_type") {
            None | Some(Value::Null) => String::new(),
            Some(Value::String(s)) => s.clone(),
            Some(v) => {
                return Err(fail(format!(
                    "`model_type` must be a string such as \"qwen2_5_vl\", got {v}"
                )))
            }
        };
        let family = match model_type.as_str() {
            "qwen2_5_vl" | "" => Family::Qwen25VL,
            "opencua" => Family::OpenCua,
            other => {
                return Err(Error::Config {
                    path: path.into(),
                    message: format!(
                        "model_type `{other}` is not one gta1 loads: it serves Qwen2.5-VL-architecture \
                         checkpoints, model_type `qwen2_5_vl` or `opencua`"
                    ),
                })
            }
        };
        use bounds::*;
        let hidden_size = text.count_or("hidden_size", 8192, 1, DIM)?;
        let num_attention_heads = text.count_or("num_attention_heads", 64, 1, COUNT)?;
        let head_dim = hidden_size / num_attention_heads;
        // vLLM's rule: M-RoPE exactly when the rope settings name its sections.
        let (positions, mrope_section) = match rope.raw("mrope_section") {
            Some(v) => (
                Positions::MRope,
                usize_list(v)
                    .filter(|s| s.len() == 3 && s.iter().all(|&x| x <= DIM))
                    .ok_or_else(|| {
                        rope.err(
                            "mrope_section",
                            &format!("a list of 3 integers (T, H, W) each at most {DIM}"),
                            v,
                        )
                    })?,
            ),
            None => (Positions::Linear, vec![head_dim / 2, 0, 0]),
        };
        let text_cfg = TextConfig {
            vocab_size: text.count_or("vocab_size", 152_064, 1, VOCAB)?,
            hidden_size,
            intermediate_size: text.count_or("intermediate_size", 29_568, 1, WIDE)?,
            num_hidden_layers: text.count_or("num_hidden_layers", 80, 1, COUNT)?,
            num_attention_heads,
            num_key_value_heads: text.count_or("num_key_value_heads", 8, 1, COUNT)?,
            rms_norm_eps: text.f64_in("rms_norm_eps", 1e-5, 0.0, 1.0)?,
            rope_theta: rope.f64_in("rope_theta", 1_000_000.0, 1.0, 1e15)?,
            positions,
            mrope_section,
            max_position_embeddings: text.count_or("max_position_embeddings", 32_768, 1, VOCAB)?,
        };
        let vision = Lookup {
            path,
            scopes: vec![vision_scope],
        };
        // Screenshots are RGB: the patch rows are built from 3 channels.
        let in_channels = match vision.raw("in_channels") {
            Some(_) => vision.count_or("in_channels", 3, 3, 3)?,
            None => vision.count_or("in_chans", 3, 3, 3)?,
        };
        let depth = vision.count_or("depth", 32, 1, COUNT)?;
        let vision_cfg = VisionConfig {
            depth,
            hidden_size: vision.count_or("hidden_size", 3584, 1, DIM)?,
            intermediate_size: vision.count_or("intermediate_size", 3420, 1, WIDE)?,
            num_heads: vision.count_or("num_heads", 16, 1, COUNT)?,
            in_channels,
            out_hidden_size: vision.count_or("out_hidden_size", 3584, 1, DIM)?,
            patch_size: vision.count_or("patch_size", 14, 1, PATCH)?,
            spatial_merge_size: vision.count_or("spatial_merge_size", 2, 1, PATCH)?,
            temporal_patch_size: vision.count_or("temporal_patch_size", 2, 1, PATCH)?,
            window_size: vision.count_or("window_size", 112, 1, DIM)?,
            fullatt_block_indexes: vision
                .usize_list_or("fullatt_block_indexes", &[7, 15, 23, 31])?,
            tokens_per_second: vision.count_or("tokens_per_second", 4, 0, DIM)?,
        };
        if let Some(&b) = vision_cfg
            .fullatt_block_indexes
            .iter()
            .find(|&&b| b >= depth)
        {
            return Err(Error::Config {
                path: path.into(),
                message: format!(
                    "`fullatt_block_indexes` names block {b}, but the vision tower has depth {depth} \
                     (blocks 0 to {})",
                    depth - 1
                ),
            });
        }
        // Special ids live at the top level; some tools also copy them into text_config.
        let top = Lookup {
            path,
            scopes: vec![root, text_scope],
        };
        // An id the file gives must be a token of the vocabulary; a class default is kept as it is (tiny
        // checkpoints leave the video ids out, and nothing matches them then).
        let vocab = text_cfg.vocab_size;
        let id = |key: &str, default: u32| -> Result<u32> {
            match top.raw(key) {
                None => Ok(default),
                Some(v) => token_ids(v)
                    .filter(|ids| ids.len() == 1 && v.is_number() && (ids[0] as usize) < vocab)
                    .map(|ids| ids[0])
                    .ok_or_else(|| {
                        top.err(
                            key,
                            &format!(
                                "a token id of the vocabulary (0 to {}, vocab_size {vocab})",
                                vocab - 1
                            ),
                            v,
                        )
                    }),
            }
        };
        let image_token_id = match family {
            Family::Qwen25VL => id("image_token_id", 151_655)?,
            Family::OpenCua => id("media_placeholder_token_id", 151_664)?,
        };
        let cfg = ModelConfig {
            image_token_id,
            video_token_id: id("video_token_id", 151_656)?,
            vision_start_token_id: id("vision_start_token_id", 151_652)?,
            vision_end_token_id: id("vision_end_token_id", 151_653)?,
            eos_token_ids: top.ids("eos_token_id")?,
            // v5 honours only the top-level flag; 4.57 delegates to text_config (spec §4.6).
            tie_word_embeddings: top.bool_or("tie_word_embeddings", false)?,
            architectures: match root.get("architectures") {
                None | Some(Value::Null) => vec![],
                Some(v) => v
                    .as_array()
                    .and_then(|a| a.iter().map(|x| x.as_str().map(String::from)).collect())
                    .ok_or_else(|| top.err("architectures", "a list of class names", v))?,
            },
            model_type,
            family,
            text: text_cfg,
            vision: vision_cfg,
        };
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// The constraints of spec §8 whose violation would otherwise surface as a shape error deep in the model.
    fn validate(&self, path: &Path) -> Result<()> {
        let t = &self.text;
        let v = &self.vision;
        let fail = |message: String| {
            Err(Error::Config {
                path: path.into(),
                message,
            })
        };
        // Sizes and counts are at least 1 (read with `count_or`), so none of the divisions below is by zero.
        if !t.hidden_size.is_multiple_of(t.num_attention_heads) {
            return fail(format!(
                "hidden_size {} is not divisible by num_attention_heads {}",
                t.hidden_size, t.num_attention_heads
            ));
        }
        if !t.num_attention_heads.is_multiple_of(t.num_key_value_heads) {
            return fail(format!(
                "num_attention_heads {} is not divisible by num_key_value_heads {}",
                t.num_attention_heads, t.num_key_value_heads
            ));
        }
        // Three entries of at most bounds::DIM each (checked as read), so the sum cannot overflow.
        if t.mrope_section.iter().sum::<usize>() * 2 != t.head_dim() {
            return fail(format!(
                "sum(mrope_section {:?}) must equal head_dim/2 = {}",
                t.mrope_section,
                t.head_dim() / 2
            ));
        }
        if !v.hidden_size.is_multiple_of(v.num_heads) || !v.head_dim().is_multiple_of(4) {
            return fail(format!(
                "vision hidden_size {} / num_heads {} must give a head_dim divisible by 4",
                v.hidden_size, v.num_heads
            ));
        }
        if v.out_hidden_size != t.hidden_size {
            return fail(format!(
                "vision out_hidden_size {} must equal the text hidden_size {}",
                v.out_hidden_size, t.hidden_size
            ));
        }
        // Ids given in the file were checked as they were read; eos ids are always given.
        if let Some(id) = outside_vocabulary(&self.eos_token_ids, t.vocab_size) {
            return fail(format!(
                "`eos_token_id` {id} is not a token of the vocabulary (vocab_size {}: ids 0 to {})",
                t.vocab_size,
                t.vocab_size - 1
            ));
        }
        if v.window_merged() == 0 {
            return fail(format!(
                "window_size {} must be at least patch_size·spatial_merge_size = {}",
                v.window_size,
                v.patch_size * v.spatial_merge_size
            ));
        }
        Ok(())
    }
}

impl PreprocessorConfig {
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_value(&read_json(path)?, path)
    }

    /// `min_pixels`/`max_pixels` may appear directly or as `size.shortest_edge`/`size.longest_edge`
    /// (which, despite their names, are areas: spec §1.1).
    pub fn from_value(root: &Value, path: &Path) -> Result<Self> {
        let d = Self::default();
        let empty = Value::Object(Default::default());
        let size = root.get("size").unwrap_or(&empty);
        let direct = Lookup {
            path,
            scopes: vec![root],
        };
        let sized = Lookup {
            path,
            scopes: vec![size],
        };
        use bounds::{PATCH, PIXELS};
        let min_pixels = match direct.raw("min_pixels") {
            Some(_) => direct.count_or("min_pixels", d.min_pixels, 1, PIXELS)?,
            None => sized.count_or("shortest_edge", d.min_pixels, 1, PIXELS)?,
        };
        let max_pixels = match direct.raw("max_pixels") {
            Some(_) => direct.count_or("max_pixels", d.max_pixels, 1, PIXELS)?,
            None => sized.count_or("longest_edge", d.max_pixels, 1, PIXELS)?,
        };
        // Normalisation divides by the std: it must be finite and positive, the mean finite.
        let triple = |key: &str, default: [f32; 3], positive: bool| -> Result<[f32; 3]> {
            let want = if positive {
                "a list of 3 finite positive numbers"
            } else {
                "a list of 3 finite numbers"
            };
            match direct.raw(key) {
                None => Ok(default),
                Some(v) => v
                    .as_array()
                    .filter(|a| a.len() == 3)
                    .and_then(|a| {
                        let x: Option<Vec<f32>> =
                            a.iter().map(|x| x.as_f64().map(|x| x as f32)).collect();
                        x.map(|x| [x[0], x[1], x[2]])
                    })
                    .filter(|x| x.iter().all(|c| c.is_finite() && (!positive || *c > 0.0)))
                    .ok_or_else(|| direct.err(key, want, v)),
            }
        };
        let cfg = Self {
            min_pixels,
            max_pixels,
            patch_size: direct.count_or("patch_size", d.patch_size, 1, PATCH)?,
            temporal_patch_size: direct.count_or(
                "temporal_patch_size",
                d.temporal_patch_size,
                1,
                PATCH,
            )?,
            merge_size: direct.count_or("merge_size", d.merge_size, 1, PATCH)?,
            image_mean: triple("image_mean", d.image_mean, false)?,
            image_std: triple("image_std", d.image_std, true)?,
        };
        if cfg.min_pixels > cfg.max_pixels {
            return Err(Error::Config {
                path: path.into(),
                message: format!(
                    "min_pixels {} is larger than max_pixels {}",
                    cfg.min_pixels, cfg.max_pixels
                ),
            });
        }
        Ok(cfg)
    }

    /// The preprocessor must cut the patches the vision tower's weights were trained on: its patch size,
    /// temporal patch and merge size are the model's (a `patch_size` of 7 for weights of 14 would only fail
    /// at the first image, deep in the model).
    pub fn check_against(&self, vision: &VisionConfig, path: &Path) -> Result<()> {
        for (key, ours, model_key, theirs) in [
            (
                "patch_size",
                self.patch_size,
                "patch_size",
                vision.patch_size,
            ),
            (
                "temporal_patch_size",
                self.temporal_patch_size,
                "temporal_patch_size",
                vision.temporal_patch_size,
            ),
            (
                "merge_size",
                self.merge_size,
                "spatial_merge_size",
                vision.spatial_merge_size,
            ),
        ] {
            if ours != theirs {
                return Err(Error::Config {
                    path: path.into(),
                    message: format!(
                        "`{key}` is {ours}, but config.json's vision_config has {model_key} {theirs}: the \
                         preprocessor must cut the patches the vision weights expect (set {key} to {theirs})"
                    ),
                });
            }
        }
        Ok(())
    }
}

impl GenerationDefaults {
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let root = read_json(path)?;
        let l = Lookup {
            path,
            scopes: vec![&root],
        };
        // Sampling settings within what the sampler can use: finite, in range.
        let opt_f = |k: &str, lo: f64, hi: f64| -> Result<Option<f64>> {
            l.raw(k).map(|_| l.f64_in(k, 1.0, lo, hi)).transpose()
        };
        Ok(Self {
            eos_token_ids: l.ids("eos_token_id")?,
            pad_token_id: l.ids("pad_token_id")?.first().copied(),
            do_sample: l.bool_or("do_sample", false)?,
            temperature: match l.raw("temperature") {
                // 0 means greedy.
                Some(v) if v.as_f64() == Some(0.0) => Some(0.0),
                _ => opt_f("temperature", 0.0, 1e6)?,
            },
            top_p: opt_f("top_p", 0.0, 1.0 + 1e-9)?,
            top_k: l
                .raw("top_k")
                .map(|_| l.count_or("top_k", 0, 0, bounds::VOCAB))
                .transpose()?,
            repetition_penalty: opt_f("repetition_penalty", 0.0, 1e6)?,
        })
    }
}

/// The files of a checkpoint directory, found once.
#[derive(Debug, Clone)]
pub struct CheckpointFiles {
    pub dir: PathBuf,
    pub config: ModelConfig,
    pub preprocessor: PreprocessorConfig,
    pub generation: GenerationDefaults,
}

impl CheckpointFiles {
    /// Reads the three config files of `dir`. Only `config.json` is required.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        let config = ModelConfig::from_file(dir.join("config.json"))?;
        let pre = dir.join("preprocessor_config.json");
        let preprocessor = if files::present(&pre) {
            PreprocessorConfig::from_file(&pre)?
        } else {
            PreprocessorConfig::default()
        };
        preprocessor.check_against(&config.vision, &pre)?;
        let gen = dir.join("generation_config.json");
        let mut generation = if files::present(&gen) {
            GenerationDefaults::from_file(&gen)?
        } else {
            GenerationDefaults::default()
        };
        let vocab = config.text.vocab_size;
        if let Some(id) = outside_vocabulary(
            generation
                .eos_token_ids
                .iter()
                .chain(&generation.pad_token_id),
            vocab,
        ) {
            return Err(Error::Config {
                path: gen,
                message: format!(
                    "token id {id} (eos_token_id or pad_token_id) is not in the vocabulary (vocab_size {vocab})"
                ),
            });
        }
        if generation.eos_token_ids.is_empty() {
            generation.eos_token_ids = config.eos_token_ids.clone();
        }
        Ok(Self {
            dir,
            config,
            preprocessor,
            generation,
        })
    }

    /// Every id that ends generation: the generation config's list, plus the model config's eos.
    pub fn stop_ids(&self) -> Vec<u32> {
        let mut ids = self.generation.eos_token_ids.clone();
        for id in &self.config.eos_token_ids {
            if !ids.contains(id) {
                ids.push(*id);
            }
        }
        ids
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn parse(v: Value) -> Result<ModelConfig> {
        ModelConfig::from_value(&v, Path::new("config.json"))
    }

    fn tiny_text() -> Value {
        json!({"vocab_size": 1024, "hidden_size": 64, "intermediate_size": 176, "num_hidden_layers": 3,
               "num_attention_heads": 4, "num_key_value_heads": 2, "rms_norm_eps": 1e-6})
    }

    fn tiny_vision(chan_key: &str) -> Value {
        let mut v = json!({"depth": 4, "hidden_size": 32, "intermediate_size": 80, "num_heads": 2,
                           "out_hidden_size": 64, "window_size": 112, "fullatt_block_indexes": [1, 3],
                           "tokens_per_second": 2});
        v[chan_key] = json!(3);
        v
    }

    #[test]
    fn real_7b_config_parses_with_hub_values() {
        let cfg = ModelConfig::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/configs/qwen2.5-vl-7b/config.json"
        ))
        .unwrap();
        assert_eq!(cfg.text.hidden_size, 3584);
        assert_eq!(cfg.text.num_key_value_heads, 4);
        assert_eq!(cfg.text.mrope_section, vec![16, 24, 24]);
        assert_eq!(cfg.text.rms_norm_eps, 1e-6);
        assert_eq!(cfg.vision.hidden_size, 1280);
        assert_eq!(cfg.vision.in_channels, 3);
        assert_eq!(cfg.vision.fullatt_block_indexes, vec![7, 15, 23, 31]);
        assert_eq!(cfg.image_token_id, 151_655);
        assert_eq!(cfg.eos_token_ids, vec![151_645]);
        let pre = PreprocessorConfig::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/configs/qwen2.5-vl-7b/preprocessor_config.json"
        ))
        .unwrap();
        assert_eq!((pre.min_pixels, pre.max_pixels), (3136, 12_845_056));
        let gen = GenerationDefaults::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/configs/qwen2.5-vl-7b/generation_config.json"
        ))
        .unwrap();
        assert_eq!(gen.eos_token_ids, vec![151_645, 151_643]);
        assert_eq!(gen.repetition_penalty, Some(1.05));
    }

    #[test]
    fn three_dialects_agree() {
        // Hub: flat text fields, rope_scaling at top level, in_chans.
        let mut flat = tiny_text();
        flat["rope_theta"] = json!(1e6);
        flat["rope_scaling"] = json!({"type": "mrope", "mrope_section": [2, 3, 3]});
        flat["vision_config"] = tiny_vision("in_chans");
        flat["image_token_id"] = json!(1001);
        // 4.5x: nested text_config with rope_scaling inside, in_channels.
        let mut t = tiny_text();
        t["rope_theta"] = json!(1e6);
        t["rope_scaling"] =
            json!({"mrope_section": [2, 3, 3], "rope_type": "default", "type": "default"});
        let nested = json!({"text_config": t, "vision_config": tiny_vision("in_channels"), "image_token_id": 1001});
        // v5: rope_parameters with rope_theta inside.
        let mut t5 = tiny_text();
        t5["rope_parameters"] =
            json!({"mrope_section": [2, 3, 3], "rope_theta": 1e6, "rope_type": "default"});
        let v5 = json!({"text_config": t5, "vision_config": tiny_vision("in_channels"), "image_token_id": 1001,
                        "tie_word_embeddings": false});
        let a = parse(flat).unwrap();
        assert_eq!(a, parse(nested).unwrap());
        assert_eq!(a, parse(v5).unwrap());
        assert_eq!(a.image_token_id, 1001);
        // Class defaults for keys left out.
        assert_eq!(a.video_token_id, 151_656);
    }

    #[test]
    fn class_defaults_apply_to_absent_keys() {
        let mut t = tiny_text();
        t.as_object_mut().unwrap().remove("rms_norm_eps");
        t["rope_scaling"] = json!({"mrope_section": [2, 3, 3]});
        let mut vis = tiny_vision("in_chans");
        vis.as_object_mut().unwrap().remove("tokens_per_second");
        let cfg = parse(json!({"text_config": t, "vision_config": vis})).unwrap();
        assert_eq!(cfg.text.rms_norm_eps, 1e-5);
        assert_eq!(cfg.vision.tokens_per_second, 4);
        assert_eq!(cfg.text.rope_theta, 1e6);
    }

    /// vLLM's rule: M-RoPE exactly when the rope settings name its sections, else 1-D positions (OpenCUA and
    /// the OpenCUA-based GTA1 checkpoints); `opencua` configs name the image token
    /// `media_placeholder_token_id`.
    #[test]
    fn no_mrope_section_means_1d_positions_and_opencua_names_its_image_token() {
        let t = tiny_text();
        let cfg =
            parse(json!({"text_config": t.clone(), "vision_config": tiny_vision("in_chans")}))
                .unwrap();
        assert_eq!(cfg.text.positions, Positions::Linear);
        assert_eq!(cfg.text.mrope_section, vec![cfg.text.head_dim() / 2, 0, 0]);
        assert_eq!(cfg.family, Family::Qwen25VL);
        let cfg = parse(json!({"model_type": "opencua", "text_config": t,
                               "vision_config": tiny_vision("in_chans"),
                               "media_placeholder_token_id": 1000}))
        .unwrap();
        assert_eq!(
            (cfg.family, cfg.text.positions),
            (Family::OpenCua, Positions::Linear)
        );
        assert_eq!(cfg.image_token_id, 1000);
    }

    #[test]
    fn bad_configs_are_explained() {
        let mut t = tiny_text();
        let e = parse(json!({"model_type": "llava", "text_config": t.clone(),
                             "vision_config": tiny_vision("in_chans")}))
        .unwrap_err();
        assert!(e.to_string().contains("model_type `llava`"), "{e}");
        t["rope_scaling"] = json!({"mrope_section": [2, 3, 4]});
        let e = parse(json!({"text_config": t.clone(), "vision_config": tiny_vision("in_chans")}))
            .unwrap_err();
        assert!(e.to_string().contains("head_dim/2"), "{e}");
        t["rope_scaling"] = json!({"mrope_section": [2, 3, 3]});
        t["hidden_size"] = json!("64");
        let e =
            parse(json!({"text_config": t, "vision_config": tiny_vision("in_chans")})).unwrap_err();
        assert!(
            e.to_string()
                .contains("`hidden_size` must be a non-negative integer"),
            "{e}"
        );
    }

    #[test]
    fn preprocessor_size_dict_is_read_as_areas() {
        let v = json!({"size": {"shortest_edge": 100, "longest_edge": 5000}});
        let p = PreprocessorConfig::from_value(&v, Path::new("p.json")).unwrap();
        assert_eq!((p.min_pixels, p.max_pixels), (100, 5000));
        let p = PreprocessorConfig::from_value(&json!({}), Path::new("p.json")).unwrap();
        assert_eq!(p, PreprocessorConfig::default());
    }

    #[test]
    fn out_of_range_values_name_the_field_and_what_is_valid() {
        let base = || {
            let mut t = tiny_text();
            t["rope_scaling"] = json!({"mrope_section": [2, 3, 3]});
            json!({"text_config": t, "vision_config": tiny_vision("in_chans")})
        };
        for (edit, needle) in [
            (
                json!({"text_config": {"hidden_size": 0}}),
                "`hidden_size` must be an integer from 1",
            ),
            (
                json!({"text_config": {"vocab_size": 1u64 << 40}}),
                "`vocab_size`",
            ),
            (
                json!({"text_config": {"rope_scaling": {"mrope_section": [1u64 << 63, 1u64 << 63, 8]}}}),
                "mrope_section",
            ),
            (
                json!({"text_config": {"rms_norm_eps": -1.0}}),
                "rms_norm_eps",
            ),
            (
                json!({"vision_config": {"patch_size": 1u64 << 40}}),
                "`patch_size`",
            ),
            (json!({"vision_config": {"in_chans": 4}}), "`in_chans`"),
            (
                json!({"image_token_id": (1u64 << 32) + 497}),
                "`image_token_id`",
            ),
            (json!({"image_token_id": 5000}), "`image_token_id`"),
            (json!({"eos_token_id": 1u64 << 40}), "`eos_token_id`"),
            (json!({"model_type": 5}), "`model_type` must be a string"),
            (json!({"architectures": "x"}), "`architectures`"),
        ] {
            let mut v = base();
            merge(&mut v, &edit);
            let e = parse(v).unwrap_err().to_string();
            assert!(e.contains(needle), "{edit}: {e}");
        }
        for bad in [json!([1, 2, 3]), Value::Null, json!("x")] {
            let e = parse(bad).unwrap_err().to_string();
            assert!(e.contains("must be a JSON object"), "{e}");
        }
        let e = parse(json!({"text_config": "x"})).unwrap_err().to_string();
        assert!(e.contains("`text_config` must be an object"), "{e}");
    }

    fn merge(into: &mut Value, edit: &Value) {
        match (into, edit) {
            (Value::Object(a), Value::Object(b)) => {
                for (k, v) in b {
                    match a.get_mut(k) {
                        Some(slot) if slot.is_object() && v.is_object() => merge(slot, v),
                        _ => {
                            a.insert(k.clone(), v.clone());
                        }
                    }
                }
            }
            (slot, v) => *slot = v.clone(),
        }
    }

    #[test]
    fn the_preprocessor_must_match_the_vision_tower() {
        let cfg = parse({
            let mut t = tiny_text();
            t["rope_scaling"] = json!({"mrope_section": [2, 3, 3]});
            json!({"text_config": t, "vision_config": tiny_vision("in_chans")})
        })
        .unwrap();
        for (edit, needle) in [
            (json!({"patch_size": 7}), "`patch_size` is 7"),
            (
                json!({"temporal_patch_size": 1}),
                "`temporal_patch_size` is 1",
            ),
            (json!({"merge_size": 1}), "`merge_size` is 1"),
        ] {
            let p = PreprocessorConfig::from_value(&edit, Path::new("p.json")).unwrap();
            let e = p
                .check_against(&cfg.vision, Path::new("p.json"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{e}");
        }
        for (edit, needle) in [
            (json!({"patch_size": 0}), "patch_size"),
            (json!({"image_std": [0, 1, 1]}), "image_std"),
            (json!({"image_mean": [1e300, 1, 1]}), "image_mean"),
            (json!({"min_pixels": 1_000_000_000_000u64}), "min_pixels"),
        ] {
            let e = PreprocessorConfig::from_value(&edit, Path::new("p.json"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{e}");
        }
    }

    proptest::proptest! {
        /// Any value in any size field: an error, or a config whose size arithmetic cannot overflow.
        #[test]
        fn size_arithmetic_from_any_config_cannot_overflow(
            picks in proptest::collection::vec((0usize..14, 0usize..12), 1..6)
        ) {
            const KEYS: [&str; 14] = ["hidden_size", "intermediate_size", "num_hidden_layers",
                "num_attention_heads", "num_key_value_heads", "vocab_size", "max_position_embeddings",
                "v:hidden_size", "v:num_heads", "v:depth", "v:patch_size", "v:temporal_patch_size",
                "v:spatial_merge_size", "v:window_size"];
            let values = [json!(0), json!(1), json!(2), json!(3), json!(64), json!(1u64 << 16),
                json!(1u64 << 20), json!(1u64 << 32), json!(u64::MAX), json!(-1), json!(1.5), json!("7")];
            let mut t = tiny_text();
            t["rope_scaling"] = json!({"mrope_section": [2, 3, 3]});
            let mut v = json!({"text_config": t, "vision_config": tiny_vision("in_chans")});
            for (k, x) in picks {
                let key = KEYS[k];
                match key.strip_prefix("v:") {
                    Some(vk) => v["vision_config"][vk] = values[x].clone(),
                    None => v["text_config"][key] = values[x].clone(),
                }
            }
            if let Ok(c) = parse(v) {
                let t = &c.text;
                let vis = &c.vision;
                let weights = [t.hidden_size, t.intermediate_size, t.num_hidden_layers]
                    .iter().try_fold(1usize, |a, &b| a.checked_mul(b));
                proptest::prop_assert!(weights.is_some());
                proptest::prop_assert!(t.vocab_size.checked_mul(t.hidden_size).is_some());
                proptest::prop_assert!(t.head_dim() > 0 && vis.head_dim() > 0);
                let patch = [vis.in_channels, vis.temporal_patch_size, vis.patch_size, vis.patch_size]
                    .iter().try_fold(1usize, |a, &b| a.checked_mul(b));
                proptest::prop_assert!(patch.is_some_and(|p| p.checked_mul(vis.hidden_size).is_some()));
                proptest::prop_assert!(vis.window_merged() > 0);
            }
        }
    }
}
