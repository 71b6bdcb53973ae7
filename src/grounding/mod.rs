//! Grounding: screenshot + instruction → a point in the screenshot's own pixels, asked the way each model was
//! trained to be asked (its profile), with the answer parsed and mapped back to native resolution.

pub mod coords;
pub mod draw;
pub mod hub;
pub mod parse;
pub mod profile;
pub mod zoom;

use crate::error::{Error, Result};
use crate::generate::SamplingParams;
use crate::model::Compute;
use crate::pipeline::{CacheConfig, CacheDomain, ImageRef, Pipeline};
use crate::preprocess::PixelBudget;
use crate::prompt::{ContentPart, Message};
use coords::{map_point, map_point_unclamped, CoordinateSpace, MappedPoint, Size};
use parse::{parse_point, ParsedPoint};
use profile::{ContentOrder, Profile};
use std::path::Path;
use std::time::Instant;

pub use crate::pipeline::Timings;

/// What one instruction produced.
#[derive(Debug, Clone)]
pub struct GroundResult {
    pub instruction: String,
    /// The answer decoded without special tokens.
    pub raw: String,
    /// The point as written in the answer (before mapping and clamping; negative = refusal).
    pub parsed: Option<ParsedPoint>,
    pub point: Option<MappedPoint>,
    pub prompt_text: String,
    pub input_ids: Vec<u32>,
    pub generated_tokens: usize,
    /// The probability of the tokens that spell the point (the product of their token probabilities): a sure
    /// click is near 1, a guess far below. None when the answer has no point.
    pub confidence: Option<f64>,
    /// The size the model saw, and the screenshot's own size.
    pub resized: Size,
    pub original: Size,
    pub timings: Timings,
    /// The zoom-in steps when the call asked for them ([`zoom`]): `point` and `confidence` are then the last
    /// good step's, `raw` and `parsed` the first call's, `timings` the sum of all steps.
    pub zoom: Option<ZoomTrace>,
}

/// The steps of a zoom-in walk and why it ended.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ZoomTrace {
    pub steps: Vec<zoom::ZoomStep>,
    pub stopped: String,
    /// With `prezoom`: what step 0's pre-zoom saw and chose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prezoom: Option<zoom::Prezoom>,
}

impl ZoomTrace {
    /// The step whose point replaces the first call's: the last good one, when the walk moved the point
    /// (a zoom step, or the pre-zoom's choice); None when the first call's point stands.
    pub fn refined(&self) -> Option<&zoom::ZoomStep> {
        (self.steps.len() > 1 || self.prezoom.is_some())
            .then(|| self.steps.last())
            .flatten()
    }
}

/// An answer read the one way every path reads it (CLI, server, local and remote benchmark runs): the first
/// point of the text as a client sees it (special tokens removed), mapped from the profile's coordinate space.
/// `clamp` keeps the point inside the images (what a click needs); benchmarks judge refusals on the
/// unclamped point.
pub fn read_answer(
    raw: &str,
    space: CoordinateSpace,
    resized: Size,
    original: Size,
    clamp: bool,
) -> (Option<ParsedPoint>, Option<MappedPoint>) {
    let parsed = parse_point(raw);
    let point = parsed.map(|p| {
        if clamp {
            map_point(p.x, p.y, space, resized, original)
        } else {
            map_point_unclamped(p.x, p.y, space, resized, original)
        }
    });
    (parsed, point)
}

/// Overrides of the profile's settings for one call.
#[derive(Debug, Clone, Default)]
pub struct GroundOptions {
    pub min_pixels: Option<usize>,
    pub max_pixels: Option<usize>,
    pub max_new_tokens: Option<usize>,
    /// Whose cache entries the call may reuse (the server's tenant, salt and session; shared elsewhere).
    pub cache_domain: CacheDomain,
    /// Zoom-in refinement after the call on the whole screenshot ([`zoom`]).
    pub zoom: Option<zoom::ZoomOptions>,
}

/// A loaded model with its profile: the prompts a grounding model was trained on, and how to read its answers.
pub struct Grounder {
    pub pipeline: Pipeline,
    pub profile: Profile,
}

