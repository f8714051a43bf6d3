//! The robots whose bridges the server has seen on Zenoh, the outcome of each rollout sent
//! to one, and the stop request.

use std::time::Duration;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use serde::Deserialize;

use super::request::{JsonBody, RobotName, bus_or_conflict};
use crate::problem::{self, ApiError};
use crate::state::Shared;

use quill_wire::api::{AdjustSent, RobotList, StopSent};

/// List robots
#[utoipa::path(get, path = "/v1/robots", tag = "robots",
    responses((status = 200, description = "Robots whose bridges have been seen on Zenoh, alive or gone", body = RobotList)))]
pub(crate) async fn list_robots(State(state): Shared) -> Json<RobotList> {
    Json(RobotList {
        robots: state.robots.list(),
    })
}

/// A robot's presence, progress and last outcome
#[utoipa::path(get, path = "/v1/robots/{robot}", tag = "robots", params(("robot" = String, Path, description = "robot name")),
    responses((status = 200, description = "What the server knows of the robot", body = crate::robots::RobotPresence),
              (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn get_robot(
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

/// The longest a client may wait for a robot's verdict, s.
pub const MAX_VERDICT_WAIT_S: f64 = 30.0;

/// `?wait=S` on a rollout's outcome.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub(crate) struct OutcomeQuery {
    /// Wait up to this many seconds (0 to 30) for the bridge's verdict while it is
    /// `pending`; 0 (the default) answers at once.
    wait: Option<f64>,
}

/// A robot's verdict on a rollout
#[utoipa::path(get, path = "/v1/robots/{robot}/rollouts/{rollout}", tag = "robots",
    params(("robot" = String, Path, description = "robot name"), ("rollout" = String, Path, description = "rollout id"), OutcomeQuery),
    responses((status = 200, description = "The bridge's verdict on a rollout sent to the robot (`pending` until it answers), its report or reason, and how far it has run", body = crate::robots::RolloutOutcome),
              (status = 404, description = "Not found", body = problem::Problem),
              (status = 422, description = "Invalid content", body = problem::Problem)))]
pub(crate) async fn get_rollout_outcome(
    State(state): Shared,
    Path((robot, rollout)): Path<(String, String)>,
    query: Result<Query<OutcomeQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<crate::robots::RolloutOutcome>, ApiError> {
    let Query(query) = query.map_err(|e| {
        ApiError::invalid(format!(
            "{}; the only parameter is `wait`, in seconds (0 to {MAX_VERDICT_WAIT_S})",
            e.body_text()
        ))
    })?;
    let wait = query.wait.unwrap_or(0.0);
    if !(0.0..=MAX_VERDICT_WAIT_S).contains(&wait) {
        return Err(ApiError::invalid(format!(
            "`wait` must be 0 to {MAX_VERDICT_WAIT_S} seconds, not {wait}"
        )));
    }
    state
        .robots
        .wait_for_verdict(&robot, &rollout, Duration::from_secs_f64(wait))
        .await
        .map(Json)
        .ok_or_else(|| {
            ApiError::new(
                StatusCode::NOT_FOUND,
                format!(
                    "no rollout `{rollout}` was sent to robot `{robot}` (or it is long forgotten)"
                ),
            )
        })
}

/// Stop a robot
#[utoipa::path(post, path = "/v1/robots/{robot}/stop", tag = "robots", params(("robot" = String, Path, description = "robot name")),
    responses((status = 202, description = "The stop was published; the bridge holds position and reports `stopped` on the robot's status", body = StopSent),
              (status = 503, description = "The stop could not be published on Zenoh", body = problem::Problem)))]
pub(crate) async fn stop_robot(
    State(state): Shared,
    RobotName(robot): RobotName,
) -> Result<(StatusCode, Json<StopSent>), ApiError> {
    let bus = bus_or_conflict(&state, "it cannot reach any robot")?;
    bus.publish_stop(&robot).await.map_err(|e| {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("the stop could not be published: {e}"),
        )
    })?;
    let alive = state.robots.get(&robot).is_some_and(|p| p.alive);
    Ok((StatusCode::ACCEPTED, Json(StopSent { robot, alive })))
}

