//! The writing plane: where the paper lies in the robot's base frame, the pen on the hand,
//! and the map from paper coordinates (m, `frame: "paper"`) to pen-tip poses in the base frame.

use nalgebra::{IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::PlaneError;

/// Pose of the paper in the base frame, and the pen heights above it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WritingPlane {
    /// The paper's origin (its point (0, 0)) in the base frame, m.
    pub origin_m: [f64; 3],
    /// The paper's x direction in the base frame (normalised on use).
    pub x_axis: [f64; 3],
    /// The paper's y direction in the base frame (made orthogonal to x on use). The paper's
    /// normal, x × y, points away from the paper on the side the pen comes from.
    pub y_axis: [f64; 3],
    /// Pen height above the paper between strokes, m.
    pub lift_height_m: f64,
    /// Height above the first and last points from which the pen descends and to which it
    /// retreats, m.
    pub approach_height_m: f64,
    /// Speed of the approach descent and the retreat, m/s.
    pub approach_speed_m_s: f64,
}

impl Default for WritingPlane {
    /// A table 5 cm below Baxter's base frame, the paper's origin 0.6 m in front of the
    /// robot and 0.35 m to its left; paper x points to the robot's right (−y of the base),
    /// paper y away from the robot (+x). Baxter's left arm writes a 15 cm square there with
    /// the pen straight down and every joint well inside its limits.
    fn default() -> Self {
        Self {
            origin_m: [0.6, 0.35, -0.05],
            x_axis: [0.0, -1.0, 0.0],
            y_axis: [1.0, 0.0, 0.0],
            lift_height_m: 0.015,
            approach_height_m: 0.05,
            approach_speed_m_s: 0.05,
        }
    }
}

impl WritingPlane {
    /// The default plane of a shipped arm: Baxter's ([`WritingPlane::default`]), or for the
    /// Panda a table 0.2 m above its base with the paper's origin 0.525 m in front of it and
    /// 0.075 m to its left (a 15 cm sheet centred 0.6 m in front), axes as Baxter's. There
    /// the Panda writes the shipped 永, 口 and 人 from its ready posture with every joint at
    /// least 0.72 rad from its limits (the ready posture's own margin; `quill-bridge ik
    /// --arm panda --check`). Nearer the base the elbow folds toward joint 4's lower limit
    /// (0.16 rad at 0.325 m).
    pub fn for_arm(arm: crate::geometry::model::Arm) -> Self {
        match arm {
            crate::geometry::model::Arm::Left | crate::geometry::model::Arm::Right => {
                Self::default()
            }
            crate::geometry::model::Arm::Panda => Self {
                origin_m: [0.525, 0.075, 0.2],
                ..Self::default()
            },
        }
    }

    /// The sheet slid by `shift_m` along its own x and y and turned by `turn_rad` about its
    /// normal at its origin (counter-clockwise seen from the pen's side): how a nudged sheet
    /// lies, for the simulator and the tests.
    pub fn moved(&self, shift_m: [f64; 2], turn_rad: f64) -> Self {
        let x = Vector3::from(self.x_axis).normalize();
        let y = Vector3::from(self.y_axis);
        let y = (y - x * x.dot(&y)).normalize();
        let origin = Vector3::from(self.origin_m) + x * shift_m[0] + y * shift_m[1];
        let (sin, cos) = turn_rad.sin_cos();
        let turned_x = x * cos + y * sin;
        let turned_y = y * cos - x * sin;
        Self {
            origin_m: origin.into(),
            x_axis: turned_x.into(),
            y_axis: turned_y.into(),
            ..self.clone()
        }
    }

    /// This plane's settings with the pose a tracker sent.
    pub fn with_pose(&self, pose: &quill_wire::PlanePose) -> Self {
        Self {
            origin_m: pose.origin_m,
            x_axis: pose.x_axis,
            y_axis: pose.y_axis,
            ..self.clone()
        }
    }

    /// This plane where a tracker's pose payload (`quill_wire::PlanePose`) puts it, with its
    /// checked frame, or why the payload cannot place it.
    pub fn placed_by(&self, payload: &[u8]) -> Result<(Self, PlaneFrame), String> {
        let pose = quill_wire::PlanePose::from_payload(payload).map_err(|e| e.to_string())?;
        let placed = self.with_pose(&pose);
        let frame = placed.frame().map_err(|e| e.to_string())?;
        Ok((placed, frame))
    }

    /// The pose part of this plane, as a tracker sends it.
    pub fn pose(&self) -> quill_wire::PlanePose {
        quill_wire::PlanePose {
            origin_m: self.origin_m,
            x_axis: self.x_axis,
            y_axis: self.y_axis,
        }
    }
}

/// The pen held by the hand: its tip in the hand (tip link) frame; the pen's axis is the
/// hand's z axis, pointing from the hand to the tip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PenTool {
    /// The pen tip in the hand frame, m.
    pub tip_m: [f64; 3],
}

impl Default for PenTool {
    fn default() -> Self {
        Self {
            tip_m: [0.0, 0.0, 0.12],
        }
    }
}

impl PenTool {
    /// The tool frame for [`crate::Chain::with_tool`].
    pub fn tool_frame(&self) -> IsometryMatrix3<f64> {
        let [x, y, z] = self.tip_m;
        IsometryMatrix3::translation(x, y, z)
    }
}

/// A checked writing plane: an orthonormal frame with z the paper's normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame {
    frame: IsometryMatrix3<f64>,
    /// Pen height between strokes, m.
    pub lift_height_m: f64,
    /// Approach and retreat height, m.
    pub approach_height_m: f64,
    /// Approach and retreat speed, m/s.
    pub approach_speed_m_s: f64,
}

