//! Learning jobs: start, read, cancel, follow (server-sent events), and a succeeded job's
//! rerun recording.

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::stream::{self, Stream};
use lfd::Skill;

use super::request::{ConfigOverrides, JsonBody, StoredSkill};
use crate::jobs::JobEvent;
use crate::problem::{self, ApiError};
use crate::recording::{self, RecordingError};
use crate::state::AppState;
use crate::state::Shared;
use crate::store::{JobRecord, JobState};

/// Learn the skill (start a job)
#[utoipa::path(post, path = "/v1/skills/{id}/jobs", tag = "jobs", params(("id" = String, Path, description = "skill id")),
    request_body(content = Object, description = "Learning settings over the skill's (any field of LearnConfig)"),
    responses((status = 202, description = "Queued; Location names the job", body = quill_wire::api::Job),
              (status = 404, description = "Not found", body = problem::Problem), (status = 409, description = "Conflicts with the stored state", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
pub(crate) async fn start_job(
    State(state): Shared,
    StoredSkill(skill): StoredSkill,
    JsonBody(ConfigOverrides(overrides)): JsonBody<ConfigOverrides>,
) -> Result<Response, ApiError> {
    let base = lfd::CheckedConfig::from_stored(&skill.config).map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("stored config: {e}"),
        )
    })?;
    let config = base
        .with_overrides(&overrides)
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    let demos = state.store.list_demos(&skill.id).await?;
    if demos.is_empty() {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "the skill has no demonstrations yet; upload some to /v1/skills/{id}/demos first",
        ));
    }
    let Some(job) = state
        .store
        .create_job(&skill.id, &config, state.max_queued_jobs)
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
        Json(quill_wire::api::Job::from(job)),
    )
        .into_response())
}

pub(crate) async fn job_or_404(state: &AppState, id: &str) -> Result<JobRecord, ApiError> {
    ApiError::found(state.store.get_job(id).await?, "job", id)
}

/// A learning job
#[utoipa::path(get, path = "/v1/jobs/{job}", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "OK", body = quill_wire::api::Job), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn get_job(
    State(state): Shared,
    Path(job): Path<String>,
) -> Result<Response, ApiError> {
    Ok(Json(quill_wire::api::Job::from(job_or_404(&state, &job).await?)).into_response())
}

/// A job's rerun recording
#[utoipa::path(get, path = "/v1/jobs/{job}/recording", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "A rerun recording (`.rrd`) of the job's skill and the skill's demos", content_type = "application/x-rerun"),
              (status = 404, description = "Not found", body = problem::Problem), (status = 409, description = "The job has not succeeded", body = problem::Problem),
              (status = 503, description = "This server cannot make recordings: `quill-viewer` is not installed beside it (or where `viewer` names it)", body = problem::Problem)))]
pub(crate) async fn job_recording(
    State(state): Shared,
    Path(job): Path<String>,
) -> Result<Response, ApiError> {
    let record = job_or_404(&state, &job).await?;
    let model = match (record.state, &record.model) {
        (JobState::Succeeded, Some(model)) => model.clone(),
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
    let unavailable =
        |e: RecordingError| ApiError::new(StatusCode::SERVICE_UNAVAILABLE, e.to_string());
    let viewer = recording::find_viewer(state.recordings.viewer.as_deref()).map_err(unavailable)?;
    let name = Skill::from_json(&body)
        .map(|skill| skill.name)
        .unwrap_or_else(|_| record.skill.clone());
    let bytes = recording::render(&viewer, &name, &body, &demos, &state.recordings.scratch)
        .await
        .map_err(|e| match e {
            RecordingError::NoViewer(_) => unavailable(e),
            _ => ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, format!("recording: {e}")),
        })?;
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

/// Cancel a learning job
#[utoipa::path(post, path = "/v1/jobs/{job}/cancel", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "Ended (cancelled, or already over)", body = quill_wire::api::Job),
              (status = 202, description = "Asked to stop", body = quill_wire::api::Job), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn cancel_job(
    State(state): Shared,
    Path(job): Path<String>,
) -> Result<Response, ApiError> {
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
    Ok((status, Json(quill_wire::api::Job::from(record))).into_response())
}

/// Follow a learning job (server-sent events)
///
/// Server-sent events of a job: its current state, progress while it runs, then the final
/// state, after which the stream ends. The store is polled too, so a job that another
/// server runs (shared PostgreSQL) is followed as well.
#[utoipa::path(get, path = "/v1/jobs/{job}/events", tag = "jobs", params(("job" = String, Path, description = "job id")),
    responses((status = 200, description = "Server-sent events: `state` and `progress` events with JSON data; ends after the final state", content_type = "text/event-stream", body = String),
              (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn job_events(
    State(state): Shared,
    Path(job): Path<String>,
) -> Result<Sse<impl Stream<Item = Result<SseEvent, Infallible>>>, ApiError> {
    let receiver = state.runner.subscribe(&job);
    let record = job_or_404(&state, &job).await?;
    let first = if record.is_final() {
        crate::jobs::final_event(&record)
    } else {
        JobEvent::state(&job, record.state, record.error.clone())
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
                        f.done = event.state.is_final();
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
                let event = crate::jobs::final_event(&record);
                return Some((Ok(sse(&event)), f));
            }
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(10))))
}

pub(crate) fn sse(event: &JobEvent) -> SseEvent {
    let kind = if event.state.is_final() {
        "state"
    } else if event.progress.stage.is_some() {
        "progress"
    } else {
        "state"
    };
    SseEvent::default()
        .event(kind)
        .data(serde_json::to_string(event).unwrap_or_default())
}
