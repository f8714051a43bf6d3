//! The ROS 2 side's bytes against an independent implementation: CDR from rosbags and REP 2016
//! type hashes from zenoh-ros2-sdk, both computed from the shipped `.msg` files by
//! `scripts/ros2-golden.py` into `tests/data/ros2/`.

use quill_bridge::ros2::messages::{Header, Stamp};
use quill_bridge::ros2::type_hash::{DEFINITIONS, type_hash};
use quill_bridge::ros2::{
    Float64MultiArrayMessage, JointStateMessage, JointTrajectoryMessage, JointTrajectoryPoint,
};

fn golden(name: &str) -> Vec<u8> {
    let text = std::fs::read_to_string(format!(
        "{}/tests/data/ros2/{name}.cdr.hex",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let text = text.trim();
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap())
        .collect()
}

/// `message`'s `bytes` are the golden ones of `name`, and `read` makes them `message` again.
fn assert_golden<M: PartialEq + std::fmt::Debug, E: std::fmt::Debug>(
    name: &str,
    message: &M,
    bytes: Vec<u8>,
    read: fn(&[u8]) -> Result<M, E>,
) {
    let golden = golden(name);
    assert_eq!(bytes, golden, "{name}");
    assert_eq!(&read(&golden).unwrap(), message, "{name}");
}

#[test]
fn joint_states_are_the_bytes_rosbags_writes() {
    let message = JointStateMessage {
        header: Header {
            stamp: Stamp {
                sec: 1_700_000_000,
                nanosec: 123_456_789,
            },
            frame_id: "base".into(),
        },
        name: vec!["head_pan".into(), "left_s0".into(), "left_s1".into()],
        position: vec![0.25, -0.5, 1.0],
        velocity: vec![],
        effort: vec![0.0, 1.5, -2.5],
    };
    assert_golden(
        "joint_state",
        &message,
        message.to_cdr(),
        JointStateMessage::from_cdr,
    );
}

#[test]
fn joint_trajectories_are_the_bytes_rosbags_writes() {
    let message = JointTrajectoryMessage {
        header: Header::default(),
        joint_names: vec!["left_s0".into(), "left_s1".into()],
        points: (0..3)
            .map(|k| JointTrajectoryPoint {
                positions: vec![0.1 * k as f64, -0.2 * k as f64],
                velocities: if k == 0 {
                    vec![0.0, 0.0]
                } else {
                    vec![0.5, -1.0]
                },
                accelerations: vec![],
                effort: vec![],
                time_from_start: Stamp {
                    sec: 0,
                    nanosec: 10_000_000 * (k + 1),
                },
            })
            .collect(),
    };
    assert_golden(
        "joint_trajectory",
        &message,
        message.to_cdr(),
        JointTrajectoryMessage::from_cdr,
    );
}

#[test]
fn position_arrays_are_the_bytes_rosbags_writes() {
    let message = Float64MultiArrayMessage {
        data: vec![0.5, -0.25, 3.0],
    };
    assert_golden(
        "float64_multi_array",
        &message,
        message.to_cdr(),
        Float64MultiArrayMessage::from_cdr,
    );
}

#[test]
fn type_hashes_are_the_ones_zenoh_ros2_sdk_computes() {
    let text = std::fs::read_to_string(format!(
        "{}/tests/data/ros2/type_hashes.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let expected: std::collections::BTreeMap<String, String> = serde_json::from_str(&text).unwrap();
    assert_eq!(expected.len(), DEFINITIONS.len());
    for definition in DEFINITIONS {
        assert_eq!(
            type_hash(definition.type_name).unwrap(),
            expected[definition.type_name],
            "{}",
            definition.type_name
        );
    }
    // The JointState hash ROS 2 Jazzy's own rosidl gives (as published by rmw_zenoh robots).
    assert_eq!(
        expected["sensor_msgs/msg/JointState"],
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    );
}

#[test]
fn every_truncation_of_a_message_is_an_error_not_a_panic() {
    type Parses = fn(&[u8]) -> bool;
    let parsers: [(&str, Parses); 3] = [
        ("joint_state", |b| JointStateMessage::from_cdr(b).is_ok()),
        ("joint_trajectory", |b| {
            JointTrajectoryMessage::from_cdr(b).is_ok()
        }),
        ("float64_multi_array", |b| {
            Float64MultiArrayMessage::from_cdr(b).is_ok()
        }),
    ];
    for (name, parses) in parsers {
        let bytes = golden(name);
        assert!(parses(&bytes));
        for cut in 0..bytes.len() {
            assert!(!parses(&bytes[..cut]), "{name} cut to {cut} bytes parsed");
        }
    }
}
