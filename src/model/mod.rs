//! The Qwen2.5-VL network in candle: config dialects, weights, vision tower, decoder, rotary, KV cache.
//!
//! [`Qwen25VL`] is immutable once loaded; everything a request changes lives in a [`DecodeState`] the caller
//! owns, so one request can never see another's cache or positions.

pub mod attention;
pub mod config;
pub mod files;
pub mod footprint;
pub mod fused;
pub mod layers;
pub mod rope;
pub mod softmax;
pub mod text;
pub mod vision;
pub mod weights;

use crate::backend::int8::Quantize;
use crate::backend::{Backend, WeightsChoice};
use crate::error::{Error, Result};
use candle_core::{DType, Device, Tensor};
use config::ModelConfig;
use rope::{PositionIds, VisionTokens};
use std::path::Path;
use text::{TextCache, TextModel};
use vision::VisionTower;

/// Per-request decoding state: the KV caches and the M-RoPE offset of the prompt.
pub struct DecodeState {
    pub cache: TextCache,
    /// `rope_deltas` of the prompt (spec §4.4).
    pub rope_delta: i64,
}

impl DecodeState {
    /// Tokens in the cache (prompt plus generated).
    pub fn len(&self) -> usize {
        self.cache.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cache.is_empty()
    }
}

impl DecodeState {
    /// A copy of the keys and values of the first `len` tokens, layer by layer: what a later prompt that starts
    /// with the same tokens can reuse instead of recomputing (copied, so this request's later tokens never
    /// reach it).
    pub fn snapshot(&self, len: usize) -> Result<PrefixKv> {
        let mut layers = Vec::with_capacity(self.cache.layers.len());
        for c in &self.cache.layers {
            let (Some(k), Some(v)) = (c.k()?, c.v()?) else {
                return Err(Error::Input("cannot snapshot an empty cache".into()));
            };
            let n = len.min(k.dim(0)?);
            layers.push((k.narrow(0, 0, n)?.copy()?, v.narrow(0, 0, n)?.copy()?));
        }
        Ok(PrefixKv { layers })
    }
}

/// Keys and values `[tokens, kv_heads, head_dim]` of each decoder layer for a prompt prefix.
pub struct PrefixKv {
    layers: Vec<(Tensor, Tensor)>,
}

impl PrefixKv {
    /// `tokens` zero keys and values of one one-value layer: for the cache's own tests.
    #[cfg(test)]
    pub(crate) fn zeros(tokens: usize) -> Self {
        let z = Tensor::zeros(
            (tokens, 1, 1),
            candle_core::DType::F32,
            &candle_core::Device::Cpu,
        )
        .expect("zeros");
        Self {
            layers: vec![(z.clone(), z)],
        }
    }

    pub fn len(&self) -> usize {
        self.layers
            .first()
            .and_then(|(k, _)| k.dim(0).ok())
            .unwrap_or(0)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Memory held, in bytes.
    pub fn bytes(&self) -> usize {
        self.layers
            .iter()
            .map(|(k, v)| (k.elem_count() + v.elem_count()) * k.dtype().size_in_bytes())
            .sum()
    }
}

/// Result of a prefill: the per-request state and the prompt's final hidden states.
pub struct Prefill {
    pub state: DecodeState,
    /// `[L, hidden]`, final-normed. Logits of any row come from [`Qwen25VL::logits`].
    pub hidden: Tensor,
    pub positions: PositionIds,
}

pub struct Qwen25VL {
    pub vision: VisionTower,
    pub text: TextModel,
    pub config: ModelConfig,
    dtype: DType,
    storage: DType,
    quantize: Quantize,
    device: Device,
    backend: Backend,
}

/// Where and how the model computes: device, dtype and the backend of its matrix products, and the dtype
/// its weights are kept in.
#[derive(Debug, Clone)]
pub struct Compute {
    pub device: Device,
    /// The dtype of activations and products.
    pub dtype: DType,
    pub backend: Backend,
    /// The dtype of the product weights: auto is decided at load from the checkpoint (and, through
    /// [`footprint::plan`], the memory available).
    pub weights: WeightsChoice,
    /// int8 product weights (`--quantize int8`, CPU only).
    pub quantize: Quantize,
}

impl Compute {
    /// candle on the CPU in `dtype`: what tests use unless they ask for a backend.
    pub fn cpu(dtype: DType) -> Self {
        Self {
            device: Device::Cpu,
            dtype,
            backend: Backend::Candle,
            weights: WeightsChoice::Auto,
            quantize: Quantize::None,
        }
    }

