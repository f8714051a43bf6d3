//! ROS 2 arms over rmw_zenoh, natively: the bridge joins the robot's ROS graph as a node of
//! its own (no DDS, no ROS install, no extra bridge process). It reads
//! `sensor_msgs/msg/JointState`, and hands each checked plan to ros2_control, either whole as
//! a `trajectory_msgs/msg/JointTrajectory` (then follows it through the joint states) or
//! streamed as `std_msgs/msg/Float64MultiArray` positions.
//!
//! - [`cdr`]: the CDR encoding of the payloads;
//! - [`messages`]: the three messages;
//! - [`type_hash`]: their REP 2016 hashes, from the shipped `.msg` files;
//! - [`graph`]: rmw_zenoh's keys, liveliness tokens and attachments;
//! - [`settings`]: the `[ros2]` settings;
//! - [`link`]: the node on a Zenoh session;
//! - [`follow`]: following a trajectory the controller executes.

pub mod cdr;
pub mod follow;
pub mod graph;
pub mod link;
pub mod messages;
pub mod settings;
pub mod type_hash;

pub use follow::{Follower, Outcome};
pub use link::{Ros2Link, hold_message, replacement_message, trajectory_message};
pub use messages::{
    Float64MultiArrayMessage, JointStateMessage, JointTrajectoryMessage, JointTrajectoryPoint,
};
pub use settings::{Ros2Mode, Ros2Output};
