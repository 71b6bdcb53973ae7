//! Wire types of the OpenAI-compatible endpoints and of GTA1's `/call_llm`, and their conversion into prompt
//! messages plus the image references they carry.

use super::error::ApiError;
use crate::model::config::json_kind;
use crate::prompt::{Content, ContentPart, Message};
use serde::Deserialize;
use serde_json::Value;

#[derive(Debug, Deserialize)]
pub struct ChatRequest {
    #[serde(default)]
    pub model: Option<String>,
    pub messages: Vec<WireMessage>,
    pub max_tokens: Option<usize>,
    pub max_completion_tokens: Option<usize>,
    pub temperature: Option<f64>,
    pub top_p: Option<f64>,
    pub top_k: Option<i64>,
    pub seed: Option<u64>,
    pub stop: Option<Stop>,
    pub n: Option<usize>,
    #[serde(default)]
    pub stream: bool,
    /// Per-token log-probabilities in the answer (`choices[i].logprobs.content`).
    #[serde(default)]
    pub logprobs: Option<bool>,
    /// 0–20 most likely alternatives per token (needs `logprobs: true`).
    pub top_logprobs: Option<usize>,
    /// `{"include_usage": true}`: the stream ends with a chunk carrying `usage` (and no choices), as OpenAI and
    /// vLLM send it.
    #[serde(default)]
    pub stream_options: Option<StreamOptions>,
    /// Extension: per-request pixel budget (the coordinate space follows it).
    pub max_pixels: Option<usize>,
    /// vLLM's extension: generate through end-of-sequence tokens up to `max_tokens` (load tests).
    #[serde(default)]
    pub ignore_eos: bool,
    /// vLLM's extension: requests reuse each other's cached screenshots and prefixes only when their salts
    /// are equal (and their key and session, docs/security.md).
    pub cache_salt: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
pub struct StreamOptions {
    #[serde(default)]
    pub include_usage: bool,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum Stop {
    One(String),
    Many(Vec<String>),
}

impl Stop {
    pub fn into_vec(self) -> Vec<String> {
        match self {
            Stop::One(s) => vec![s],
            Stop::Many(v) => v,
        }
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect()
    }
}

#[derive(Debug, Deserialize)]
pub struct WireMessage {
    pub role: String,
    #[serde(default)]
    pub content: Value,
}

/// GTA1's OpenCUA-style client (`POST /call_llm`).
#[derive(Debug, Deserialize)]
pub struct CallLlmRequest {
    pub messages: Vec<WireMessage>,
    pub max_new_tokens: Option<usize>,
    pub temperature: Option<f64>,
    pub top_p: Option<f64>,
    pub cache_salt: Option<String>,
}

/// Native grounding request (`POST /v1/ground`).
#[derive(Debug, Deserialize)]
pub struct GroundRequest {
    pub image: String,
    pub instruction: Option<String>,
    pub instructions: Option<Vec<String>>,
    pub max_pixels: Option<usize>,
    pub max_new_tokens: Option<usize>,
    /// As on chat completions: the cache domain's salt.
    pub cache_salt: Option<String>,
    /// Zoom-in refinement (docs/zoom.md).
    pub zoom: Option<WireZoom>,
}

/// `zoom` of `/v1/ground` and of the MCP tools: ZoomClick's parameters by default.
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WireZoom {
    /// Zoom steps after the call on the whole screenshot, each grounding the instruction again on a crop
    /// around the last point (0 to 8).
    pub depth: usize,
    /// Stop as soon as a step's confidence reaches this (0 to 1): easy targets cost one call.
    #[serde(default)]
    pub below_confidence: Option<f64>,
    /// The window's side as a fraction of the view's (default 0.5).
    #[serde(default)]
    pub shrink: Option<f64>,
    /// The smallest window side in pixels (default 768).
    #[serde(default)]
    #[schemars(schema_with = "optional_pixels_count")]
    pub min_crop: Option<usize>,
    /// `clip` (default: centred, cut at the edges) or `shift` (full size, slid inside).
    #[serde(default)]
    pub center: Option<crate::grounding::zoom::CenterMode>,
    /// ZoomClick's pre-zoom at step 0: also ground on the four quarters and keep a quarter's point within
    /// 50 px of the direct one (five calls at step 0; default false).
    #[serde(default)]
    pub prezoom: Option<bool>,
}

fn optional_pixels_count(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    schemars::json_schema!({"type": ["integer", "null"], "minimum": 0})
}

impl WireZoom {
    /// The options, checked (a 400 naming `zoom` otherwise).
    pub fn options(&self) -> Result<crate::grounding::zoom::ZoomOptions, ApiError> {
        let d = crate::grounding::zoom::ZoomOptions::default();
        let o = crate::grounding::zoom::ZoomOptions {
            depth: self.depth,
            below_confidence: self.below_confidence,
            shrink: self.shrink.unwrap_or(d.shrink),
            min_crop: self.min_crop.unwrap_or(d.min_crop),
            center: self.center.unwrap_or(d.center),
            prezoom: self.prezoom.unwrap_or(d.prezoom),
        };
        o.validate()
            .map_err(|e| ApiError::bad_request(e).param("zoom"))?;
        Ok(o)
    }
}

/// `/v1/ground`'s answer, also the MCP `ground` tool's structured content (its JSON Schema is that tool's
/// output schema, so both always say the same).
#[derive(Debug, Clone, serde::Serialize, schemars::JsonSchema)]
pub struct GroundResponse {
    /// The profile that read the answers (prompt, parser, coordinate space).
    pub profile: String,
    /// The size the model saw (a multiple of 28 on each side).
    pub resized: WireSize,
    /// The screenshot's own size: `x` and `y` are in these pixels.
    pub original: WireSize,
    /// One per instruction, in order.
    pub results: Vec<GroundItem>,
}

#[derive(Debug, Clone, Copy, serde::Serialize, schemars::JsonSchema)]
pub struct WireSize {
    #[schemars(schema_with = "pixels_schema")]
    pub width: usize,
    #[schemars(schema_with = "pixels_schema")]
    pub height: usize,
}

/// A count of pixels in a JSON Schema: a plain non-negative integer (schemars' own `"format": "uint"` is no
/// format JSON Schema validators know, and they warn about it).
pub fn pixels_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    schemars::json_schema!({"type": "integer", "minimum": 0})
}

#[derive(Debug, Clone, Copy, serde::Serialize, schemars::JsonSchema)]
pub struct WirePoint {
    pub x: f64,
    pub y: f64,
}

#[derive(Debug, Clone, serde::Serialize, schemars::JsonSchema)]
pub struct GroundItem {
    pub instruction: String,
    /// The point in the screenshot's own pixels (null when the answer has none).
    pub x: Option<f64>,
    pub y: Option<f64>,
    /// The point in the resized image the model saw.
    pub point_resized: Option<WirePoint>,
    /// The point as the model wrote it, before mapping and clamping.
    pub parsed: Option<WirePoint>,
    /// The model's answer text.
    pub raw: String,
    /// The probability of the tokens that spell the point: near 1 for a sure click.
    pub confidence: Option<f64>,
    pub error: Option<String>,
    /// Milliseconds per stage and the cache use (`preprocess`, `vision`, `prefill`, `decode`, `total`, `cache`).
    pub timings_ms: Value,
    /// With `zoom`: each step's crop and point in the screenshot's pixels, and why the walk ended. `x`, `y`
    /// and `confidence` are then the last good step's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zoom: Option<WireZoomTrace>,
}

#[derive(Debug, Clone, serde::Serialize, schemars::JsonSchema)]
pub struct WireZoomTrace {
    pub steps: Vec<WireZoomStep>,
    pub stopped: String,
    /// With `prezoom`: the four quarters' points and which point step 0 kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prezoom: Option<crate::grounding::zoom::Prezoom>,
}

#[derive(Debug, Clone, serde::Serialize, schemars::JsonSchema)]
pub struct WireZoomStep {
    /// The crop the model saw, in the screenshot's pixels (`x2`, `y2` exclusive).
    #[serde(rename = "box")]
    pub crop: WireBox,
    /// The size the crop was resized to.
    pub resized: WireSize,
    pub x: f64,
    pub y: f64,
    pub confidence: Option<f64>,
    pub raw: String,
    pub time_ms: f64,
}

#[derive(Debug, Clone, Copy, serde::Serialize, schemars::JsonSchema)]
pub struct WireBox {
    #[schemars(schema_with = "pixels_schema")]
    pub x1: usize,
    #[schemars(schema_with = "pixels_schema")]
    pub y1: usize,
    #[schemars(schema_with = "pixels_schema")]
    pub x2: usize,
    #[schemars(schema_with = "pixels_schema")]
    pub y2: usize,
}

impl From<&crate::grounding::ZoomTrace> for WireZoomTrace {
    fn from(t: &crate::grounding::ZoomTrace) -> Self {
        WireZoomTrace {
            steps: t
                .steps
                .iter()
                .map(|s| WireZoomStep {
                    crop: WireBox {
                        x1: s.crop.x1,
                        y1: s.crop.y1,
                        x2: s.crop.x2,
                        y2: s.crop.y2,
                    },
                    resized: s.resized.into(),
                    x: s.x,
                    y: s.y,
                    confidence: s.confidence,
                    raw: s.raw.clone(),
                    time_ms: s.time_ms,
                })
                .collect(),
            stopped: t.stopped.clone(),
            prezoom: t.prezoom.clone(),
        }
    }
}

impl From<crate::preprocess::Size> for WireSize {
    fn from(s: crate::preprocess::Size) -> Self {
        WireSize {
            width: s.width,
            height: s.height,
        }
    }
}

/// Converts wire messages into prompt messages, collecting image references in order.
pub fn to_messages(wire: &[WireMessage]) -> Result<(Vec<Message>, Vec<String>), ApiError> {
    if wire.is_empty() {
        return Err(
            ApiError::bad_request("`messages` is empty: send at least one user message")
                .param("messages"),
        );
    }
    let mut images = Vec::new();
    let mut out = Vec::new();
    for (i, m) in wire.iter().enumerate() {
        if !matches!(m.role.as_str(), "system" | "user" | "assistant") {
            return Err(ApiError::bad_request(format!(
                "messages[{i}].role is `{}`: use system, user or assistant",
                m.role
            ))
            .param("messages"));
        }
        let content = match &m.content {
            Value::String(s) => Content::Text(s.clone()),
            Value::Null => Content::Text(String::new()),
            Value::Array(parts) => {
                let mut ps = Vec::new();
                for (j, p) in parts.iter().enumerate() {
                    ps.push(part(p, &mut images).map_err(|e| {
                        ApiError::bad_request(format!("messages[{i}].content[{j}]: {e}"))
                            .param("messages")
                    })?);
                }
                Content::Parts(ps)
            }
            other => {
                return Err(ApiError::bad_request(format!(
                    "messages[{i}].content must be a string or a list of parts, got {}",
                    json_kind(other)
                ))
                .param("messages"))
            }
        };
        out.push(Message {
            role: m.role.clone(),
            content,
        });
    }
    Ok((out, images))
}

fn part(p: &Value, images: &mut Vec<String>) -> Result<ContentPart, String> {
    if let Value::String(s) = p {
        return Ok(ContentPart::Text { text: s.clone() });
    }
    let ty = p.get("type").and_then(Value::as_str).unwrap_or("");
    let url = match (ty, p.get("image_url"), p.get("image")) {
        (_, Some(Value::String(u)), _) => Some(u.clone()),
        (_, Some(Value::Object(o)), _) => Some(
            o.get("url")
                .and_then(Value::as_str)
                .ok_or("image_url needs a string `url`")?
                .to_string(),
        ),
        (_, _, Some(Value::String(u))) => Some(u.clone()),
        ("image_url" | "image", _, _) => {
            return Err("image part without an image_url.url or image".into())
        }
        _ => None,
    };
    if let Some(u) = url {
        images.push(u);
        return Ok(ContentPart::Image);
    }
    match (ty, p.get("text")) {
        ("text" | "", Some(Value::String(t))) => Ok(ContentPart::Text { text: t.clone() }),
        ("text", _) => Err("text part without a string `text`".into()),
        (other, _) => Err(format!(
            "unsupported content part type `{other}` (use text or image_url)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn wire(v: Value) -> Vec<WireMessage> {
        serde_json::from_value(v).unwrap()
    }

    #[test]
    fn gta1_agent_request_converts_in_order() {
        let w = wire(json!([
            {"role": "system", "content": "You are an expert UI element locator."},
            {"role": "user", "content": [{"type": "text", "text": "the Save button"},
                                          {"type": "image_url", "image_url": {"url": "data:image/png;base64,AAAA"}}]}
        ]));
        let (m, imgs) = to_messages(&w).unwrap();
        assert_eq!(imgs, vec!["data:image/png;base64,AAAA"]);
        assert_eq!(
            m[1].content,
            Content::Parts(vec![
                ContentPart::Text {
                    text: "the Save button".into()
                },
                ContentPart::Image
            ])
        );
    }

    #[test]
    fn call_llm_image_parts_and_errors() {
        let (_, imgs) = to_messages(&wire(
            json!([{"role": "user", "content": [{"type": "image", "image": "data:x;base64,AA"}]}]),
        ))
        .unwrap();
        assert_eq!(imgs.len(), 1);
        assert!(to_messages(&[]).is_err());
        assert!(to_messages(&wire(json!([{"role": "tool", "content": "x"}]))).is_err());
        assert!(to_messages(&wire(json!([{"role": "user", "content": 5}]))).is_err());
        assert!(to_messages(&wire(
            json!([{"role": "user", "content": [{"type": "audio"}]}])
        ))
        .is_err());
        assert!(to_messages(&wire(
            json!([{"role": "user", "content": [{"type": "image_url", "image_url": {}}]}])
        ))
        .is_err());
    }
}
