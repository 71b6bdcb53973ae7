//! gta1 as a Model Context Protocol server (docs/mcp.md): the tools `ground` and `ground_annotated`, over
//! stdio (`gta1 mcp`) and over streamable HTTP (`/mcp` on `gta1 serve`), with the official Rust SDK (rmcp).
//!
//! Both transports answer through [`super::ground_answer`], the code behind `/v1/ground`: the same limits,
//! queue, caches and answer. The HTTP transport is stateless (no session kept between calls), so any replica
//! behind a gateway answers any call, and sits behind the router's own Host guard, API key and metrics.

use super::error::ApiError;
use super::openai::GroundResponse;
use super::{ground_answer, AppState, Caller, Screenshot};
use crate::pipeline::CacheDomain;
use rmcp::handler::server::tool::{schema_for_output, ToolRouter};
use rmcp::handler::server::wrapper::Parameters;
use rmcp::model::{
    CallToolResult, ContentBlock, Implementation, ServerCapabilities, ServerConfig as McpInfo,
};
use rmcp::service::RequestContext;
use rmcp::{tool, tool_handler, tool_router, RoleServer, ServerHandler};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Widest picture `ground_annotated` returns (hosts cap a tool's output; Claude Code at about 25k tokens).
pub const ANNOTATED_MAX_WIDTH: u32 = 1280;

/// Arguments of `ground` and `ground_annotated`.
#[derive(Debug, Deserialize, schemars::JsonSchema)]
pub struct GroundArgs {
    /// The screenshot: a file path (absolute, or relative to the server's working directory; over HTTP only
    /// under the server's --allowed-local-media-path), an http(s) URL (where the server allows remote
    /// images), or a data URL / bare base64 of a PNG, JPEG or WebP. Leave it out with `screen: true`.
    #[serde(default)]
    pub image: Option<String>,
    /// Capture the screen of the machine gta1 runs on (the X11 display DISPLAY names) instead of `image`;
    /// the point is then in that screen's pixels.
    #[serde(default)]
    pub screen: bool,
    /// What to find, e.g. "the blue Save button".
    #[serde(default)]
    pub instruction: Option<String>,
    /// Several things to find on the same screenshot (it is encoded once).
    #[serde(default)]
    pub instructions: Option<Vec<String>>,
    /// Pixel budget of the resized screenshot the model sees (default: the model profile's).
    #[serde(default)]
    #[schemars(schema_with = "optional_pixels_schema")]
    pub max_pixels: Option<usize>,
    /// Zoom-in refinement for small targets on large screens: `{"depth": 2}` grounds again on two
    /// successively smaller crops around the point; `below_confidence` stops once a step is that sure.
    #[serde(default)]
    pub zoom: Option<super::openai::WireZoom>,
}

fn optional_pixels_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    schemars::json_schema!({"type": ["integer", "null"], "minimum": 784})
}

/// Which transport a tool call came over: what it may read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// `gta1 mcp`: the host that started the process owns the machine; local paths and the screen are its.
    Stdio,
    /// `/mcp`: a network client; local paths only under `--allowed-local-media-path`, the screen only with
    /// `--allow-screen-capture`.
    Http { allow_screen: bool },
}

/// The server's state once the model has loaded, or why it did not (`gta1 mcp` answers the handshake while
/// the model loads).
pub type Loading = tokio::sync::watch::Receiver<Option<Result<AppState, String>>>;

/// The MCP server: one per call on HTTP (stateless), one per process on stdio.
#[derive(Clone)]
pub struct GroundTools {
    state: Loading,
    transport: Transport,
    tool_router: ToolRouter<Self>,
}

#[tool_router]
impl GroundTools {
    pub fn new(state: AppState, transport: Transport) -> Self {
        let (_, rx) = tokio::sync::watch::channel(Some(Ok(state)));
        Self::loading(rx, transport)
    }

    /// Tools whose calls wait until `state` holds the loaded model.
    pub fn loading(state: Loading, transport: Transport) -> Self {
        GroundTools {
            state,
            transport,
            tool_router: Self::tool_router(),
        }
    }

