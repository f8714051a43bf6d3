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
    /// An arm name other than `left` or `right`.
    #[error("unknown arm {0:?}: expected \"left\" or \"right\"")]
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
