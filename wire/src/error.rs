//! The one error of the contract: a payload that cannot be used, with the reason.

use thiserror::Error;

/// A payload (trajectory, joint trajectory, joint state, status) that cannot be used.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{0}")]
pub struct PayloadError(pub String);
