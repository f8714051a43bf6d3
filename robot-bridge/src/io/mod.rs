//! The bridge's top layer, I/O: the Zenoh runtime, ROS 2 over rmw_zenoh, the simulated arm,
//! teaching, the watch for a server, and the configuration that wires them together. It
//! may import planning and geometry; nothing below imports it.

pub mod config;
pub mod ros2;
pub mod runtime;
pub mod server_watch;
pub mod sim;
pub(crate) mod stoppable;
pub mod teach;
pub(crate) mod writing;
