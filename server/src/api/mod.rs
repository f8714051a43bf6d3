//! The HTTP API (architecture.md §4): skills, demonstrations, learning jobs with server-sent
//! progress, the latest model, rollouts, and the operational routes.

pub mod openapi;
pub mod problem;
pub mod reference;
pub mod upload_schema;

use std::convert::Infallible;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Extension, Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::stream::{self, Stream};
use lfd::{Demo, DemoSet, LearnConfig, Limits, RolloutRequest, Skill};
use serde::{Deserialize, Serialize};

use crate::jobs::{JobEvent, JobRunner};
use crate::store::Store;
use problem::ApiError;
use reference::ApiReference;

/// What every handler shares.
#[derive(Debug)]
pub struct AppState {
    /// Storage.
    pub store: Store,
    /// Learning jobs.
    pub runner: Arc<JobRunner>,
    /// What one upload may hold (`ServerConfig::upload_limits`).
    pub limits: Limits,
    /// What a skill's demonstrations may hold together; the same limits its jobs apply
    /// (`ServerConfig::skill_limits`).
    pub skill_limits: Limits,
    /// Most jobs waiting in the queue.
    pub max_queued_jobs: usize,
    /// HTTP requests served.
    pub requests: AtomicU64,
    /// Rollouts served.
    pub rollouts: AtomicU64,
    /// The Zenoh session, once open (absent when Zenoh is off).
    pub bus: std::sync::OnceLock<Arc<crate::bus::Bus>>,
    /// Parsed models by skill, keyed by model id: a rollout then costs one small query
    /// instead of reading and parsing the whole skill document.
    pub models: std::sync::Mutex<std::collections::HashMap<String, (String, Arc<Skill>)>>,
    /// The robots seen on Zenoh (empty when Zenoh is off).
    pub robots: crate::robots::RobotRegistry,
}

impl AppState {
    /// The latest learned skill of `id`, parsed (cached per model).
    async fn latest_skill(&self, id: &str) -> Result<Arc<Skill>, ApiError> {
        let model_id = self.store.latest_model_id(id).await?.ok_or_else(|| {
            ApiError::new(
                StatusCode::CONFLICT,
                "the skill has no learned model yet; start a job",
            )
        })?;
        if let Ok(cache) = self.models.lock()
            && let Some((cached, skill)) = cache.get(id)
            && *cached == model_id
        {
            return Ok(Arc::clone(skill));
        }
        let body = self
            .store
            .model_body(&model_id)
            .await?
            .ok_or_else(|| ApiError::new(StatusCode::CONFLICT, "the model was just deleted"))?;
        let skill = Arc::new(Skill::from_json(&body).map_err(|e| {
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                format!("stored model: {e}"),
            )
        })?);
        if let Ok(mut cache) = self.models.lock() {
            cache.insert(id.to_string(), (model_id, Arc::clone(&skill)));
        }
        Ok(skill)
    }
}

type Shared = State<Arc<AppState>>;

