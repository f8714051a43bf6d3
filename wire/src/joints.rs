//! What goes to the robot and comes back (architecture.md §5): joint commands (JSON on
//! `{prefix}/robots/{robot}/joint_command`, and `baxter_core_msgs/JointCommand` in ROS1
//! serialization for `zenoh-bridge-ros1`), and joint states.

use serde::{Deserialize, Serialize};

use crate::PayloadError;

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
    let hex = ros1_type_hex(JOINT_COMMAND_TYPE);
    format!("{hex}/{JOINT_COMMAND_MD5}/{namespace}/robot/limb/{arm}/joint_command")
}

/// A ROS1 type name as `zenoh-bridge-ros1` writes it in keys: its bytes in lowercase hex.
fn ros1_type_hex(type_name: &str) -> String {
    type_name.bytes().map(|b| format!("{b:02x}")).collect()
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
        state.pick(wanted)
    }

    /// Parses a ROS1-serialized `sensor_msgs/JointState` (as `zenoh-bridge-ros1` carries
    /// Baxter's `/robot/joint_states`): `Header` (`uint32 seq`, `time stamp`, `string
    /// frame_id`), then `string[] name`, `float64[] position`, `float64[] velocity`,
    /// `float64[] effort`, little-endian with `uint32` lengths.
    pub fn from_ros1(bytes: &[u8]) -> Result<Self, PayloadError> {
        let mut reader = Ros1Reader { bytes, at: 0 };
        let _seq = reader.u32("header.seq")?;
        let seconds = reader.u32("header.stamp.secs")?;
        let nanoseconds = reader.u32("header.stamp.nsecs")?;
        let _frame = reader.string("header.frame_id")?;
        let count = reader.length("name", 4)?;
        let mut names = Vec::with_capacity(count);
        for _ in 0..count {
            names.push(reader.string("name")?);
        }
        let positions = reader.floats("position")?;
        let velocities = reader.floats("velocity")?;
        let _effort = reader.floats("effort")?;
        Ok(JointState {
            stamp: f64::from(seconds) + f64::from(nanoseconds) * 1e-9,
            names,
            positions,
            velocities,
        })
    }

    /// Picks out `wanted` joints in that order, refusing missing or non-finite values.
    pub fn pick(&self, wanted: &[String]) -> Result<(f64, Vec<f64>), PayloadError> {
        if self.names.len() != self.positions.len() {
            return Err(PayloadError(format!(
                "joint state has {} names and {} positions",
                self.names.len(),
                self.positions.len()
            )));
        }
        let mut positions = Vec::with_capacity(wanted.len());
        for name in wanted {
            let index = self
                .names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| PayloadError(format!("joint state has no joint {name}")))?;
            let value = self.positions[index];
            if !value.is_finite() {
                return Err(PayloadError(format!(
                    "joint state: {name} = {value} is not finite"
                )));
            }
            positions.push(value);
        }
        Ok((self.stamp, positions))
    }
}

/// ROS1 type name of the joint states Baxter publishes.
pub const JOINT_STATE_TYPE: &str = "sensor_msgs/JointState";

/// The key on which `zenoh-bridge-ros1` carries Baxter's `/robot/joint_states`: the type name
/// in hex, then any MD5 (`*`, so a differing message definition still matches), the bridge
/// namespace and the topic.
pub fn ros1_joint_states_key(namespace: &str) -> String {
    let hex = ros1_type_hex(JOINT_STATE_TYPE);
    format!("{hex}/*/{namespace}/robot/joint_states")
}

/// Reads ROS1 serialization, never past the end and never allocating for a length the bytes
/// cannot hold.
struct Ros1Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Ros1Reader<'_> {
    fn take(&mut self, n: usize, field: &str) -> Result<&[u8], PayloadError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|end| *end <= self.bytes.len());
        let end = end.ok_or_else(|| {
            PayloadError(format!(
                "ROS1 joint state ends inside `{field}` (byte {} of {})",
                self.at,
                self.bytes.len()
            ))
        })?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    fn u32(&mut self, field: &str) -> Result<u32, PayloadError> {
        let b = self.take(4, field)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// An array length whose elements take at least `min_size` bytes each.
    fn length(&mut self, field: &str, min_size: usize) -> Result<usize, PayloadError> {
        let n = self.u32(field)? as usize;
        let left = self.bytes.len() - self.at;
        if n.saturating_mul(min_size) > left {
            return Err(PayloadError(format!(
                "ROS1 joint state: `{field}` claims {n} elements but {left} bytes are left"
            )));
        }
        Ok(n)
    }

    fn string(&mut self, field: &str) -> Result<String, PayloadError> {
        let n = self.length(field, 1)?;
        let b = self.take(n, field)?;
        String::from_utf8(b.to_vec())
            .map_err(|_| PayloadError(format!("ROS1 joint state: `{field}` is not UTF-8")))
    }

    fn floats(&mut self, field: &str) -> Result<Vec<f64>, PayloadError> {
        let n = self.length(field, 8)?;
        let b = self.take(8 * n, field)?;
        Ok(b.chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect())
    }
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

    fn ros1_joint_state(names: &[&str], positions: &[f64]) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(&7u32.to_le_bytes());
        b.extend_from_slice(&100u32.to_le_bytes());
        b.extend_from_slice(&500_000_000u32.to_le_bytes());
        b.extend_from_slice(&4u32.to_le_bytes());
        b.extend_from_slice(b"base");
        b.extend_from_slice(&(names.len() as u32).to_le_bytes());
        for name in names {
            b.extend_from_slice(&(name.len() as u32).to_le_bytes());
            b.extend_from_slice(name.as_bytes());
        }
        for array in [positions, positions, &[][..]] {
            b.extend_from_slice(&(array.len() as u32).to_le_bytes());
            for v in array {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        b
    }

    #[test]
    fn a_ros1_joint_state_is_read_and_picked() {
        let bytes = ros1_joint_state(&["head_pan", "left_s1", "left_s0"], &[0.1, 0.2, 0.3]);
        let state = JointState::from_ros1(&bytes).unwrap();
        assert_eq!(state.stamp, 100.5);
        assert_eq!(state.velocities, vec![0.1, 0.2, 0.3]);
        let (_, q) = state.pick(&["left_s0".into(), "left_s1".into()]).unwrap();
        assert_eq!(q, vec![0.3, 0.2]);
    }

    #[test]
    fn truncated_or_lying_ros1_joint_states_are_refused() {
        let bytes = ros1_joint_state(&["left_s0"], &[0.3]);
        for cut in 0..bytes.len() {
            let error = JointState::from_ros1(&bytes[..cut]).unwrap_err();
            assert!(error.to_string().contains("ROS1 joint state"), "{error}");
        }
        let mut lying = bytes.clone();
        // The name count claims four billion entries.
        lying[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
        let error = JointState::from_ros1(&lying).unwrap_err();
        assert!(error.to_string().contains("claims"), "{error}");
    }

    #[test]
    fn ros1_joint_states_key_matches_any_md5() {
        assert_eq!(
            ros1_joint_states_key("*"),
            "73656e736f725f6d7367732f4a6f696e745374617465/*/*/robot/joint_states"
        );
    }

    #[test]
    fn ros1_key_has_the_hex_type_and_md5() {
        assert_eq!(
            ros1_joint_command_key("*", "left"),
            "6261787465725f636f72655f6d7367732f4a6f696e74436f6d6d616e64/19bfec8434dd568ab3c633d187c36f2e/*/robot/limb/left/joint_command"
        );
    }
}
