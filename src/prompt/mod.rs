//! Prompt construction (spec §2): render the checkpoint's chat template with minijinja, tokenise with the
//! `tokenizers` crate (loaded from any of the checkpoint's tokenizer files: [`tokenizer`]), expand each image
//! placeholder (the config's image token: `<|image_pad|>`, or OpenCUA's `<|media_placeholder|>`) to its
//! t·h·w/4 image tokens.

pub mod tokenizer;

pub mod bounded;
#[cfg(target_os = "linux")]
pub mod sandbox;

use crate::error::{Error, Result};
use crate::model::files;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tokenizers::Tokenizer;

/// One part of a message's content, serialised the way the chat template expects it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ContentPart {
    Text { text: String },
    Image,
}

/// Content is either a plain string or a list of parts, as in the OpenAI/HF message format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Content {
    Text(String),
    Parts(Vec<ContentPart>),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Message {
    pub role: String,
    pub content: Content,
}

impl Message {
    pub fn text(role: &str, text: &str) -> Self {
        Self {
            role: role.into(),
            content: Content::Text(text.into()),
        }
    }
    pub fn parts(role: &str, parts: Vec<ContentPart>) -> Self {
        Self {
            role: role.into(),
            content: Content::Parts(parts),
        }
    }
    /// Number of image parts.
    pub fn image_count(&self) -> usize {
        match &self.content {
            Content::Text(_) => 0,
            Content::Parts(p) => p.iter().filter(|p| matches!(p, ContentPart::Image)).count(),
        }
    }
}

/// A rendered and tokenised prompt.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedPrompt {
    /// The template's output, with one placeholder per image (before expansion).
    pub text: String,
    /// Token ids with every image placeholder expanded.
    pub input_ids: Vec<u32>,
}

/// Finds the chat template of a checkpoint: `chat_template.jinja`, then `chat_template.json`, then the
/// `chat_template` field of `tokenizer_config.json` (the precedence of transformers 5).
pub fn find_chat_template(dir: &Path) -> Result<String> {
    let jinja = dir.join("chat_template.jinja");
    if files::present(&jinja) {
        return files::read_text(&jinja, files::Kind::Source);
    }
    for file in ["chat_template.json", "tokenizer_config.json"] {
        let p = dir.join(file);
        if !files::present(&p) {
            continue;
        }
        let v = crate::model::config::read_json(&p)?;
        match v.get("chat_template") {
            Some(serde_json::Value::String(s)) => return Ok(s.clone()),
            // A list of named templates: take "default".
            Some(serde_json::Value::Array(list)) => {
                let named = list
                    .iter()
                    .find(|t| t.get("name").and_then(|n| n.as_str()) == Some("default"));
                if let Some(t) = named
                    .and_then(|t| t.get("template"))
                    .and_then(|t| t.as_str())
                {
                    return Ok(t.to_string());
                }
            }
            _ => {}
        }
    }
    Err(Error::Prompt(format!(
        "no chat template in {} (looked for chat_template.jinja, chat_template.json, tokenizer_config.json)",
        dir.display()
    )))
}

/// Chat template + tokenizer of one checkpoint.
pub struct PromptBuilder {
    env: minijinja::Environment<'static>,
    tokenizer: Tokenizer,
    image_token_id: u32,
    image_token: String,
    /// Bytes of the longest vocabulary entry: no token covers more text, so a text of `n` bytes has at
    /// least `n / max_token_bytes` tokens (the context check before tokenising, [`Self::min_tokens`]).
    max_token_bytes: usize,
    /// Where renders and tokenisations run, within bounded memory (Linux; see [`sandbox`]).
    #[cfg(target_os = "linux")]
    sandbox: Option<sandbox::Sandbox>,
}

impl PromptBuilder {
    /// `image_token_id` comes from the model config (never hard-coded: tiny models remap it).
    pub fn new(template: String, tokenizer: Tokenizer, image_token_id: u32) -> Result<Self> {
        let image_token = tokenizer.id_to_token(image_token_id).ok_or_else(|| {
            Error::Prompt(format!(
                "the tokenizer has no token for the config's image_token_id {image_token_id}"
            ))
        })?;
        let mut env = minijinja::Environment::new();
        env.set_trim_blocks(true);
        env.set_lstrip_blocks(true);
        minijinja_contrib::add_to_environment(&mut env);
        env.set_unknown_method_callback(minijinja_contrib::pycompat::unknown_method_callback);
        // A bounded number of template instructions per render: a loop that never ends, or runs 10^10 times,
        // stops with an error instead of holding the worker (see [`bounded`]).
        env.set_fuel(Some(bounded::TEMPLATE_FUEL));
        // Long operator chains compile to deep trees walked recursively: a bounded tag length, and a
        // thread with a stack measured for it ([`bounded::COMPILE_STACK`]).
        bounded::check_template_shape(&template)?;
        let compiled = std::thread::scope(|scope| {
            std::thread::Builder::new()
                .name("gta1-template".into())
                .stack_size(bounded::COMPILE_STACK)
                .spawn_scoped(scope, || env.add_template_owned("chat", template))
                .map_err(|e| Error::Internal(format!("cannot start the template compiler: {e}")))?
                .join()
                .map_err(|_| Error::Checkpoint("the chat template's compiler panicked".into()))
        })?;
        compiled.map_err(|e| Error::Prompt(format!("chat template does not compile: {e}")))?;
        tokenizer::check_expansion(&tokenizer)?;
        let max_token_bytes = tokenizer
            .get_vocab(true)
            .keys()
            .map(String::len)
            .max()
            .unwrap_or(1)
            .max(1);
        #[allow(unused_mut)]
        let mut builder = Self {
            env,
            tokenizer,
            max_token_bytes,
            image_token_id,
            image_token,
            #[cfg(target_os = "linux")]
            sandbox: None,
        };
        #[cfg(target_os = "linux")]
        {
            builder.sandbox = Some(sandbox::Sandbox::start(&builder)?);
        }
        Ok(builder)
    }

