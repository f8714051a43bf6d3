//! What goes to the robot and comes back: joint commands (JSON on
//! `{prefix}/robots/{robot}/joint_command`, and `baxter_core_msgs/JointCommand` in ROS1
//! serialization for `zenoh-bridge-ros1`), and joint states.

use serde::{Deserialize, Serialize};

use crate::error::PayloadError;

/// `baxter_core_msgs/JointCommand` position mode.
pub const POSITION_MODE: i32 = 1;
/// ROS1 type name of Baxter's joint command.
pub const JOINT_COMMAND_TYPE: &str = "baxter_core_msgs/JointCommand";
/// MD5 of the message definition, as ROS1 computes it.
pub const JOINT_COMMAND_MD5: &str = "19bfec8434dd568ab3c633d187c36f2e";

/// One joint command (architecture.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    /// Sequence number, from 0 for each bridge process.
    pub seq: u64,
    /// Joint names.
    pub names: Vec<String>,
    /// Commanded positions, rad.
    pub positions: Vec<f64>,
    /// Velocities toward the next command, rad/s (feed-forward; zero when holding).
    pub velocities: Vec<f64>,
    /// Baxter's command mode: 1 = position.
    pub mode: i32,
}

impl JointCommand {
    /// The command as ROS1-serialized `baxter_core_msgs/JointCommand` bytes: `int32 mode`,
    /// `float64[] command`, `string[] names`, little-endian, arrays and strings prefixed by
    /// a `uint32` length. This is the body `zenoh-bridge-ros1` carries (no outer length).
    pub fn to_ros1(&self) -> Vec<u8> {
        let names: usize = self.names.iter().map(|n| 4 + n.len()).sum();
        let mut bytes = Vec::with_capacity(4 + 4 + 8 * self.positions.len() + 4 + names);
        bytes.extend_from_slice(&self.mode.to_le_bytes());
        push_length(&mut bytes, self.positions.len());
        for value in &self.positions {
            bytes.extend_from_slice(&value.to_le_bytes());
        }
        push_length(&mut bytes, self.names.len());
        for name in &self.names {
            push_length(&mut bytes, name.len());
            bytes.extend_from_slice(name.as_bytes());
        }
        bytes
    }
}

fn push_length(bytes: &mut Vec<u8>, length: usize) {
    // Lengths here are joint counts and joint-name lengths, far below u32::MAX.
    bytes.extend_from_slice(&(length.min(u32::MAX as usize) as u32).to_le_bytes());
}

/// The `zenoh-bridge-ros1` key of an arm's joint command topic:
/// `{hex(type)}/{md5}/{namespace}/robot/limb/{arm}/joint_command`.
pub fn ros1_joint_command_key(namespace: &str, arm: &str) -> String {
    let hex: String = JOINT_COMMAND_TYPE
        .bytes()
        .map(|b| format!("{b:02x}"))
        .collect();
    format!("{hex}/{JOINT_COMMAND_MD5}/{namespace}/robot/limb/{arm}/joint_command")
}

/// One joint state (architecture.md §5), from the robot or the simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Time of the reading, s since the Unix epoch.
    pub stamp: f64,
    /// Joint names.
    pub names: Vec<String>,
    /// Positions, rad.
    pub positions: Vec<f64>,
    /// Velocities, rad/s.
    #[serde(default)]
    pub velocities: Vec<f64>,
}

impl JointState {
    /// Parses a joint state and picks out `wanted` joints in that order (a robot may report
    /// more joints than one arm has).
    pub fn positions_of(bytes: &[u8], wanted: &[String]) -> Result<(f64, Vec<f64>), PayloadError> {
        let state: Self = serde_json::from_slice(bytes)
            .map_err(|e| PayloadError(format!("not a joint state: {e}")))?;
        if state.names.len() != state.positions.len() {
            return Err(PayloadError(format!(
                "joint state has {} names and {} positions",
                state.names.len(),
                state.positions.len()
            )));
        }
        let mut positions = Vec::with_capacity(wanted.len());
        for name in wanted {
            let index = state
                .names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| PayloadError(format!("joint state has no joint {name}")))?;
            let value = state.positions[index];
            if !value.is_finite() {
                return Err(PayloadError(format!(
                    "joint state: {name} = {value} is not finite"
                )));
            }
            positions.push(value);
        }
        Ok((state.stamp, positions))
    }
}

/// Seconds since the Unix epoch, for stamps.
pub fn now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_picks_the_arm_joints_in_order() {
        let text =
            br#"{"stamp":1.5,"names":["head_pan","left_s1","left_s0"],"positions":[0.1,0.2,0.3]}"#;
        let (stamp, q) =
            JointState::positions_of(text, &["left_s0".into(), "left_s1".into()]).unwrap();
        assert_eq!(stamp, 1.5);
        assert_eq!(q, vec![0.3, 0.2]);
        let error = JointState::positions_of(text, &["left_e0".into()]).unwrap_err();
        assert!(error.to_string().contains("left_e0"));
        assert!(JointState::positions_of(b"[1,2]", &[]).is_err());
    }

    #[test]
    fn ros1_key_has_the_hex_type_and_md5() {
        assert_eq!(
            ros1_joint_command_key("*", "left"),
            "6261787465725f636f72655f6d7367732f4a6f696e74436f6d6d616e64/19bfec8434dd568ab3c633d187c36f2e/*/robot/limb/left/joint_command"
        );
    }
}
