//! What keeps another web site from using a local gta1 through the user's browser.
//!
//! - **DNS rebinding**: a page at `http://evil.example:8000`, whose name the attacker's DNS re-points at
//!   127.0.0.1, is same-origin with the server as far as the browser knows, so it could read every answer.
//!   Its requests carry `Host: evil.example:8000`, so only `Host` values this server answers to are
//!   accepted ([`HostPolicy`]): IP literals (a browser that sends one connected to that address; no DNS is
//!   involved, so nothing can be rebound), `localhost` and `*.localhost` (browsers resolve those to loopback
//!   themselves), and the names the operator lists with `--allowed-host`. Anything else is a 403 naming it.
//! - **CSRF**: a cross-site form or `fetch` with a "simple" content type (`text/plain`, a form,
//!   multipart) is sent without a CORS preflight. The API's POST bodies must therefore say
//!   `application/json` (or `application/*+json`), which a browser only sends cross-site after a preflight
//!   this server never grants (it sends no CORS headers): 415 otherwise.
//! - Every response says `X-Content-Type-Options: nosniff`, and those without a policy of their own (every
//!   API answer and error page; the playground sets its own) get `Content-Security-Policy: default-src
//!   'none'`, so an answer that echoes text is never run as a page.

use super::error::ApiError;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::Response;

/// The `Host` values a server answers to.
#[derive(Debug, Clone, Default)]
pub struct HostPolicy {
    /// `--allowed-host '*'`: every host (the operator's own proxy checks it, or rebinding is no concern).
    pub any: bool,
    /// Lower-case names without a port; `.example.com` (or `*.example.com`) also matches its subdomains.
    pub names: Vec<String>,
}

impl HostPolicy {
    /// From `--allowed-host` values (each may hold several, comma-separated, as the env twin does).
    pub fn from_flags(values: &[String]) -> Result<Self, String> {
        let mut policy = HostPolicy::default();
        for v in values.iter().flat_map(|v| v.split(',')) {
            let v = v.trim().to_ascii_lowercase();
            if v.is_empty() {
                continue;
            }
            if v == "*" {
                policy.any = true;
                continue;
            }
            let name = v.strip_prefix("*.").map(|s| format!(".{s}")).unwrap_or(v);
            let plain = name.trim_start_matches('.');
            let ok = !plain.is_empty()
                && plain.len() <= 253
                && plain
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'-' | b'_'));
            if !ok {
                return Err(format!(
                    "--allowed-host {name:?}: give a host name without scheme or port (gta1.example.com), \
                     .example.com for a domain and its subdomains, or * for any host"
                ));
            }
            policy.names.push(name.trim_end_matches('.').to_string());
        }
        Ok(policy)
    }

    /// Whether a request with this `Host` header value may be answered.
    pub fn allows(&self, host: &str) -> bool {
        if self.any {
            return true;
        }
        let Some(name) = host_name(host) else {
            return false;
        };
        if name.parse::<std::net::IpAddr>().is_ok() || name == "localhost" {
            return true;
        }
        if name.ends_with(".localhost") {
            return true;
        }
        self.names
            .iter()
            .any(|allowed| match allowed.strip_prefix('.') {
                Some(domain) => name == domain || name.ends_with(allowed.as_str()),
                None => name == *allowed,
            })
    }
}

/// The name part of a `Host` value, lower-cased, without port, brackets or a trailing dot; `None` when it
/// is not of the form `name[:port]` or `[v6][:port]`.
fn host_name(host: &str) -> Option<String> {
    let host = host.trim();
    let (name, port) = if let Some(rest) = host.strip_prefix('[') {
        let (v6, after) = rest.split_once(']')?;
        v6.parse::<std::net::Ipv6Addr>().ok()?;
        (v6, after.strip_prefix(':'))
    } else {
        match host.rsplit_once(':') {
            Some((n, p)) => (n, Some(p)),
            None => (host, None),
        }
    };
    if port.is_some_and(|p| p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit())) {
        return None;
    }
    let name = name.trim_end_matches('.').to_ascii_lowercase();
    let ok = !name.is_empty()
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'-' | b'_' | b':'));
    ok.then_some(name)
}

