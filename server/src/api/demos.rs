//! A skill's demonstrations: upload (JSON or CSV), list, read, delete.

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::request::{StoredSkill, body};

use crate::problem::{self, ApiError};
use crate::state::Shared;

use quill_wire::api::{DemoIds, DemoSummary};

/// Upload demonstrations
#[utoipa::path(post, path = "/v1/skills/{id}/demos", tag = "demos", params(("id" = String, Path, description = "skill id")),
    request_body(description = "A demonstration set {demos: [...]}, one demonstration {strokes: [...]} (application/json), or CSV demo,stroke,t,x,y (text/csv)",
        content((quill_wire::demo::Upload = "application/json"), (String = "text/csv"))),
    responses((status = 201, description = "Created", body = DemoIds), (status = 400, description = "The request cannot be read", body = problem::Problem), (status = 404, description = "Not found", body = problem::Problem),
              (status = 409, description = "Conflicts with the stored state", body = problem::Problem), (status = 413, description = "Too large", body = problem::Problem), (status = 415, description = "Unsupported content type", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
pub(crate) async fn add_demos(
    State(state): Shared,
    StoredSkill(skill): StoredSkill,
    headers: HeaderMap,
    raw: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let bytes = body(raw)?;
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let demos = state.intake.parse(content_type, &bytes)?;
    let ids = state.intake.store_demos(&skill.id, demos).await?;
    Ok((StatusCode::CREATED, Json(DemoIds { demos: ids })).into_response())
}

/// List a skill's demonstrations
#[utoipa::path(get, path = "/v1/skills/{id}/demos", tag = "demos", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "OK", body = Vec<DemoSummary>), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn list_demos(
    State(state): Shared,
    StoredSkill(skill): StoredSkill,
) -> Result<Response, ApiError> {
    let demos: Vec<DemoSummary> = (state.store.list_demos(&skill.id).await?)
        .into_iter()
        .map(DemoSummary::from)
        .collect();
    Ok(Json(demos).into_response())
}

/// The path of one demonstration.
#[derive(serde::Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
pub(crate) struct DemoPath {
    /// skill id
    id: String,
    /// demo id
    demo: String,
}

/// A demonstration
#[utoipa::path(get, path = "/v1/skills/{id}/demos/{demo}", tag = "demos", params(DemoPath),
    responses((status = 200, description = "The stored demonstration, `{\"strokes\": [...]}`", body = Object), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn get_demo(
    State(state): Shared,
    _skill: StoredSkill,
    Path(DemoPath { id, demo }): Path<DemoPath>,
) -> Result<impl IntoResponse, ApiError> {
    let body = state.store.demo_body(&id, &demo).await?;
    let body = body.ok_or_else(|| ApiError::not_found("demo of this skill", &demo))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], body))
}

/// Delete a demonstration
#[utoipa::path(delete, path = "/v1/skills/{id}/demos/{demo}", tag = "demos", params(DemoPath),
    responses((status = 204, description = "Deleted"), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn delete_demo(
    State(state): Shared,
    _skill: StoredSkill,
    Path(DemoPath { id, demo }): Path<DemoPath>,
) -> Result<StatusCode, ApiError> {
    if state.store.delete_demo(&id, &demo).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::not_found("demo of this skill", &demo))
    }
}
