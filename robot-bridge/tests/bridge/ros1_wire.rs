//! The ROS1 bytes of the sample `baxter_core_msgs/JointCommand` equal the reference exactly
//! (tests/data/baxter_jointcommand_wire.json, cross-checked there with rosbags).

use quill_bridge::command::{JOINT_COMMAND_MD5, JointCommand, ros1_joint_command_key};

#[test]
fn sample_command_serializes_to_the_reference_bytes() {
    let reference = quill_testkit::json_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/baxter_jointcommand_wire.json"
    ));
    let message = &reference["message"];
    let command = JointCommand {
        seq: 0,
        names: serde_json::from_value(message["names"].clone()).unwrap(),
        positions: serde_json::from_value(message["command"].clone()).unwrap(),
        velocities: vec![0.0; 7],
        mode: message["mode"].as_i64().unwrap() as i32,
    };
    let bytes = command.to_ros1();
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(hex, reference["ros1"]["body_hex"].as_str().unwrap());
    assert_eq!(
        bytes.len() as u64,
        reference["ros1"]["body_len"].as_u64().unwrap()
    );
    assert_eq!(
        JOINT_COMMAND_MD5,
        reference["ros1"]["md5sum"].as_str().unwrap()
    );
    assert_eq!(
        ros1_joint_command_key("*", "left"),
        reference["zenoh_plugin_ros1_key"]["left_joint_command"]
            .as_str()
            .unwrap()
    );
    assert_eq!(
        ros1_joint_command_key("*", "right"),
        reference["zenoh_plugin_ros1_key"]["right_joint_command"]
            .as_str()
            .unwrap()
    );
}
