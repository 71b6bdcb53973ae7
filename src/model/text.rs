//! The Qwen2 decoder with M-RoPE (spec §4.2–4.6).

use super::attention::{attention, Mask};
use super::config::TextConfig;
use super::fused::residual_add;
use super::layers::{Epilogue, GatedMlp, Linear, Products, RmsNorm};
use super::rope::{apply_rotary, MRope};
use crate::backend::device::device_path;
use crate::backend::int8::{Int8Linear, Quantize};
use crate::backend::Backend;
use candle_core::{DType, Module, Result, Tensor};
use candle_nn::kv_cache::KvCache;
use candle_nn::VarBuilder;
use std::sync::Arc;

struct SelfAttention {
    /// q, k and v projections as one product: columns `[q | k | v]`.
    qkv: Linear,
    o: Linear,
    backend: Backend,
    heads: usize,
    kv_heads: usize,
    head_dim: usize,
}

impl SelfAttention {
    /// The input is `norm`'s output.
    fn load(vb: VarBuilder, cfg: &TextConfig, products: Products, norm: &RmsNorm) -> Result<Self> {
        let hd = cfg.head_dim();
        let h = cfg.hidden_size;
        let kv = cfg.num_key_value_heads * hd;
        let qd = cfg.num_attention_heads * hd;
        Ok(Self {
            qkv: Linear::load_fused(
                vb.clone(),
                &["q_proj", "k_proj", "v_proj"],
                h,
                &[qd, kv, kv],
                true,
                products.attention_input(norm)?,
            )?,
            o: Linear::load(vb.pp("o_proj"), qd, h, false, products)?,
            backend: products.backend,
            heads: cfg.num_attention_heads,
            kv_heads: cfg.num_key_value_heads,
            head_dim: hd,
        })
    }

    fn forward(
        &self,
        x: &Tensor,
        cos: &Tensor,
        sin: &Tensor,
        cache: &mut KvCache,
    ) -> Result<Tensor> {
        let s = x.dim(0)?;
        let (qd, kd) = (self.heads * self.head_dim, self.kv_heads * self.head_dim);
        let qkv = self.qkv.forward(x)?;
        let q = qkv
            .narrow(1, 0, qd)?
            .reshape((s, self.heads, self.head_dim))?;
        let k = qkv
            .narrow(1, qd, kd)?
            .reshape((s, self.kv_heads, self.head_dim))?;
        let v = qkv
            .narrow(1, qd + kd, kd)?
            .reshape((s, self.kv_heads, self.head_dim))?;
        let q = apply_rotary(&q, cos, sin)?;
        let k = apply_rotary(&k, cos, sin)?;
        let offset = cache.current_seq_len();
        let (k, v) = cache.append(&k, &v.contiguous()?)?;
        let scale = 1.0 / (self.head_dim as f64).sqrt();
        let o = attention(&q, &k, &v, Mask::Causal { offset }, scale, self.backend)?;
        self.o.forward(&o)
    }
}

/// One decoder layer: pre-norm attention and SwiGLU MLP, no MLP biases (spec §4.2).
pub struct DecoderLayer {
    input_norm: RmsNorm,
    attn: SelfAttention,
    post_norm: RmsNorm,
    mlp: GatedMlp,
}

impl DecoderLayer {
    pub fn load(vb: VarBuilder, cfg: &TextConfig, products: Products) -> Result<Self> {
        let (h, i) = (cfg.hidden_size, cfg.intermediate_size);
        let input_norm = RmsNorm::load(vb.pp("input_layernorm"), h, cfg.rms_norm_eps)?;
        let post_norm = RmsNorm::load(vb.pp("post_attention_layernorm"), h, cfg.rms_norm_eps)?;
        Ok(Self {
            attn: SelfAttention::load(vb.pp("self_attn"), cfg, products, &input_norm)?,
            mlp: GatedMlp::load(vb.pp("mlp"), h, i, false, products, &post_norm)?,
            input_norm,
            post_norm,
        })
    }

    /// `x: [S, hidden]` of the new tokens; `cache` holds this layer's keys and values of earlier tokens.
    pub fn forward(
        &self,
        x: &Tensor,
        cos: &Tensor,
        sin: &Tensor,
        cache: &mut KvCache,
    ) -> Result<Tensor> {
        let attn = self
            .attn
            .forward(&self.input_norm.forward(x)?, cos, sin, cache)?;
        let x = residual_add(x, &attn)?;
        residual_add(&x, &self.mlp.forward(&self.post_norm.forward(&x)?)?)
    }
}

/// Per-request decoder state: one KV cache per layer. A new one is made for every request, so nothing leaks
/// from one request into the next.
pub struct TextCache {
    pub(crate) layers: Vec<KvCache>,
}

