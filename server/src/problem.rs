//! RFC 9457 problem details: every error the API returns is `application/problem+json` with a
//! `detail` that says what is wrong and where.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

/// A problem response (the wire contract's).
pub use quill_wire::api::Problem;

/// An API error: status plus detail.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// What exactly is wrong.
    pub detail: String,
    /// See [`Problem::missing_glyphs`].
    pub missing_glyphs: Vec<String>,
}

impl ApiError {
    /// An error with `status` and `detail`.
    pub fn new(status: StatusCode, detail: impl Into<String>) -> Self {
        ApiError {
            status,
            detail: detail.into(),
            missing_glyphs: Vec::new(),
        }
    }

    /// 422: the characters `glyphs` of a writing have no learned skill.
    pub fn missing_glyphs(glyphs: &[char], detail: impl Into<String>) -> Self {
        ApiError {
            missing_glyphs: glyphs.iter().map(char::to_string).collect(),
            ..Self::invalid(detail)
        }
    }

    /// 404.
    pub fn not_found(what: &str, id: &str) -> Self {
        Self::new(StatusCode::NOT_FOUND, format!("no {what} with id `{id}`"))
    }

    /// The stored `record`, or a 404 naming the `what` with `id` that is not there.
    pub fn found<T>(record: Option<T>, what: &str, id: &str) -> Result<T, Self> {
        record.ok_or_else(|| Self::not_found(what, id))
    }

    /// 422: the request is well-formed but its content is invalid.
    pub fn invalid(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, detail)
    }

    /// 400: the request cannot be read.
    pub fn bad_request(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, detail)
    }
}

impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> Self {
        tracing::error!(error = %e, "storage failure");
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("storage is unavailable: {e}"),
        )
    }
}

impl From<crate::intake::IntakeError> for ApiError {
    fn from(e: crate::intake::IntakeError) -> Self {
        match e {
            crate::intake::IntakeError::Storage(e) => ApiError::from(e),
            e => ApiError::new(
                StatusCode::from_u16(e.status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR),
                e.to_string(),
            ),
        }
    }
}

impl ApiError {
    /// The RFC 9457 document of this error, as the API answers it (and the Zenoh
    /// queryables reply it).
    pub fn problem(&self) -> Problem {
        let title = self
            .status
            .canonical_reason()
            .unwrap_or("Error")
            .to_string();
        let slug = title.to_lowercase().replace(' ', "-");
        Problem {
            kind: format!("https://quill.invalid/problems/{slug}"),
            title,
            status: self.status.as_u16(),
            detail: self.detail.clone(),
            missing_glyphs: self.missing_glyphs.clone(),
            groups: Vec::new(),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let problem = self.problem();
        let body = serde_json::to_string(&problem).unwrap_or_default();
        let mut response = (self.status, body).into_response();
        response.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if self.status == StatusCode::UNAUTHORIZED {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        response
    }
}
