//! Reading a request: its body under the server's limit, JSON objects, the content type.

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::http::{HeaderMap, StatusCode, header};

use crate::problem::ApiError;

pub(crate) fn body(result: Result<Bytes, BytesRejection>) -> Result<Bytes, ApiError> {
    result.map_err(|e| {
        let status = e.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                status,
                "the request body exceeds the server's limit (max_body_bytes)",
            )
        } else {
            ApiError::new(status, format!("cannot read the request body: {e}"))
        }
    })
}

/// Reads a JSON object body (an empty body is `{}`). Anything but an object is refused before
/// serde sees it: serde would otherwise read an array into a struct field by field.
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(
    bytes: &Bytes,
    what: &str,
) -> Result<T, ApiError> {
    let value: serde_json::Value = if bytes.is_empty() {
        serde_json::Value::Object(Default::default())
    } else {
        serde_json::from_slice(bytes).map_err(|e| {
            ApiError::bad_request(format!(
                "{what} is not valid JSON at line {}, column {}: {}",
                e.line(),
                e.column(),
                lfd::error::json_error_message(bytes, &e)
            ))
        })?
    };
    if !value.is_object() {
        return Err(ApiError::invalid(format!("{what} must be a JSON object")));
    }
    serde_json::from_value(value).map_err(|e| ApiError::invalid(format!("{what}: {e}")))
}

pub(crate) fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
    match headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    {
        None => Ok(()),
        Some(t) if t.starts_with("application/json") => Ok(()),
        Some(t) => Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!("content type `{t}` is not accepted here; send application/json"),
        )),
    }
}
