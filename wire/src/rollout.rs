//! A rollout request (architecture.md §4, `POST /v1/skills/{id}/rollouts`): how to roll a skill
//! out, under a similarity transform (origin, scale, rotation) and a duration factor, with
//! optional explicit starts and goals, and which robot's bridge should execute it. `lfd` rolls
//! a skill out from it; the server takes it over HTTP; the CLI builds it from its flags.

use serde::{Deserialize, Serialize};

/// How to roll a skill out. Every field is optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields, default)]
pub struct RolloutRequest {
    /// Where the skill frame's origin lands (m); zero by default.
    pub origin: Option<Vec<f64>>,
    /// Uniform scale of the shape (0.001 to 1000; 1 by default).
    pub scale: Option<f64>,
    /// Rotation about the origin (rad, counter-clockwise; 2-D skills only).
    pub rotation: Option<f64>,
    /// Duration factor: 2 writes twice as slowly (1 by default).
    pub duration: Option<f64>,
    /// Per stroke, an explicit start in the output frame (`null` keeps the learned one).
    pub start: Option<Vec<Option<Vec<f64>>>>,
    /// Per stroke, an explicit goal in the output frame (`null` keeps the learned one).
    pub goal: Option<Vec<Option<Vec<f64>>>>,
    /// Sample step (s), the skill's `rollout_dt` by default.
    pub dt: Option<f64>,
    /// The robot whose bridge should execute the trajectory (HTTP only: the server sends it
    /// there; rolling out ignores it). 1 to 64 letters, digits, `-` or `_`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(pattern = "^[A-Za-z0-9_-]{1,64}$"))]
    pub robot: Option<String>,
    /// Continue a running rollout from its state at a time, with this request's goals (or
    /// origin, scale, rotation): the DMP's own online change (HTTP only, with `robot`).
    #[serde(rename = "continue", skip_serializing_if = "Option::is_none")]
    pub continue_from: Option<Continuation>,
}

/// Which rollout a trajectory continues, and from when: `t`, s on that rollout's clock (0 at
/// its first sample). The continuation starts at the rollout's first sample at or after `t`,
/// from the position, velocity and phase the rollout has there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Continuation {
    /// The rollout's id.
    #[cfg_attr(feature = "openapi", schema(pattern = "^[A-Za-z0-9_-]{1,64}$"))]
    pub rollout: String,
    /// The time from which it changes, s on the rollout's clock.
    pub t: f64,
}