impl TextCache {
    pub fn new(num_layers: usize, capacity: usize) -> Self {
        Self {
            layers: (0..num_layers)
                .map(|_| KvCache::new(0, capacity.max(16)))
                .collect(),
        }
    }
    /// Tokens already in the cache.
    pub fn len(&self) -> usize {
        self.layers.first().map_or(0, |c| c.current_seq_len())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Makes room for `extra` more tokens, growing every layer's buffer (at least doubling it) when needed: the
    /// cache starts near the prompt's size, so a large `max_tokens` costs memory only for the tokens generated.
    pub fn reserve(&mut self, extra: usize) -> Result<()> {
        let Some(first) = self.layers.first() else {
            return Ok(());
        };
        let need = first.current_seq_len() + extra;
        let cap = first.k_cache().max_seq_len();
        if need <= cap {
            return Ok(());
        }
        let new_cap = need.max(cap * 2);
        for c in self.layers.iter_mut() {
            let mut grown = KvCache::new(0, new_cap);
            if let (Some(k), Some(v)) = (c.k()?, c.v()?) {
                grown.append(&k, &v)?;
            }
            *c = grown;
        }
        Ok(())
    }

    /// The per-layer caches (for benchmarks and tools that copy a prefilled context).
    pub fn layers_mut(&mut self) -> &mut [KvCache] {
        &mut self.layers
    }
}

/// The token-embedding table `[vocab, hidden]`.
enum TokenEmbeddings {
    /// In the storage dtype ([`Products::storage`]).
    Table(Tensor),
    /// int8 with a scale per token (`--quantize int8`); shared with the LM head when the two are tied.
    Int8(Arc<Int8Linear>),
}

/// Embeddings, decoder layers, final norm and LM head.
pub struct TextModel {
    embed_tokens: TokenEmbeddings,
    /// The compute dtype.
    dtype: DType,
    layers: Vec<DecoderLayer>,
    norm: RmsNorm,
    lm_head: Linear,
    rope: MRope,
    cfg: TextConfig,
}

impl TextModel {
    /// `vb` is rooted at the checkpoint root (`model.*`, `lm_head.*`). The head is tied exactly when
    /// `lm_head.weight` is absent (spec §4.6).
    pub fn load(vb: VarBuilder, cfg: &TextConfig, products: Products) -> Result<Self> {
        let m = vb.pp("model");
        // Kept in the storage dtype (the table is as large as the head), or as int8 rows with a scale per token
        // under `--quantize int8`; rows are widened as they are looked up.
        let table = m.pp("embed_tokens").get_with_hints_dtype(
            (cfg.vocab_size, cfg.hidden_size),
            "weight",
            Default::default(),
            products.storage,
        )?;
        let embed_tokens = if products.quantize == Quantize::Int8 && !device_path(vb.device()) {
            let q = Int8Linear::new(&table, None, false, products.backend)?;
            drop(table);
            TokenEmbeddings::Int8(Arc::new(q))
        } else {
            TokenEmbeddings::Table(table)
        };
        // The head before the layers: under int8 it is read whole (as large as the table) and quantized, and
        // the load peaks lowest while little else is in memory.
        let norm = RmsNorm::load(m.pp("norm"), cfg.hidden_size, cfg.rms_norm_eps)?;
        let lm_head = if vb.contains_tensor("lm_head.weight") {
            Linear::load(
                vb.pp("lm_head"),
                cfg.hidden_size,
                cfg.vocab_size,
                false,
                products.reading(&norm, 1)?,
            )?
        } else {
            match &embed_tokens {
                TokenEmbeddings::Table(t) => {
                    Linear::new(t.clone(), None, Epilogue::None, products)?
                }
                TokenEmbeddings::Int8(q) => {
                    Linear::from_int8(q.clone(), Epilogue::None, cfg.vocab_size)
                }
            }
        };
        let layers = (0..cfg.num_hidden_layers)
            .map(|i| DecoderLayer::load(m.pp(format!("layers.{i}")), cfg, products))
            .collect::<Result<Vec<_>>>()?;
        let rope = MRope::new(
            cfg.head_dim(),
            cfg.rope_theta,
            &cfg.mrope_section,
            vb.dtype(),
            vb.device(),
        );
        Ok(Self {
            embed_tokens,
            dtype: vb.dtype(),
            layers,
            norm,
            lm_head,
            rope,
            cfg: cfg.clone(),
        })
    }

    pub fn config(&self) -> &TextConfig {
        &self.cfg
    }

    pub fn new_cache(&self, capacity: usize) -> TextCache {
        TextCache::new(self.layers.len(), capacity)
    }

    /// Token embeddings `[S, hidden]`.
    pub fn embed(&self, ids: &[u32]) -> Result<Tensor> {
        match &self.embed_tokens {
            TokenEmbeddings::Table(table) => {
                let idx = Tensor::from_slice(ids, ids.len(), table.device())?;
                table.index_select(&idx, 0)?.to_dtype(self.dtype)
            }
            TokenEmbeddings::Int8(q) => q.rows(ids)?.to_dtype(self.dtype),
        }
    }

    /// Runs the new tokens' embeddings `x: [S, hidden]` at 3-axis positions `(t, h, w)` through the decoder,
    /// appending to `cache`; returns the final-normed hidden states `[S, hidden]`.
    pub fn forward(
        &self,
        x: &Tensor,
        t: &[i64],
        h: &[i64],
        w: &[i64],
        cache: &mut TextCache,
    ) -> Result<Tensor> {
        let out = self.forward_until(x, t, h, w, cache, &|| false)?;
        Ok(out.expect("never interrupted"))
    }

    /// [`Self::forward`] that asks `stop` before each layer and returns `None` once it says yes (the cache is
    /// then unusable): a cancelled prefill frees the worker within one layer.
    pub fn forward_until(
        &self,
        x: &Tensor,
        t: &[i64],
        h: &[i64],
        w: &[i64],
        cache: &mut TextCache,
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<Tensor>> {
        cache.reserve(x.dim(0)?)?;
        let (cos, sin) = self.rope.cos_sin(t, h, w)?;
        let mut x = x.clone();
        for (layer, c) in self.layers.iter().zip(cache.layers.iter_mut()) {
            if stop() {
                return Ok(None);
            }
            x = layer.forward(&x, &cos, &sin, c)?;
        }
        self.norm.forward(&x).map(Some)
    }

    /// `hidden [S, hidden]` → logits `[S, vocab]` in the model dtype.
    pub fn logits(&self, hidden: &Tensor) -> Result<Tensor> {
        self.lm_head.forward(hidden)
    }

    pub fn layers(&self) -> &[DecoderLayer] {
        &self.layers
    }
}
