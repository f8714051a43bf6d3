//! The HTTP API's payloads (architecture.md §4), defined once: the server serialises them,
//! its OpenAPI document is derived from them (feature `openapi`), and clients (the typed
//! client in `quill-client`, `quill-demo`, the tests) read them. The database keeps its
//! own row types; these are what a client sees.
//!
//! Times are ms since the Unix epoch where a name ends in `_at` or `_ms`; durations are s.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub use crate::job::JobProgress;
use crate::job::JobState;
pub use crate::problem::Problem;
use crate::status::{BridgeState, PlanReport, StatusEvent};
use crate::trajectory::Trajectory;
use crate::writing::{Layout, PlacedCharacter};

/// `POST /v1/skills`: a new skill.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CreateSkill {
    /// Human name, 1 to 200 characters (not all white space).
    #[cfg_attr(
        feature = "openapi",
        schema(min_length = 1, max_length = 200, pattern = r"\S")
    )]
    pub name: String,
    /// The character the skill writes (one Unicode scalar, like `永`), or a short label:
    /// 1 to 16 characters, no control characters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_length = 1, max_length = 16))]
    pub glyph: Option<String>,
    /// Learning settings over the defaults (any field of `LearnConfig`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub config: Option<serde_json::Value>,
}

/// `PATCH /v1/skills/{id}`: the glyph a skill writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct UpdateSkill {
    /// The character the skill writes (1 to 16 characters, no control character), or null
    /// to clear it. Required: an empty change is not taken for a clearing.
    #[cfg_attr(feature = "openapi", schema(min_length = 1, max_length = 16))]
    #[serde(deserialize_with = "Option::deserialize")]
    pub glyph: Option<String>,
}

/// A skill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Skill {
    /// Identifier.
    pub id: String,
    /// Human name (e.g. "永").
    pub name: String,
    /// The character (or short label) the skill writes, if given.
    pub glyph: Option<String>,
    /// The skill's learning settings (a complete `LearnConfig` as JSON).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub config: serde_json::Value,
    /// Creation time (ms since the epoch).
    pub created_at: i64,
}

/// The ids of uploaded demonstrations (`POST /v1/skills/{id}/demos`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DemoIds {
    /// In upload order.
    pub demos: Vec<String>,
}

/// A demonstration as listed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DemoSummary {
    /// Identifier.
    pub id: String,
    /// Number of strokes.
    pub strokes: i64,
    /// Number of samples.
    pub samples: i64,
    /// Upload time (ms since the epoch).
    pub created_at: i64,
}

/// A learning job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Job {
    /// Identifier.
    pub id: String,
    /// The skill it learns.
    pub skill: String,
    /// Where it is in its life: `queued`, `running`, `succeeded`, `failed` or `cancelled`.
    #[cfg_attr(feature = "openapi", schema(value_type = String))]
    pub state: JobState,
    /// The complete learning settings of this job.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub config: serde_json::Value,
    /// Its latest progress while it runs; once it has ended, its selection or its problem.
    #[serde(default)]
    pub progress: JobProgress,
    /// Why it failed or was cancelled.
    pub error: Option<String>,
    /// How many times a worker has started it.
    pub attempts: i64,
    /// Submission time (ms since the epoch).
    pub created_at: i64,
    /// Last start (ms since the epoch).
    pub started_at: Option<i64>,
    /// End (ms since the epoch).
    pub finished_at: Option<i64>,
    /// The model it produced.
    pub model: Option<String>,
}

/// The robots list (`GET /v1/robots`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct RobotList {
    /// Every robot whose bridge has been seen, by name.
    pub robots: Vec<RobotPresence>,
}

/// What the server knows of one robot.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct RobotPresence {
    /// The robot's name, as in its Zenoh keys.
    pub robot: String,
    /// Whether its bridge's liveliness token is present now.
    pub alive: bool,
    /// When the token appeared (ms since the Unix epoch).
    pub since_ms: Option<i64>,
    /// When the token went away (ms since the Unix epoch), if it has.
    pub gone_ms: Option<i64>,
    /// The bridge's last status event (`{state, trajectory, progress, ...}`), if any:
    /// `executing` progress included, 10 times a second while the arm moves.
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub status: Option<StatusEvent>,
    /// When that status arrived (ms since the Unix epoch).
    pub status_ms: Option<i64>,
    /// The bridge's last outcome: its last status event other than `executing` progress
    /// (`accepted` with its report, `queued`, `rejected` with its reason, `done`,
    /// `stopped`), kept apart so that progress does not hide it. Cleared when a new bridge
    /// process appears.
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub outcome: Option<StatusEvent>,
    /// When that outcome arrived (ms since the Unix epoch).
    pub outcome_ms: Option<i64>,
}

impl RobotPresence {
    /// A robot of which nothing has been heard yet.
    pub fn new(robot: &str) -> RobotPresence {
        RobotPresence {
            robot: robot.to_string(),
            alive: false,
            since_ms: None,
            gone_ms: None,
            status: None,
            status_ms: None,
            outcome: None,
            outcome_ms: None,
        }
    }
}

/// What `POST /v1/robots/{robot}/stop` did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StopSent {
    /// The robot asked to stop.
    pub robot: String,
    /// Whether its bridge's liveliness token is present: a stop sent to no bridge stops
    /// nothing.
    pub alive: bool,
}

/// What `POST /v1/robots/{robot}/adjust` did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AdjustSent {
    /// The robot asked.
    pub robot: String,
    /// The pace asked for; the bridge's `adjusted` event says what it applied.
    pub speed: f64,
    /// Whether its bridge's liveliness token is present.
    pub alive: bool,
}

