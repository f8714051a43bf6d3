//! The three ROS 2 messages the bridge speaks, as Rust structs with their CDR encoding:
//! `sensor_msgs/msg/JointState` (read from the robot), `trajectory_msgs/msg/JointTrajectory`
//! (the whole plan, for ros2_control's `joint_trajectory_controller`) and
//! `std_msgs/msg/Float64MultiArray` (streamed positions, for its forward position
//! controller). Field order and types follow the `.msg` files in `robot-bridge/ros2/msg/`.

use crate::error::PayloadError;
use crate::io::ros2::cdr::{CdrReader, CdrWriter};

/// `builtin_interfaces/msg/Time` and `Duration` (the same two fields).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, below 10⁹.
    pub nanosec: u32,
}

impl Stamp {
    /// The stamp of `seconds` (≥ 0), rounded to the nanosecond.
    pub fn from_seconds(seconds: f64) -> Self {
        let total = (seconds.max(0.0) * 1e9).round() as i64;
        Self {
            sec: (total / 1_000_000_000) as i32,
            nanosec: (total % 1_000_000_000) as u32,
        }
    }

    /// The stamp in seconds.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn read(r: &mut CdrReader<'_>, what: &str) -> Result<Self, PayloadError> {
        Ok(Self {
            sec: r.i32(what)?,
            nanosec: r.u32(what)?,
        })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// Time of the data (zero in a trajectory means "start now").
    pub stamp: Stamp,
    /// Frame of the data.
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, PayloadError> {
        Ok(Self {
            stamp: Stamp::read(r, "header.stamp")?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `sensor_msgs/msg/JointState`: positions in rad (velocities rad/s, efforts N·m), by name.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointStateMessage {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s (often empty).
    pub velocity: Vec<f64>,
    /// Efforts (often empty).
    pub effort: Vec<f64>,
}

impl JointStateMessage {
    /// The CDR message.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.strings(&self.name);
        w.f64s(&self.position);
        w.f64s(&self.velocity);
        w.f64s(&self.effort);
        w.finish()
    }

    /// Parses a CDR message.
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, PayloadError> {
        let mut r = CdrReader::new(bytes)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            name: r.strings("name")?,
            position: r.f64s("position")?,
            velocity: r.f64s("velocity")?,
            effort: r.f64s("effort")?,
        })
    }

    /// The positions of `joints`, in that order, matched by name; a joint missing from the
    /// message, a message with fewer positions than names, or a non-finite position is an
    /// error naming it.
    pub fn positions_of(&self, joints: &[String]) -> Result<Vec<f64>, PayloadError> {
        if self.position.len() != self.name.len() {
            return Err(PayloadError(format!(
                "the joint state names {} joints but carries {} positions",
                self.name.len(),
                self.position.len()
            )));
        }
        joints
            .iter()
            .map(|joint| {
                let at = self.name.iter().position(|n| n == joint).ok_or_else(|| {
                    PayloadError(format!(
                        "joint {joint} is missing from the joint state (it names {})",
                        self.name.join(", ")
                    ))
                })?;
                let q = self.position[at];
                if q.is_finite() {
                    Ok(q)
                } else {
                    Err(PayloadError(format!("joint {joint} has position {q}")))
                }
            })
            .collect()
    }
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectoryPoint {
    /// Positions, rad, in the order of `joint_names`.
    pub positions: Vec<f64>,
    /// Velocities, rad/s (empty or one per joint).
    pub velocities: Vec<f64>,
    /// Accelerations, rad/s² (empty or one per joint).
    pub accelerations: Vec<f64>,
    /// Efforts (empty or one per joint).
    pub effort: Vec<f64>,
    /// When the point is to be reached, from the trajectory's start.
    pub time_from_start: Stamp,
}

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectoryMessage {
    /// A zero stamp: execute on receipt.
    pub header: Header,
    /// Joint names, the URDF's.
    pub joint_names: Vec<String>,
    /// The points, in strictly increasing `time_from_start`.
    pub points: Vec<JointTrajectoryPoint>,
}

impl JointTrajectoryMessage {
    /// The CDR message.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.strings(&self.joint_names);
        w.sequence_len(self.points.len());
        for point in &self.points {
            w.f64s(&point.positions);
            w.f64s(&point.velocities);
            w.f64s(&point.accelerations);
            w.f64s(&point.effort);
            point.time_from_start.write(&mut w);
        }
        w.finish()
    }

    /// Parses a CDR message.
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, PayloadError> {
        let mut r = CdrReader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let joint_names = r.strings("joint_names")?;
        // A point is at least four counts and a duration: 24 bytes.
        let count = r.sequence_len(24, "points")?;
        let mut points = Vec::with_capacity(count);
        for _ in 0..count {
            points.push(JointTrajectoryPoint {
                positions: r.f64s("points[].positions")?,
                velocities: r.f64s("points[].velocities")?,
                accelerations: r.f64s("points[].accelerations")?,
                effort: r.f64s("points[].effort")?,
                time_from_start: Stamp::read(&mut r, "points[].time_from_start")?,
            });
        }
        Ok(Self {
            header,
            joint_names,
            points,
        })
    }
}

/// `std_msgs/msg/Float64MultiArray` with an empty layout: what ros2_control's
/// `forward_command_controller` reads, one value per joint in its configured order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Float64MultiArrayMessage {
    /// The values.
    pub data: Vec<f64>,
}

