//! The one way through the model, for the CLI, the server's engine, its warm-up and the benchmark runner:
//!
//! screenshot bytes → [`Pipeline::inspect`] (hash and sizes from the header, no pixels decoded) →
//! messages → [`Pipeline::prompt`] (token ids; image token counts come from the resized sizes) →
//! [`Pipeline::check_context`] (before anything expensive) → [`Pipeline::prefill`] (vision encodings from the
//! image cache, the longest cached prompt prefix reused) → [`Pipeline::generate`] (per-token callback that can
//! stop) → text.
//!
//! Both caches are owned here and bounded. Every entry belongs to a [`CacheDomain`] (the API key, the
//! request's `cache_salt` and, by default, its `x-session-id`): a request only ever finds the entries of its
//! own domain, so it cannot learn through a hit (its counts or its time) what another domain sent.

pub mod dump;
mod prefix;

use crate::error::{Error, Result};
use crate::generate::{generate, Generation, SamplingParams};
use crate::model::config::CheckpointFiles;
use crate::model::{Compute, Prefill, Qwen25VL};
use crate::preprocess::{image_size, smart_resize, ImageProcessor, PixelBudget};
use crate::prompt::{EncodedPrompt, Message, PromptBuilder};
use candle_core::Tensor;
use prefix::PrefixCache;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

pub use crate::preprocess::Size;

/// Cache sizes. Defaults suit a server: a few screenshots of vision encodings and of prompt prefixes.
#[derive(Debug, Clone, Copy)]
pub struct CacheConfig {
    /// Vision encodings kept (0 disables).
    pub image_entries: usize,
    /// Bytes of prompt-prefix keys/values kept (0 disables).
    pub prefix_bytes: usize,
}

impl Default for CacheConfig {
    fn default() -> Self {
        Self {
            image_entries: 16,
            prefix_bytes: 1 << 30,
        }
    }
}

/// Who may reuse a cache entry: requests of one domain share vision encodings and prompt prefixes, requests
/// of different domains never find each other's entries (docs/security.md). [`CacheDomain::SHARED`] is the
/// one domain of the CLI, the benchmark runner and `--cache-scope shared` without keys or salts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct CacheDomain([u8; 32]);

impl CacheDomain {
    pub const SHARED: CacheDomain = CacheDomain([0; 32]);

    /// The domain named by labelled parts (tenant, salt, session, ...); no parts is [`Self::SHARED`]. Each
    /// part is length-prefixed, so no two different lists hash alike.
    pub fn of(parts: &[(&str, &[u8])]) -> Self {
        if parts.is_empty() {
            return Self::SHARED;
        }
        let mut h = Sha256::new();
        h.update(b"gta1-cache-domain");
        for (label, value) in parts {
            for field in [label.as_bytes(), value] {
                h.update((field.len() as u64).to_le_bytes());
                h.update(field);
            }
        }
        Self(h.finalize().into())
    }

    /// A domain no other call has: its entries serve only the call that made them (its further instructions
    /// and choices).
    pub fn private() -> Self {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        Self::of(&[
            ("private", &n.to_le_bytes()),
            ("process", &pid.to_le_bytes()),
        ])
    }
}

/// A screenshot as the pipeline knows it before decoding any pixel: its identity and the sizes the model will
/// see. Enough to count its tokens and check limits.
#[derive(Debug, Clone)]
pub struct ImageRef {
    /// SHA-256 of the bytes and the pixel budget: equal keys give the same encoding.
    pub key: [u8; 32],
    pub original: Size,
    pub resized: Size,
    pub grid_thw: [usize; 3],
    pub budget: PixelBudget,
}

impl ImageRef {
    /// Image tokens in the prompt (`t·h·w / merge²`).
    pub fn num_tokens(&self, merge: usize) -> usize {
        self.grid_thw.iter().product::<usize>() / (merge * merge)
    }
}

/// Milliseconds spent per stage by this request, and what came from a cache (then the stage it skipped
/// reports 0: the time is this request's, never the time of the work that filled the cache).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Waiting in the server's queue (0 outside the server).
    pub queue: f64,
    pub preprocess: f64,
    pub vision: f64,
    pub prefill: f64,
    pub decode: f64,
    pub total: f64,
    pub cache: CacheUse,
}

impl Timings {
    /// Adds another call's stage times and cache use (not its queue wait or total): the sum over a
    /// request's instructions, or over a zoom walk's steps.
    pub fn add_stages(&mut self, t: &Timings) {
        self.preprocess += t.preprocess;
        self.vision += t.vision;
        self.prefill += t.prefill;
        self.decode += t.decode;
        self.cache.images_cached += t.cache.images_cached;
        self.cache.images_encoded += t.cache.images_encoded;
        self.cache.prefix_tokens += t.cache.prefix_tokens;
    }
}

