//! Turning an image reference from a request into bytes: data URLs and bare base64 always; http(s) URLs only
//! when enabled (size, time and redirect caps, private address ranges refused, every redirect target judged
//! like the first URL); local regular files only under an allow-listed directory.

use super::error::ApiError;
use base64::Engine as _;
use std::io::Read;
use std::net::{IpAddr, SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct MediaPolicy {
    pub allow_remote: bool,
    /// Also fetch from private, loopback and link-local addresses (an intranet image host). Off by default:
    /// with it, any client can make the server request internal URLs.
    pub allow_private_hosts: bool,
    pub allowed_local_dir: Option<PathBuf>,
    /// Largest single image, in bytes.
    pub max_bytes: usize,
    pub fetch_timeout: Duration,
}

/// Redirects followed per image URL; one more is refused.
pub const MAX_REDIRECTS: usize = 3;

/// Decodes a `data:image/...;base64,` URL or bare base64.
pub fn decode_base64_image(s: &str) -> Result<Vec<u8>, ApiError> {
    let payload = if let Some(rest) = s.strip_prefix("data:") {
        let (meta, data) = rest.split_once(',').ok_or_else(|| {
            ApiError::bad_request("malformed data URL: expected data:image/<type>;base64,<data>")
        })?;
        if !meta.ends_with(";base64") {
            return Err(ApiError::bad_request(
                "data URLs must be base64-encoded (data:image/png;base64,...)",
            ));
        }
        data
    } else {
        s
    };
    let cleaned: String = payload
        .chars()
        .filter(|c| !c.is_ascii_whitespace())
        .collect();
    base64::engine::general_purpose::STANDARD
        .decode(cleaned.as_bytes())
        .or_else(|_| {
            base64::engine::general_purpose::STANDARD_NO_PAD
                .decode(cleaned.trim_end_matches('=').as_bytes())
        })
        .map_err(|e| {
            ApiError::bad_request(format!(
                "the image is not valid base64 ({e}); send data:image/png;base64,..."
            ))
        })
}

/// True for loopback, private, link-local, CGNAT, multicast and other non-public addresses.
pub fn is_private(ip: IpAddr) -> bool {
    match ip {
        IpAddr::V4(v) => NON_GLOBAL_V4.iter().any(|n| n.contains(&v)),
        IpAddr::V6(v) => {
            // Addresses that carry an IPv4 address are judged by it too: IPv4-mapped (::ffff:a.b.c.d),
            // IPv4-compatible (::a.b.c.d), NAT64 (64:ff9b::/96) and 6to4 (2002:AABB:CCDD::/48).
            if let Some(v4) = embedded_v4(v) {
                if is_private(IpAddr::V4(v4)) {
                    return true;
                }
            }
            NON_GLOBAL_V6.iter().any(|n| n.contains(&v))
        }
    }
}

fn embedded_v4(v: std::net::Ipv6Addr) -> Option<std::net::Ipv4Addr> {
    let s = v.segments();
    let low =
        |a: u16, b: u16| std::net::Ipv4Addr::new((a >> 8) as u8, a as u8, (b >> 8) as u8, b as u8);
    if let Some(m) = v.to_ipv4_mapped() {
        return Some(m);
    }
    if s[..6] == [0; 6] {
        return Some(low(s[6], s[7])); // IPv4-compatible (deprecated, still routable by some stacks)
    }
    if s[..6] == [0x64, 0xff9b, 0, 0, 0, 0] {
        return Some(low(s[6], s[7])); // NAT64 well-known prefix
    }
    if s[0] == 0x2002 {
        return Some(low(s[1], s[2])); // 6to4
    }
    None
}

/// The IANA special-purpose ranges that are not globally reachable (RFC 6890 and its updates), IPv4.
static NON_GLOBAL_V4: std::sync::LazyLock<Vec<ipnet::Ipv4Net>> = std::sync::LazyLock::new(|| {
    [
        "0.0.0.0/8",       // "this network"
        "10.0.0.0/8",      // private
        "100.64.0.0/10",   // shared address space (CGN)
        "127.0.0.0/8",     // loopback
        "169.254.0.0/16",  // link local (cloud metadata)
        "172.16.0.0/12",   // private
        "192.0.0.0/24",    // IETF protocol assignments
        "192.0.2.0/24",    // documentation
        "192.88.99.0/24",  // 6to4 relay anycast (deprecated)
        "192.168.0.0/16",  // private
        "198.18.0.0/15",   // benchmarking
        "198.51.100.0/24", // documentation
        "203.0.113.0/24",  // documentation
        "224.0.0.0/4",     // multicast
        "240.0.0.0/4",     // reserved, and 255.255.255.255 broadcast
    ]
    .iter()
    .map(|n| n.parse().expect("valid IPv4 network"))
    .collect()
});

/// The same for IPv6.
static NON_GLOBAL_V6: std::sync::LazyLock<Vec<ipnet::Ipv6Net>> = std::sync::LazyLock::new(|| {
    [
        "::/128",         // unspecified
        "::1/128",        // loopback
        "::ffff:0:0/96",  // IPv4-mapped (judged by the embedded address as well)
        "64:ff9b:1::/48", // local-use NAT64
        "100::/64",       // discard only
        "2001:db8::/32",  // documentation
        "2001:2::/48",    // benchmarking
        "2001:10::/28",   // ORCHID (deprecated)
        "fc00::/7",       // unique local
        "fe80::/10",      // link local
        "fec0::/10",      // site local (deprecated)
        "ff00::/8",       // multicast
    ]
    .iter()
    .map(|n| n.parse().expect("valid IPv6 network"))
    .collect()
});

/// A resolver that refuses hosts resolving to non-public addresses (so a DNS name pointing inside is refused
/// at connect time, whatever the URL's text looks like).
struct PublicOnly {
    allow_private: bool,
}

impl ureq::Resolver for PublicOnly {
    fn resolve(&self, netloc: &str) -> std::io::Result<Vec<SocketAddr>> {
        let addrs: Vec<SocketAddr> = netloc.to_socket_addrs()?.collect();
        if addrs.is_empty() || (!self.allow_private && addrs.iter().any(|a| is_private(a.ip()))) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::PermissionDenied,
                "private address refused",
            ));
        }
        Ok(addrs)
    }
}