impl Float64MultiArrayMessage {
    /// The CDR message (layout: no dimensions, data offset 0).
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.sequence_len(0); // layout.dim
        w.u32(0); // layout.data_offset
        w.f64s(&self.data);
        w.finish()
    }

    /// Parses a CDR message (the layout's dimensions are read and dropped).
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, PayloadError> {
        let mut r = CdrReader::new(bytes)?;
        let dims = r.sequence_len(13, "layout.dim")?;
        for _ in 0..dims {
            r.string("layout.dim[].label")?;
            r.u32("layout.dim[].size")?;
            r.u32("layout.dim[].stride")?;
        }
        r.u32("layout.data_offset")?;
        Ok(Self {
            data: r.f64s("data")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_read_back_what_was_written() {
        let state = JointStateMessage {
            header: Header {
                stamp: Stamp { sec: 7, nanosec: 5 },
                frame_id: "base".into(),
            },
            name: vec!["a".into(), "bc".into()],
            position: vec![0.5, -1.25],
            velocity: vec![],
            effort: vec![1.0, 2.0],
        };
        assert_eq!(JointStateMessage::from_cdr(&state.to_cdr()).unwrap(), state);
        let trajectory = JointTrajectoryMessage {
            header: Header::default(),
            joint_names: vec!["a".into()],
            points: (0..3)
                .map(|k| JointTrajectoryPoint {
                    positions: vec![k as f64],
                    velocities: vec![0.1],
                    time_from_start: Stamp::from_seconds(0.01 * (k + 1) as f64),
                    ..JointTrajectoryPoint::default()
                })
                .collect(),
        };
        assert_eq!(
            JointTrajectoryMessage::from_cdr(&trajectory.to_cdr()).unwrap(),
            trajectory
        );
        let array = Float64MultiArrayMessage {
            data: vec![1.0, 2.0, 3.0],
        };
        assert_eq!(
            Float64MultiArrayMessage::from_cdr(&array.to_cdr()).unwrap(),
            array
        );
    }

    #[test]
    fn positions_are_picked_by_name_and_a_missing_joint_is_named() {
        let state = JointStateMessage {
            name: vec!["head_pan".into(), "left_s1".into(), "left_s0".into()],
            position: vec![0.0, 0.2, 0.1],
            ..JointStateMessage::default()
        };
        let wanted = ["left_s0".to_string(), "left_s1".to_string()];
        assert_eq!(state.positions_of(&wanted).unwrap(), vec![0.1, 0.2]);
        let error = state
            .positions_of(&["left_e0".to_string()])
            .unwrap_err()
            .to_string();
        assert!(error.contains("left_e0 is missing"), "{error}");
    }

    #[test]
    fn stamps_round_to_the_nanosecond() {
        let stamp = Stamp::from_seconds(2.000_000_001_5);
        assert_eq!(stamp, Stamp { sec: 2, nanosec: 2 });
        assert!((Stamp::from_seconds(12.5).seconds() - 12.5).abs() < 1e-12);
    }
}
