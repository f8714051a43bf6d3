//! Error types of the bridge library, one enum per concern.

use thiserror::Error;

/// A robot model could not be built or a joint vector does not fit it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// The URDF text could not be read.
    #[error("URDF: {0}")]
    Urdf(String),
    /// No link of this name in the URDF.
    #[error("the URDF has no link named {0:?}")]
    UnknownLink(String),
    /// No joint path from base to tip.
    #[error("no serial chain of moving joints from {base:?} to {tip:?}")]
    NotConnected {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A joint that cannot be used.
    #[error("joint {0}: {1}")]
    BadJoint(String, String),
    /// An arm name other than the shipped ones.
    #[error(
        "unknown arm {0:?}: expected \"left\" or \"right\" (Baxter) or \"panda\" (Franka Emika Panda); for another arm give --urdf with --base and --tip"
    )]
    UnknownArm(String),
    /// A joint vector of the wrong length.
    #[error("expected {expected} joint positions, got {got}")]
    WrongLength {
        /// Joints of the chain.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A joint value that is NaN or infinite.
    #[error("joint {joint}: position {value} is not finite")]
    NotFinite {
        /// Joint name.
        joint: String,
        /// The value.
        value: f64,
    },
}

/// Inverse kinematics failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IkError {
    /// The seed posture does not fit the chain.
    #[error("IK seed: {0}")]
    Seed(ModelError),
    /// The target pose is unusable.
    #[error("IK target: {0}")]
    Target(String),
    /// Solver settings that cannot work.
    #[error("IK settings: {0}")]
    Settings(String),
    /// No solution within the tolerances and the time budget.
    #[error(
        "no IK solution within tolerance: best position error {position_error_m:.3e} m, rotation error {rotation_error_rad:.3e} rad after {iterations} iterations"
    )]
    NotFound {
        /// Best position error reached, m.
        position_error_m: f64,
        /// Best orientation error reached, rad.
        rotation_error_rad: f64,
        /// Iterations spent.
        iterations: usize,
    },
}

/// A writing-plane configuration that cannot be used.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("writing plane: {0}")]
pub struct PlaneError(pub String);

/// A payload that cannot be used (the wire contract's error).
pub use quill_wire::PayloadError;

/// Why a trajectory was rejected before anything moved; the text goes out on the bridge's
/// status key.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Rejection {
    /// The payload or the robot state is unusable.
    #[error("bad input: {0}")]
    Payload(String),
    /// Planner settings that cannot work.
    #[error("settings: {0}")]
    Settings(String),
    /// Some points cannot be reached.
    #[error(
        "{count} of {points} points unreachable; the first is point {first_index} at paper ({:.4}, {:.4}) m, {:.4} m above the paper: {detail}",
        first_point_m[0], first_point_m[1], first_point_m[2]
    )]
    Unreachable {
        /// Unreachable points.
        count: usize,
        /// All points (approach and retreat included).
        points: usize,
        /// Index of the first unreachable point.
        first_index: usize,
        /// Paper x, y and height of the first unreachable point, m.
        first_point_m: [f64; 3],
        /// The IK error.
        detail: String,
    },
    /// Two consecutive solutions are too far apart.
    #[error("joint {joint} jumps {step_rad:.3} rad between points {from_index} and {} (limit {limit_rad} rad)", from_index + 1)]
    Jump {
        /// The joint.
        joint: String,
        /// Index of the first of the two points.
        from_index: usize,
        /// The jump, rad.
        step_rad: f64,
        /// The limit, rad.
        limit_rad: f64,
    },
    /// Too fast for the velocity or acceleration limits.
    #[error(
        "too fast: needs {required_slowdown:.2}× more time (at most {max_slowdown}× allowed); peak velocity {velocity_fraction:.2}× and acceleration {acceleration_fraction:.2}× the allowed"
    )]
    TooFast {
        /// Factor by which the time would have to stretch.
        required_slowdown: f64,
        /// The largest factor allowed.
        max_slowdown: f64,
        /// Peak velocity over the allowed velocity.
        velocity_fraction: f64,
        /// Peak acceleration over the allowed acceleration.
        acceleration_fraction: f64,
    },
    /// A planned position outside a joint limit.
    #[error(
        "joint {joint} at command {index} would be {value_rad:.4} rad, outside [{lower_rad}, {upper_rad}]"
    )]
    JointLimit {
        /// The joint.
        joint: String,
        /// Command index.
        index: usize,
        /// The value.
        value_rad: f64,
        /// Lower limit.
        lower_rad: f64,
        /// Upper limit.
        upper_rad: f64,
    },
    /// The bridge is busy with another trajectory.
    #[error("busy: trajectory {0} is executing")]
    Busy(String),
    /// No joint state from the robot yet, or a stale one.
    #[error("robot state: {0}")]
    NoState(String),
    /// Nothing on the robot's side takes the trajectory (no ROS 2 controller subscribes).
    #[error("controller: {0}")]
    NoController(String),
    /// A part of a writing that cannot be written: it came alone, late or twice, or it (or
    /// another part of its writing) failed a check.
    #[error("writing: {0}")]
    Writing(String),
    /// The rest of the running plan cannot be replaced now (the plan has not reached the
    /// paper, or ends before the switch, or the switch came too late).
    #[error("adjust: {0}")]
    Adjust(String),
}

/// The bridge (or simulator, or teacher) could not run.
#[derive(Debug, Error)]
pub enum BridgeError {
    /// A configuration that cannot work.
    #[error("configuration: {0}")]
    Config(String),
    /// Zenoh failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// Teaching failed.
    #[error("teach: {0}")]
    Teach(String),
}

impl BridgeError {
    /// Wraps any Zenoh error.
    pub fn zenoh(error: impl std::fmt::Display) -> Self {
        Self::Zenoh(quill_process::without_source_locations(&error.to_string()))
    }
}

/// `value` as a message shows it: plainly between 1e-4 and 1e9, in exponent form beyond, so
/// that an absurd setting reads `1e300`, not three hundred digits.
pub(crate) fn readable(value: f64) -> String {
    let size = value.abs();
    if size == 0.0 || !size.is_finite() || (1e-4..1e9).contains(&size) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

#[cfg(test)]
mod readable_tests {
    #[test]
    fn absurd_numbers_read_in_exponent_form_and_ordinary_ones_plainly() {
        use super::readable;
        assert_eq!(readable(1e300), "1e300");
        assert_eq!(readable(-1e-300), "-1e-300");
        assert_eq!(readable(0.005), "0.005");
        assert_eq!(readable(1e9), "1e9");
        assert_eq!(readable(123456.5), "123456.5");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(f64::NAN), "NaN");
    }
}