    /// Finds where a described UI element is on a screenshot and answers the point to click, in the
    /// screenshot's own pixels.
    #[tool(
        description = "Find a UI element on a screenshot and answer the point to click, in the screenshot's own pixels (x right, y down from the top-left). Give `image` (a file path, an http(s) URL or a data URL) or `screen: true` (capture this machine's screen), and `instruction` (e.g. \"the blue Save button\") or several `instructions`. The answer has one result per instruction with x, y, a confidence (near 1 for a sure click) and the screenshot's size.",
        output_schema = schema_for_output::<GroundResponse>(),
        annotations(read_only_hint = true)
    )]
    async fn ground(
        &self,
        Parameters(args): Parameters<GroundArgs>,
        ctx: RequestContext<RoleServer>,
    ) -> CallToolResult {
        self.answer(args, &ctx, false).await
    }

    /// The same answer with a picture of the screenshot and the points marked.
    #[tool(
        description = "The same as `ground`, plus a PNG of the screenshot with each point marked (at most 1280 pixels wide), to check the answer by eye.",
        output_schema = schema_for_output::<GroundResponse>(),
        annotations(read_only_hint = true)
    )]
    async fn ground_annotated(
        &self,
        Parameters(args): Parameters<GroundArgs>,
        ctx: RequestContext<RoleServer>,
    ) -> CallToolResult {
        self.answer(args, &ctx, true).await
    }
}

#[tool_handler(router = self.tool_router)]
impl ServerHandler for GroundTools {
    fn get_info(&self) -> McpInfo {
        McpInfo::new(ServerCapabilities::builder().enable_tools().build())
            .with_server_info(Implementation::new("gta1", env!("CARGO_PKG_VERSION")))
            .with_instructions(
                "gta1 grounds GUI instructions: call `ground` with a screenshot (a file path, URL or data URL, \
                 or screen: true) and what to click; it answers the point in the screenshot's own pixels.",
            )
    }
}

impl GroundTools {
    async fn answer(
        &self,
        args: GroundArgs,
        ctx: &RequestContext<RoleServer>,
        annotate: bool,
    ) -> CallToolResult {
        match self.try_answer(args, ctx, annotate).await {
            Ok(r) => r,
            Err(message) => CallToolResult::error(vec![ContentBlock::text(message)]),
        }
    }

    async fn try_answer(
        &self,
        args: GroundArgs,
        ctx: &RequestContext<RoleServer>,
        annotate: bool,
    ) -> Result<CallToolResult, String> {
        let state = {
            let mut rx = self.state.clone();
            let loaded = rx
                .wait_for(Option::is_some)
                .await
                .map_err(|_| "the model stopped loading".to_string())?;
            loaded
                .clone()
                .unwrap_or_else(|| Err("the model is not loaded".into()))?
        };
        let mut instructions = args.instructions.unwrap_or_default();
        if let Some(i) = args.instruction {
            instructions.insert(0, i);
        }
        let bytes = self.screenshot(&state, args.image, args.screen).await?;
        let kept = annotate.then(|| bytes.clone());
        let domain = self.cache_domain(&state, ctx)?;
        let zoom = args
            .zoom
            .map(|z| z.options())
            .transpose()
            .map_err(|e| e.message)?;
        let answer = ground_answer(
            &state,
            Screenshot::Bytes(bytes),
            instructions,
            super::GroundParams {
                max_pixels: args.max_pixels,
                max_new_tokens: None,
                zoom,
            },
            domain,
        )
        .await
        .map_err(|e| e.message)?;
        let body = answer.body;
        let mut content: Vec<ContentBlock> = body
            .results
            .iter()
            .map(|r| ContentBlock::text(summary(r, &body)))
            .collect();
        if let Some(bytes) = kept {
            let points: Vec<_> = body
                .results
                .iter()
                .filter_map(|r| Some(crate::grounding::coords::Point { x: r.x?, y: r.y? }))
                .collect();
            let shot = bytes.clone();
            let png = tokio::task::spawn_blocking(move || {
                crate::grounding::draw::marked_png(&shot, &points, ANNOTATED_MAX_WIDTH)
            })
            .await
            .map_err(|e| e.to_string())?
            .map_err(|e| e.to_string())?;
            use base64::Engine as _;
            content.push(ContentBlock::image(
                base64::engine::general_purpose::STANDARD.encode(png),
                "image/png",
            ));
        }
        let mut result = CallToolResult::success(content);
        result.structured_content = Some(serde_json::to_value(&body).map_err(|e| e.to_string())?);
        Ok(result)
    }