/// The router with every route and the body limit. `guarded` says whether the server has
/// tokens (the caller adds the authorisation layer), so that the OpenAPI document and the
/// reference page state exactly the security the server applies.
pub fn router(state: Arc<AppState>, max_body_bytes: usize, guarded: bool) -> Router {
    let reference = Arc::new(ApiReference::new(&openapi::document(guarded)));
    let page = Arc::clone(&reference);
    Router::new()
        .route("/v1/skills", post(create_skill).get(list_skills))
        .route("/v1/skills/{id}", get(get_skill).delete(delete_skill))
        .route("/v1/skills/{id}/demos", post(add_demos).get(list_demos))
        .route(
            "/v1/skills/{id}/demos/{demo}",
            get(get_demo).delete(delete_demo),
        )
        .route("/v1/skills/{id}/jobs", post(start_job))
        .route("/v1/skills/{id}/model", get(get_model))
        .route("/v1/skills/{id}/rollouts", post(rollout))
        .route("/v1/jobs/{job}", get(get_job))
        // A custom method, not DELETE: a cancelled job stays readable with its final state.
        .route("/v1/jobs/{job}/cancel", post(cancel_job))
        .route("/v1/jobs/{job}/events", get(job_events))
        .route("/v1/jobs/{job}/recording", get(job_recording))
        .route("/v1/robots", get(list_robots))
        .route("/v1/robots/{robot}", get(get_robot))
        .route("/healthz", get(health))
        .route("/openapi.json", get(openapi_json))
        .route("/docs", get(move || async move { page.page_response() }))
        .route(
            reference::SCRIPT_PATH,
            get(|headers: HeaderMap| async move { reference::script_response(&headers) }),
        )
        .route("/readyz", get(ready))
        .route("/metrics", get(metrics))
        .fallback(|| async { ApiError::new(StatusCode::NOT_FOUND, "no such route") })
        .method_not_allowed_fallback(|| async {
            ApiError::new(
                StatusCode::METHOD_NOT_ALLOWED,
                "this route does not take that method",
            )
        })
        // Bodies beyond the limit are refused before they are read in full.
        .layer(DefaultBodyLimit::max(max_body_bytes))
        // A tracing span per request, so that logs say which request they belong to.
        .layer(tower_http::trace::TraceLayer::new_for_http())
        .layer(axum::middleware::from_fn_with_state(
            Arc::clone(&state),
            count_requests,
        ))
        .layer(Extension(reference))
        .with_state(state)
}

async fn count_requests(
    State(state): Shared,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    state.requests.fetch_add(1, Ordering::Relaxed);
    next.run(request).await
}

fn body(result: Result<Bytes, BytesRejection>) -> Result<Bytes, ApiError> {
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
fn parse_json<T: serde::de::DeserializeOwned>(bytes: &Bytes, what: &str) -> Result<T, ApiError> {
    let value: serde_json::Value = if bytes.is_empty() {
        serde_json::Value::Object(Default::default())
    } else {
        serde_json::from_slice(bytes)
            .map_err(|e| ApiError::bad_request(format!("{what} is not valid JSON: {e}")))?
    };
    if !value.is_object() {
        return Err(ApiError::invalid(format!("{what} must be a JSON object")));
    }
    serde_json::from_value(value).map_err(|e| ApiError::invalid(format!("{what}: {e}")))
}

fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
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

/// A new skill.
#[derive(Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateSkill {
    /// Human name, 1 to 200 characters (not all white space).
    #[schema(min_length = 1, max_length = 200, pattern = r"\S")]
    name: String,
    /// Learning settings over the defaults (any field of `LearnConfig`).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    config: Option<serde_json::Value>,
}

/// The ids of uploaded demonstrations.
#[derive(serde::Serialize, utoipa::ToSchema)]
pub struct DemoIds {
    /// In upload order.
    pub demos: Vec<String>,
}