/// Change the pace of a robot's running plan
///
/// The rest of the plan the robot executes is re-timed from a little ahead of now, its path
/// unchanged: `speed` 2 writes the rest twice as fast, 0.5 at half the pace. The bridge takes
/// at most the fastest pace the joints' limits allow and says in its `adjusted` status event
/// what it applied (`splice.pace`), or in `adjust_refused` why not.
#[utoipa::path(post, path = "/v1/robots/{robot}/adjust", tag = "robots", params(("robot" = String, Path, description = "robot name")),
    request_body = quill_wire::Adjust,
    responses((status = 202, description = "The change was published; the bridge reports `adjusted` (or `adjust_refused`) on the robot's status", body = AdjustSent),
              (status = 503, description = "The change could not be published on Zenoh", body = problem::Problem)))]
pub(crate) async fn adjust_robot(
    State(state): Shared,
    RobotName(robot): RobotName,
    JsonBody(adjust): JsonBody<quill_wire::Adjust>,
) -> Result<(StatusCode, Json<AdjustSent>), ApiError> {
    adjust
        .check()
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    let bus = bus_or_conflict(&state, "it cannot reach any robot")?;
    bus.publish_adjust(&robot, &adjust).await.map_err(|e| {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("the change could not be published: {e}"),
        )
    })?;
    let alive = state.robots.get(&robot).is_some_and(|p| p.alive);
    Ok((
        StatusCode::ACCEPTED,
        Json(AdjustSent {
            robot,
            speed: adjust.speed,
            alive,
        }),
    ))
}

/// Follow a robot (server-sent events)
///
/// A robot's reports as server-sent events: first `presence` (what `GET
/// /v1/robots/{robot}` says), then every `status` event of its bridge and every `pen` sample
/// as they come over Zenoh, JSON each; the stream stays open until the client leaves.
#[utoipa::path(get, path = "/v1/robots/{robot}/events", tag = "robots", params(("robot" = String, Path, description = "robot name")),
    responses((status = 200, description = "Server-sent events: `presence` (the robot as `GET /v1/robots/{robot}` gives it, or null), then `status` (the bridge's status events) and `pen` (`{stamp, xy, height_m, down}`) as they arrive; `lagged` (`{missed}`) when the client fell behind and events were dropped for it", content_type = "text/event-stream", body = String)))]
pub(crate) async fn robot_events(
    State(state): Shared,
    RobotName(robot): RobotName,
) -> Result<
    axum::response::sse::Sse<
        impl futures_util::Stream<Item = Result<axum::response::sse::Event, std::convert::Infallible>>,
    >,
    ApiError,
> {
    use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
    use tokio::sync::broadcast::error::RecvError;
    bus_or_conflict(&state, "it hears no robot")?;
    // Subscribed before the presence is read, so that nothing falls between the two.
    let receiver = state.robots.subscribe();
    let presence = serde_json::to_string(&state.robots.get(&robot)).unwrap_or_default();
    let first = SseEvent::default().event("presence").data(presence);
    let stream = futures_util::stream::unfold(
        (Some(first), receiver, robot),
        |(mut first, mut receiver, robot)| async move {
            if let Some(event) = first.take() {
                return Some((Ok(event), (None, receiver, robot)));
            }
            loop {
                match receiver.recv().await {
                    Ok(event) if event.robot == robot => {
                        let (kind, data) = match &event.report {
                            crate::robots::Report::Status(status) => {
                                ("status", serde_json::to_string(status))
                            }
                            crate::robots::Report::Pen(pen) => ("pen", serde_json::to_string(pen)),
                        };
                        let Ok(data) = data else { continue };
                        let event = SseEvent::default().event(kind).data(data);
                        return Some((Ok(event), (None, receiver, robot)));
                    }
                    // A client too slow for the relay is told how much it missed, so that a
                    // pen trace with a gap is not taken for the robot's.
                    Err(RecvError::Lagged(missed)) => {
                        let event = SseEvent::default()
                            .event("lagged")
                            .data(format!("{{\"missed\": {missed}}}"));
                        return Some((Ok(event), (None, receiver, robot)));
                    }
                    // Another robot's.
                    Ok(_) => {}
                    Err(RecvError::Closed) => return None,
                }
            }
        },
    );
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(10))))
}