impl Grounder {
    /// Loads a checkpoint directory with a profile, which must be for the checkpoint's architecture.
    ///
    /// Once the weights are in memory the process keeps freed memory for reuse
    /// ([`crate::memory::keep_freed_memory_for_reuse`]): not before, or the loader's large temporary copies
    /// would stay in the heap (measured: +1.7 GB peak RSS on the 7B shapes).
    pub fn load(
        dir: &Path,
        profile: Profile,
        compute: &Compute,
        caches: CacheConfig,
    ) -> Result<Self> {
        // Checked before the weights load; the config files are read once.
        let files = crate::model::config::CheckpointFiles::open(dir)?;
        profile.check_architecture(&files.config, dir)?;
        // On a GPU the prefix cache lives in device memory: its bound must fit beside the model there.
        let reserve = if compute.device.is_cpu() {
            0
        } else {
            caches.prefix_bytes as u64
        };
        let compute = Self::plan_memory(dir, &files.config, &profile, compute, reserve)?;
        let pipeline = Pipeline::from_files(dir, files, &compute, caches)?;
        crate::memory::keep_freed_memory_for_reuse();
        Ok(Self { pipeline, profile })
    }

    /// Decides the weights' dtype from the shards' headers and checks that weights and working set (for
    /// images up to the profile's `max_pixels`) fit the memory available (on a GPU: its free memory, less
    /// `reserve` and what CUDA keeps); returns `compute` with the choice.
    /// An automatic choice that cannot fit is refused before any weight is read; an explicit
    /// `--weights-dtype` that seems not to fit is only warned about.
    fn plan_memory(
        dir: &Path,
        config: &crate::model::config::ModelConfig,
        profile: &Profile,
        compute: &Compute,
        reserve: u64,
    ) -> Result<Compute> {
        use crate::model::footprint;
        let files = crate::model::weights::weight_files(dir)?;
        let tensors = crate::model::weights::tensor_infos(&files)?;
        let checkpoint = footprint::checkpoint_dtype(&tensors);
        let candidates = compute
            .storage_candidates(checkpoint)
            .map_err(Error::Input)?;
        let available = footprint::available_on(&compute.device, reserve);
        let plan = match footprint::plan(
            config,
            &tensors,
            &candidates,
            compute.dtype,
            profile.max_pixels,
            available.clone(),
            compute.quantize,
        ) {
            Ok(plan) => plan,
            Err(e) if compute.weights.dtype().is_some() => {
                tracing::warn!("{e} (loading anyway: --weights-dtype was given)");
                footprint::plan(
                    config,
                    &tensors,
                    &candidates,
                    compute.dtype,
                    profile.max_pixels,
                    None,
                    compute.quantize,
                )?
            }
            Err(e) => return Err(e),
        };
        tracing::info!(
            checkpoint = ?checkpoint,
            weights = %match compute.quantize {
                crate::backend::int8::Quantize::Int8 => "int8".to_string(),
                crate::backend::int8::Quantize::None => format!("{:?}", plan.storage),
            },
            compute = ?compute.dtype,
            quantize = compute.quantize.name(),
            needed = %footprint::human(plan.footprint.total()),
            available = %available.as_ref().map_or("unknown".into(), |a| format!("{} ({})", footprint::human(a.bytes), a.source)),
            "memory"
        );
        Ok(compute
            .clone()
            .with_weights(crate::backend::WeightsChoice::of(plan.storage)))
    }

    pub fn budget(&self, opts: &GroundOptions) -> PixelBudget {
        PixelBudget {
            min_pixels: opts.min_pixels.unwrap_or(self.profile.min_pixels),
            max_pixels: opts.max_pixels.unwrap_or(self.profile.max_pixels),
        }
    }

    /// The messages of the profile's request for one instruction.
    pub fn messages(&self, instruction: &str, resized: Size) -> Vec<Message> {
        let mut messages = Vec::new();
        if let Some(system) = self.profile.system_text(resized.width, resized.height) {
            messages.push(Message::text("system", &system));
        }
        let text = ContentPart::Text {
            text: self.profile.user_text(instruction),
        };
        let parts = match self.profile.content_order {
            ContentOrder::ImageFirst => vec![ContentPart::Image, text],
            ContentOrder::TextFirst => vec![text, ContentPart::Image],
        };
        messages.push(Message::parts("user", parts));
        messages
    }

