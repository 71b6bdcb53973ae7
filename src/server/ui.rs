//! The playground page at `/` (`--no-ui` turns it off): one HTML file with its script and styles, compiled
//! into the binary, so it works offline and on an air-gapped machine. The page calls the same API as any
//! client (`/v1/models`, `/v1/ground`) under the same key rules; the page itself loads without a key.

use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;
use axum::Router;

const INDEX: &str = include_str!("ui/index.html");
const SCRIPT: &str = include_str!("ui/app.js");
const STYLES: &str = include_str!("ui/app.css");

/// Only this origin: the page's own script, styles and API calls, and the screenshot as a `blob:`/`data:`
/// image; no inline script, no frames, no forms posting elsewhere.
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; script-src 'self'; style-src 'self'; \
     img-src 'self' blob: data:; media-src 'self' blob: mediastream:; connect-src 'self'; base-uri 'none'; \
     form-action 'none'; frame-ancestors 'none'";

fn asset(content_type: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, content_type),
            // nosniff is set on every response by the router (`guard::harden`).
            (header::CONTENT_SECURITY_POLICY, CONTENT_SECURITY_POLICY),
            (header::REFERRER_POLICY, "no-referrer"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
}

/// `/`, `/ui/app.js`, `/ui/app.css`.
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", INDEX) }),
        )
        .route(
            "/ui/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", SCRIPT) }),
        )
        .route(
            "/ui/app.css",
            get(|| async { asset("text/css; charset=utf-8", STYLES) }),
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_is_small_and_self_contained() {
        let size = INDEX.len() + SCRIPT.len() + STYLES.len();
        assert!(size < 150 << 10, "{size} bytes");
        // Nothing from another host: no absolute URLs in the page, its script or its styles.
        for (name, text) in [
            ("index.html", INDEX),
            ("app.js", SCRIPT),
            ("app.css", STYLES),
        ] {
            for bad in [
                "http://",
                "https://",
                "//cdn",
                "<script>",
                "innerHTML",
                "outerHTML",
                "insertAdjacentHTML",
            ] {
                assert!(!text.contains(bad), "{name} contains {bad}");
            }
        }
    }
}