/// Where a rollout sent to a robot stands, as the robot's bridge reported it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Sent; the bridge has not answered yet (or no bridge runs for the robot).
    Pending,
    /// Passed every check; the arm moves (or has moved).
    Accepted,
    /// Waiting behind the running trajectory (busy policy `queue`).
    Queued,
    /// Refused; nothing moved. `reason` says why.
    Rejected,
}

/// The outcome of one rollout sent to a robot (`GET /v1/robots/{robot}/rollouts/{rollout}`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct RolloutOutcome {
    /// The robot it was sent to.
    pub robot: String,
    /// The rollout's id (`rollout` of the trajectory).
    pub rollout: String,
    /// When the server published it (ms since the Unix epoch).
    pub sent_ms: i64,
    /// The bridge's verdict.
    pub verdict: Verdict,
    /// Why it was refused (`rejected`) or stopped (`stopped`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The checks' report, once accepted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub report: Option<PlanReport>,
    /// The latest state the bridge reported for it (`executing`, `done`, `stopped`, ...);
    /// absent while pending.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<String>))]
    pub state: Option<BridgeState>,
    /// Fraction of the plan executed.
    pub progress: f64,
    /// When the bridge last reported on it (ms since the Unix epoch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub updated_ms: Option<i64>,
}

/// `POST /v1/writings`: a text to write.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CreateWriting {
    /// What to write (1 to 2000 characters): spaces advance one box, `\n` starts a new line
    /// (or column).
    #[cfg_attr(feature = "openapi", schema(min_length = 1, max_length = 2000))]
    pub text: String,
    /// Where the characters go, in metres on the paper. Every field has a default (origin
    /// [0, 0], 3 cm boxes 5 mm apart, lines 4 cm apart, no wrapping, horizontal).
    #[serde(default)]
    pub layout: Layout,
    /// The skill to write a glyph with, by glyph (`{"永": "SKILL_ID"}`); any other glyph is
    /// written with the latest learned skill that writes it.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub skills: BTreeMap<String, String>,
    /// Duration factor: 2 writes twice as slowly (0.05 to 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Sample step (s); each skill's own by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Robot whose bridge should write it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(pattern = "^[A-Za-z0-9_-]{1,64}$"))]
    pub robot: Option<String>,
}

/// A character's place in a writing, as the API shows it: where it was placed, and the skill
/// it was written with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CharacterPlace {
    /// Where it went.
    #[serde(flatten)]
    pub placed: PlacedCharacter,
    /// The skill it was written with.
    pub skill: String,
}

/// A composed writing (`POST /v1/writings`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Composed {
    /// The writing's id (`GET /v1/writings/{writing}`).
    pub writing: String,
    /// The trajectories (quill.trajectory/1), to be written one after the other: one unless
    /// the text was cut at line ends to fit.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub parts: Vec<Trajectory>,
    /// Every written character with its box, in the text's order.
    pub characters: Vec<CharacterPlace>,
}

/// Where a writing sent to a robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum WritingState {
    /// Composed only: no robot was named.
    Composed,
    /// Sent; the bridge has not accepted every part yet.
    Pending,
    /// The robot writes it: `writing_part` says which part.
    Writing,
    /// Every part was written to the end.
    Done,
    /// A part was refused: nothing moved (the bridge checks every part before the first).
    Rejected,
    /// Stopped before the end.
    Stopped,
}

/// One part of a writing and the robot's outcome for it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PartStatus {
    /// The rollout id its trajectory carries (`GET /v1/robots/{robot}/rollouts/{rollout}`).
    pub rollout: String,
    /// Its samples.
    pub samples: usize,
    /// First to last sample, s.
    pub duration_s: f64,
    /// The bridge's outcome for it, once sent to a robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome: Option<RolloutOutcome>,
}

/// A writing and where the robot stands in it (`GET /v1/writings/{id}`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct WritingStatus {
    /// Identifier.
    pub writing: String,
    /// The text.
    pub text: String,
    /// The robot it was sent to.
    pub robot: Option<String>,
    /// When it was composed (ms since the Unix epoch).
    pub created_ms: i64,
    /// Where it stands.
    pub state: WritingState,
    /// The part being written, from 0, while `writing`.
    pub writing_part: Option<usize>,
    /// Its parts.
    pub parts: Vec<PartStatus>,
    /// Every written character with its box.
    pub characters: Vec<CharacterPlace>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_reads_back_what_the_server_stores_while_it_runs_and_once_it_ended() {
        let running = serde_json::json!({
            "id": "j", "skill": "s", "state": "running", "config": {},
            "progress": {"stage": "mixture", "iteration": 6, "mixtures_done": 1,
                         "mixtures_total": 4},
            "error": null, "attempts": 1, "created_at": 1, "started_at": 2,
            "finished_at": null, "model": null
        });
        let job: Job = serde_json::from_value(running.clone()).unwrap();
        assert_eq!(job.progress.iteration, Some(6));
        assert_eq!(serde_json::to_value(&job).unwrap(), running);
        let failed = serde_json::json!({"problem": {
            "type": "t", "title": "x", "status": 422, "detail": "d", "groups": [[0, 1], [2]]}});
        let progress: JobProgress = serde_json::from_value(failed.clone()).unwrap();
        assert_eq!(
            progress.problem.as_ref().unwrap().groups,
            [vec![0, 1], vec![2]]
        );
        assert_eq!(serde_json::to_value(&progress).unwrap(), failed);
    }
}
