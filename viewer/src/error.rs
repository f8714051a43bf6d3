//! The viewer's error type.

use thiserror::Error;

/// Something the viewer could not do.
#[derive(Debug, Error)]
pub enum ViewerError {
    /// Unusable input (skill, demos, joints).
    #[error("{0}")]
    Input(String),
    /// Rerun refused to log or encode.
    #[error("rerun: {0}")]
    Rerun(String),
    /// A figure could not be drawn or written.
    #[error("figure: {0}")]
    Figure(String),
    /// Zenoh failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

impl From<rerun::RecordingStreamError> for ViewerError {
    fn from(e: rerun::RecordingStreamError) -> Self {
        Self::Rerun(e.to_string())
    }
}

impl From<rerun::SerializationError> for ViewerError {
    fn from(e: rerun::SerializationError) -> Self {
        Self::Rerun(e.to_string())
    }
}

impl From<rerun::external::re_log_encoding::EncodeError> for ViewerError {
    fn from(e: rerun::external::re_log_encoding::EncodeError) -> Self {
        Self::Rerun(e.to_string())
    }
}
