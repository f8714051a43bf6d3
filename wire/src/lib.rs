//! Quill's wire contract (architecture.md §5): every payload that crosses a process, and the
//! Zenoh key space, defined once, as typed serde structs with their validation. The server,
//! the robot bridge, the viewer and `quill-demo` all read and write these types; none
//! of them spells a key or looks up a JSON field by name.
//!
//! - [`api`]: the HTTP API's requests and responses.
//! - [`demo::Upload`]: a demonstration upload (architecture.md §1).
//! - [`rollout::RolloutRequest`] and [`writing::Layout`]: how to roll a skill out, and where a
//!   text goes on the paper.
//! - [`Trajectory`]: a rollout on the paper (`quill.trajectory/1`).
//! - [`JointCommand`] and [`JointState`]: what goes to the robot and comes back (JSON, and
//!   the ROS1 bytes `zenoh-bridge-ros1` carries).
//! - [`StatusEvent`]: the bridge's state, with the checks' [`PlanReport`].
//! - [`PenSample`]: where the (simulated) pen tip is.
//! - [`JobEvent`]: a learning job's progress and final state.
//! - [`KeySpace`], [`RobotKeys`] and [`Key`]: the keys, built and parsed.

pub mod adjust;
pub mod api;
pub mod demo;
mod error;
pub mod job;
pub mod joints;
pub mod keys;
pub mod pen;
pub mod plane;
pub mod problem;
pub mod rollout;
pub mod status;
pub mod trajectory;
pub mod writing;

pub use adjust::Adjust;
pub use error::PayloadError;
pub use job::{JobEvent, JobProgress, JobState};
pub use joints::{JointCommand, JointState};
pub use keys::{Key, KeySpace, RobotKeys};
pub use pen::PenSample;
pub use plane::PlanePose;
pub use status::{BridgeState, PlanReport, SpliceReport, StatusEvent};
pub use trajectory::{
    CharacterBox, MAX_PAYLOAD_BYTES, MAX_TRAJECTORY_DURATION_S, MAX_TRAJECTORY_SAMPLES,
    MAX_WRITING_PARTS, TRAJECTORY_FORMAT, Trajectory, WritingPart,
};