/// What a request got from the caches.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct CacheUse {
    /// Images whose vision encoding came from the image cache (preprocess and vision skipped).
    pub images_cached: usize,
    /// Images encoded by this request.
    pub images_encoded: usize,
    /// Prompt tokens whose keys and values were reused from the prefix cache (prefill skipped for them; when
    /// they cover every image token, the vision tower is skipped too).
    pub prefix_tokens: usize,
}

/// Counters of the caches since start, for metrics.
#[derive(Debug, Default)]
pub struct CacheStats {
    pub image_hits: std::sync::atomic::AtomicU64,
    pub image_misses: std::sync::atomic::AtomicU64,
    pub prefix_hits: std::sync::atomic::AtomicU64,
    pub prefix_misses: std::sync::atomic::AtomicU64,
    pub prefix_reused_tokens: std::sync::atomic::AtomicU64,
    /// Tokens whose keys and values the running prefill or generation holds (0 between jobs): what
    /// `vllm:kv_cache_usage_perc` reports.
    pub kv_active_tokens: std::sync::atomic::AtomicU64,
}

/// Vision encodings by (domain, screenshot key).
type ImageCache = lru::LruCache<(CacheDomain, [u8; 32]), Tensor>;

/// The model with its tokenizer, chat template, image processor and caches.
pub struct Pipeline {
    pub model: Qwen25VL,
    pub prompts: PromptBuilder,
    pub processor: ImageProcessor,
    /// Token ids that end generation (`<|im_end|>`, `<|endoftext|>` and the generation config's).
    pub stop_ids: Vec<u32>,
    pub stats: Arc<CacheStats>,
    images: Mutex<Option<ImageCache>>,
    prefixes: Mutex<PrefixCache>,
}

impl Pipeline {
    /// Loads a checkpoint directory.
    pub fn load(dir: &Path, compute: &Compute, caches: CacheConfig) -> Result<Self> {
        Self::from_files(dir, CheckpointFiles::open(dir)?, compute, caches)
    }

    /// Loads the weights of `dir` whose config files were already read as `files`.
    pub fn from_files(
        dir: &Path,
        files: CheckpointFiles,
        compute: &Compute,
        caches: CacheConfig,
    ) -> Result<Self> {
        // The tokenizer and template first: they are checked in seconds, the weights take minutes.
        let prompts = PromptBuilder::from_dir(dir, files.config.image_token_id)?;
        let model = Qwen25VL::load(dir, &files.config, compute)?;
        Ok(Self {
            stop_ids: files.stop_ids(),
            processor: ImageProcessor::new(files.preprocessor.clone()),
            model,
            prompts,
            stats: Arc::new(CacheStats::default()),
            images: Mutex::new(
                std::num::NonZeroUsize::new(caches.image_entries).map(lru::LruCache::new),
            ),
            prefixes: Mutex::new(PrefixCache::new(caches.prefix_bytes)),
        })
    }

    /// Tokens the model accepts in all (prompt + generated).
    pub fn context_length(&self) -> usize {
        self.model.config.text.max_position_embeddings
    }

    fn merge(&self) -> usize {
        self.model.config.vision.spatial_merge_size
    }

    /// Identity and sizes of a screenshot from its header: no pixel is decoded, so limits that depend on the
    /// image's token count can be checked before any expensive step.
    pub fn inspect(&self, bytes: &[u8], budget: PixelBudget) -> Result<ImageRef> {
        let (w, h) = image_size(bytes, self.processor.max_decoded_pixels)?;
        let c = &self.processor.config;
        let (rh, rw) = smart_resize(h, w, c.factor(), budget.min_pixels, budget.max_pixels)?;
        let mut hasher = Sha256::new();
        hasher.update(budget.min_pixels.to_le_bytes());
        hasher.update(budget.max_pixels.to_le_bytes());
        hasher.update(bytes);
        Ok(ImageRef {
            key: hasher.finalize().into(),
            original: Size {
                width: w,
                height: h,
            },
            resized: Size {
                width: rw,
                height: rh,
            },
            grid_thw: [1, rh / c.patch_size, rw / c.patch_size],
            budget,
        })
    }

