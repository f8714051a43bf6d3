//! The paper's pose in the robot's base frame, as a tracker (a camera, say) publishes it on
//! `{prefix}/robots/{robot}/plane` while the arm writes: the same three fields as the bridge's
//! `[plane]` configuration, so that a pose read from a config file can be sent as it is.

use serde::{Deserialize, Serialize};

use crate::PayloadError;

/// Where the sheet lies: its origin (its point (0, 0)) and its x and y directions, in the
/// robot's base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanePose {
    /// The paper's origin in the base frame, m.
    pub origin_m: [f64; 3],
    /// The paper's x direction in the base frame (normalised on use).
    pub x_axis: [f64; 3],
    /// The paper's y direction in the base frame (made orthogonal to x on use).
    pub y_axis: [f64; 3],
}

impl PlanePose {
    /// Parses a pose payload (small by nature: anything over 4 KiB is not one), with finite
    /// numbers only; the bridge checks the axes when it builds the frame.
    pub fn from_payload(bytes: &[u8]) -> Result<Self, PayloadError> {
        if bytes.len() > 4 * 1024 {
            return Err(PayloadError(format!(
                "a plane pose is a few hundred bytes, not {} bytes",
                bytes.len()
            )));
        }
        let pose: PlanePose = serde_json::from_slice(bytes)
            .map_err(|e| PayloadError(format!("not a plane pose: {e}")))?;
        for (name, values) in [
            ("origin_m", pose.origin_m),
            ("x_axis", pose.x_axis),
            ("y_axis", pose.y_axis),
        ] {
            if !values.iter().all(|v| v.is_finite()) {
                return Err(PayloadError(format!("{name} is not finite: {values:?}")));
            }
        }
        Ok(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_parse_and_junk_is_refused_with_the_field() {
        let text = r#"{"origin_m": [0.6, 0.35, -0.05], "x_axis": [0, -1, 0], "y_axis": [1, 0, 0]}"#;
        let pose = PlanePose::from_payload(text.as_bytes()).unwrap();
        assert_eq!(pose.origin_m, [0.6, 0.35, -0.05]);
        let back = serde_json::to_string(&pose).unwrap();
        assert_eq!(PlanePose::from_payload(back.as_bytes()).unwrap(), pose);
        let huge = r#"{"origin_m": [1e999, 0, 0], "x_axis": [0, -1, 0], "y_axis": [1, 0, 0]}"#;
        assert!(PlanePose::from_payload(huge.as_bytes()).is_err());
        let missing = r#"{"origin_m": [0, 0, 0], "x_axis": [0, -1, 0]}"#;
        let error = PlanePose::from_payload(missing.as_bytes()).unwrap_err();
        assert!(error.0.contains("y_axis"), "{error}");
        assert!(PlanePose::from_payload(&vec![b' '; 5000]).is_err());
    }
}
