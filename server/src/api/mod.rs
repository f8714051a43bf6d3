//! The HTTP API (architecture.md §4): skills, demonstrations, learning jobs with server-sent
//! progress, the latest model, rollouts, and the operational routes.

pub mod demos;
pub mod jobs;
pub mod openapi;
pub mod operations;
pub mod reference;
mod request;
pub mod robots;
pub mod skills;
pub mod studio;
pub mod writings;

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Router;
use axum::extract::{DefaultBodyLimit, Extension, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use axum::routing::{get, post};

use crate::problem::ApiError;
use crate::state::{AppState, Shared};
use reference::ApiReference;

/// The router with every route and the body limit. `guarded` says whether the server has
/// tokens (the caller adds the authorisation layer), so that the OpenAPI document and the
/// reference page state exactly the security the server applies.
pub fn router(state: Arc<AppState>, max_body_bytes: usize, guarded: bool) -> Router {
    let reference = Arc::new(ApiReference::new(&openapi::document(guarded)));
    let page = Arc::clone(&reference);
    Router::new()
        .route(
            "/v1/skills",
            post(skills::create_skill).get(skills::list_skills),
        )
        .route(
            "/v1/skills/{id}",
            get(skills::get_skill)
                .patch(skills::update_skill)
                .delete(skills::delete_skill),
        )
        .route(
            "/v1/skills/{id}/demos",
            post(demos::add_demos).get(demos::list_demos),
        )
        .route(
            "/v1/skills/{id}/demos/{demo}",
            get(demos::get_demo).delete(demos::delete_demo),
        )
        .route("/v1/skills/{id}/jobs", post(jobs::start_job))
        .route("/v1/skills/{id}/model", get(skills::get_model))
        .route("/v1/skills/{id}/rollouts", post(skills::rollout))
        .route("/v1/writings", post(writings::create_writing))
        .route("/v1/writings/{writing}", get(writings::get_writing))
        .route("/v1/jobs/{job}", get(jobs::get_job))
        // A custom method, not DELETE: a cancelled job stays readable with its final state.
        .route("/v1/jobs/{job}/cancel", post(jobs::cancel_job))
        .route("/v1/jobs/{job}/events", get(jobs::job_events))
        .route("/v1/jobs/{job}/recording", get(jobs::job_recording))
        .route("/v1/robots", get(robots::list_robots))
        .route("/v1/robots/{robot}", get(robots::get_robot))
        .route(
            "/v1/robots/{robot}/rollouts/{rollout}",
            get(robots::get_rollout_outcome),
        )
        .route("/v1/robots/{robot}/stop", post(robots::stop_robot))
        .route("/v1/robots/{robot}/adjust", post(robots::adjust_robot))
        .route("/v1/robots/{robot}/events", get(robots::robot_events))
        .route("/", get(studio::page))
        .route("/skills/{id}", get(studio::page))
        .route(studio::SCRIPT_PATH, get(studio::script))
        .route(studio::STYLES_PATH, get(studio::styles))
        .route("/healthz", get(operations::health))
        .route("/openapi.json", get(operations::openapi_json))
        .route("/docs", get(move || async move { page.page_response() }))
        .route(
            reference::SCRIPT_PATH,
            get(|headers: HeaderMap| async move { reference::script_response(&headers) }),
        )
        .route("/readyz", get(operations::ready))
        .route("/metrics", get(operations::metrics))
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
