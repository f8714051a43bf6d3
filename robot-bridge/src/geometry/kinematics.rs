//! Forward kinematics of a [`Chain`]: the pose of every link, of the tool, and the geometric
//! Jacobian of the tool point, all in the base link's frame (m, rad).

use nalgebra::{IsometryMatrix3, Matrix6xX, Rotation3, Translation3, Vector3};

use crate::geometry::model::{Chain, MAX_MOVING_JOINTS, Motion};

/// The pose of one link in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPose {
    /// URDF link name.
    pub link: String,
    /// Pose of the link frame in the base frame.
    pub pose: IsometryMatrix3<f64>,
}

fn joint_motion(
    axis: &nalgebra::Unit<Vector3<f64>>,
    prismatic: bool,
    value: f64,
) -> IsometryMatrix3<f64> {
    if prismatic {
        IsometryMatrix3::from_parts(
            Translation3::from(axis.into_inner() * value),
            Rotation3::identity(),
        )
    } else {
        IsometryMatrix3::from_parts(
            Translation3::identity(),
            Rotation3::from_axis_angle(axis, value),
        )
    }
}

/// The rotation vector (axis × angle, rad) of `rotation`, accurate for small angles too
/// (nalgebra's `scaled_axis` goes through `acos`, which loses half the digits near 0).
pub fn rotation_log(rotation: &Rotation3<f64>) -> Vector3<f64> {
    let m = rotation.matrix();
    let sine_axis = 0.5
        * Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        );
    let sine = sine_axis.norm();
    let cosine = 0.5 * (m.trace() - 1.0);
    if cosine > -0.99 {
        let angle = sine.atan2(cosine);
        if sine < 1e-300 {
            Vector3::zeros()
        } else {
            sine_axis * (angle / sine)
        }
    } else {
        // Near a half turn the antisymmetric part vanishes; nalgebra's eigen-based form is
        // accurate there.
        rotation.scaled_axis()
    }
}

impl Chain {
    /// The pose of every link along the chain (the base link first, then each joint's child
    /// link), for joint positions `q` (one per moving joint; callers check the length).
    pub fn link_poses(&self, q: &[f64]) -> Vec<LinkPose> {
        let mut poses = Vec::with_capacity(self.joints().len() + 1);
        let mut frame = IsometryMatrix3::identity();
        poses.push(LinkPose {
            link: self.base_link().to_string(),
            pose: frame,
        });
        let mut moving = 0;
        for joint in self.joints() {
            frame *= joint.origin;
            match joint.motion {
                Motion::Fixed => {}
                Motion::Revolute(axis) => {
                    frame *= joint_motion(&axis, false, q.get(moving).copied().unwrap_or(0.0));
                    moving += 1;
                }
                Motion::Prismatic(axis) => {
                    frame *= joint_motion(&axis, true, q.get(moving).copied().unwrap_or(0.0));
                    moving += 1;
                }
            }
            poses.push(LinkPose {
                link: joint.child_link.clone(),
                pose: frame,
            });
        }
        poses
    }

    /// The pose of the tip link.
    pub fn tip_pose(&self, q: &[f64]) -> IsometryMatrix3<f64> {
        let mut frame = IsometryMatrix3::identity();
        for (joint, &value) in self.folded.iter().zip(q) {
            frame = frame * joint.origin * joint_motion(&joint.axis, joint.prismatic, value);
        }
        frame * self.tip_offset
    }

    /// The pose of the tool frame (the tip link's pose times the tool offset).
    pub fn tool_pose(&self, q: &[f64]) -> IsometryMatrix3<f64> {
        self.tip_pose(q) * self.tool
    }

    /// The tool pose and the geometric Jacobian of the tool point: column j maps joint j's
    /// velocity to the tool's linear (rows 0–2, m/s) and angular (rows 3–5, rad/s) velocity
    /// in the base frame. `jacobian` must be 6 × dof.
    pub fn tool_pose_and_jacobian(
        &self,
        q: &[f64],
        jacobian: &mut Matrix6xX<f64>,
    ) -> IsometryMatrix3<f64> {
        let dof = self.dof();
        // Joint axes and origins in the base frame, on the stack (chains are at most
        // `MAX_MOVING_JOINTS` long).
        let mut axes = [Vector3::zeros(); MAX_MOVING_JOINTS];
        let mut points = [Vector3::zeros(); MAX_MOVING_JOINTS];
        let mut frame = IsometryMatrix3::identity();
        for (j, (joint, &value)) in self.folded.iter().zip(q).enumerate() {
            frame *= joint.origin;
            axes[j] = frame.rotation * joint.axis.into_inner();
            points[j] = frame.translation.vector;
            frame *= joint_motion(&joint.axis, joint.prismatic, value);
        }
        let tool = frame * self.tip_offset * self.tool;
        let tool_point = tool.translation.vector;
        for j in 0..dof {
            let (axis, point) = (axes[j], points[j]);
            let (linear, angular) = if self.folded[j].prismatic {
                (axis, Vector3::zeros())
            } else {
                (axis.cross(&(tool_point - point)), axis)
            };
            let mut column = jacobian.column_mut(j);
            column[0] = linear.x;
            column[1] = linear.y;
            column[2] = linear.z;
            column[3] = angular.x;
            column[4] = angular.y;
            column[5] = angular.z;
        }
        tool
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::model::Arm;

    #[test]
    fn rotation_log_is_accurate_for_tiny_medium_and_half_turn_angles() {
        for angle in [1e-9, 1e-4, 0.7, 3.0, std::f64::consts::PI - 1e-6] {
            let axis = nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
            let log = rotation_log(&Rotation3::from_axis_angle(&axis, angle));
            assert!(
                (log - axis.into_inner() * angle).norm() < 1e-9 * angle.max(1.0),
                "{angle}"
            );
        }
    }

    #[test]
    fn link_poses_end_at_the_tip_pose() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        let q = [0.3, -0.4, 0.2, 1.1, -0.5, 0.7, 0.1];
        let poses = chain.link_poses(&q);
        let last = poses.last().unwrap();
        assert_eq!(last.link, "left_hand");
        let tip = chain.tip_pose(&q);
        assert!((last.pose.to_homogeneous() - tip.to_homogeneous()).amax() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let tool = IsometryMatrix3::translation(0.0, 0.0, 0.12);
        let chain = Chain::baxter(Arm::Left).unwrap().with_tool(tool);
        let q = [0.3, -0.4, 0.2, 1.1, -0.5, 0.7, 0.1];
        let mut jacobian = Matrix6xX::zeros(7);
        let pose = chain.tool_pose_and_jacobian(&q, &mut jacobian);
        assert!((pose.to_homogeneous() - chain.tool_pose(&q).to_homogeneous()).amax() < 1e-12);
        let h = 1e-7;
        for j in 0..7 {
            let mut plus = q;
            plus[j] += h;
            let moved = chain.tool_pose(&plus);
            let linear = (moved.translation.vector - pose.translation.vector) / h;
            let angular = rotation_log(&(moved.rotation * pose.rotation.inverse())) / h;
            for r in 0..3 {
                assert!(
                    (jacobian[(r, j)] - linear[r]).abs() < 1e-5,
                    "linear {r},{j}"
                );
                assert!(
                    (jacobian[(r + 3, j)] - angular[r]).abs() < 1e-5,
                    "angular {r},{j}: {} vs {}",
                    jacobian[(r + 3, j)],
                    angular[r]
                );
            }
        }
    }
}
