//! Quill's robot bridge: robot models read from URDF, kinematics and inverse kinematics, the
//! writing plane, the checks a trajectory passes before anything moves, joint-command
//! streaming over Zenoh (JSON and ROS1 `baxter_core_msgs/JointCommand`), a simulated Baxter,
//! and teaching by demonstration. It knows trajectories and joints, nothing of learning.

pub mod command;
pub mod error;
pub mod ik;
pub mod kinematics;
pub mod model;
pub mod plan;
pub mod plane;
pub mod trajectory;

pub use error::{IkError, ModelError, PayloadError, PlaneError, Rejection};
pub use ik::{IkSettings, IkSolution, IkSolver, Orientation};
pub use model::{Arm, Chain, JointLimits};
pub use plan::{JointPlan, PlanReport, PlanSettings, plan};
pub use plane::{PenTool, PlaneFrame, WritingPlane};
pub use trajectory::{JointTrajectory, PaperTrajectory};
