//! Robot models: a serial kinematic chain read from a URDF, from a named base link to a named
//! tip link, so that any URDF arm works. Fixed joints are kept for the per-link frames and
//! folded into the next moving joint for the fast paths (FK of the tip, Jacobian, IK).

use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Unit, Vector3};

use crate::error::ModelError;

/// The project's own kinematic Baxter (both arms, no meshes), from Rethink Robotics' URDF.
pub const BAXTER_URDF: &str = include_str!("../../robots/baxter.urdf");

/// The shipped kinematic Franka Emika Panda (`robots/panda.urdf`, from Franka's
/// `franka_description`, Apache-2.0).
pub const PANDA_URDF: &str = include_str!("../../robots/panda.urdf");

/// A shipped arm: one of Baxter's two, or a Franka Emika Panda.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arm {
    /// Baxter's left arm (`left_s0` … `left_w2`).
    Left,
    /// Baxter's right arm (`right_s0` … `right_w2`).
    Right,
    /// A Franka Emika Panda (`panda_joint1` … `panda_joint7`), base `panda_link0`, hand
    /// `panda_hand`.
    Panda,
}

/// Baxter's neutral posture (the arm raised in front of the body), rad: where the simulated
/// arm and `quill-bridge ik` start.
pub const BAXTER_NEUTRAL: [f64; 7] = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0];

/// Panda's "ready" posture (franka_description's initial positions), rad: the hand points
/// down 0.3 m in front of the base.
pub const PANDA_READY: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * std::f64::consts::FRAC_PI_4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
];

impl Arm {
    /// `"left"`, `"right"` or `"panda"`, the prefix of the arm's joint and link names.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Left => "left",
            Arm::Right => "right",
            Arm::Panda => "panda",
        }
    }

    /// The robot model's name (`baxter` or `panda`).
    pub fn robot(self) -> &'static str {
        match self {
            Arm::Left | Arm::Right => "baxter",
            Arm::Panda => "panda",
        }
    }

    /// The robot's name in the key space by default: `baxter-left`, `baxter-right`, `panda`.
    pub fn default_robot_name(self) -> String {
        match self {
            Arm::Left | Arm::Right => format!("baxter-{}", self.name()),
            Arm::Panda => "panda".into(),
        }
    }

    /// The shipped URDF, base link and tip link of this arm.
    pub fn model(self) -> (&'static str, &'static str, String) {
        match self {
            Arm::Left | Arm::Right => (BAXTER_URDF, "base", format!("{}_hand", self.name())),
            Arm::Panda => (PANDA_URDF, "panda_link0", "panda_hand".into()),
        }
    }

    /// Where the simulator and `quill-bridge ik` start: Baxter's neutral posture, Panda's
    /// ready posture, rad.
    pub fn neutral(self) -> [f64; 7] {
        match self {
            Arm::Left | Arm::Right => BAXTER_NEUTRAL,
            Arm::Panda => PANDA_READY,
        }
    }
}

impl std::str::FromStr for Arm {
    type Err = ModelError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "left" => Ok(Arm::Left),
            "right" => Ok(Arm::Right),
            "panda" => Ok(Arm::Panda),
            other => Err(ModelError::UnknownArm(other.to_string())),
        }
    }
}

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Does not move.
    Fixed,
    /// Rotates about `axis` (unit, in the joint's own frame) by the joint value in rad.
    Revolute(Unit<Vector3<f64>>),
    /// Slides along `axis` by the joint value in m.
    Prismatic(Unit<Vector3<f64>>),
}

/// A joint of the chain, in URDF terms.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// The URDF joint name.
    pub name: String,
    /// The link this joint moves (its URDF child link).
    pub child_link: String,
    /// Pose of the joint frame in the parent link's frame.
    pub origin: IsometryMatrix3<f64>,
    /// How the joint moves.
    pub motion: Motion,
}

/// Position and velocity limits of one moving joint (rad, rad/s; m, m/s for prismatic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Highest speed, always > 0.
    pub velocity: f64,
}

impl JointLimits {
    /// The middle of the range.
    pub fn mid(&self) -> f64 {
        0.5 * (self.lower + self.upper)
    }
}

/// A moving joint with every fixed transform before it folded into its origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FoldedJoint {
    pub origin: IsometryMatrix3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub prismatic: bool,
}

/// A serial chain from a base link to a tip link, optionally with a tool frame after the tip.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    base_link: String,
    tip_link: String,
    joints: Vec<ChainJoint>,
    names: Vec<String>,
    limits: Vec<JointLimits>,
    pub(crate) folded: Vec<FoldedJoint>,
    /// Fixed transform from the last moving joint's frame to the tip link.
    pub(crate) tip_offset: IsometryMatrix3<f64>,
    /// The tool frame (e.g. the pen tip) in the tip link's frame.
    pub(crate) tool: IsometryMatrix3<f64>,
}