/// The 403 for a `Host` this server does not answer to, or `None` when it does. A request without `Host`
/// (HTTP/1.0; no browser sends one) is answered.
pub fn check_host(policy: &HostPolicy, headers: &HeaderMap) -> Option<ApiError> {
    let host = headers.get(header::HOST)?;
    let text = host.to_str().unwrap_or("");
    if policy.allows(text) {
        return None;
    }
    let shown: String = text.chars().take(100).collect();
    let name = host_name(text).unwrap_or_else(|| shown.clone());
    Some(ApiError::new(
        StatusCode::FORBIDDEN,
        "forbidden",
        format!(
            "this server does not answer to the host {shown:?} (a guard against DNS rebinding: only IP \
             addresses, localhost and the names given with --allowed-host are accepted). If {name:?} is a \
             name of this server, start it with --allowed-host {name} (or GTA1_ALLOWED_HOSTS={name}); \
             --allowed-host '*' accepts any host"
        ),
    ))
}

/// The 415 for a POST body that does not say it is JSON, or `None` when it does (`application/json`,
/// `application/*+json`, any parameters such as `charset`).
pub fn check_json_content_type(headers: &HeaderMap) -> Option<ApiError> {
    let given = headers
        .get(header::CONTENT_TYPE)
        .map(|v| v.to_str().unwrap_or("?"));
    let essence = given
        .map(|v| {
            v.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase()
        })
        .unwrap_or_default();
    let json = essence == "application/json"
        || essence
            .strip_prefix("application/")
            .is_some_and(|sub| sub.ends_with("+json"));
    if json {
        return None;
    }
    let what = match given {
        Some(v) => format!("Content-Type {:?}", v.chars().take(100).collect::<String>()),
        None => "no Content-Type".into(),
    };
    Some(ApiError::new(
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "invalid_request_error",
        format!(
            "the request body has {what}: send JSON with `Content-Type: application/json` (other types are \
             refused so that another web site cannot post to this server from a form)"
        ),
    ))
}

/// The policy for responses without one of their own: nothing in them may run or load.
const API_CONTENT_SECURITY_POLICY: &str = "default-src 'none'; frame-ancestors 'none'";

/// `nosniff` on every response, and a deny-all policy on those without their own.
pub fn harden(resp: &mut Response) {
    let h = resp.headers_mut();
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    if !h.contains_key(header::CONTENT_SECURITY_POLICY) {
        h.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(API_CONTENT_SECURITY_POLICY),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(flags: &[&str]) -> HostPolicy {
        HostPolicy::from_flags(&flags.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
    }

    #[test]
    fn ip_literals_and_localhost_are_answered_other_names_only_when_listed() {
        let p = policy(&[]);
        for ok in [
            "127.0.0.1:8000",
            "127.0.0.1",
            "[::1]:8000",
            "[::1]",
            "localhost:8000",
            "LOCALHOST.",
            "app.localhost:3000",
            "10.1.2.3:80",
            "[fe80::1]:1",
        ] {
            assert!(p.allows(ok), "{ok}");
        }
        for bad in [
            "evil.example:8000",
            "evil.example",
            "localhost.evil.example",
            "127.0.0.1.nip.io:8000",
            "",
            "a b",
            "[::1",
            "host:port",
            "127.0.0.1:",
        ] {
            assert!(!p.allows(bad), "{bad}");
        }
        let p = policy(&["gta1.internal, .corp.example", "*.svc.cluster.local"]);
        assert!(p.allows("gta1.internal:8000"));
        assert!(p.allows("GTA1.Internal"));
        assert!(p.allows("corp.example"));
        assert!(p.allows("a.b.corp.example:1"));
        assert!(p.allows("gta1.default.svc.cluster.local:8000"));
        assert!(!p.allows("xcorp.example"));
        assert!(!p.allows("gta1.internal.evil"));
        assert!(policy(&["*"]).allows("anything.at.all:1"));
        assert!(HostPolicy::from_flags(&["http://x".into()]).is_err());
        assert!(HostPolicy::from_flags(&["x:80".into()]).is_err());
    }

    #[test]
    fn only_json_bodies_are_read() {
        let with = |ct: Option<&str>| {
            let mut h = HeaderMap::new();
            if let Some(ct) = ct {
                h.insert(header::CONTENT_TYPE, ct.parse().unwrap());
            }
            check_json_content_type(&h).map(|e| e.status)
        };
        for ok in [
            "application/json",
            "Application/JSON; charset=utf-8",
            "application/vnd.api+json",
            "application/json;charset=UTF-8",
        ] {
            assert_eq!(with(Some(ok)), None, "{ok}");
        }
        for bad in [
            "text/plain",
            "application/x-www-form-urlencoded",
            "multipart/form-data; boundary=x",
            "text/json",
            "application/jsonx",
            "",
        ] {
            assert_eq!(
                with(Some(bad)),
                Some(StatusCode::UNSUPPORTED_MEDIA_TYPE),
                "{bad}"
            );
        }
        assert_eq!(with(None), Some(StatusCode::UNSUPPORTED_MEDIA_TYPE));
    }
}