    /// Renders and tokenises `messages` with one image placeholder run per image, in order.
    pub fn prompt(&self, messages: &[Message], images: &[ImageRef]) -> Result<EncodedPrompt> {
        // A text that cannot fit whatever its tokens is refused before the tokenizer sees it (30 MiB of text
        // would otherwise exhaust the tokenising sandbox's memory).
        let at_least = self.prompts.min_tokens(messages);
        let ctx = self.context_length();
        if at_least > ctx {
            return Err(Error::Input(format!(
                "the messages hold {} bytes of text, at least {at_least} tokens, above the context length of \
                 {ctx}: shorten the text",
                crate::prompt::bounded::text_bytes(messages)
            )));
        }
        let counts: Vec<usize> = images.iter().map(|i| i.num_tokens(self.merge())).collect();
        self.prompts.encode(messages, &counts)
    }

    /// Refuses a prompt that cannot fit the context with `max_new_tokens` more: a 400 before any vision pass.
    pub fn check_context(&self, prompt_tokens: usize, max_new_tokens: usize) -> Result<()> {
        let ctx = self.context_length();
        // Saturating: max_tokens comes from the request (2^64-1 must not wrap into a pass).
        if prompt_tokens.saturating_add(max_new_tokens) > ctx {
            return Err(Error::Input(format!(
                "the prompt has {prompt_tokens} tokens (images included) and {max_new_tokens} new tokens are \
                 asked for (max_tokens), above the context length of {ctx}: at most {} new tokens fit; lower \
                 max_pixels, send a smaller screenshot, shorten the text or ask for fewer tokens",
                ctx.saturating_sub(prompt_tokens)
            )));
        }
        Ok(())
    }

