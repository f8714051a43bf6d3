//! Quill's robot bridge: robot models read from URDF, kinematics and inverse kinematics, the
//! writing plane, the checks a trajectory passes before anything moves, joint-command
//! streaming over Zenoh (JSON and ROS1 `baxter_core_msgs/JointCommand`), ROS 2 arms over
//! rmw_zenoh (`JointTrajectory` out, `JointState` in), a simulated Baxter,
//! and teaching by demonstration. It knows trajectories and joints, nothing of learning.

// Loops over joint indices read like the math (q[j], limits[j], J[:, j]); iterator chains
// over four parallel arrays would not.
#![allow(clippy::needless_range_loop)]

pub mod command;
pub mod config;
pub mod error;
pub mod executor;
pub mod ik;
pub mod kinematics;
pub mod model;
pub mod plan;
pub mod plane;
pub mod process;
pub mod ros2;
pub mod runtime;
pub mod safety;
pub mod server_watch;
pub mod sim;
mod stoppable;
pub mod teach;
pub mod trajectory;

/// The linear-algebra crate of the public API (poses are `nalgebra` isometries).
pub use nalgebra;

pub use config::{BridgeConfig, BusyPolicy, Keys};
pub use error::{BridgeError, IkError, ModelError, PayloadError, PlaneError, Rejection};
pub use executor::{Executor, State, StatusEvent};
pub use ik::{IkSettings, IkSolution, IkSolver, Orientation};
pub use model::{Arm, Chain, JointLimits};
pub use plan::{JointPlan, PlanReport, PlanSettings, plan};
pub use plane::{PenTool, PlaneFrame, WritingPlane};
pub use runtime::Bridge;
pub use sim::{PenSample, Simulator};
pub use trajectory::{JointTrajectory, Trajectory, paper_trajectory};