impl MediaPolicy {
    /// Resolves every image reference of a request, in order, refusing once their bytes together pass
    /// `max_total`, and ending by `deadline` (each remote hop and read is bounded by the time left; blocking:
    /// call from a blocking task).
    pub fn fetch_all(
        &self,
        refs: &[String],
        max_total: usize,
        deadline: std::time::Instant,
    ) -> Result<Vec<Vec<u8>>, ApiError> {
        let mut total = 0usize;
        let mut out = Vec::with_capacity(refs.len());
        for (k, r) in refs.iter().enumerate() {
            let room = max_total.saturating_sub(total);
            let bytes = self.fetch_one(r, self.max_bytes.min(room), deadline)?;
            total += bytes.len();
            if total > max_total {
                return Err(ApiError::bad_request(format!(
                    "the request's images add up to more than {max_total} bytes (image {} passes it): send \
                     fewer or smaller (JPEG) images, or raise --max-total-image-bytes",
                    k + 1
                )));
            }
            out.push(bytes);
        }
        Ok(out)
    }

    /// Resolves one image reference to its bytes, reading at most `limit` + 1 bytes of a remote or local image.
    fn fetch_one(
        &self,
        url: &str,
        limit: usize,
        deadline: std::time::Instant,
    ) -> Result<Vec<u8>, ApiError> {
        let url = url.trim();
        if url.is_empty() {
            return Err(ApiError::bad_request("empty image URL"));
        }
        if url.starts_with("data:") {
            return decode_base64_image(url);
        }
        if url.starts_with("http://") || url.starts_with("https://") {
            return self.fetch_remote(url, limit, deadline);
        }
        if let Some(path) = url
            .strip_prefix("file://")
            .or_else(|| url.starts_with('/').then_some(url))
        {
            return self.read_local(path, limit);
        }
        decode_base64_image(url)
    }

