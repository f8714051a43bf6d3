//! Baxter's `sensor_msgs/JointState` in ROS1 bytes, as `zenoh-bridge-ros1` carries them: any
//! bytes either read into a state whose arrays fit in the message, or give a clear error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use quill_bridge::command::JointState;

fuzz_target!(|data: &[u8]| {
    match JointState::from_ros1(data) {
        Ok(state) => {
            // Every name and number came out of the message: none can be invented.
            let floats = state.positions.len() + state.velocities.len();
            assert!(floats * 8 + state.names.len() * 4 <= data.len());
            assert!(state.stamp.is_finite());
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
