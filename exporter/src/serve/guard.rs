//! What stands between the network and the API: the checks every request passes before a route
//! sees it, and the headers every answer carries. The model is Jupyter's server, a local tool with
//! a browser page:
//!
//! - **Host**: served only when the `Host` header names this server (`localhost`, its address,
//!   with its port), so that a site which rebinds its DNS name to 127.0.0.1 gets nothing.
//! - **Token**: every `/api/` request carries the secret of this start ([`Guard::token`], in the
//!   URL `qft serve` prints), as the header `X-Qft-Token` (what the page sends), `Authorization:
//!   token <secret>`, or the query parameter `token`. Another page cannot read it.
//! - **POST**: `Content-Type: application/json` (a cross-site "simple" request cannot send it
//!   without a preflight the server does not answer), and an `Origin`, where the browser sends
//!   one, that is the server's own.
//! - **Body**: read within [`BODY_TIMEOUT`] and at most [`BODY_LIMIT`] bytes.
//! - **Answers**: a Content-Security-Policy that lets the page load only its own script and style
//!   ([`CSP`]), no framing, `nosniff`, no referrer (the token is in the page's URL), no caching.
//!
//! Every refusal is JSON `{"error": ...}` saying what to do, as the API's own errors are.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::ApiError;

/// The largest request body accepted, bytes: a design is well under 4 KB.
pub const BODY_LIMIT: usize = 64 * 1024;

/// How long a client may take to send its request body once the headers are in.
pub const BODY_TIMEOUT: Duration = Duration::from_secs(10);

/// The page's Content-Security-Policy: its script, style and API from the server itself, nothing
/// else, and no page may frame it.
pub const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; connect-src 'self'; \
                       img-src 'self' data:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// The header the page sends its token in.
pub const TOKEN_HEADER: &str = "x-qft-token";

/// What a request must match: the token of this start, the `Host` values that name the server
/// and the origins of its own page.
#[derive(Debug)]
pub struct Guard {
    pub token: String,
    /// `Host` header values accepted; empty when the server listens on every address (then any
    /// host, and the token is the only check).
    hosts: Vec<String>,
}

impl Guard {
    /// The guard of a server bound to `bound`, with a fresh random token.
    pub fn new(bound: SocketAddr) -> std::io::Result<Guard> {
        let mut secret = [0u8; 24];
        getrandom::fill(&mut secret).map_err(|e| std::io::Error::other(format!("no random token: {e}")))?;
        let token = secret.iter().map(|b| format!("{b:02x}")).collect();
        Ok(Guard::with_token(bound, token))
    }

    /// The guard of a server bound to `bound` with `token`.
    pub fn with_token(bound: SocketAddr, token: String) -> Guard {
        let (ip, port) = (bound.ip(), bound.port());
        let mut names: Vec<String> = Vec::new();
        if !ip.is_unspecified() {
            // The host part of a socket address: an IPv6 address in brackets.
            names.push(SocketAddr::new(ip, 0).to_string().trim_end_matches(":0").to_string());
            if ip.is_loopback() {
                names.extend(["localhost", "127.0.0.1", "[::1]"].map(String::from));
            }
        }
        let mut hosts: Vec<String> = names.iter().map(|n| format!("{n}:{port}")).collect();
        if port == 80 {
            hosts.extend(names);
        }
        hosts.sort();
        hosts.dedup();
        Guard { token, hosts }
    }

    /// Whether `host` (a `Host` header's value) names this server.
    fn host_ok(&self, host: &str) -> bool {
        self.hosts.is_empty() || self.hosts.iter().any(|h| h.eq_ignore_ascii_case(host))
    }

    /// Whether `origin` is this server's own page (`http://` and an accepted host).
    fn origin_ok(&self, origin: &str) -> bool {
        origin.strip_prefix("http://").is_some_and(|host| self.host_ok(host))
    }

    /// Whether the request carries the token (compared in constant time).
    fn token_ok(&self, headers: &HeaderMap, query: Option<&str>) -> bool {
        let header = headers.get(TOKEN_HEADER).and_then(|v| v.to_str().ok());
        let authorization =
            headers.get(header::AUTHORIZATION).and_then(|v| v.to_str().ok()).and_then(|v| v.strip_prefix("token "));
        let in_query = query.into_iter().flat_map(|q| q.split('&')).find_map(|kv| kv.strip_prefix("token="));
        [header, authorization, in_query]
            .into_iter()
            .flatten()
            .any(|given| same(given.as_bytes(), self.token.as_bytes()))
    }
}

/// `a == b` in time that depends only on the lengths.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// A refusal with `status` and `message`.
fn refused(status: StatusCode, message: impl std::fmt::Display) -> Response {
    ApiError { status, ..ApiError::bad(message) }.into_response()
}

/// The checks of the module docs, then the route, then the answer's headers.
pub async fn guard(State(g): State<Arc<Guard>>, request: Request, next: Next) -> Response {
    let mut answer = match check(&g, request).await {
        Ok(request) => next.run(request).await,
        Err(refusal) => refusal,
    };
    let headers = answer.headers_mut();
    for (name, value) in [
        (header::CONTENT_SECURITY_POLICY, CSP),
        (header::X_FRAME_OPTIONS, "DENY"),
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        (header::REFERRER_POLICY, "no-referrer"),
        (header::CACHE_CONTROL, "no-store"),
    ] {
        headers.insert(name, HeaderValue::from_static(value));
    }
    answer
}