    /// The screenshot's bytes: the screen, or `image` read under this transport's rules.
    async fn screenshot(
        &self,
        state: &AppState,
        image: Option<String>,
        screen: bool,
    ) -> Result<Vec<u8>, String> {
        match (image, screen) {
            (Some(_), true) => Err("give either `image` or `screen: true`, not both".into()),
            (None, false) => Err(
                "no screenshot: give `image` (a file path, an http(s) URL or a data URL) or `screen: true`"
                    .into(),
            ),
            (None, true) => {
                if let Transport::Http { allow_screen: false } = self.transport {
                    return Err("screen capture is off on this HTTP server (the server's screen is not the \
                                caller's): pass `image`, or start gta1 serve with --allow-screen-capture"
                        .into());
                }
                let capture = tokio::task::spawn_blocking(crate::screen::capture)
                    .await
                    .map_err(|e| e.to_string())?
                    .map_err(|e| e.to_string())?;
                Ok(capture.png)
            }
            (Some(image), false) => {
                let reference = self.reference(&image)?;
                // On stdio the host owns the machine: say plainly that a file is missing.
                if self.transport == Transport::Stdio && reference.starts_with('/') {
                    if let Err(e) = std::fs::metadata(&reference) {
                        return Err(format!(
                            "cannot read {reference}: {e} (a relative path is resolved from gta1's working \
                             directory, {}); give the screenshot's absolute path",
                            std::env::current_dir()
                                .map(|d| d.display().to_string())
                                .unwrap_or_default()
                        ));
                    }
                }
                let s = state.clone();
                let deadline = std::time::Instant::now() + s.cfg.request_timeout;
                let policy = self.media_policy(state);
                tokio::task::spawn_blocking(move || {
                    policy
                        .fetch_all(&[reference], s.cfg.max_total_image_bytes, deadline)
                        .map(|mut v| v.remove(0))
                        .map_err(|e: ApiError| e.message)
                })
                .await
                .map_err(|e| e.to_string())?
            }
        }
    }

    /// On stdio every local path is readable (the host owns the machine); over HTTP the server's policy.
    fn media_policy(&self, state: &AppState) -> super::media::MediaPolicy {
        let mut policy = state.cfg.media.clone();
        if self.transport == Transport::Stdio {
            policy.allowed_local_dir = Some(PathBuf::from("/"));
        }
        policy
    }

    /// `image` as a reference the media policy resolves: data URLs, http(s) URLs and `file://` as they are; a
    /// path (one that looks like a path, or names an image file) made absolute; anything else is base64.
    fn reference(&self, image: &str) -> Result<String, String> {
        let image = image.trim();
        if image.is_empty() {
            return Err("`image` is empty: give a file path, an http(s) URL or a data URL".into());
        }
        let lower = image.get(..12).unwrap_or(image).to_ascii_lowercase();
        if ["data:", "http://", "https://", "file://"]
            .iter()
            .any(|p| lower.starts_with(p))
        {
            return Ok(image.to_string());
        }
        if !looks_like_path(image) {
            return Ok(image.to_string());
        }
        let path = match image.strip_prefix("~/") {
            Some(rest) => std::env::var_os("HOME")
                .map(|h| Path::new(&h).join(rest))
                .ok_or("`~` cannot be expanded: HOME is unset; give an absolute path")?,
            None => PathBuf::from(image),
        };
        let path = if path.is_absolute() {
            path
        } else if self.transport == Transport::Stdio {
            std::env::current_dir()
                .map_err(|e| format!("cannot resolve the relative path {image}: {e}"))?
                .join(path)
        } else {
            return Err(format!(
                "{image} is a relative path: over HTTP give an absolute path under the server's \
                 --allowed-local-media-path, or send the image as a data URL"
            ));
        };
        Ok(path.to_string_lossy().into_owned())
    }