    /// `self` with `--quantize`; int8 is a CPU path (refused on a GPU with what to use instead).
    pub fn with_quantize(mut self, quantize: Quantize) -> std::result::Result<Self, String> {
        if quantize == Quantize::Int8 && !self.device.is_cpu() {
            return Err(format!(
                "--quantize int8 runs on the CPU only; on {} use --quantize none (bf16 weights)",
                crate::backend::device::label(&self.device)
            ));
        }
        self.quantize = quantize;
        Ok(self)
    }

    /// Resolves `--device`, `--backend`, `--dtype` and `--weights-dtype` (in that order: the device decides
    /// what the others may be), or a message saying what cannot be and what to use instead.
    pub fn resolve(
        device: crate::backend::device::DeviceChoice,
        backend: crate::backend::BackendKind,
        dtype: crate::backend::DTypeChoice,
        weights: WeightsChoice,
    ) -> std::result::Result<Self, String> {
        let device = device.open()?;
        let backend = Backend::select_for(backend, &device)?;
        let dtype = backend.compute_dtype_for(dtype, &device)?;
        Ok(Self {
            device,
            dtype,
            backend,
            weights,
            quantize: Quantize::None,
        })
    }

    /// What the environment asks for (`GTA1_DEVICE`, `GTA1_BACKEND`, default auto), in `dtype`: for tests and
    /// benches.
    pub fn from_env(dtype: DType) -> std::result::Result<Self, String> {
        let device: crate::backend::device::DeviceChoice =
            std::env::var("GTA1_DEVICE").unwrap_or_default().parse()?;
        let device = device.open()?;
        let backend = if device.is_cpu() {
            Backend::from_env()?
        } else {
            Backend::Candle
        };
        Ok(Self {
            device,
            dtype,
            backend,
            weights: WeightsChoice::Auto,
            quantize: Quantize::None,
        })
    }

    /// The weights' storage dtypes allowed here ([`footprint::storage_candidates`]); on a GPU weights are kept
    /// in the compute dtype (widening at each product is a CPU kernel).
    pub fn storage_candidates(&self, checkpoint: DType) -> std::result::Result<Vec<DType>, String> {
        if self.device.is_cpu() || self.weights.dtype().is_some_and(|d| d == self.dtype) {
            return footprint::storage_candidates(self.weights, checkpoint, self.dtype);
        }
        match self.weights {
            WeightsChoice::Auto => Ok(vec![self.dtype]),
            other => Err(format!(
                "--weights-dtype {}: on a GPU the weights are kept in the compute dtype ({}); use \
                 --weights-dtype auto, or --dtype {} to compute in it",
                other.name(),
                format!("{:?}", self.dtype).to_lowercase(),
                other.name()
            )),
        }
    }

    /// `self` keeping its weights in `weights`.
    pub fn with_weights(mut self, weights: WeightsChoice) -> Self {
        self.weights = weights;
        self
    }
}

impl Qwen25VL {
    /// Loads the weights of checkpoint directory `dir` (single file or sharded) computing in
    /// `compute.dtype`, the product weights kept as [`footprint::storage_candidates`]' first choice (no
    /// memory check: [`crate::grounding::Grounder::load`] makes it and passes its choice).
    pub fn load(dir: &Path, config: &ModelConfig, compute: &Compute) -> Result<Self> {
        let files = weights::weight_files(dir)?;
        let checkpoint = match compute.weights.dtype() {
            Some(d) => d,
            None => footprint::checkpoint_dtype(&weights::tensor_infos(&files)?),
        };
        let storage = compute
            .storage_candidates(checkpoint)
            .map_err(Error::Input)?[0];
        let vb = weights::var_builder(&files, compute.dtype, &compute.device)?;
        let werr =
            |e: candle_core::Error| Error::Weights(format!("{e} (checkpoint {})", dir.display()));
        let products = layers::Products {
            backend: compute.backend,
            compute: compute.dtype,
            storage,
            quantize: compute.quantize,
            exact_inputs: Default::default(),
        };
        // The text model first: its token table and head are the largest tensors, and each is read whole
        // before it is quantized, so the load peaks lowest while little else is in memory.
        let text = TextModel::load(vb.clone(), &config.text, products).map_err(werr)?;
        let vision = VisionTower::load(vb.pp("visual"), &config.vision, products).map_err(werr)?;
        Ok(Self {
            vision,
            text,
            config: config.clone(),
            dtype: compute.dtype,
            storage,
            quantize: compute.quantize,
            device: compute.device.clone(),
            backend: compute.backend,
        })
    }

