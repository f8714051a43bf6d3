//! The payloads the bridge reads and writes (architecture.md §5): the trajectory that arrives
//! on `{prefix}/robots/{robot}/trajectory` (the wire contract's trajectory document, checked
//! here for the paper), and the joint trajectory that `quill-bridge ik` writes
//! (`quill.joints/1`). Parsing checks everything:
//! whatever arrives over the network, a bad payload is an error that names the sample.

use serde::{Deserialize, Serialize};

use crate::error::PayloadError;

/// Format tag of a joint trajectory.
pub const JOINTS_FORMAT: &str = "quill.joints/1";
/// Largest accepted coordinate on the paper, m: nothing a robot arm writes is larger.
pub const MAX_PAPER_COORDINATE_M: f64 = 10.0;

pub use quill_wire::Trajectory;

/// Parses a trajectory payload for this bridge: the contract's checks
/// ([`Trajectory::from_payload`]), then what placing it on the paper needs: the `paper`
/// frame, two coordinates, each within ±[`MAX_PAPER_COORDINATE_M`].
pub fn paper_trajectory(bytes: &[u8]) -> Result<Trajectory, PayloadError> {
    let trajectory = Trajectory::from_payload(bytes)?;
    check_paper(&trajectory)?;
    Ok(trajectory)
}

/// The checks of [`paper_trajectory`] beyond the contract's.
pub fn check_paper(trajectory: &Trajectory) -> Result<(), PayloadError> {
    if trajectory.frame != "paper" {
        return Err(PayloadError(format!(
            "frame is {:?}; the bridge places trajectories in the \"paper\" frame only",
            trajectory.frame
        )));
    }
    for (i, p) in trajectory.p.iter().enumerate() {
        if p.len() != 2 {
            return Err(PayloadError(format!(
                "p[{i}] has {} coordinates; a trajectory on the paper has 2",
                p.len()
            )));
        }
        for (d, value) in p.iter().enumerate() {
            if value.abs() > MAX_PAPER_COORDINATE_M {
                return Err(PayloadError(format!(
                    "p[{i}][{d}] = {value} is not a finite coordinate within ±{MAX_PAPER_COORDINATE_M} m"
                )));
            }
        }
    }
    Ok(())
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
    use quill_wire::TRAJECTORY_FORMAT;

    fn payload(t: &str, p: &str, pen: &str) -> String {
        format!(
            r#"{{"format":"{TRAJECTORY_FORMAT}","skill":"s","rollout":"r","frame":"paper","t":{t},"p":{p}{pen}}}"#
        )
    }

    #[test]
    fn a_good_payload_parses_and_pen_down_defaults_to_down() {
        let text = payload("[0,0.01,0.02]", "[[0,0],[0.001,0],[0.002,0]]", "");
        let trajectory = paper_trajectory(text.as_bytes()).unwrap();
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
                "p[1] has 3 coordinates",
            ),
            (
                payload("[0,1]", "[[0,0,0],[0,0,0]]", ""),
                "a trajectory on the paper has 2",
            ),
            ("{}".to_string(), "payload"),
            (
                r#"{"format":"other.format/1","frame":"paper","t":[0,1],"p":[[0,0],[0,0]]}"#
                    .to_string(),
                "expected",
            ),
            ("\u{0}garbage".to_string(), "payload"),
        ];
        for (text, expected) in cases {
            let error = paper_trajectory(text.as_bytes()).unwrap_err().to_string();
            assert!(error.contains(expected), "{text}: {error}");
        }
        let wrong_frame = payload("[0,1]", "[[0,0],[0,0]]", "").replace("paper", "base");
        assert!(
            paper_trajectory(wrong_frame.as_bytes())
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