#[utoipa::path(post, path = "/v1/skills", tag = "skills", request_body = CreateSkill,
    responses((status = 201, description = "Created", body = crate::store::SkillRecord),
              (status = 400, description = "The request cannot be read", body = problem::Problem), (status = 415, description = "Unsupported content type", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
async fn create_skill(
    State(state): Shared,
    headers: HeaderMap,
    raw: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    require_json(&headers)?;
    let request: CreateSkill = parse_json(&body(raw)?, "the skill")?;
    if request.config.as_ref().is_some_and(|c| !c.is_object()) {
        return Err(ApiError::invalid(
            "`config` must be a JSON object of learning settings",
        ));
    }
    let name = request.name.trim();
    if name.is_empty() || name.chars().count() > 200 {
        return Err(ApiError::invalid("`name` must have 1 to 200 characters"));
    }
    let config = LearnConfig::default()
        .with_overrides(request.config.as_ref().unwrap_or(&serde_json::json!({})))
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    let config = serde_json::to_value(&config).map_err(|e| ApiError::invalid(e.to_string()))?;
    let skill = state.store.create_skill(name, &config).await?;
    let location = format!("/v1/skills/{}", skill.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(skill),
    )
        .into_response())
}

#[utoipa::path(get, path = "/v1/skills", tag = "skills", responses((status = 200, description = "OK", body = Vec<crate::store::SkillRecord>)))]
async fn list_skills(State(state): Shared) -> Result<Response, ApiError> {
    Ok(Json(state.store.list_skills().await?).into_response())
}

async fn skill_or_404(state: &AppState, id: &str) -> Result<crate::store::SkillRecord, ApiError> {
    state
        .store
        .get_skill(id)
        .await?
        .ok_or_else(|| ApiError::not_found("skill", id))
}

#[utoipa::path(get, path = "/v1/skills/{id}", tag = "skills", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "OK", body = crate::store::SkillRecord), (status = 404, description = "Not found", body = problem::Problem)))]
async fn get_skill(State(state): Shared, Path(id): Path<String>) -> Result<Response, ApiError> {
    Ok(Json(skill_or_404(&state, &id).await?).into_response())
}

#[utoipa::path(delete, path = "/v1/skills/{id}", tag = "skills", params(("id" = String, Path, description = "skill id")),
    responses((status = 204, description = "Deleted with its demos, jobs and models"), (status = 404, description = "Not found", body = problem::Problem)))]
async fn delete_skill(State(state): Shared, Path(id): Path<String>) -> Result<Response, ApiError> {
    if let Ok(mut cache) = state.models.lock() {
        cache.remove(&id);
    }
    if state.store.delete_skill(&id).await? {
        Ok(StatusCode::NO_CONTENT.into_response())
    } else {
        Err(ApiError::not_found("skill", &id))
    }
}

/// Parses an uploaded body as a demonstration set, a single demonstration, or CSV.
pub fn parse_upload(
    content_type: Option<&str>,
    bytes: &[u8],
    limits: &Limits,
) -> Result<Vec<Demo>, ApiError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| ApiError::bad_request(format!("the body is not UTF-8: {e}")))?;
    let content_type = content_type.unwrap_or("application/json");
    if content_type.starts_with("text/csv") {
        return DemoSet::from_csv_with_limits("upload", text, limits)
            .map(|s| s.demos)
            .map_err(|e| demo_error(&e));
    }
    if !content_type.starts_with("application/json") {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!(
                "content type `{content_type}` is not accepted; send application/json or text/csv"
            ),
        ));
    }
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| ApiError::bad_request(format!("the body is not valid JSON: {e}")))?;
    if value.get("demos").is_some() {
        DemoSet::from_json_with_limits(text, limits)
            .map(|s| s.demos)
            .map_err(|e| demo_error(&e))
    } else if value.get("strokes").is_some() {
        Demo::from_json_with_limits(text, limits)
            .map(|d| vec![d])
            .map_err(|e| demo_error(&e))
    } else {
        Err(ApiError::invalid(
            "the body must be a demonstration set {\"demos\": [...]} or one demonstration {\"strokes\": [...]}",
        ))
    }
}

fn demo_error(e: &lfd::DemoError) -> ApiError {
    match e {
        lfd::DemoError::Json { .. } | lfd::DemoError::Csv { .. } => {
            ApiError::bad_request(e.to_string())
        }
        lfd::DemoError::TooLarge { .. } => {
            ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, e.to_string())
        }
        _ => ApiError::invalid(e.to_string()),
    }
}