    /// The vision encoding of one image, from `domain`'s cache or computed (timed into `t`); `cancelled` is
    /// asked before each vision block.
    fn encode(
        &self,
        image: &ImageRef,
        bytes: &[u8],
        domain: CacheDomain,
        t: &mut Timings,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Tensor> {
        use std::sync::atomic::Ordering::Relaxed;
        if let Some(hit) = self
            .images
            .lock()
            .expect("image cache")
            .as_mut()
            .and_then(|c| c.get(&(domain, image.key)).cloned())
        {
            self.stats.image_hits.fetch_add(1, Relaxed);
            t.cache.images_cached += 1;
            return Ok(hit);
        }
        self.stats.image_misses.fetch_add(1, Relaxed);
        let start = Instant::now();
        let input = self.processor.process_bytes(bytes, image.budget)?;
        if input.grid_thw != image.grid_thw {
            return Err(Error::Internal(format!(
                "the decoded image gives grid {:?}, its header {:?}",
                input.grid_thw, image.grid_thw
            )));
        }
        t.preprocess += ms(start);
        let start = Instant::now();
        let rows = input.grid_thw.iter().product::<usize>();
        let pv = Tensor::from_slice(
            &input.pixel_values,
            (rows, input.pixel_values.len() / rows),
            self.model.device(),
        )?;
        let embeds = self
            .model
            .encode_images_until(&pv, &[input.grid_thw], cancelled)?;
        // A GPU runs ops asynchronously: wait for them, so that the time is the vision tower's.
        self.model.device().synchronize()?;
        t.vision += ms(start);
        t.cache.images_encoded += 1;
        if let Some(c) = self.images.lock().expect("image cache").as_mut() {
            c.put((domain, image.key), embeds.clone());
        }
        Ok(embeds)
    }

    /// Runs the prompt, reusing the keys and values of the longest prefix of it cached in `domain` (image
    /// identity included) and encoding only the images whose tokens are not covered by that prefix. `images` pairs each
    /// image of the prompt with its bytes, in order. `cancelled` is asked before each vision block and each
    /// decoder layer; when it says yes the prefill stops with [`Error::Cancelled`], so a timed-out request frees
    /// the worker within one layer. The prompt's keys and values are then cached for later prompts.
    pub fn prefill(
        &self,
        prompt: &EncodedPrompt,
        images: &[(&ImageRef, &[u8])],
        domain: CacheDomain,
        max_new_tokens: usize,
        t: &mut Timings,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Prefill> {
        use std::sync::atomic::Ordering::Relaxed;
        let ids = &prompt.input_ids;
        self.check_context(ids.len(), max_new_tokens)?;
        let refs: Vec<&ImageRef> = images.iter().map(|(r, _)| *r).collect();
        let key = prefix::key(ids, self.model.config.image_token_id, &refs)?;
        let found = self
            .prefixes
            .lock()
            .expect("prefix cache")
            .longest(domain, &key);
        // Keep at least one token to run: its hidden state gives the first logits.
        let (entry, reuse) = match found {
            Some((e, n)) => {
                let n = n.min(ids.len() - 1);
                (Some(e), n)
            }
            None => (None, 0),
        };
        if reuse > 0 {
            self.stats.prefix_hits.fetch_add(1, Relaxed);
            self.stats
                .prefix_reused_tokens
                .fetch_add(reuse as u64, Relaxed);
        } else {
            self.stats.prefix_misses.fetch_add(1, Relaxed);
        }
        t.cache.prefix_tokens += reuse;
        // Room for the first new tokens; the cache grows if the answer is longer.
        let capacity = ids.len() + max_new_tokens.min(256);
        self.stats.kv_active_tokens.store(capacity as u64, Relaxed);
        let image_id = self.model.config.image_token_id;
        let needs_vision = ids[reuse..].contains(&image_id);
        let embeds = if needs_vision {
            let mut parts = Vec::with_capacity(images.len());
            for (r, bytes) in images {
                if cancelled() {
                    return Err(Error::Cancelled);
                }
                parts.push(self.encode(r, bytes, domain, t, cancelled)?);
            }
            // Images never attend to each other, so per-image encodings concatenate to the batched result.
            Some(Tensor::cat(&parts, 0)?)
        } else {
            // Every image token comes from the prefix cache: the screenshots were reused, as an image-cache
            // hit reuses them, and are counted so (the response's `images_cached` and the counter agree).
            self.stats
                .image_hits
                .fetch_add(images.len() as u64, Relaxed);
            t.cache.images_cached += images.len();
            None
        };
        if cancelled() {
            return Err(Error::Cancelled);
        }
        let grids: Vec<[usize; 3]> = refs.iter().map(|r| r.grid_thw).collect();
        let start = Instant::now();
        let pre = self.model.prefill_from(
            ids,
            embeds.as_ref(),
            &grids,
            capacity,
            entry.as_deref().map(|e| (&e.kv, reuse)),
            cancelled,
        )?;
        let mut cache = self.prefixes.lock().expect("prefix cache");
        if cache.enabled() {
            cache.insert(domain, key, pre.state.snapshot(ids.len())?);
        }
        drop(cache);
        self.model.device().synchronize()?;
        t.prefill += ms(start);
        Ok(pre)
    }

    /// Generates from a prefill; `on_token` sees each kept token and returns `false` to stop. Timed into `t`.
    pub fn generate(
        &self,
        prefill: Prefill,
        prompt_ids: &[u32],
        params: &SamplingParams,
        t: &mut Timings,
        on_token: impl FnMut(u32) -> bool,
    ) -> Result<Generation> {
        let start = Instant::now();
        let l = prefill.hidden.dim(0)?;
        let first = self
            .model
            .logits(&prefill.hidden.narrow(0, l - 1, 1)?)?
            .squeeze(0)?;
        let mut state = prefill.state;
        let out = generate(&self.model, &mut state, first, prompt_ids, params, on_token)?;
        t.decode += ms(start);
        Ok(out)
    }

    /// Text of generated tokens, special tokens removed (what an OpenAI client sees).
    pub fn decode(&self, tokens: &[u32]) -> Result<String> {
        self.prompts.decode(tokens)
    }

    /// Empties both caches and zeroes their counters: after the warm-up, whose tiny image nobody will send
    /// again and which no metric should count.
    pub fn reset_caches(&self) {
        use std::sync::atomic::Ordering::Relaxed;
        if let Some(c) = self.images.lock().expect("image cache").as_mut() {
            c.clear();
        }
        self.prefixes.lock().expect("prefix cache").clear();
        for c in [
            &self.stats.image_hits,
            &self.stats.image_misses,
            &self.stats.prefix_hits,
            &self.stats.prefix_misses,
            &self.stats.prefix_reused_tokens,
        ] {
            c.store(0, Relaxed);
        }
    }

    /// Bytes of keys and values per token (every layer, K and V, in the activation dtype).
    pub fn kv_bytes_per_token(&self) -> usize {
        self.model.config.text.kv_values_per_token() * self.model.dtype().size_in_bytes()
    }

    /// The prefix cache's byte budget (0 when it is off).
    pub fn prefix_cache_budget(&self) -> usize {
        self.prefixes.lock().expect("prefix cache").budget()
    }

    /// The prefix cache's current size: entries and bytes.
    pub fn prefix_cache_usage(&self) -> (usize, usize) {
        let c = self.prefixes.lock().expect("prefix cache");
        (c.len(), c.bytes())
    }
}

pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