    /// Grounds one instruction on a screenshot (`bytes`, inspected as `image`). The vision encoding and the
    /// prompt prefix come from the pipeline's caches when an earlier call left them; `cancelled` is asked
    /// between stages and tokens.
    pub fn ground_one(
        &self,
        image: &ImageRef,
        bytes: &[u8],
        instruction: &str,
        opts: &GroundOptions,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<GroundResult> {
        if instruction.trim().is_empty() {
            return Err(Error::Input(
                "the instruction is empty: say which element to find".into(),
            ));
        }
        let start = Instant::now();
        let p = &self.pipeline;
        let messages = self.messages(instruction, image.resized);
        let prompt = p.prompt(&messages, std::slice::from_ref(image))?;
        let max_new = opts.max_new_tokens.unwrap_or(self.profile.max_new_tokens);
        let mut t = Timings::default();
        let pre = p.prefill(
            &prompt,
            &[(image, bytes)],
            opts.cache_domain,
            max_new,
            &mut t,
            cancelled,
        )?;
        let params = SamplingParams {
            max_new_tokens: max_new,
            temperature: self.profile.temperature,
            stop_ids: p.stop_ids.clone(),
            logprobs: Some(0),
            ..Default::default()
        };
        let out = p.generate(pre, &prompt.input_ids, &params, &mut t, |_| !cancelled())?;
        if cancelled() {
            return Err(Error::Cancelled);
        }
        let raw = p.decode(&out.tokens)?;
        let (parsed, point) = read_answer(
            &raw,
            self.profile.coordinates,
            image.resized,
            image.original,
            true,
        );
        let confidence = match parsed {
            Some(pp) => Some(self.point_confidence(&out, pp.span)?),
            None => None,
        };
        t.total = pipeline_ms(start);
        Ok(GroundResult {
            confidence,
            instruction: instruction.to_string(),
            raw,
            parsed,
            point,
            prompt_text: prompt.text,
            input_ids: prompt.input_ids,
            generated_tokens: out.tokens.len(),
            resized: image.resized,
            original: image.original,
            timings: t,
            zoom: None,
        })
    }

    /// Grounds one instruction as the options ask: one call ([`Self::ground_one`]), then the zoom-in steps
    /// when `opts.zoom` is set, each on a crop of the decoded screenshot around the last point.
    pub fn ground_instruction(
        &self,
        image: &ImageRef,
        bytes: &[u8],
        instruction: &str,
        opts: &GroundOptions,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<GroundResult> {
        let mut first = self.ground_one(image, bytes, instruction, opts, cancelled)?;
        let Some(options) = opts.zoom else {
            return Ok(first);
        };
        let space = self.profile.coordinates;
        // The point in the view's own pixels, unclamped: an answer outside the crop ends the walk.
        let unclamped = |raw: &str, resized: Size, view: Size| {
            read_answer(raw, space, resized, view, false)
                .1
                .map(|p| (p.native.x, p.native.y))
        };
        let mut walk = zoom::Walk::new(image.original, options);
        let mut rgb = None;
        let mut sum = first.timings;
        let mut step0 = zoom::StepAnswer {
            point: unclamped(&first.raw, image.resized, image.original),
            resized: image.resized,
            confidence: first.confidence,
            raw: first.raw.clone(),
            time_ms: first.timings.total,
        };
        // ZoomClick's pre-zoom, unless the gate already holds the direct answer as sure enough.
        let sure = matches!((first.confidence, options.below_confidence), (Some(c), Some(min)) if c >= min);
        let mut prezoom = None;
        if options.prezoom && options.depth > 0 && !sure {
            let start = Instant::now();
            let rgb = self.decoded(&mut rgb, bytes)?;
            let mut points = Vec::new();
            let mut confidences = Vec::new();
            for k in 0..zoom::PATCHES.len() {
                if cancelled() {
                    return Err(Error::Cancelled);
                }
                let (patch, r) = self.ground_crop(
                    rgb,
                    zoom::patch_box(image.original, k),
                    instruction,
                    opts,
                    cancelled,
                )?;
                sum.add_stages(&r.timings);
                points.push(unclamped(&r.raw, patch.resized, patch.original));
                confidences.push(r.confidence);
            }
            let choice = zoom::prezoom(image.original, step0.point, &points);
            if let Some(k) = choice.patch {
                step0.confidence = confidences[k];
            }
            step0.point = Some((choice.x, choice.y));
            step0.time_ms += pipeline_ms(start);
            prezoom = Some(choice);
        }
        let mut next = walk.advance(step0);
        while let Some(view) = next {
            if cancelled() {
                return Err(Error::Cancelled);
            }
            let start = Instant::now();
            let rgb = self.decoded(&mut rgb, bytes)?;
            let (crop_image, r) = self.ground_crop(rgb, view, instruction, opts, cancelled)?;
            sum.add_stages(&r.timings);
            next = walk.advance(zoom::StepAnswer {
                point: unclamped(&r.raw, crop_image.resized, crop_image.original),
                resized: crop_image.resized,
                confidence: r.confidence,
                raw: r.raw,
                time_ms: pipeline_ms(start),
            });
        }
        sum.total = walk
            .steps
            .iter()
            .map(|s| s.time_ms)
            .sum::<f64>()
            .max(first.timings.total);
        let trace = ZoomTrace {
            steps: walk.steps,
            stopped: walk.stopped.unwrap_or_default(),
            prezoom,
        };
        if let Some(last) = trace.refined() {
            first.point = Some(last.mapped(image.original, image.resized));
            first.confidence = last.confidence;
        }
        first.timings = sum;
        first.zoom = Some(trace);
        Ok(first)
    }

    /// The screenshot decoded once for a zoom walk's crops (upright, as the model saw it).
    fn decoded<'a>(
        &self,
        slot: &'a mut Option<crate::preprocess::RgbImage>,
        bytes: &[u8],
    ) -> Result<&'a crate::preprocess::RgbImage> {
        if slot.is_none() {
            *slot = Some(crate::preprocess::decode_rgb(
                bytes,
                self.pipeline.processor.max_decoded_pixels,
            )?);
        }
        Ok(slot.as_ref().expect("just decoded"))
    }

