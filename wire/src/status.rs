//! The bridge's status events on `{prefix}/robots/{robot}/status`, with the report of the
//! checks a trajectory passed.

use serde::{Deserialize, Serialize};

/// The bridge's state as published on `{prefix}/robots/{robot}/status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BridgeState {
    /// Passed every check; about to move.
    Accepted,
    /// Waiting behind the running trajectory (busy policy `queue`).
    Queued,
    /// Refused; nothing moved. `reason` says why.
    Rejected,
    /// Moving; `progress` from 0 to 1.
    Executing,
    /// Finished.
    Done,
    /// Stopped on request (or because the robot's state went stale); holding position.
    Stopped,
    /// The rest of the running plan was replaced (the sheet moved); `splice` says from when,
    /// over what blend, and what the checks of the new rest found.
    Adjusted,
    /// A replacement of the rest of the running plan was refused before the switch; the old
    /// plan goes on. `reason` says why.
    AdjustRefused,
}

impl BridgeState {
    /// The JSON name.
    pub fn as_str(self) -> &'static str {
        match self {
            BridgeState::Accepted => "accepted",
            BridgeState::Queued => "queued",
            BridgeState::Rejected => "rejected",
            BridgeState::Executing => "executing",
            BridgeState::Done => "done",
            BridgeState::Stopped => "stopped",
            BridgeState::Adjusted => "adjusted",
            BridgeState::AdjustRefused => "adjust_refused",
        }
    }
}

/// What the checks found, sent with the `accepted` status and printed by `quill-bridge ik
/// --check`. `Default` is all zeros and empty, for building one field by field.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanReport {
    /// Samples of the incoming trajectory.
    pub trajectory_samples: usize,
    /// Points solved by IK (approach and retreat included).
    pub points: usize,
    /// Largest IK position error, m.
    pub max_ik_error_m: f64,
    /// Smallest distance of any planned position to its joint's limit, per joint, rad.
    pub min_limit_distance_rad: Vec<f64>,
    /// Peak speed as a fraction of the URDF limit, per joint (after any slow-down).
    pub peak_velocity_fraction: Vec<f64>,
    /// Peak acceleration as a fraction of the limit, per joint (after any slow-down).
    pub peak_acceleration_fraction: Vec<f64>,
    /// Largest change of any joint between consecutive path points, rad.
    pub max_step_rad: f64,
    /// Factor by which the trajectory was slowed down (1 = as requested).
    pub slowdown: f64,
    /// Length of the joint-space move to the start, s.
    pub move_duration_s: f64,
    /// Length of the whole plan, s.
    pub duration_s: f64,
}

/// A status event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatusEvent {
    /// The state.
    pub state: BridgeState,
    /// The trajectory's rollout id (or skill), empty when unknown.
    pub trajectory: String,
    /// Why, for `rejected` and `stopped`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Fraction of the plan executed.
    pub progress: f64,
    /// The checks' report, with `accepted`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<PlanReport>,
    /// The splice, with `adjusted`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub splice: Option<SpliceReport>,
}

/// How the rest of a running plan was replaced: the switch, the blend, and what the checks of
/// the new rest found (the same checks as a whole plan's, on the commands that will be sent).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SpliceReport {
    /// What asked for it (`plane`).
    pub cause: String,
    /// Plan time of the switch, s from the plan's start.
    pub from_s: f64,
    /// Length of the blend from the old commands to the new ones, s.
    pub blend_s: f64,
    /// Factor by which the rest was slowed down, its path unchanged, so that it keeps within
    /// the acceleration limits on the moved sheet (1 = its timing unchanged).
    pub stretch: f64,
    /// The rest's pace after the splice as a factor of the planned one (what a change of
    /// pace asks for; 1 = as planned).
    pub pace: f64,
    /// Commands replaced (the rest of the plan).
    pub commands: usize,
    /// Time from the request's arrival to the checked new rest, ms.
    pub checked_ms: f64,
    /// Of that, the IK of the new rest, ms.
    pub ik_ms: f64,
    /// Largest IK position error of the new rest, m.
    pub max_ik_error_m: f64,
    /// Smallest distance of any new command to its joint's limit, rad.
    pub min_limit_distance_rad: f64,
    /// Peak joint speed of the new commands as a fraction of the URDF limit.
    pub peak_velocity_fraction: f64,
    /// Peak joint acceleration of the new commands as a fraction of the limit.
    pub peak_acceleration_fraction: f64,
}

impl StatusEvent {
    /// An event without reason or report.
    pub fn new(state: BridgeState, trajectory: &str, progress: f64) -> Self {
        Self {
            state,
            trajectory: trajectory.to_string(),
            reason: None,
            progress,
            report: None,
            splice: None,
        }
    }

    /// A rejection for `reason`; nothing moved.
    pub fn rejected(trajectory: &str, reason: impl std::fmt::Display) -> Self {
        Self {
            reason: Some(reason.to_string()),
            ..Self::new(BridgeState::Rejected, trajectory, 0.0)
        }
    }

    /// A refused replacement of the rest of the running plan for `reason`; the old plan goes
    /// on.
    pub fn adjust_refused(trajectory: &str, reason: impl std::fmt::Display) -> Self {
        Self {
            reason: Some(reason.to_string()),
            ..Self::new(BridgeState::AdjustRefused, trajectory, 0.0)
        }
    }

    /// Parses a status payload (small by nature: anything over 64 KiB is not a bridge's).
    pub fn from_payload(bytes: &[u8]) -> Option<Self> {
        if bytes.len() > 64 * 1024 {
            return None;
        }
        serde_json::from_slice(bytes).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_events_round_trip_in_snake_case() {
        let event = StatusEvent::rejected("r1", "joint left_s0 out of reach");
        let text = serde_json::to_string(&event).unwrap();
        assert!(text.contains(r#""state":"rejected""#), "{text}");
        assert_eq!(StatusEvent::from_payload(text.as_bytes()), Some(event));
        assert_eq!(StatusEvent::from_payload(b"[1]"), None);
        assert_eq!(BridgeState::Executing.as_str(), "executing");
    }
}
