//! Grounding: screenshot + instruction → a point in the screenshot's own pixels, asked the way each model was
//! trained to be asked (its profile), with the answer parsed and mapped back to native resolution.

pub mod coords;
pub mod dump;
pub mod hub;
pub mod parse;
pub mod profile;

use crate::error::{Error, Result};
use crate::generate::{generate, SamplingParams};
use crate::model::config::CheckpointFiles;
use crate::model::rope::PositionIds;
use crate::model::{Compute, Qwen25VL};
use crate::preprocess::{ImageInput, ImageProcessor, PixelBudget};
use crate::prompt::{ContentPart, Message, PromptBuilder};
use candle_core::Tensor;
use coords::{map_point, MappedPoint, Size};
use parse::{parse_point, ParsedPoint};
use profile::{ContentOrder, Profile};
use std::path::Path;
use std::time::Instant;

/// Wall-clock time of each stage, in milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    pub preprocess: f64,
    pub vision: f64,
    pub prefill: f64,
    pub decode: f64,
    pub total: f64,
}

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
    pub positions: PositionIds,
    pub generated_tokens: usize,
    /// The size the model saw, and the screenshot's own size.
    pub resized: Size,
    pub original: Size,
    pub timings: Timings,
}

/// A preprocessed and vision-encoded screenshot, reusable for many instructions.
pub struct EncodedImage {
    pub image: ImageInput,
    pub embeds: Tensor,
    pub preprocess_ms: f64,
    pub vision_ms: f64,
}

/// Overrides of the profile's settings for one call.
#[derive(Debug, Clone, Default)]
pub struct GroundOptions {
    pub min_pixels: Option<usize>,
    pub max_pixels: Option<usize>,
    pub max_new_tokens: Option<usize>,
}

/// A loaded model with its tokenizer, image processor and profile.
pub struct Grounder {
    pub model: Qwen25VL,
    pub prompts: PromptBuilder,
    pub processor: ImageProcessor,
    pub profile: Profile,
    pub stop_ids: Vec<u32>,
}

impl Grounder {
    /// Loads a checkpoint directory with a profile.
    pub fn load(dir: &Path, profile: Profile, compute: &Compute) -> Result<Self> {
        let files = CheckpointFiles::open(dir)?;
        let model = Qwen25VL::load(dir, &files.config, compute)?;
        let prompts = PromptBuilder::from_dir(dir, files.config.image_token_id)?;
        Ok(Self {
            stop_ids: files.stop_ids(),
            processor: ImageProcessor::new(files.preprocessor.clone()),
            model,
            prompts,
            profile,
        })
    }

    pub fn budget(&self, opts: &GroundOptions) -> PixelBudget {
        PixelBudget {
            min_pixels: opts.min_pixels.unwrap_or(self.profile.min_pixels),
            max_pixels: opts.max_pixels.unwrap_or(self.profile.max_pixels),
        }
    }

    /// Decodes, preprocesses and runs the vision tower once.
    pub fn encode_image(&self, bytes: &[u8], opts: &GroundOptions) -> Result<EncodedImage> {
        let t = Instant::now();
        let image = self.processor.process_bytes(bytes, self.budget(opts))?;
        let preprocess_ms = ms(t);
        let t = Instant::now();
        let rows = image.grid_thw.iter().product::<usize>();
        let pv = Tensor::from_slice(
            &image.pixel_values,
            (rows, image.pixel_values.len() / rows),
            self.model.device(),
        )?;
        let embeds = self.model.encode_images(&pv, &[image.grid_thw])?;
        Ok(EncodedImage {
            image,
            embeds,
            preprocess_ms,
            vision_ms: ms(t),
        })
    }

    /// The messages of the profile's request for one instruction.
    pub fn messages(&self, instruction: &str, resized: (usize, usize)) -> Vec<Message> {
        let mut messages = Vec::new();
        if let Some(system) = self.profile.system_text(resized.0, resized.1) {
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

    /// Grounds one instruction against an encoded screenshot.
    pub fn ground_encoded(
        &self,
        enc: &EncodedImage,
        instruction: &str,
        opts: &GroundOptions,
    ) -> Result<GroundResult> {
        if instruction.trim().is_empty() {
            return Err(Error::Input(
                "the instruction is empty: say which element to find".into(),
            ));
        }
        let start = Instant::now();
        let img = &enc.image;
        let resized = img.resized_size();
        let messages = self.messages(instruction, resized);
        let merge = self.model.config.vision.spatial_merge_size;
        let prompt = self.prompts.encode(&messages, &[img.num_tokens(merge)])?;
        let max_new = opts.max_new_tokens.unwrap_or(self.profile.max_new_tokens);
        let t = Instant::now();
        let pre = self.model.prefill(
            &prompt.input_ids,
            Some(&enc.embeds),
            &[img.grid_thw],
            prompt.input_ids.len() + max_new,
        )?;
        let first = self.model.last_logits(&pre)?;
        let prefill_ms = ms(t);
        let positions = pre.positions.clone();
        let mut state = pre.state;
        let params = SamplingParams {
            max_new_tokens: max_new,
            temperature: self.profile.temperature,
            stop_ids: self.stop_ids.clone(),
            ..Default::default()
        };
        let t = Instant::now();
        let out = generate(
            &self.model,
            &mut state,
            first,
            &prompt.input_ids,
            &params,
            |_| true,
        )?;
        let decode_ms = ms(t);
        let raw = self.prompts.decode(&out.tokens)?;
        // Parse the text with special tokens kept: `<|box_start|>…<|box_end|>` answers need them.
        let with_special = self
            .prompts
            .tokenizer()
            .decode(&out.tokens, false)
            .map_err(|e| Error::Prompt(format!("cannot decode tokens: {e}")))?;
        let parsed = parse_point(&with_special);
        let (w, h) = resized;
        let point = parsed.map(|p| {
            map_point(
                p.x,
                p.y,
                self.profile.coordinates,
                Size {
                    width: w,
                    height: h,
                },
                Size {
                    width: img.original_size.0,
                    height: img.original_size.1,
                },
            )
        });
        Ok(GroundResult {
            instruction: instruction.to_string(),
            raw,
            parsed,
            point,
            prompt_text: prompt.text,
            input_ids: prompt.input_ids,
            positions,
            generated_tokens: out.tokens.len(),
            resized: Size {
                width: w,
                height: h,
            },
            original: Size {
                width: img.original_size.0,
                height: img.original_size.1,
            },
            timings: Timings {
                preprocess: enc.preprocess_ms,
                vision: enc.vision_ms,
                prefill: prefill_ms,
                decode: decode_ms,
                total: enc.preprocess_ms + enc.vision_ms + ms(start),
            },
        })
    }

    /// Grounds several instructions against one screenshot, encoding the image once.
    pub fn ground(
        &self,
        bytes: &[u8],
        instructions: &[String],
        opts: &GroundOptions,
    ) -> Result<(EncodedImage, Vec<GroundResult>)> {
        let enc = self.encode_image(bytes, opts)?;
        let results = instructions
            .iter()
            .map(|i| self.ground_encoded(&enc, i, opts))
            .collect::<Result<Vec<_>>>()?;
        Ok((enc, results))
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
