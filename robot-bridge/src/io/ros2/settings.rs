//! How the bridge speaks to a ROS 2 arm: the `[ros2]` settings of `bridge.toml` (mode,
//! topics, node name, domain, tolerances) and their checks. They live with the ROS 2 link
//! that uses them; the bridge's configuration includes them.

use serde::{Deserialize, Serialize};

/// How trajectories reach a ROS 2 arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ros2Mode {
    /// The whole checked plan as one `trajectory_msgs/msg/JointTrajectory` on
    /// `trajectory_topic`, for ros2_control's `joint_trajectory_controller`.
    #[default]
    Trajectory,
    /// Positions at the control rate as `std_msgs/msg/Float64MultiArray` on `command_topic`,
    /// for ros2_control's forward position controller.
    Stream,
}

/// A ROS 2 arm over rmw_zenoh: its joint states in, its controller's topic out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Output {
    /// Speak ROS 2: read `joint_states_topic` (instead of Quill's JSON states) and send plans
    /// to the controller.
    pub enabled: bool,
    /// The ROS domain id (`ROS_DOMAIN_ID`).
    pub domain_id: u32,
    /// The `joint_trajectory_controller`'s topic.
    pub trajectory_topic: String,
    /// The robot's `sensor_msgs/msg/JointState` topic.
    pub joint_states_topic: String,
    /// Whole trajectories (default) or streamed positions.
    pub mode: Ros2Mode,
    /// The forward position controller's topic, for `mode = "stream"`.
    pub command_topic: String,
    /// The bridge's node name as `ros2 node list` shows it (must contain `quill`).
    pub node_name: String,
    /// A followed trajectory is done when every joint is this close to its last point, rad.
    pub reach_tolerance_rad: f64,
    /// How long after a trajectory's end the arm may take to reach its last point before the
    /// bridge reports it stopped, s.
    pub execution_grace_s: f64,
}

impl Default for Ros2Output {
    fn default() -> Self {
        Self {
            enabled: false,
            domain_id: 0,
            trajectory_topic: "/joint_trajectory_controller/joint_trajectory".into(),
            joint_states_topic: "/joint_states".into(),
            mode: Ros2Mode::Trajectory,
            command_topic: "/forward_position_controller/commands".into(),
            node_name: "quill_bridge".into(),
            reach_tolerance_rad: 0.02,
            execution_grace_s: 2.0,
        }
    }
}

impl Ros2Output {
    /// Checks the names and numbers.
    pub fn validate(&self) -> Result<(), String> {
        for (field, topic) in [
            ("trajectory_topic", &self.trajectory_topic),
            ("joint_states_topic", &self.joint_states_topic),
            ("command_topic", &self.command_topic),
        ] {
            super::graph::check_topic(topic).map_err(|e| format!("ros2.{field}: {e}"))?;
        }
        // rmw_zenoh takes any domain id; DDS-based ROS 2 stops at 232.
        if self.domain_id > 232 {
            return Err(format!("ros2.domain_id {} is above 232", self.domain_id));
        }
        let valid_name = !self.node_name.is_empty()
            && !self.node_name.starts_with(|c: char| c.is_ascii_digit())
            && self
                .node_name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid_name || !self.node_name.contains("quill") {
            return Err(format!(
                "ros2.node_name {:?} must be letters, digits and '_' and contain \"quill\"",
                self.node_name
            ));
        }
        if !(self.reach_tolerance_rad.is_finite() && self.reach_tolerance_rad > 0.0) {
            return Err("ros2.reach_tolerance_rad must be positive".into());
        }
        if !(self.execution_grace_s.is_finite() && self.execution_grace_s > 0.0) {
            return Err("ros2.execution_grace_s must be positive".into());
        }
        Ok(())
    }
}
