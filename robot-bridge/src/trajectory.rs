//! The payloads the bridge reads and writes (architecture.md §5): the paper trajectory that
//! arrives on `{prefix}/robots/{robot}/trajectory` (`quill.trajectory/1`), and the joint
//! trajectory that `quill-bridge ik` writes (`quill.joints/1`). Parsing checks everything:
//! whatever arrives over the network, a bad payload is an error that names the sample.

use serde::{Deserialize, Serialize};

use crate::error::PayloadError;

/// Format tag of a paper trajectory.
pub const TRAJECTORY_FORMAT: &str = "quill.trajectory/1";
/// Format tag of a joint trajectory.
pub const JOINTS_FORMAT: &str = "quill.joints/1";
/// Most samples accepted in one trajectory (over 16 minutes at 100 Hz).
pub const MAX_TRAJECTORY_SAMPLES: usize = 100_000;
/// Largest accepted payload, bytes.
pub const MAX_PAYLOAD_BYTES: usize = 16 * 1024 * 1024;
/// Largest accepted coordinate on the paper, m: nothing a robot arm writes is larger.
pub const MAX_PAPER_COORDINATE_M: f64 = 10.0;

/// A trajectory on the paper: times (s) from 0, positions (m) in the paper's frame, and the
/// pen state at each sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperTrajectory {
    /// Always [`TRAJECTORY_FORMAT`].
    pub format: String,
    /// The skill it came from, if known.
    #[serde(default)]
    pub skill: String,
    /// The rollout's identifier, if known.
    #[serde(default)]
    pub rollout: String,
    /// Always `paper`.
    pub frame: String,
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Pen positions on the paper, m.
    pub p: Vec<[f64; 2]>,
    /// Pen on the paper at each sample; all down when absent.
    #[serde(default)]
    pub pen_down: Vec<bool>,
}

impl PaperTrajectory {
    /// Parses and checks a payload.
    pub fn from_json(bytes: &[u8]) -> Result<Self, PayloadError> {
        if bytes.len() > MAX_PAYLOAD_BYTES {
            return Err(PayloadError(format!(
                "payload of {} bytes is over the limit of {MAX_PAYLOAD_BYTES}",
                bytes.len()
            )));
        }
        let mut trajectory: Self = serde_json::from_slice(bytes)
            .map_err(|e| PayloadError(format!("not a {TRAJECTORY_FORMAT} payload: {e}")))?;
        if trajectory.pen_down.is_empty() {
            trajectory.pen_down = vec![true; trajectory.t.len()];
        }
        trajectory.validate()?;
        Ok(trajectory)
    }