    /// The dtype the product weights are kept in (the compute dtype, or bf16/f16 widened at each product).
    pub fn storage_dtype(&self) -> DType {
        self.storage
    }

    pub fn dtype(&self) -> DType {
        self.dtype
    }
    /// Whether the product weights are int8 (`--quantize int8`).
    pub fn quantize(&self) -> Quantize {
        self.quantize
    }
    pub fn device(&self) -> &Device {
        &self.device
    }
    pub fn backend(&self) -> Backend {
        self.backend
    }

    fn vision_tokens(&self) -> VisionTokens {
        VisionTokens {
            vision_start: self.config.vision_start_token_id,
            image: self.config.image_token_id,
        }
    }

    /// Vision tower on the rows of all images: `[Σ t·h·w/4, hidden]`, in `<|image_pad|>` order.
    pub fn encode_images(&self, pixel_values: &Tensor, grids: &[[usize; 3]]) -> Result<Tensor> {
        self.encode_images_until(pixel_values, grids, &|| false)
    }

    /// [`Self::encode_images`] that asks `stop` before each vision block: [`Error::Cancelled`] once it says yes.
    pub fn encode_images_until(
        &self,
        pixel_values: &Tensor,
        grids: &[[usize; 3]],
        stop: &dyn Fn() -> bool,
    ) -> Result<Tensor> {
        self.vision
            .forward_until(pixel_values, grids, stop)?
            .ok_or(Error::Cancelled)
    }

    /// 3-axis positions of a prompt (spec §4.4), or 1-D positions on all three axes when the checkpoint has no
    /// M-RoPE ([`config::Positions::Linear`]).
    pub fn positions(&self, input_ids: &[u32], grids: &[[usize; 3]]) -> Result<PositionIds> {
        if self.config.text.positions == config::Positions::Linear {
            return rope::linear_positions(
                input_ids,
                grids,
                self.config.vision.spatial_merge_size,
                self.config.image_token_id,
            )
            .map_err(Error::Input);
        }
        rope::rope_index(
            input_ids,
            grids,
            self.config.vision.spatial_merge_size,
            self.vision_tokens(),
        )
        .map_err(Error::Input)
    }

    /// Token embeddings with the image-token rows replaced by `image_embeds`, in order (spec §4.1).
    pub fn embed(&self, input_ids: &[u32], image_embeds: Option<&Tensor>) -> Result<Tensor> {
        let image_id = self.config.image_token_id;
        let n_image = input_ids.iter().filter(|&&t| t == image_id).count();
        let rows = image_embeds.map(|e| e.dim(0)).transpose()?.unwrap_or(0);
        if n_image != rows {
            return Err(Error::Input(format!(
                "the prompt has {n_image} image tokens but the images give {rows} embeddings"
            )));
        }
        let text = self.text.embed(input_ids)?;
        let Some(img) = image_embeds else {
            return Ok(text);
        };
        let img = img.to_dtype(text.dtype())?;
        // Stitch runs of text rows and image rows together; image tokens of one image are contiguous.
        let mut pieces = Vec::new();
        let (mut i, mut used) = (0usize, 0usize);
        while i < input_ids.len() {
            let is_img = input_ids[i] == image_id;
            let mut j = i;
            while j < input_ids.len() && (input_ids[j] == image_id) == is_img {
                j += 1;
            }
            if is_img {
                pieces.push(img.narrow(0, used, j - i)?);
                used += j - i;
            } else {
                pieces.push(text.narrow(0, i, j - i)?);
            }
            i = j;
        }
        Ok(Tensor::cat(&pieces, 0)?)
    }