    /// GETs an http(s) image, following up to [`MAX_REDIRECTS`] redirects by hand so that each target is
    /// checked like the first URL (scheme, private addresses) before it is requested.
    fn fetch_remote(
        &self,
        url: &str,
        limit: usize,
        deadline: std::time::Instant,
    ) -> Result<Vec<u8>, ApiError> {
        if !self.allow_remote {
            return Err(ApiError::bad_request(
                "remote image URLs are disabled on this server: send the image as a data URL \
                 (data:image/png;base64,...) or start the server with --allow-remote-images",
            ));
        }
        let agent = ureq::AgentBuilder::new()
            .resolver(PublicOnly {
                allow_private: self.allow_private_hosts,
            })
            .redirects(0)
            .timeout(self.fetch_timeout)
            .build();
        let first = url;
        // The time this hop may take: the fetch timeout, or what is left of the request's deadline.
        let left = |url: &url::Url| {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Err(ApiError::new(
                    axum::http::StatusCode::GATEWAY_TIMEOUT,
                    "timeout",
                    format!("the image at {url} did not arrive before the request's deadline (--request-timeout)"),
                ));
            }
            Ok(left.min(self.fetch_timeout))
        };
        let mut url = url::Url::parse(url)
            .map_err(|e| ApiError::bad_request(format!("invalid image URL {first}: {e}")))?;
        let mut redirects = 0;
        let resp = loop {
            if !matches!(url.scheme(), "http" | "https") {
                return Err(ApiError::bad_request(format!(
                    "the image URL {first} redirects to {url}: only http and https image URLs are fetched"
                )));
            }
            let resp = agent
                .get(url.as_str())
                .timeout(left(&url)?)
                .call()
                .map_err(|e| {
                    ApiError::bad_request(format!("cannot fetch the image at {url}: {e}"))
                })?;
            if !(300..400).contains(&resp.status()) {
                break resp;
            }
            redirects += 1;
            if redirects > MAX_REDIRECTS {
                return Err(ApiError::bad_request(format!(
                    "the image URL {first} redirects more than {MAX_REDIRECTS} times"
                )));
            }
            let location = resp.header("location").ok_or_else(|| {
                ApiError::bad_request(format!(
                    "the image URL {url} answered {} without a Location",
                    resp.status()
                ))
            })?;
            url = url.join(location).map_err(|e| {
                ApiError::bad_request(format!(
                    "the image URL {url} redirects to an invalid URL: {e}"
                ))
            })?;
        };
        // ureq bounds the whole exchange by the hop's timeout; the deadline is also checked between reads.
        let mut buf = Vec::new();
        let mut body = resp.into_reader().take(limit as u64 + 1);
        let mut chunk = vec![0u8; 64 * 1024];
        loop {
            left(&url)?;
            let n = match body.read(&mut chunk) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    return Err(ApiError::bad_request(format!(
                        "cannot read the image at {url}: {e}"
                    )))
                }
            };
            if n == 0 {
                break;
            }
            buf.extend_from_slice(&chunk[..n]);
        }
        if buf.len() > self.max_bytes {
            return Err(ApiError::bad_request(format!(
                "the image at {url} is larger than {} bytes",
                self.max_bytes
            )));
        }
        Ok(buf)
    }

    /// Reads a regular file under the allowed directory. The file is opened without blocking (a FIFO or
    /// device cannot hang the request) and checked to be a regular file through the opened handle. A path
    /// that does not exist and one outside the directory get the same message, so clients learn nothing
    /// about files outside it.
    fn read_local(&self, path: &str, limit: usize) -> Result<Vec<u8>, ApiError> {
        let Some(root) = &self.allowed_local_dir else {
            return Err(ApiError::bad_request(
                "local image paths are disabled: start the server with --allowed-local-media-path DIR",
            ));
        };
        let not_here = || {
            ApiError::bad_request(format!(
                "{path} is not a readable image file under the allowed media directory"
            ))
        };
        let root = root
            .canonicalize()
            .map_err(|e| ApiError::bad_request(format!("allowed media dir: {e}")))?;
        let p = std::path::Path::new(path)
            .canonicalize()
            .map_err(|_| not_here())?;
        if !p.starts_with(&root) {
            return Err(not_here());
        }
        let mut open = std::fs::OpenOptions::new();
        open.read(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            open.custom_flags(libc::O_NONBLOCK);
        }
        let file = open.open(&p).map_err(|_| not_here())?;
        let meta = file.metadata().map_err(|_| not_here())?;
        if !meta.is_file() {
            return Err(ApiError::bad_request(format!(
                "{path} is not a regular file"
            )));
        }
        if meta.len() > self.max_bytes as u64 {
            return Err(ApiError::bad_request(format!(
                "{path} is larger than {} bytes",
                self.max_bytes
            )));
        }
        let mut buf = Vec::with_capacity((meta.len() as usize).min(limit + 1));
        file.take(limit as u64 + 1)
            .read_to_end(&mut buf)
            .map_err(|e| ApiError::bad_request(format!("cannot read {path}: {e}")))?;
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn private_ranges_are_refused() {
        for ip in [
            "127.0.0.1",
            "10.1.2.3",
            "172.16.0.1",
            "192.168.1.1",
            "169.254.169.254",
            "100.64.0.1",
            "0.0.0.0",
            "::1",
            "fd00::1",
            "fe80::1",
            "::ffff:127.0.0.1",
        ] {
            assert!(is_private(ip.parse().unwrap()), "{ip}");
        }
        // Ranges a hand-written check missed: NAT64, 6to4 and IPv4-compatible forms of private IPv4
        // addresses, site-local, documentation, benchmarking and IETF protocol assignments.
        for ip in [
            "64:ff9b::7f00:1",    // NAT64 of 127.0.0.1
            "64:ff9b::a9fe:a9fe", // NAT64 of 169.254.169.254
            "2002:7f00:1::1",     // 6to4 of 127.0.0.1
            "2002:c0a8:101::1",   // 6to4 of 192.168.1.1
            "::127.0.0.1",        // IPv4-compatible
            "::10.0.0.1",
            "fec0::1",
            "2001:db8::1",
            "198.18.0.1",
            "198.19.255.255",
            "192.0.0.8",
            "192.0.2.1",
            "255.255.255.255",
            "224.0.0.1",
            "ff02::1",
        ] {
            assert!(is_private(ip.parse().unwrap()), "{ip}");
        }
        // Public addresses, including the public IPv4 behind NAT64 and 6to4 forms.
        for ip in [
            "8.8.8.8",
            "1.1.1.1",
            "2606:4700::1111",
            "64:ff9b::808:808",
            "2002:808:808::1",
            "198.20.0.1",
        ] {
            assert!(!is_private(ip.parse().unwrap()), "{ip}");
        }
    }

    #[test]
    fn base64_forms() {
        assert_eq!(
            decode_base64_image("data:image/png;base64,aGVsbG8=").unwrap(),
            b"hello"
        );
        assert_eq!(decode_base64_image("aGVsbG8").unwrap(), b"hello");
        assert!(decode_base64_image("data:image/png,raw").is_err());
        assert!(decode_base64_image("data:image/png;base64,%%%").is_err());
    }

    /// One reference through the request path.
    fn fetch(p: &MediaPolicy, url: &str) -> Result<Vec<u8>, ApiError> {
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        p.fetch_all(&[url.to_string()], usize::MAX, deadline)
            .map(|mut v| v.remove(0))
    }

    /// A server that drips its body a byte at a time cannot keep a download past the request's deadline,
    /// however long the fetch timeout.
    #[test]
    fn a_dripping_download_ends_at_the_deadline() {
        use std::io::Write;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        std::thread::spawn(move || {
            if let Ok((mut c, _)) = listener.accept() {
                let mut req = [0u8; 1024];
                let _ = c.read(&mut req);
                let _ = c.write_all(
                    b"HTTP/1.1 200 OK\r\ncontent-type: image/png\r\ncontent-length: 100000\r\n\r\n",
                );
                for _ in 0..1000 {
                    if c.write_all(b"x").is_err() {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        });
        let p = MediaPolicy {
            allow_remote: true,
            allow_private_hosts: true,
            allowed_local_dir: None,
            max_bytes: 1 << 20,
            fetch_timeout: Duration::from_secs(60),
        };
        let start = std::time::Instant::now();
        let deadline = start + Duration::from_millis(800);
        let url = format!("http://{addr}/slow.png");
        let e = p.fetch_all(&[url], usize::MAX, deadline).unwrap_err();
        let took = start.elapsed();
        assert!(took < Duration::from_secs(3), "took {took:?}");
        assert!(
            e.message.contains("deadline") || e.message.contains("timed out"),
            "{}",
            e.message
        );
    }

    #[test]
    fn remote_and_local_are_off_by_default() {
        let p = MediaPolicy {
            allow_remote: false,
            allow_private_hosts: false,
            allowed_local_dir: None,
            max_bytes: 1 << 20,
            fetch_timeout: Duration::from_secs(1),
        };
        assert!(fetch(&p, "http://example.com/a.png")
            .unwrap_err()
            .message
            .contains("--allow-remote-images"));
        assert!(fetch(&p, "file:///etc/passwd")
            .unwrap_err()
            .message
            .contains("--allowed-local-media-path"));
        let on = MediaPolicy {
            allow_remote: true,
            ..p.clone()
        };
        assert!(fetch(&on, "http://127.0.0.1:1/a.png").is_err());
        let local = MediaPolicy {
            allowed_local_dir: Some(std::env::temp_dir()),
            ..p
        };
        assert!(fetch(&local, "/etc/passwd")
            .unwrap_err()
            .message
            .contains("not a readable image file under the allowed media directory"));
    }
}