#[utoipa::path(post, path = "/v1/skills/{id}/demos", tag = "demos", params(("id" = String, Path, description = "skill id")),
    request_body(description = "A demonstration set {demos: [...]}, one demonstration {strokes: [...]} (application/json), or CSV demo,stroke,t,x,y (text/csv)",
        content((upload_schema::Upload = "application/json"), (String = "text/csv"))),
    responses((status = 201, description = "Created", body = DemoIds), (status = 400, description = "The request cannot be read", body = problem::Problem), (status = 404, description = "Not found", body = problem::Problem),
              (status = 409, description = "Conflicts with the stored state", body = problem::Problem), (status = 413, description = "Too large", body = problem::Problem), (status = 415, description = "Unsupported content type", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
async fn add_demos(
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
    let demos = parse_upload(content_type, &bytes, &state.limits)?;
    let ids = store_demos(&state, &id, demos).await?;
    Ok((
        StatusCode::CREATED,
        Json(serde_json::json!({ "demos": ids })),
    )
        .into_response())
}

/// Checks uploaded demonstrations against the skill's existing ones (same strokes and
/// dimension) and stores them; used by HTTP and by the Zenoh queryable.
pub async fn store_demos(
    state: &AppState,
    skill: &str,
    demos: Vec<Demo>,
) -> Result<Vec<String>, ApiError> {
    // The listing gives the counts; only the first stored body is read, as the reference
    // the new demos must agree with.
    let existing = state.store.list_demos(skill).await?;
    if existing.len() + demos.len() > state.skill_limits.max_demos {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "the skill would hold {} demos; the limit is {} (max_demos_per_skill)",
                existing.len() + demos.len(),
                state.skill_limits.max_demos
            ),
        ));
    }
    let stored: i64 = existing.iter().map(|d| d.samples).sum();
    let adding: usize = demos
        .iter()
        .flat_map(|d| &d.strokes)
        .map(lfd::Stroke::len)
        .sum();
    let total = usize::try_from(stored)
        .unwrap_or(usize::MAX)
        .saturating_add(adding);
    if total > state.skill_limits.max_total_samples {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "the skill's demos would hold {total} samples; the limit is {} (max_samples_per_skill)",
                state.skill_limits.max_total_samples
            ),
        ));
    }
    let first_body = match existing.first() {
        Some(first) => state.store.demo_body(skill, &first.id).await?,
        None => None,
    };
    let reference = match first_body {
        Some(body) => Some(
            Demo::from_json_with_limits(&body, &Limits::unbounded()).map_err(|e| {
                ApiError::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    format!("a stored demo is unreadable: {e}"),
                )
            })?,
        ),
        None => None,
    };
    let first = reference.as_ref().or(demos.first());
    if let Some(first) = first {
        for (i, d) in demos.iter().enumerate() {
            if d.strokes.len() != first.strokes.len() || d.dims() != first.dims() {
                return Err(ApiError::new(
                    StatusCode::CONFLICT,
                    format!(
                        "demos[{i}] has {} strokes of dimension {}, but this skill's demos have {} strokes of dimension {}",
                        d.strokes.len(),
                        d.dims(),
                        first.strokes.len(),
                        first.dims()
                    ),
                ));
            }
        }
    }
    let rows: Vec<(String, usize, usize)> = demos
        .iter()
        .map(|d| {
            let samples = d.strokes.iter().map(lfd::Stroke::len).sum();
            (d.to_json(), d.strokes.len(), samples)
        })
        .collect();
    Ok(state.store.add_demos(skill, &rows).await?)
}

#[utoipa::path(get, path = "/v1/skills/{id}/demos", tag = "demos", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "OK", body = Vec<crate::store::DemoRecord>), (status = 404, description = "Not found", body = problem::Problem)))]
async fn list_demos(State(state): Shared, Path(id): Path<String>) -> Result<Response, ApiError> {
    skill_or_404(&state, &id).await?;
    Ok(Json(state.store.list_demos(&id).await?).into_response())
}

#[utoipa::path(get, path = "/v1/skills/{id}/demos/{demo}", tag = "demos",
    params(("id" = String, Path, description = "skill id"), ("demo" = String, Path, description = "demo id")),
    responses((status = 200, description = "The stored demonstration, `{\"strokes\": [...]}`", body = Object), (status = 404, description = "Not found", body = problem::Problem)))]
