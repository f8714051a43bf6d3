//! The bridge's tests, one binary with a module per area: the reference bytes of ROS1 and ROS 2
//! messages (`ros1_wire`, `ros2_wire`), forward kinematics against three tools' vectors
//! (`fk_vectors`), the safety properties of the planner (`safety_props`), its configuration,
//! and whole robots over ROS1 and ROS 2 on a Zenoh router on loopback.
#![allow(
    clippy::expect_used,
    clippy::needless_range_loop,
    clippy::unwrap_used,
    missing_docs
)]

mod bridge_config;
mod fk_vectors;
mod ros1_robot;
mod ros1_wire;
mod ros2_robot;
mod ros2_wire;
mod safety_props;