impl WritingPlane {
    /// Checks the configuration and builds the paper's frame.
    pub fn frame(&self) -> Result<PlaneFrame, PlaneError> {
        let finite = |name: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(PlaneError(format!("{name} is not finite: {v:?}")))
            }
        };
        finite("origin_m", &self.origin_m)?;
        finite("x_axis", &self.x_axis)?;
        finite("y_axis", &self.y_axis)?;
        let x = Vector3::from(self.x_axis);
        let y = Vector3::from(self.y_axis);
        let x = x
            .try_normalize(1e-9)
            .ok_or_else(|| PlaneError("x_axis has zero length".into()))?;
        let y = (y - x * x.dot(&y))
            .try_normalize(1e-9)
            .ok_or_else(|| PlaneError("y_axis is zero or parallel to x_axis".into()))?;
        let normal = x.cross(&y);
        // The approach and retreat are sampled at the control rate over height / speed, so
        // the bounds keep them to minutes, not to more samples than memory holds.
        for (name, value, (least, most)) in [
            ("lift_height_m", self.lift_height_m, (0.0, 0.5)),
            ("approach_height_m", self.approach_height_m, (0.0, 1.0)),
            ("approach_speed_m_s", self.approach_speed_m_s, (0.005, 2.0)),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(PlaneError(format!(
                    "{name} must be a positive number, got {value}"
                )));
            }
            if !(least..=most).contains(&value) {
                return Err(PlaneError(format!(
                    "{name} is {}, outside {least}–{most}",
                    crate::error::readable(value)
                )));
            }
        }
        if self.approach_height_m < self.lift_height_m {
            return Err(PlaneError(format!(
                "approach_height_m ({}) must not be below lift_height_m ({})",
                self.approach_height_m, self.lift_height_m
            )));
        }
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, normal]));
        Ok(PlaneFrame {
            frame: IsometryMatrix3::from_parts(
                Translation3::from(Vector3::from(self.origin_m)),
                rotation,
            ),
            lift_height_m: self.lift_height_m,
            approach_height_m: self.approach_height_m,
            approach_speed_m_s: self.approach_speed_m_s,
        })
    }
}

impl PlaneFrame {
    /// The paper's frame in the base frame (z = the normal).
    pub fn isometry(&self) -> &IsometryMatrix3<f64> {
        &self.frame
    }

    /// The base-frame point at paper coordinates `xy` (m) and `height_m` above the paper.
    pub fn to_base(&self, xy: [f64; 2], height_m: f64) -> Point3<f64> {
        self.frame * Point3::new(xy[0], xy[1], height_m)
    }

    /// Paper coordinates and height above the paper of a base-frame point.
    pub fn to_paper(&self, point: &Point3<f64>) -> ([f64; 2], f64) {
        let local = self.frame.inverse_transform_point(point);
        ([local.x, local.y], local.z)
    }

    /// The pen-tip pose that writes at `xy`, `height_m` above the paper: the pen's axis (tool
    /// z) into the paper, tool x along the paper's x.
    pub fn pen_pose(&self, xy: [f64; 2], height_m: f64) -> IsometryMatrix3<f64> {
        let r = self.frame.rotation.matrix();
        let (x, y, normal) = (
            r.column(0).into_owned(),
            r.column(1).into_owned(),
            r.column(2).into_owned(),
        );
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, -y, -normal]));
        let point = self.to_base(xy, height_m);
        IsometryMatrix3::from_parts(Translation3::from(point.coords), rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_points_round_trip_through_the_base_frame() {
        let frame = WritingPlane::default().frame().unwrap();
        let point = frame.to_base([0.03, 0.07], 0.01);
        assert!((point - Point3::new(0.67, 0.32, -0.04)).norm() < 1e-12);
        let (xy, height) = frame.to_paper(&point);
        assert!((xy[0] - 0.03).abs() < 1e-12 && (xy[1] - 0.07).abs() < 1e-12);
        assert!((height - 0.01).abs() < 1e-12);
    }

    #[test]
    fn the_pen_points_into_the_paper() {
        let frame = WritingPlane::default().frame().unwrap();
        let pose = frame.pen_pose([0.0, 0.0], 0.0);
        let pen_axis = pose.rotation * Vector3::z();
        assert!((pen_axis - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        assert!((pose.rotation.matrix().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_planes_are_rejected_with_the_field_named() {
        let plane = WritingPlane {
            y_axis: [0.0, -2.0, 0.0],
            ..WritingPlane::default()
        };
        assert!(plane.frame().unwrap_err().to_string().contains("parallel"));
        let plane = WritingPlane {
            lift_height_m: f64::NAN,
            ..WritingPlane::default()
        };
        assert!(
            plane
                .frame()
                .unwrap_err()
                .to_string()
                .contains("lift_height_m")
        );
        let plane = WritingPlane {
            origin_m: [0.0, f64::INFINITY, 0.0],
            ..WritingPlane::default()
        };
        assert!(plane.frame().unwrap_err().to_string().contains("origin_m"));
        // A crawl down from a great height would be more approach samples than memory holds.
        for (plane, expected) in [
            (
                WritingPlane {
                    approach_speed_m_s: 1e-300,
                    ..WritingPlane::default()
                },
                "approach_speed_m_s is 1e-300, outside 0.005–2",
            ),
            (
                WritingPlane {
                    approach_height_m: 1e9,
                    ..WritingPlane::default()
                },
                "approach_height_m is 1e9, outside 0–1",
            ),
        ] {
            let message = plane.frame().unwrap_err().to_string();
            assert!(message.contains(expected), "{message}");
        }
    }
}
