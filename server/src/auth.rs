//! Bearer-token authorisation: when tokens are configured every route but the operational
//! ones needs `Authorization: Bearer TOKEN`; read-only tokens may only read.

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::config::Token;
use crate::problem::ApiError;

/// Routes anyone may call (probes and scrapers carry no tokens).
pub(crate) const OPEN: &[&str] = &["/healthz", "/readyz", "/metrics"];

/// Whether `path` is Quill Studio's page or one of its files: they hold no data (the page
/// asks the API for everything, with the token its user enters), and the page must load
/// for its user to enter one.
fn is_studio(path: &str) -> bool {
    path == "/"
        || path.starts_with("/studio/")
        || path
            .strip_prefix("/skills/")
            .is_some_and(|id| !id.is_empty() && !id.contains('/'))
}

/// Compares in time that depends only on the lengths, not on where they differ.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The middleware.
pub async fn require_token(
    State(tokens): State<Arc<Vec<Token>>>,
    request: Request,
    next: Next,
) -> Response {
    if tokens.is_empty() || OPEN.contains(&request.uri().path()) || is_studio(request.uri().path())
    {
        return next.run(request).await;
    }
    let presented = request
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim);
    let Some(presented) = presented else {
        return ApiError::new(
            StatusCode::UNAUTHORIZED,
            "this server needs `Authorization: Bearer TOKEN`",
        )
        .into_response();
    };
    // Check every token so the time taken does not reveal which one matched.
    let mut matched: Option<&Token> = None;
    for token in tokens.iter() {
        if constant_time_eq(token.secret.as_bytes(), presented.as_bytes()) {
            matched = Some(token);
        }
    }
    match matched {
        None => ApiError::new(StatusCode::UNAUTHORIZED, "the token is not valid").into_response(),
        Some(token) if !token.write && !matches!(*request.method(), Method::GET | Method::HEAD) => {
            ApiError::new(StatusCode::FORBIDDEN, "this token may only read").into_response()
        }
        Some(_) => next.run(request).await,
    }
}

#[cfg(test)]
mod tests {
    use super::is_studio;

    #[test]
    fn only_the_studio_s_own_files_are_open() {
        for open in ["/", "/studio/studio.js", "/skills/abc"] {
            assert!(is_studio(open), "{open}");
        }
        for guarded in [
            "/v1/skills",
            "/v1/skills/abc",
            "/skills/",
            "/skills/a/demos",
            "/docs",
        ] {
            assert!(!is_studio(guarded), "{guarded}");
        }
    }
}
