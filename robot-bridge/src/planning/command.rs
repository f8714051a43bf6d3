//! What goes to the robot and comes back: joint commands and joint states, defined in the
//! wire contract (`quill_wire::joints`, with their ROS1 bytes), and the bridge's clock.

pub use quill_wire::joints::*;

/// Seconds since the Unix epoch, for stamps.
pub fn now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}