async fn get_demo(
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

#[utoipa::path(delete, path = "/v1/skills/{id}/demos/{demo}", tag = "demos",
    params(("id" = String, Path, description = "skill id"), ("demo" = String, Path, description = "demo id")),
    responses((status = 204, description = "Deleted"), (status = 404, description = "Not found", body = problem::Problem)))]
async fn delete_demo(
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

#[utoipa::path(post, path = "/v1/skills/{id}/jobs", tag = "jobs", params(("id" = String, Path, description = "skill id")),
    request_body(content = Object, description = "Learning settings over the skill's (any field of LearnConfig)"),
    responses((status = 202, description = "Queued; Location names the job", body = crate::store::JobRecord),
              (status = 404, description = "Not found", body = problem::Problem), (status = 409, description = "Conflicts with the stored state", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
async fn start_job(
    State(state): Shared,
    Path(id): Path<String>,
    headers: HeaderMap,
    raw: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    require_json(&headers)?;
    let skill = skill_or_404(&state, &id).await?;
    let overrides: serde_json::Value = parse_json(&body(raw)?, "the job's config overrides")?;
    let base: LearnConfig = serde_json::from_value(skill.config.clone()).map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("stored config: {e}"),
        )
    })?;
    let config = base
        .with_overrides(&overrides)
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    let demos = state.store.list_demos(&id).await?;
    if demos.is_empty() {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "the skill has no demonstrations yet; upload some to /v1/skills/{id}/demos first",
        ));
    }
    let config = serde_json::to_value(&config).map_err(|e| ApiError::invalid(e.to_string()))?;
    let Some(job) = state
        .store
        .create_job(&id, &config, state.max_queued_jobs)
        .await?
    else {
        let mut response = ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "{} jobs are waiting, the most this server queues (max_queued_jobs); retry later",
                state.max_queued_jobs
            ),
        )
        .into_response();
        response.headers_mut().insert(
            header::RETRY_AFTER,
            axum::http::HeaderValue::from_static("10"),
        );
        return Ok(response);
    };
    state.runner.notify();
    let location = format!("/v1/jobs/{}", job.id);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(job),
    )
        .into_response())
}

async fn job_or_404(state: &AppState, id: &str) -> Result<crate::store::JobRecord, ApiError> {
    state
        .store
        .get_job(id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))
}

#[utoipa::path(get, path = "/v1/jobs/{job}", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "OK", body = crate::store::JobRecord), (status = 404, description = "Not found", body = problem::Problem)))]
async fn get_job(State(state): Shared, Path(job): Path<String>) -> Result<Response, ApiError> {
    Ok(Json(job_or_404(&state, &job).await?).into_response())
}

#[utoipa::path(get, path = "/v1/jobs/{job}/recording", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "A rerun recording (`.rrd`) of the job's skill and the skill's demos", content_type = "application/x-rerun"),
              (status = 404, description = "Not found", body = problem::Problem), (status = 409, description = "The job has not succeeded", body = problem::Problem)))]
async fn job_recording(
    State(state): Shared,
    Path(job): Path<String>,
) -> Result<Response, ApiError> {
    let record = job_or_404(&state, &job).await?;
    let model = match (record.state.as_str(), &record.model) {
        ("succeeded", Some(model)) => model.clone(),
        _ => {
            return Err(ApiError::new(
                StatusCode::CONFLICT,
                format!(
                    "job `{job}` is {}; only a succeeded job has a recording",
                    record.state
                ),
            ));
        }
    };
    let body = state
        .store
        .model_body(&model)
        .await?
        .ok_or_else(|| ApiError::not_found("model", &model))?;
    let demos = state.store.demo_bodies(&record.skill).await?;
    let bytes = tokio::task::spawn_blocking(move || -> Result<Vec<u8>, String> {
        let skill = Skill::from_json(&body).map_err(|e| e.to_string())?;
        let demos: Vec<Demo> = demos
            .iter()
            .filter_map(|d| Demo::from_json_with_limits(d, &Limits::unbounded()).ok())
            .collect();
        let set = DemoSet::new(skill.name.clone(), demos).ok();
        quill_viewer::render_bytes(Some(&skill), set.as_ref(), None)
            .map(|(bytes, _)| bytes)
            .map_err(|e| e.to_string())
    })
    .await
    .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
    .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, format!("recording: {e}")))?;
    Ok((
        [
            (
                axum::http::header::CONTENT_TYPE,
                "application/x-rerun".to_string(),
            ),
            (
                axum::http::header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"quill-job-{job}.rrd\""),
            ),
        ],
        bytes,
    )
        .into_response())
}