    /// Checks format, frame, lengths, finiteness, time order and size.
    pub fn validate(&self) -> Result<(), PayloadError> {
        if self.format != TRAJECTORY_FORMAT {
            return Err(PayloadError(format!(
                "format is {:?}, expected {TRAJECTORY_FORMAT:?}",
                self.format
            )));
        }
        if self.frame != "paper" {
            return Err(PayloadError(format!(
                "frame is {:?}; the bridge places trajectories in the \"paper\" frame only",
                self.frame
            )));
        }
        let n = self.t.len();
        if n < 2 {
            return Err(PayloadError(format!(
                "t has {n} samples; at least 2 are needed"
            )));
        }
        if n > MAX_TRAJECTORY_SAMPLES {
            return Err(PayloadError(format!(
                "t has {n} samples, over the limit of {MAX_TRAJECTORY_SAMPLES}"
            )));
        }
        if self.p.len() != n || self.pen_down.len() != n {
            return Err(PayloadError(format!(
                "t has {n} samples but p has {} and pen_down {}",
                self.p.len(),
                self.pen_down.len()
            )));
        }
        for i in 0..n {
            if !self.t[i].is_finite() {
                return Err(PayloadError(format!("t[{i}] is not finite")));
            }
            if i > 0 && !(self.t[i] > self.t[i - 1]) {
                return Err(PayloadError(format!(
                    "t[{i}] = {} does not follow t[{}] = {}: times must increase",
                    self.t[i],
                    i - 1,
                    self.t[i - 1]
                )));
            }
            for (d, value) in self.p[i].iter().enumerate() {
                if !value.is_finite() || value.abs() > MAX_PAPER_COORDINATE_M {
                    return Err(PayloadError(format!(
                        "p[{i}][{d}] = {value} is not a finite coordinate within ±{MAX_PAPER_COORDINATE_M} m"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Duration from the first to the last sample, s.
    pub fn duration_s(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }
}

/// A joint trajectory: what the bridge executes, and what `quill-bridge ik` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Always [`JOINTS_FORMAT`].
    pub format: String,
    /// Robot model name (e.g. `baxter`).
    pub robot: String,
    /// Arm (`left` or `right`).
    pub arm: String,
    /// Joint names, in the order of `positions`.
    pub names: Vec<String>,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Joint positions at each sample, rad.
    pub positions: Vec<Vec<f64>>,
    /// Pen on the paper at each sample.
    pub pen_down: Vec<bool>,
}

impl JointTrajectory {
    /// Parses and checks a joint trajectory (lengths, finiteness, time order).
    pub fn from_json(bytes: &[u8]) -> Result<Self, PayloadError> {
        let joints: Self = serde_json::from_slice(bytes)
            .map_err(|e| PayloadError(format!("not a {JOINTS_FORMAT} payload: {e}")))?;
        if joints.format != JOINTS_FORMAT {
            return Err(PayloadError(format!(
                "format is {:?}, expected {JOINTS_FORMAT:?}",
                joints.format
            )));
        }
        let n = joints.t.len();
        if joints.positions.len() != n || joints.pen_down.len() != n {
            return Err(PayloadError(format!(
                "t has {n} samples but positions has {} and pen_down {}",
                joints.positions.len(),
                joints.pen_down.len()
            )));
        }
        for (i, row) in joints.positions.iter().enumerate() {
            if row.len() != joints.names.len() {
                return Err(PayloadError(format!(
                    "positions[{i}] has {} values for {} joints",
                    row.len(),
                    joints.names.len()
                )));
            }
            if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                return Err(PayloadError(format!("positions[{i}][{j}] is not finite")));
            }
            if !joints.t[i].is_finite() || (i > 0 && !(joints.t[i] > joints.t[i - 1])) {
                return Err(PayloadError(format!("t[{i}] is not finite and increasing")));
            }
        }
        Ok(joints)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn payload(t: &str, p: &str, pen: &str) -> String {
        format!(
            r#"{{"format":"quill.trajectory/1","skill":"s","rollout":"r","frame":"paper","t":{t},"p":{p}{pen}}}"#
        )
    }

    #[test]
    fn a_good_payload_parses_and_pen_down_defaults_to_down() {
        let text = payload("[0,0.01,0.02]", "[[0,0],[0.001,0],[0.002,0]]", "");
        let trajectory = PaperTrajectory::from_json(text.as_bytes()).unwrap();
        assert_eq!(trajectory.pen_down, vec![true; 3]);
        assert!((trajectory.duration_s() - 0.02).abs() < 1e-15);
    }

    #[test]
    fn bad_payloads_say_what_is_wrong_and_where() {
        let cases = [
            (payload("[0,0.01,0.01]", "[[0,0],[0,0],[0,0]]", ""), "t[2]"),
            (payload("[0,0.01]", "[[0,0]]", ""), "p has 1"),
            (payload("[0,0.01]", "[[0,0],[0,1e9]]", ""), "p[1][1]"),
            (payload("[0]", "[[0,0]]", ""), "at least 2"),
            (
                payload("[0,1]", "[[0,0],[0,0]]", r#","pen_down":[true]"#),
                "pen_down 1",
            ),
            (
                payload("[0,1]", "[[0,0],[0,0,0]]", ""),
                "not a quill.trajectory/1",
            ),
            ("{}".to_string(), "not a quill.trajectory/1"),
            ("\u{0}garbage".to_string(), "not a quill.trajectory/1"),
        ];
        for (text, expected) in cases {
            let error = PaperTrajectory::from_json(text.as_bytes())
                .unwrap_err()
                .to_string();
            assert!(error.contains(expected), "{text}: {error}");
        }
        let wrong_frame = payload("[0,1]", "[[0,0],[0,0]]", "").replace("paper", "base");
        assert!(
            PaperTrajectory::from_json(wrong_frame.as_bytes())
                .unwrap_err()
                .to_string()
                .contains("frame")
        );
    }

    #[test]
    fn joint_trajectories_round_trip_and_are_checked() {
        let joints = JointTrajectory {
            format: JOINTS_FORMAT.into(),
            robot: "baxter".into(),
            arm: "left".into(),
            names: vec!["a".into(), "b".into()],
            t: vec![0.0, 0.01],
            positions: vec![vec![0.1, 0.2], vec![0.1, 0.25]],
            pen_down: vec![true, false],
        };
        let text = serde_json::to_vec(&joints).unwrap();
        assert_eq!(JointTrajectory::from_json(&text).unwrap(), joints);
        let broken = String::from_utf8(text).unwrap().replace("0.25", "0.25,0.3");
        assert!(
            JointTrajectory::from_json(broken.as_bytes())
                .unwrap_err()
                .to_string()
                .contains("positions[1]")
        );
    }
}
