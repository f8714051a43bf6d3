//! The operational routes: health, readiness, Prometheus metrics, the OpenAPI document.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::extract::{Extension, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::reference::ApiReference;
use crate::problem::{self, ApiError};
use crate::state::Shared;

/// Liveness: the process answers
#[utoipa::path(get, path = "/healthz", tag = "operations", responses((status = 200, description = "OK", body = String)))]
pub(crate) async fn health() -> &'static str {
    "ok\n"
}

/// This OpenAPI document
#[utoipa::path(get, path = "/openapi.json", tag = "operations", responses((status = 200, description = "This document", body = Object)))]
pub(crate) async fn openapi_json(Extension(reference): Extension<Arc<ApiReference>>) -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        reference.document.clone(),
    )
        .into_response()
}

/// Readiness: the store answers
#[utoipa::path(get, path = "/readyz", tag = "operations", responses((status = 200, description = "OK", body = String), (status = 503, description = "Unavailable", body = problem::Problem)))]
pub(crate) async fn ready(State(state): Shared) -> Response {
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

/// The counters `/metrics` reports, with their help texts, in the order of their values.
const COUNTERS: [(&str, &str); 6] = [
    ("quill_http_requests_total", "HTTP requests served."),
    ("quill_rollouts_total", "Rollouts computed."),
    (
        "quill_jobs_succeeded_total",
        "Learning jobs that succeeded here.",
    ),
    ("quill_jobs_failed_total", "Learning jobs that failed here."),
    (
        "quill_jobs_cancelled_total",
        "Learning jobs cancelled while running here.",
    ),
    ("quill_learn_seconds_total", "Time spent learning."),
];

/// Prometheus metrics
#[utoipa::path(get, path = "/metrics", tag = "operations", responses((status = 200, description = "Prometheus text format", body = String)))]
pub(crate) async fn metrics(State(state): Shared) -> Response {
    let m = &state.runner.metrics;
    let mut text = String::new();
    let count =
        |counter: &std::sync::atomic::AtomicU64| counter.load(Ordering::Relaxed).to_string();
    let values = [
        count(&state.requests),
        count(&state.rollouts),
        count(&m.succeeded),
        count(&m.failed),
        count(&m.cancelled),
        format!("{:.3}", m.learn_ms.load(Ordering::Relaxed) as f64 / 1e3),
    ];
    for ((name, help), value) in COUNTERS.into_iter().zip(values) {
        text += &format!("# HELP {name} {help}\n# TYPE {name} counter\n{name} {value}\n");
    }
    if let Ok(counts) = state.store.job_counts().await {
        text += "# HELP quill_jobs Jobs in the store by state.\n# TYPE quill_jobs gauge\n";
        for (s, n) in counts {
            text += &format!("quill_jobs{{state=\"{s}\"}} {n}\n");
        }
    }
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response()
}