    /// Runs the prompt: embeddings (with images), positions, decoder; `capacity` sizes the KV cache (prompt +
    /// new tokens).
    pub fn prefill(
        &self,
        input_ids: &[u32],
        image_embeds: Option<&Tensor>,
        grids: &[[usize; 3]],
        capacity: usize,
    ) -> Result<Prefill> {
        self.prefill_from(input_ids, image_embeds, grids, capacity, None, &|| false)
    }

    /// [`Self::prefill`] reusing the keys and values of the first `reuse` tokens from `prefix` (which must hold
    /// those very tokens, images included): only the rest of the prompt is run. `image_embeds` may be `None`
    /// when every image token lies in the reused part. `hidden` covers the new rows only. `stop` is asked before
    /// each decoder layer: [`Error::Cancelled`] once it says yes.
    pub fn prefill_from(
        &self,
        input_ids: &[u32],
        image_embeds: Option<&Tensor>,
        grids: &[[usize; 3]],
        capacity: usize,
        prefix: Option<(&PrefixKv, usize)>,
        stop: &dyn Fn() -> bool,
    ) -> Result<Prefill> {
        let reuse = prefix.map_or(0, |(p, n)| n.min(p.len()));
        if reuse >= input_ids.len() && !input_ids.is_empty() {
            return Err(Error::Input(
                "a reused prefix must leave at least one prompt token to run".into(),
            ));
        }
        if input_ids.is_empty() {
            return Err(Error::Input("the prompt has no tokens".into()));
        }
        if let Some(&bad) = input_ids
            .iter()
            .find(|&&t| t as usize >= self.config.text.vocab_size)
        {
            return Err(Error::Input(format!(
                "token id {bad} is outside the vocabulary of {} (tokenizer and model do not match)",
                self.config.text.vocab_size
            )));
        }
        let positions = self.positions(input_ids, grids)?;
        let rest = &input_ids[reuse..];
        let x = if image_embeds.is_none() && reuse > 0 {
            if rest.contains(&self.config.image_token_id) {
                return Err(Error::Input(
                    "image tokens after the reused prefix need the image embeddings".into(),
                ));
            }
            self.text.embed(rest)?
        } else {
            let all = self.embed(input_ids, image_embeds)?;
            all.narrow(0, reuse, rest.len())?
        };
        let mut cache = self.text.new_cache(capacity.max(input_ids.len()));
        if let Some((p, _)) = prefix.filter(|_| reuse > 0) {
            for ((k, v), c) in p.layers.iter().zip(cache.layers.iter_mut()) {
                c.append(&k.narrow(0, 0, reuse)?, &v.narrow(0, 0, reuse)?)?;
            }
        }
        let hidden = self
            .text
            .forward_until(
                &x,
                &positions.t[reuse..],
                &positions.h[reuse..],
                &positions.w[reuse..],
                &mut cache,
                stop,
            )?
            .ok_or(Error::Cancelled)?;
        Ok(Prefill {
            state: DecodeState {
                cache,
                rope_delta: positions.rope_delta,
            },
            hidden,
            positions,
        })
    }

    /// One cached decode step for `token`: returns its logits `[vocab]` (f32).
    pub fn decode_step(&self, token: u32, state: &mut DecodeState) -> Result<Tensor> {
        if token as usize >= self.config.text.vocab_size {
            return Err(Error::Input(format!(
                "token id {token} is outside the vocabulary"
            )));
        }
        let pos = state.cache.len() as i64 + state.rope_delta;
        let x = self.text.embed(&[token])?;
        let hidden = self
            .text
            .forward(&x, &[pos], &[pos], &[pos], &mut state.cache)?;
        Ok(self.logits(&hidden)?.squeeze(0)?)
    }

    /// Logits `[S, vocab]` in f32 of final hidden states `[S, hidden]`.
    pub fn logits(&self, hidden: &Tensor) -> Result<Tensor> {
        Ok(self.text.logits(hidden)?.to_dtype(DType::F32)?)
    }

    /// Logits of the last prompt position `[vocab]`.
    pub fn last_logits(&self, prefill: &Prefill) -> Result<Tensor> {
        let l = prefill.hidden.dim(0)?;
        Ok(self
            .logits(&prefill.hidden.narrow(0, l - 1, 1)?)?
            .squeeze(0)?)
    }
}
