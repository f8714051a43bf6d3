//! A skill's demonstrations: upload (JSON or CSV), list, read, delete.

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::request::body;
use super::skills::skill_or_404;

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
    Path(id): Path<String>,
    headers: HeaderMap,
    raw: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    skill_or_404(&state, &id).await?;
    let bytes = body(raw)?;
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let demos = state.intake.parse(content_type, &bytes)?;
    let ids = state.intake.store_demos(&id, demos).await?;
    Ok((StatusCode::CREATED, Json(DemoIds { demos: ids })).into_response())
}

/// List a skill's demonstrations
#[utoipa::path(get, path = "/v1/skills/{id}/demos", tag = "demos", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "OK", body = Vec<DemoSummary>), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn list_demos(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    skill_or_404(&state, &id).await?;
    let demos: Vec<DemoSummary> = (state.store.list_demos(&id).await?)
        .into_iter()
        .map(DemoSummary::from)
        .collect();
    Ok(Json(demos).into_response())
}

/// A demonstration
#[utoipa::path(get, path = "/v1/skills/{id}/demos/{demo}", tag = "demos",
    params(("id" = String, Path, description = "skill id"), ("demo" = String, Path, description = "demo id")),
    responses((status = 200, description = "The stored demonstration, `{\"strokes\": [...]}`", body = Object), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn get_demo(
    State(state): Shared,
    Path((id, demo)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    skill_or_404(&state, &id).await?;
    match state.store.demo_body(&id, &demo).await? {
        Some(body) => Ok((
            [(axum::http::header::CONTENT_TYPE, "application/json")],
            body,
        )
            .into_response()),
        None => Err(ApiError::not_found("demo of this skill", &demo)),
    }
}

/// Delete a demonstration
#[utoipa::path(delete, path = "/v1/skills/{id}/demos/{demo}", tag = "demos",
    params(("id" = String, Path, description = "skill id"), ("demo" = String, Path, description = "demo id")),
    responses((status = 204, description = "Deleted"), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn delete_demo(
    State(state): Shared,
    Path((id, demo)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    skill_or_404(&state, &id).await?;
    if state.store.delete_demo(&id, &demo).await? {
        Ok(StatusCode::NO_CONTENT.into_response())
    } else {
        Err(ApiError::not_found("demo of this skill", &demo))
    }
}