/// The request with its body read, or the refusal.
async fn check(g: &Guard, request: Request) -> Result<Request, Response> {
    let (parts, body) = request.into_parts();
    let host = parts.headers.get(header::HOST).and_then(|v| v.to_str().ok()).unwrap_or("");
    if !g.host_ok(host) {
        return Err(refused(
            StatusCode::FORBIDDEN,
            format!("Host `{host}` is not this server; open the address `qft serve` printed"),
        ));
    }
    if parts.uri.path().starts_with("/api/") && !g.token_ok(&parts.headers, parts.uri.query()) {
        return Err(refused(
            StatusCode::FORBIDDEN,
            "no valid token: open the URL `qft serve` printed (it ends in ?token=...), or send the token \
             as the header X-Qft-Token",
        ));
    }
    if parts.method == Method::POST {
        let content_type = parts.headers.get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("");
        let essence = content_type.split(';').next().unwrap_or("").trim();
        if !essence.eq_ignore_ascii_case("application/json") {
            return Err(refused(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                format!("Content-Type `{content_type}`: send the body as Content-Type: application/json"),
            ));
        }
        if let Some(origin) = parts.headers.get(header::ORIGIN) {
            let origin = origin.to_str().unwrap_or("");
            if !g.origin_ok(origin) {
                return Err(refused(StatusCode::FORBIDDEN, format!("Origin `{origin}` is not this server's page")));
            }
        }
    }
    let bytes = match tokio::time::timeout(BODY_TIMEOUT, axum::body::to_bytes(body, BODY_LIMIT)).await {
        Err(_) => {
            let message = format!("the request body did not arrive within {} s", BODY_TIMEOUT.as_secs());
            return Err(refused(StatusCode::REQUEST_TIMEOUT, message));
        }
        Ok(Err(e)) if too_large(&e) => {
            let message = format!("the request body is larger than {BODY_LIMIT} bytes (a design is under 4 KB)");
            return Err(refused(StatusCode::PAYLOAD_TOO_LARGE, message));
        }
        Ok(Err(e)) => return Err(refused(StatusCode::BAD_REQUEST, format!("the request body cannot be read: {e}"))),
        Ok(Ok(bytes)) => bytes,
    };
    Ok(Request::from_parts(parts, Body::from(bytes)))
}

/// Whether reading the body failed on [`BODY_LIMIT`].
fn too_large(e: &axum::Error) -> bool {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if s.is::<http_body_util::LengthLimitError>() {
            return true;
        }
        source = s.source();
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loopback() -> Guard {
        Guard::with_token("127.0.0.1:8470".parse().unwrap(), "secret".into())
    }

    #[test]
    fn only_hosts_naming_the_server_pass() {
        let g = loopback();
        for ok in ["127.0.0.1:8470", "localhost:8470", "LOCALHOST:8470", "[::1]:8470"] {
            assert!(g.host_ok(ok), "{ok}");
        }
        for bad in ["evil.example", "evil.example:8470", "127.0.0.1:8471", "localhost", "", "127.0.0.1"] {
            assert!(!g.host_ok(bad), "{bad}");
        }
        assert!(g.origin_ok("http://localhost:8470") && !g.origin_ok("http://evil.example") && !g.origin_ok("null"));
        let any = Guard::with_token("0.0.0.0:9000".parse().unwrap(), "t".into());
        assert!(any.host_ok("my-machine.lan:9000"));
        let v6 = Guard::with_token("[::1]:9000".parse().unwrap(), "t".into());
        assert!(v6.host_ok("[::1]:9000") && v6.host_ok("localhost:9000") && !v6.host_ok("evil:9000"));
    }

    #[test]
    fn the_token_is_taken_from_the_header_authorization_or_query() {
        let g = loopback();
        let with = |name: &str, value: &str| {
            let mut h = HeaderMap::new();
            h.insert(axum::http::HeaderName::from_bytes(name.as_bytes()).unwrap(), value.parse().unwrap());
            h
        };
        assert!(g.token_ok(&with(TOKEN_HEADER, "secret"), None));
        assert!(g.token_ok(&with("authorization", "token secret"), None));
        assert!(g.token_ok(&HeaderMap::new(), Some("folder=x&token=secret")));
        assert!(!g.token_ok(&with(TOKEN_HEADER, "secreT"), None));
        assert!(!g.token_ok(&with(TOKEN_HEADER, "secret2"), None));
        assert!(!g.token_ok(&HeaderMap::new(), Some("token=")));
        assert!(!g.token_ok(&HeaderMap::new(), None));
    }

    #[test]
    fn a_fresh_guard_has_a_48_digit_random_token() {
        let (a, b) =
            (Guard::new("127.0.0.1:1".parse().unwrap()).unwrap(), Guard::new("127.0.0.1:1".parse().unwrap()).unwrap());
        assert_eq!(a.token.len(), 48);
        assert!(a.token.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a.token, b.token);
    }
}