#[utoipa::path(post, path = "/v1/jobs/{job}/cancel", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "Ended (cancelled, or already over)", body = crate::store::JobRecord),
              (status = 202, description = "Asked to stop", body = crate::store::JobRecord), (status = 404, description = "Not found", body = problem::Problem)))]
async fn cancel_job(State(state): Shared, Path(job): Path<String>) -> Result<Response, ApiError> {
    let record = state
        .store
        .cancel_job(&job)
        .await?
        .ok_or_else(|| ApiError::not_found("job", &job))?;
    state.runner.cancel_local(&job);
    let status = if record.is_final() {
        StatusCode::OK
    } else {
        StatusCode::ACCEPTED
    };
    Ok((status, Json(record)).into_response())
}

/// Server-sent events of a job: its current state, progress while it runs, then the final
/// state, after which the stream ends. The store is polled too, so a job that another
/// server runs (shared PostgreSQL) is followed as well.
#[utoipa::path(get, path = "/v1/jobs/{job}/events", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "Server-sent events: `state` and `progress` events with JSON data; ends after the final state", content_type = "text/event-stream", body = String),
              (status = 404, description = "Not found", body = problem::Problem)))]
async fn job_events(
    State(state): Shared,
    Path(job): Path<String>,
) -> Result<Sse<impl Stream<Item = Result<SseEvent, Infallible>>>, ApiError> {
    let receiver = state.runner.subscribe(&job);
    let record = job_or_404(&state, &job).await?;
    let first = if record.is_final() {
        JobEvent::final_of(&record)
    } else {
        JobEvent::state(&job, &record.state, record.error.clone())
    };
    struct Follow {
        state: Arc<AppState>,
        job: String,
        receiver: tokio::sync::broadcast::Receiver<JobEvent>,
        pending: Option<JobEvent>,
        done: bool,
    }
    let follow = Follow {
        state: Arc::clone(&state),
        job,
        receiver,
        done: record.is_final(),
        pending: Some(first),
    };
    let stream = stream::unfold(follow, |mut f| async move {
        if let Some(event) = f.pending.take() {
            return Some((Ok(sse(&event)), f));
        }
        if f.done {
            return None;
        }
        loop {
            tokio::select! {
                received = f.receiver.recv() => match received {
                    Ok(event) => {
                        f.done = matches!(event.state.as_str(), "succeeded" | "failed" | "cancelled");
                        return Some((Ok(sse(&event)), f));
                    }
                    Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(tokio::sync::broadcast::error::RecvError::Closed) => {
                        tokio::time::sleep(Duration::from_millis(500)).await;
                        f.receiver = f.state.runner.subscribe(&f.job);
                    }
                },
                _ = tokio::time::sleep(Duration::from_secs(1)) => {}
            }
            if let Ok(Some(record)) = f.state.store.get_job(&f.job).await
                && record.is_final()
            {
                f.done = true;
                let event = JobEvent::final_of(&record);
                return Some((Ok(sse(&event)), f));
            }
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(10))))
}

