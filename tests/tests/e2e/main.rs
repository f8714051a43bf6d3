//! Quill's end-to-end tests, one binary (linked once) with a module per area: the whole loop
//! in one process on the rig (`rig`: a Zenoh router on loopback with the real server and the
//! bridge driving a simulated robot), the programs as separate processes, deployment
//! configurations, messages a user reads, the Panda, ROS 2 and teaching.
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

mod rig;

mod cross_process;
mod defaults;
mod deploy_configs;
mod messages;
mod moving_sheet;
mod panda_ik;
mod robot_outcomes;
mod ros2_arm;
mod teach_round_trip;
mod yong_on_baxter;
mod zenoh_bridge;