/// Longest chain accepted (all joints); a safeguard against malformed URDFs.
pub const MAX_CHAIN_JOINTS: usize = 64;

/// Most moving joints in a chain; real arms have 6 or 7.
pub const MAX_MOVING_JOINTS: usize = 16;

fn pose_to_isometry(pose: &urdf_rs::Pose) -> IsometryMatrix3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    // URDF's rpy is fixed-axis X, then Y, then Z: R = Rz(yaw) Ry(pitch) Rx(roll), which is
    // exactly nalgebra's `from_euler_angles(roll, pitch, yaw)`.
    IsometryMatrix3::from_parts(
        Translation3::new(x, y, z),
        Rotation3::from_euler_angles(roll, pitch, yaw),
    )
}

impl Chain {
    /// Reads the chain from `base_link` to `tip_link` out of URDF text.
    pub fn from_urdf_str(urdf: &str, base_link: &str, tip_link: &str) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| ModelError::Urdf(e.to_string()))?;
        Self::from_robot(&robot, base_link, tip_link)
    }

    /// Reads the chain from a URDF file.
    pub fn from_urdf_file(
        path: &std::path::Path,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ModelError::Urdf(format!("{}: {e}", path.display())))?;
        Self::from_urdf_str(&text, base_link, tip_link)
    }

    /// One arm of the shipped Baxter model, from `base` to `{arm}_hand`.
    pub fn baxter(arm: Arm) -> Result<Self, ModelError> {
        Self::shipped(arm)
    }

    /// The shipped chain of `arm` (Baxter's arms or the Panda), without a tool.
    pub fn shipped(arm: Arm) -> Result<Self, ModelError> {
        let (urdf, base, tip) = arm.model();
        Self::from_urdf_str(urdf, base, &tip)
    }

    /// Builds the chain from a parsed URDF robot.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, ModelError> {
        if !robot.links.iter().any(|l| l.name == base_link) {
            return Err(ModelError::UnknownLink(base_link.to_string()));
        }
        if !robot.links.iter().any(|l| l.name == tip_link) {
            return Err(ModelError::UnknownLink(tip_link.to_string()));
        }
        // Walk from the tip up to the base through each link's parent joint.
        let mut path = Vec::new();
        let mut link = tip_link.to_string();
        while link != base_link {
            let joint = robot
                .joints
                .iter()
                .find(|j| j.child.link == link)
                .ok_or_else(|| ModelError::NotConnected {
                    base: base_link.to_string(),
                    tip: tip_link.to_string(),
                })?;
            path.push(joint);
            if path.len() > MAX_CHAIN_JOINTS {
                return Err(ModelError::Urdf(format!(
                    "the chain from {base_link} to {tip_link} has more than {MAX_CHAIN_JOINTS} joints (a loop?)"
                )));
            }
            link = joint.parent.link.clone();
        }
        path.reverse();

        let mut joints = Vec::with_capacity(path.len());
        let mut names = Vec::new();
        let mut limits = Vec::new();
        let mut folded = Vec::new();
        let mut pending = IsometryMatrix3::identity();
        for joint in path {
            let origin = pose_to_isometry(&joint.origin);
            let axis = || {
                let [x, y, z] = joint.axis.xyz.0;
                Unit::try_new(Vector3::new(x, y, z), 1e-12)
                    .ok_or_else(|| ModelError::BadJoint(joint.name.clone(), "zero axis".into()))
            };
            let motion = match joint.joint_type {
                urdf_rs::JointType::Fixed => Motion::Fixed,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    Motion::Revolute(axis()?)
                }
                urdf_rs::JointType::Prismatic => Motion::Prismatic(axis()?),
                ref other => {
                    return Err(ModelError::BadJoint(
                        joint.name.clone(),
                        format!("joint type {other:?} is not supported in a serial chain"),
                    ));
                }
            };
            match motion {
                Motion::Fixed => pending *= origin,
                Motion::Revolute(axis) | Motion::Prismatic(axis) => {
                    let (lower, upper) = if joint.joint_type == urdf_rs::JointType::Continuous {
                        (-std::f64::consts::PI, std::f64::consts::PI)
                    } else {
                        (joint.limit.lower, joint.limit.upper)
                    };
                    let velocity = joint.limit.velocity;
                    if !(lower.is_finite() && upper.is_finite() && lower <= upper) {
                        return Err(ModelError::BadJoint(
                            joint.name.clone(),
                            format!("position limits [{lower}, {upper}] are not a finite range"),
                        ));
                    }
                    if !(velocity.is_finite() && velocity > 0.0) {
                        return Err(ModelError::BadJoint(
                            joint.name.clone(),
                            format!("velocity limit {velocity} is not a positive number"),
                        ));
                    }
                    folded.push(FoldedJoint {
                        origin: pending * origin,
                        axis,
                        prismatic: matches!(motion, Motion::Prismatic(_)),
                    });
                    pending = IsometryMatrix3::identity();
                    names.push(joint.name.clone());
                    limits.push(JointLimits {
                        lower,
                        upper,
                        velocity,
                    });
                }
            }
            joints.push(ChainJoint {
                name: joint.name.clone(),
                child_link: joint.child.link.clone(),
                origin,
                motion,
            });
        }
        if folded.len() > MAX_MOVING_JOINTS {
            return Err(ModelError::Urdf(format!(
                "the chain from {base_link} to {tip_link} has {} moving joints, more than {MAX_MOVING_JOINTS}",
                folded.len()
            )));
        }
        if folded.is_empty() {
            return Err(ModelError::NotConnected {
                base: base_link.to_string(),
                tip: tip_link.to_string(),
            });
        }
        Ok(Self {
            base_link: base_link.to_string(),
            tip_link: tip_link.to_string(),
            joints,
            names,
            limits,
            folded,
            tip_offset: pending,
            tool: IsometryMatrix3::identity(),
        })
    }

    /// The same chain with a tool frame (pose in the tip link's frame) whose origin becomes
    /// the point that [`Chain::tool_pose`], the Jacobian and IK work on.
    pub fn with_tool(mut self, tool: IsometryMatrix3<f64>) -> Self {
        self.tool = tool;
        self
    }

    /// The tool frame in the tip link's frame.
    pub fn tool(&self) -> &IsometryMatrix3<f64> {
        &self.tool
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.names.len()
    }

    /// Names of the moving joints, base to tip.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Limits of the moving joints, base to tip.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Every joint of the chain (fixed ones too), base to tip.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// The base link's name.
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// The tip link's name.
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// The middle of every joint's range.
    pub fn mid_range(&self) -> Vec<f64> {
        self.limits.iter().map(JointLimits::mid).collect()
    }

    /// Checks that `q` has one finite value per moving joint.
    pub fn check_positions(&self, q: &[f64]) -> Result<(), ModelError> {
        if q.len() != self.dof() {
            return Err(ModelError::WrongLength {
                expected: self.dof(),
                got: q.len(),
            });
        }
        if let Some((index, value)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::NotFinite {
                joint: self.names[index].clone(),
                value: *value,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_panda_has_seven_joints_and_its_ready_hand_where_franka_puts_it() {
        let chain = Chain::shipped(Arm::Panda).unwrap();
        let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
        assert_eq!(chain.joint_names(), names);
        chain.check_positions(&PANDA_READY).unwrap();
        assert_eq!(chain.limits()[3].upper, -0.0698);
        // The flange (panda_link8) at the ready posture is 0.307 m in front of the base and
        // 0.590 m above it, pointing down; the hand turns 45 degrees about the flange axis.
        let hand = chain.tip_pose(&PANDA_READY);
        let p = hand.translation.vector;
        assert!(
            (p.x - 0.307).abs() < 1e-3 && p.y.abs() < 1e-9 && (p.z - 0.590).abs() < 1e-3,
            "{p}"
        );
        let z = hand.rotation * nalgebra::Vector3::z();
        assert!((z.z + 1.0).abs() < 1e-9, "{z}");
        assert_eq!("panda".parse::<Arm>().unwrap(), Arm::Panda);
        assert_eq!(Arm::Panda.default_robot_name(), "panda");
    }

    #[test]
    fn baxter_left_arm_has_seven_joints_with_the_urdf_limits() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        assert_eq!(
            chain.joint_names(),
            [
                "left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"
            ]
        );
        assert_eq!(chain.limits()[1].lower, -2.147);
        assert_eq!(chain.limits()[1].upper, 1.047);
        assert_eq!(chain.limits()[6].velocity, 4.0);
        assert_eq!(chain.joints().first().unwrap().name, "torso_t0");
        assert_eq!(chain.joints().last().unwrap().child_link, "left_hand");
    }

    #[test]
    fn right_arm_is_selectable() {
        let chain = Chain::baxter("right".parse().unwrap()).unwrap();
        assert_eq!(chain.joint_names()[0], "right_s0");
        assert!("middle".parse::<Arm>().is_err());
    }

    #[test]
    fn unknown_or_unconnected_links_are_errors() {
        assert!(matches!(
            Chain::from_urdf_str(BAXTER_URDF, "base", "left_nose"),
            Err(ModelError::UnknownLink(_))
        ));
        assert!(matches!(
            Chain::from_urdf_str(BAXTER_URDF, "left_hand", "right_hand"),
            Err(ModelError::NotConnected { .. })
        ));
        assert!(Chain::from_urdf_str("<robot", "base", "tip").is_err());
    }

    #[test]
    fn positions_of_the_wrong_length_or_nan_are_rejected() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        assert!(chain.check_positions(&[0.0; 6]).is_err());
        let mut q = [0.0; 7];
        q[3] = f64::NAN;
        let error = chain.check_positions(&q).unwrap_err().to_string();
        assert!(error.contains("left_e1"), "{error}");
    }
}
