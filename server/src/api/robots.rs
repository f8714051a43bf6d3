//! The robots whose bridges the server has seen on Zenoh.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::Serialize;

use crate::problem::{self, ApiError};
use crate::state::Shared;

/// The robots list.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub(crate) struct RobotList {
    /// Every robot whose bridge has been seen, by name.
    robots: Vec<crate::robots::RobotPresence>,
}

#[utoipa::path(get, path = "/v1/robots", tag = "robots",
    responses((status = 200, description = "Robots whose bridges have been seen on Zenoh, alive or gone", body = RobotList)))]
pub(crate) async fn list_robots(State(state): Shared) -> Json<RobotList> {
    Json(RobotList {
        robots: state.robots.list(),
    })
}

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