/// The robots list.
#[derive(Debug, Serialize, utoipa::ToSchema)]
struct RobotList {
    /// Every robot whose bridge has been seen, by name.
    robots: Vec<crate::robots::RobotPresence>,
}

#[utoipa::path(get, path = "/v1/robots", tag = "robots",
    responses((status = 200, description = "Robots whose bridges have been seen on Zenoh, alive or gone", body = RobotList)))]
async fn list_robots(State(state): Shared) -> Json<RobotList> {
    Json(RobotList {
        robots: state.robots.list(),
    })
}

#[utoipa::path(get, path = "/v1/robots/{robot}", tag = "robots", params(("robot" = String, Path, description = "robot name")),
    responses((status = 200, description = "What the server knows of the robot", body = crate::robots::RobotPresence),
              (status = 404, description = "Not found", body = problem::Problem)))]
async fn get_robot(
    State(state): Shared,
    Path(robot): Path<String>,
) -> Result<Json<crate::robots::RobotPresence>, ApiError> {
    state.robots.get(&robot).map(Json).ok_or_else(|| {
        ApiError::new(
            StatusCode::NOT_FOUND,
            format!("no bridge for robot `{robot}` has been seen"),
        )
    })
}

#[utoipa::path(get, path = "/healthz", tag = "operations", responses((status = 200, description = "OK", body = String)))]
async fn health() -> &'static str {
    "ok\n"
}

#[utoipa::path(get, path = "/openapi.json", tag = "operations", responses((status = 200, description = "This document", body = Object)))]
async fn openapi_json(Extension(reference): Extension<Arc<ApiReference>>) -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        reference.document.clone(),
    )
        .into_response()
}

fn sse(event: &JobEvent) -> SseEvent {
    let kind = if matches!(event.state.as_str(), "succeeded" | "failed" | "cancelled") {
        "state"
    } else if event.stage.is_some() {
        "progress"
    } else {
        "state"
    };
    SseEvent::default()
        .event(kind)
        .data(serde_json::to_string(event).unwrap_or_default())
}

#[utoipa::path(get, path = "/v1/skills/{id}/model", tag = "skills", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "The latest learned skill (quill.skill/1)", body = Object), (status = 404, description = "Not found", body = problem::Problem),
              (status = 409, description = "The skill has no learned model yet", body = problem::Problem)))]
async fn get_model(State(state): Shared, Path(id): Path<String>) -> Result<Response, ApiError> {
    skill_or_404(&state, &id).await?;
    // 409 like a rollout of such a skill: the skill exists, its state does not allow this yet.
    let model = state.store.latest_model(&id).await?.ok_or_else(|| {
        ApiError::new(
            StatusCode::CONFLICT,
            "the skill has no learned model yet; start a job",
        )
    })?;
    Ok(([(header::CONTENT_TYPE, "application/json")], model).into_response())
}

/// A rollout request: `lfd::RolloutRequest` plus the robot to send it to.
#[derive(Debug, Deserialize, Default, utoipa::ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RolloutBody {
    /// Where the skill frame's origin lands (m).
    origin: Option<Vec<f64>>,
    /// Uniform scale (0.001 to 1000).
    scale: Option<f64>,
    /// Rotation about the origin (rad; 2-D skills).
    rotation: Option<f64>,
    /// Duration factor: 2 writes twice as slowly.
    duration: Option<f64>,
    /// Per stroke, an explicit start (null keeps the learned one).
    start: Option<Vec<Option<Vec<f64>>>>,
    /// Per stroke, an explicit goal (null keeps the learned one).
    goal: Option<Vec<Option<Vec<f64>>>>,
    /// Sample step (s).
    dt: Option<f64>,
    /// Robot whose bridge should execute the trajectory.
    #[schema(pattern = "^[A-Za-z0-9_-]{1,64}$")]
    pub robot: Option<String>,
}

