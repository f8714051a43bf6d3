//! Reading a request: its body under the server's limit, JSON objects, the content type.

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::http::{HeaderMap, StatusCode, header};

use crate::bus::Bus;
use crate::problem::ApiError;
use crate::state::AppState;
use crate::store::SkillRecord;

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

/// What a JSON request body is called in the errors about it ("the rollout request is not
/// valid JSON at ...").
pub(crate) trait RequestBody: serde::de::DeserializeOwned {
    /// Its name in an error, with its article.
    const WHAT: &'static str;
}

impl RequestBody for quill_wire::api::CreateSkill {
    const WHAT: &'static str = "the skill";
}

impl RequestBody for quill_wire::api::UpdateSkill {
    const WHAT: &'static str = "the change";
}

impl RequestBody for quill_wire::rollout::RolloutRequest {
    const WHAT: &'static str = "the rollout request";
}

/// A job's learning settings over its skill's: any fields of `LearnConfig`, checked when
/// merged.
#[derive(serde::Deserialize)]
#[serde(transparent)]
pub(crate) struct ConfigOverrides(pub serde_json::Value);

impl RequestBody for ConfigOverrides {
    const WHAT: &'static str = "the job's config overrides";
}

impl RequestBody for quill_wire::Adjust {
    const WHAT: &'static str = "the adjustment";
}

impl RequestBody for quill_wire::api::CreateWriting {
    const WHAT: &'static str = "the writing request";
}

/// A JSON body read as `T`: the content type checked ([`require_json`]), the body read under
/// the server's limit ([`body`]) and parsed as an object ([`parse_json`]), each refusal the
/// problem document it always was.
pub(crate) struct JsonBody<T>(pub T);

impl<S: Send + Sync, T: RequestBody> axum::extract::FromRequest<S> for JsonBody<T> {
    type Rejection = ApiError;

    async fn from_request(request: axum::extract::Request, state: &S) -> Result<Self, ApiError> {
        require_json(request.headers())?;
        let raw = Bytes::from_request(request, state).await;
        Ok(JsonBody(parse_json(&body(raw)?, T::WHAT)?))
    }
}

/// A robot's name from the path (`/v1/robots/{robot}/...`), checked: 1 to 64 letters,
/// digits, `-` or `_`, or a 422 saying so.
pub(crate) struct RobotName(pub String);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for RobotName {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &S,
    ) -> Result<Self, ApiError> {
        let axum::extract::Path(robot) =
            axum::extract::Path::<String>::from_request_parts(parts, state)
                .await
                .map_err(|e| ApiError::bad_request(e.to_string()))?;
        if !crate::robots::is_robot_name(&robot) {
            return Err(ApiError::invalid(
                "a robot name is 1 to 64 letters, digits, `-` or `_`",
            ));
        }
        Ok(RobotName(robot))
    }
}

/// Refuses a request's `robot` field unless it is a robot's name (or absent).
pub(crate) fn check_robot_field(robot: Option<&str>) -> Result<(), ApiError> {
    match robot {
        Some(robot) if !crate::robots::is_robot_name(robot) => Err(ApiError::invalid(
            "`robot` must be 1 to 64 letters, digits, `-` or `_`",
        )),
        _ => Ok(()),
    }
}

/// The skill that the path's `{id}` names, read from the store; a 404 when there is none.
pub(crate) struct StoredSkill(pub SkillRecord);

impl axum::extract::FromRequestParts<std::sync::Arc<AppState>> for StoredSkill {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &std::sync::Arc<AppState>,
    ) -> Result<Self, ApiError> {
        let axum::extract::Path(params) = axum::extract::Path::<
            std::collections::HashMap<String, String>,
        >::from_request_parts(parts, state)
        .await
        .map_err(|e| ApiError::bad_request(e.to_string()))?;
        let id = params
            .get("id")
            .ok_or_else(|| ApiError::bad_request("the path names no skill"))?;
        Ok(StoredSkill(ApiError::found(
            state.store.get_skill(id).await?,
            "skill",
            id,
        )?))
    }
}

/// The Zenoh session, or a 409 saying what cannot be done without it: 409, not 503, since
/// the server was started so (a conflict with its state), which no retry mends.
pub(crate) fn bus_or_conflict<'a>(
    state: &'a AppState,
    without_it: &str,
) -> Result<&'a std::sync::Arc<Bus>, ApiError> {
    state.bus.get().ok_or_else(|| {
        ApiError::new(
            StatusCode::CONFLICT,
            format!("Zenoh is off on this server (`--zenoh off`), so {without_it}"),
        )
    })
}
