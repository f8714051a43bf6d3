//! The bridge tests' shared parts, from `quill_testkit`: the rig (a Zenoh router on a free
//! loopback port, a test client, and a bridge driving a simulated Baxter on one shared
//! session), the test circle and path distances.
#![allow(dead_code, unused_imports)]

pub use quill_testkit::rig::{Rig, distance_to_path};
pub use quill_testkit::{
    Collector, Received, circle, client_config, free_port, open, router_config,
};