#[utoipa::path(post, path = "/v1/skills/{id}/rollouts", tag = "skills", params(("id" = String, Path, description = "skill id")),
    request_body = RolloutBody,
    responses((status = 200, description = "The trajectory (quill.trajectory/1), also published on Zenoh", body = Object),
              (status = 404, description = "Not found", body = problem::Problem), (status = 409, description = "Conflicts with the stored state", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem), (status = 503, description = "Unavailable", body = problem::Problem)))]
async fn rollout(
    State(state): Shared,
    Path(id): Path<String>,
    headers: HeaderMap,
    raw: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    require_json(&headers)?;
    let request: RolloutBody = parse_json(&body(raw)?, "the rollout request")?;
    if let Some(robot) = &request.robot
        && !crate::robots::is_robot_name(robot)
    {
        return Err(ApiError::invalid(
            "`robot` must be 1 to 64 letters, digits, `-` or `_`",
        ));
    }
    skill_or_404(&state, &id).await?;
    let skill = state.latest_skill(&id).await?;
    let lfd_request = RolloutRequest {
        origin: request.origin,
        scale: request.scale,
        rotation: request.rotation,
        duration: request.duration,
        start: request.start,
        goal: request.goal,
        dt: request.dt,
    };
    // A rollout is a millisecond of arithmetic (bounded by MAX_ROLLOUT_SAMPLES): cheaper on
    // this worker than a hop to the blocking pool.
    let mut trajectory = skill
        .rollout(&lfd_request)
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    trajectory.skill = id.clone();
    trajectory.rollout = crate::store::new_id();
    state.rollouts.fetch_add(1, Ordering::Relaxed);
    let body = serde_json::to_string(&trajectory)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    if let Some(bus) = state.bus.get()
        && let Err(e) = bus
            .publish_rollout(&id, request.robot.as_deref(), &body)
            .await
    {
        return Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("the rollout was computed but could not be published: {e}"),
        ));
    }
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
}

#[utoipa::path(get, path = "/readyz", tag = "operations", responses((status = 200, description = "OK", body = String), (status = 503, description = "Unavailable", body = problem::Problem)))]
async fn ready(State(state): Shared) -> Response {
    if state.store.ping().await {
        "ready\n".into_response()
    } else {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "the database does not answer",
        )
        .into_response()
    }
}

#[utoipa::path(get, path = "/metrics", tag = "operations", responses((status = 200, description = "Prometheus text format", body = String)))]
async fn metrics(State(state): Shared) -> Response {
    let m = &state.runner.metrics;
    let mut text = String::new();
    let mut line = |name: &str, help: &str, kind: &str, value: String| {
        text += &format!("# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {value}\n");
    };
    line(
        "quill_http_requests_total",
        "HTTP requests served.",
        "counter",
        state.requests.load(Ordering::Relaxed).to_string(),
    );
    line(
        "quill_rollouts_total",
        "Rollouts computed.",
        "counter",
        state.rollouts.load(Ordering::Relaxed).to_string(),
    );
    line(
        "quill_jobs_succeeded_total",
        "Learning jobs that succeeded here.",
        "counter",
        m.succeeded.load(Ordering::Relaxed).to_string(),
    );
    line(
        "quill_jobs_failed_total",
        "Learning jobs that failed here.",
        "counter",
        m.failed.load(Ordering::Relaxed).to_string(),
    );
    line(
        "quill_jobs_cancelled_total",
        "Learning jobs cancelled while running here.",
        "counter",
        m.cancelled.load(Ordering::Relaxed).to_string(),
    );
    line(
        "quill_learn_seconds_total",
        "Time spent learning.",
        "counter",
        format!("{:.3}", m.learn_ms.load(Ordering::Relaxed) as f64 / 1e3),
    );
    if let Ok(counts) = state.store.job_counts().await {
        text += "# HELP quill_jobs Jobs in the store by state.\n# TYPE quill_jobs gauge\n";
        for (s, n) in counts {
            text += &format!("quill_jobs{{state=\"{s}\"}} {n}\n");
        }
    }
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response()
}
