//! Quill's robot bridge: robot models read from URDF, kinematics and inverse kinematics, the
//! writing plane, the checks a trajectory passes before anything moves, joint-command
//! streaming over Zenoh (JSON and ROS1 `baxter_core_msgs/JointCommand`), ROS 2 arms over
//! rmw_zenoh (`JointTrajectory` out, `JointState` in), a simulated Baxter,
//! and teaching by demonstration, in three layers (geometry, planning, I/O). It knows
//! trajectories and joints, nothing of learning: it does not link `lfd`.

// Loops over joint indices read like the math (q[j], limits[j], J[:, j]); iterator chains
// over four parallel arrays would not.
#![allow(clippy::needless_range_loop)]

// Three layers, each importing only those below it (`scripts/check-dependencies.py` checks
// this in CI): geometry, then planning, then I/O. `error` holds every layer's error types
// and imports none of them.
pub mod error;
pub mod geometry;
pub mod io;
pub mod planning;

// The modules by their own names too, as the crate's users have always reached them.
pub use geometry::{ik, kinematics, model, plane};
pub use io::{config, ros2, runtime, server_watch, sim, teach};
pub use planning::{command, executor, plan, safety, splice, trajectory};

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