    /// Loads the tokenizer ([`tokenizer::load`]) and the chat template from a checkpoint directory.
    pub fn from_dir(dir: &Path, image_token_id: u32) -> Result<Self> {
        let tokenizer = tokenizer::load(dir)?;
        Self::new(find_chat_template(dir)?, tokenizer, image_token_id).map_err(|e| match e {
            Error::Checkpoint(m) => Error::Checkpoint(format!("{}: {m}", dir.display())),
            e => e,
        })
    }

    /// A lower bound on the prompt tokens of `messages`, from their text's length alone (no vocabulary entry
    /// spells more than `max_token_bytes` bytes of text): lets a text far over the context be refused before
    /// it is tokenised.
    pub fn min_tokens(&self, messages: &[Message]) -> usize {
        bounded::text_bytes(messages) / self.max_token_bytes
    }

    pub fn tokenizer(&self) -> &Tokenizer {
        &self.tokenizer
    }

    /// Renders the chat template with `add_generation_prompt` (in the sandbox where there is one).
    pub fn render(&self, messages: &[Message]) -> Result<String> {
        self.render_and_tokenize(messages).map(|(text, _)| text)
    }

    /// The rendered prompt and its ids before placeholder expansion: in the sandbox on Linux, else here.
    pub(crate) fn render_and_tokenize(&self, messages: &[Message]) -> Result<(String, Vec<u32>)> {
        #[cfg(target_os = "linux")]
        if let Some(sandbox) = &self.sandbox {
            return sandbox.encode(self, messages);
        }
        let text = self.render_here(messages)?;
        let enc = self
            .tokenizer
            .encode(text.as_str(), false)
            .map_err(|e| Error::Prompt(format!("tokenizer failed: {e}")))?;
        Ok((text, enc.get_ids().to_vec()))
    }

    /// Renders in this process, within the fuel budget and an output cap proportional to the messages
    /// ([`bounded::output_cap`]): what the sandbox runs.
    pub(crate) fn render_here(&self, messages: &[Message]) -> Result<String> {
        let tmpl = self
            .env
            .get_template("chat")
            .map_err(|e| Error::Prompt(e.to_string()))?;
        let cap = bounded::output_cap(messages);
        let mut out = bounded::CappedOutput::new(cap);
        let rendered = tmpl.render_captured_to(
            minijinja::context! {
                messages => messages,
                add_generation_prompt => true,
                add_vision_id => false,
            },
            &mut out,
        );
        match rendered {
            Ok(_) => out.into_string().map_err(|_| {
                Error::Internal("the chat template wrote text that is not UTF-8".into())
            }),
            Err(_) if out.overflowed() => Err(Error::Checkpoint(format!(
                "the checkpoint's chat template wrote more than {cap} bytes for this conversation: it is \
                 refused (a chat template's output is the messages plus a few hundred bytes of markup)"
            ))),
            Err(e) if e.kind() == minijinja::ErrorKind::OutOfFuel => Err(Error::Checkpoint(format!(
                "the checkpoint's chat template ran more than {} instructions for this conversation and was \
                 stopped: fix its loops (a chat template needs a few thousand)",
                bounded::TEMPLATE_FUEL
            ))),
            Err(e) => Err(Error::Prompt(format!("chat template failed: {e}"))),
        }
    }

    /// Renders, tokenises and expands: the k-th image placeholder becomes `image_tokens[k]` image tokens.
    pub fn encode(&self, messages: &[Message], image_tokens: &[usize]) -> Result<EncodedPrompt> {
        let (text, ids) = self.render_and_tokenize(messages)?;
        let placeholders = ids.iter().filter(|&&t| t == self.image_token_id).count();
        if placeholders != image_tokens.len() {
            return Err(Error::Input(format!(
                "the rendered prompt has {placeholders} image placeholders ({}) but {} images were given",
                self.image_token,
                image_tokens.len()
            )));
        }
        // The placeholder is one added token, so splicing ids equals tokenising the expanded text (spec §2.3).
        let mut input_ids = Vec::with_capacity(ids.len() + image_tokens.iter().sum::<usize>());
        let mut k = 0;
        for &id in &ids {
            if id == self.image_token_id {
                input_ids.extend(std::iter::repeat_n(id, image_tokens[k]));
                k += 1;
            } else {
                input_ids.push(id);
            }
        }
        Ok(EncodedPrompt { text, input_ids })
    }

    /// Decodes generated ids to text, without special tokens.
    pub fn decode(&self, ids: &[u32]) -> Result<String> {
        self.tokenizer
            .decode(ids, true)
            .map_err(|e| Error::Internal(format!("cannot decode generated tokens: {e}")))
    }
}