    /// The cache domain of a call: over HTTP the caller's API key and `x-session-id`, as for `/v1/ground`;
    /// on stdio the one client's.
    fn cache_domain(
        &self,
        state: &AppState,
        ctx: &RequestContext<RoleServer>,
    ) -> Result<CacheDomain, String> {
        match self.transport {
            Transport::Stdio => Ok(CacheDomain::SHARED),
            Transport::Http { .. } => {
                let caller = ctx
                    .extensions
                    .get::<axum::http::request::Parts>()
                    .map(Caller::of_parts)
                    .unwrap_or(Caller {
                        tenant: None,
                        session: None,
                    });
                caller.cache_domain(&state.cfg, None).map_err(|e| e.message)
            }
        }
    }
}

/// A string that is meant as a path rather than base64: short, and starting like a path or naming an image
/// file. (Base64 of any real image is far longer; a JPEG's starts with "/9j/".)
fn looks_like_path(s: &str) -> bool {
    if s.len() > 4096 {
        return false;
    }
    let lower = s.to_ascii_lowercase();
    let starts =
        ["/", "./", "../", "~/"].iter().any(|p| s.starts_with(p)) && !s.starts_with("/9j/");
    let ends = [".png", ".jpg", ".jpeg", ".webp", ".bmp", ".gif"]
        .iter()
        .any(|e| lower.ends_with(e));
    starts || ends
}

/// One line per instruction for the host's model: "the Save button → (812, 64) in the 1920×1080 screenshot,
/// confidence 0.93".
fn summary(r: &super::openai::GroundItem, body: &GroundResponse) -> String {
    let (w, h) = (body.original.width, body.original.height);
    match (r.x, r.y) {
        (Some(x), Some(y)) => format!(
            "{} → ({x:.0}, {y:.0}) in the {w}×{h} screenshot{}",
            r.instruction,
            r.confidence
                .map(|c| format!(", confidence {c:.2}"))
                .unwrap_or_default()
        ),
        _ => format!(
            "{} → no point found in the {w}×{h} screenshot (the model answered {:?})",
            r.instruction,
            r.raw.chars().take(200).collect::<String>()
        ),
    }
}

/// The `/mcp` endpoint: rmcp's streamable HTTP service, stateless, with JSON answers. Its own Host check is
/// off because the router's guard in front of it applies `--allowed-host` (rmcp's would allow loopback
/// names only); its body limit is the server's.
pub fn http_service(
    state: AppState,
) -> rmcp::transport::streamable_http_server::StreamableHttpService<
    GroundTools,
    rmcp::transport::streamable_http_server::session::never::NeverSessionManager,
> {
    use rmcp::transport::streamable_http_server::{
        session::never::NeverSessionManager, StreamableHttpServerConfig, StreamableHttpService,
    };
    let config = StreamableHttpServerConfig::default()
        .with_legacy_session_mode(false)
        .with_json_response(true)
        .with_sse_keep_alive(None)
        .disable_allowed_hosts()
        .with_max_request_body_bytes(state.cfg.max_body_bytes);
    let transport = Transport::Http {
        allow_screen: state.cfg.allow_screen_capture,
    };
    StreamableHttpService::new(
        move || Ok(GroundTools::new(state.clone(), transport)),
        Arc::new(NeverSessionManager::default()),
        config,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_base64_are_told_apart() {
        assert!(looks_like_path("/home/me/shot.png"));
        assert!(looks_like_path("./shot.png"));
        assert!(looks_like_path("shot.PNG"));
        assert!(looks_like_path("~/Desktop/screen.jpg"));
        assert!(looks_like_path("/tmp/screen"));
        // Base64 of a PNG and of a JPEG.
        assert!(!looks_like_path("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8DwHwAFBQIAX8jx0gAAAABJRU5ErkJggg=="));
        assert!(!looks_like_path(
            "/9j/4AAQSkZJRgABAQAAAQABAAD/2wBDAAgGBgcGBQgHBwcJCQgKDBQNDAsLDBkSEw8UHR8"
        ));
        assert!(!looks_like_path(&"A".repeat(5000)));
    }
}