    /// Grounds one instruction on the part `b` of a decoded screenshot: the crop as the model sees it, and
    /// the answer.
    fn ground_crop(
        &self,
        rgb: &crate::preprocess::RgbImage,
        b: zoom::CropBox,
        instruction: &str,
        opts: &GroundOptions,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<(ImageRef, GroundResult)> {
        let crop = zoom::crop_png(rgb, b)?;
        let image = self.pipeline.inspect(&crop, self.budget(opts))?;
        let r = self.ground_one(&image, &crop, instruction, opts, cancelled)?;
        Ok((image, r))
    }

    /// exp(Σ log p) over the generated tokens whose text overlaps `span` (bytes of the decoded answer).
    fn point_confidence(
        &self,
        out: &crate::generate::Generation,
        span: (usize, usize),
    ) -> Result<f64> {
        let mut sum = 0f64;
        let mut prev = 0usize;
        for (k, lp) in out.logprobs.iter().enumerate() {
            let end = self.pipeline.decode(&out.tokens[..=k])?.len();
            if end > prev && prev < span.1 && end > span.0 {
                sum += lp.logprob as f64;
            }
            prev = end;
        }
        Ok(sum.exp())
    }

    /// Grounds several instructions against one screenshot (encoded once, its prompt prefix reused).
    pub fn ground(
        &self,
        bytes: &[u8],
        instructions: &[String],
        opts: &GroundOptions,
    ) -> Result<(ImageRef, Vec<GroundResult>)> {
        let image = self.pipeline.inspect(bytes, self.budget(opts))?;
        let results = instructions
            .iter()
            .map(|i| self.ground_instruction(&image, bytes, i, opts, &|| false))
            .collect::<Result<Vec<_>>>()?;
        Ok((image, results))
    }
}

fn pipeline_ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
