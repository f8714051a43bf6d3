//! The bridge against a robot that speaks only rmw_zenoh's wire format, written here from the
//! bridge's own message and graph types (the trajectory mode is tested against a third-party
//! client in `tests/tests/ros2_arm.rs`).
//!
//! - Streaming: the "robot" announces a forward position controller's subscription with an
//!   `@ros2_lv` token, moves to every `Float64MultiArray` it receives, and publishes its
//!   posture as CDR `JointState`s. The bridge streams a circle at the control rate and reports
//!   `done`; then, with nobody on the command topic, it refuses at once.
//! - A stop while a controller executes a trajectory: the controller's topic gets exactly the
//!   trajectory and one hold, both `JointTrajectory` messages, and the status one `stopped`.
#![allow(clippy::expect_used, clippy::unwrap_used)]

mod common;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::{Collector, circle, client_config, free_port, open, router_config};
use quill_bridge::config::{Ros2Mode, Ros2Output};
use quill_bridge::ros2::graph::{Endpoint, EntityKind, Node};
use quill_bridge::ros2::type_hash::{
    FLOAT64_MULTI_ARRAY, JOINT_STATE, JOINT_TRAJECTORY, type_hash,
};
use quill_bridge::ros2::{Float64MultiArrayMessage, JointStateMessage, JointTrajectoryMessage};
use quill_bridge::sim::BAXTER_NEUTRAL;
use quill_bridge::{Bridge, BridgeConfig, Chain};

fn config(port: u16) -> BridgeConfig {
    BridgeConfig {
        zenoh_json5: Some(client_config(port)),
        ros2: Ros2Output {
            enabled: true,
            mode: Ros2Mode::Stream,
            command_topic: "/forward_position_controller/commands".into(),
            ..Ros2Output::default()
        },
        ..BridgeConfig::default()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn positions_stream_to_a_forward_position_controller() {
    let port = free_port();
    let _router = open(&router_config(port)).await;
    let names = Chain::baxter(quill_bridge::Arm::Left)
        .unwrap()
        .joint_names()
        .to_vec();
    let robot = open(&client_config(port)).await;
    let node = Node {
        domain_id: 0,
        zid: robot.zid().to_string(),
        node_id: 0,
        namespace: "/".into(),
        name: "forward_position_controller".into(),
    };
    let commands_endpoint = Endpoint {
        kind: EntityKind::Subscriber,
        entity_id: 1,
        topic: "/forward_position_controller/commands".into(),
        type_name: FLOAT64_MULTI_ARRAY.into(),
        type_hash: type_hash(FLOAT64_MULTI_ARRAY).unwrap(),
    };
    let states_endpoint = Endpoint {
        kind: EntityKind::Publisher,
        entity_id: 2,
        topic: "/joint_states".into(),
        type_name: JOINT_STATE.into(),
        type_hash: type_hash(JOINT_STATE).unwrap(),
    };
    let _token = robot
        .liveliness()
        .declare_token(commands_endpoint.token(&node))
        .await
        .unwrap();
    let posture = Arc::new(Mutex::new(BAXTER_NEUTRAL.to_vec()));
    let received = Arc::new(Mutex::new(Vec::new()));
    let (sink, seen) = (Arc::clone(&posture), Arc::clone(&received));
    let _commands = robot
        .declare_subscriber(commands_endpoint.key(&node))
        .callback(move |sample| {
            let message = Float64MultiArrayMessage::from_cdr(&sample.payload().to_bytes()).unwrap();
            assert!(
                sample.attachment().is_some(),
                "rmw_zenoh samples carry an attachment"
            );
            *sink.lock().unwrap() = message.data.clone();
            seen.lock().unwrap().push(message.data);
        })
        .await
        .unwrap();
    let (report, state_names, state_session) = (Arc::clone(&posture), names.clone(), robot.clone());
    let states_key = states_endpoint.key(&node);
    let states = tokio::spawn(async move {
        loop {
            let message = JointStateMessage {
                name: state_names.clone(),
                position: report.lock().unwrap().clone(),
                ..JointStateMessage::default()
            };
            state_session
                .put(&states_key, message.to_cdr())
                .await
                .unwrap();
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    });

    let config = config(port);
    let bridge = Bridge::start(config.clone(), open(&client_config(port)).await)
        .await
        .unwrap();
    let client = open(&client_config(port)).await;
    let keys = config.keys();
    let mut status = Collector::subscribe(&client, &keys.status()).await;
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let body = serde_json::to_string(&circle(201, 0.03, 2.0)).unwrap();
    client.put(keys.trajectory(), body).await.unwrap();
    let seen_states = status
        .until_state(&["done", "rejected", "stopped"], Duration::from_secs(30))
        .await;
    assert_eq!(
        seen_states.last().unwrap()["state"],
        "done",
        "{seen_states:?}"
    );
    let commands = received.lock().unwrap().clone();
    assert!(commands.len() > 200, "{} position commands", commands.len());
    let limits = Chain::baxter(quill_bridge::Arm::Left)
        .unwrap()
        .limits()
        .to_vec();
    for command in &commands {
        assert_eq!(command.len(), 7);
        for (q, limit) in command.iter().zip(&limits) {
            assert!((limit.lower..=limit.upper).contains(q));
        }
    }

    // Nobody on the command topic any more: refused at once, nothing streamed.
    drop(_token);
    tokio::time::sleep(Duration::from_millis(500)).await;
    let before = received.lock().unwrap().len();
    let body = serde_json::to_string(&circle(101, 0.02, 1.0)).unwrap();
    client.put(keys.trajectory(), body).await.unwrap();
    let seen_states = status
        .until_state(&["done", "rejected", "stopped"], Duration::from_secs(30))
        .await;
    let last = seen_states.last().unwrap();
    assert_eq!(last["state"], "rejected", "{seen_states:?}");
    assert!(
        last["reason"]
            .as_str()
            .unwrap()
            .contains("nobody subscribes to /forward_position_controller/commands"),
        "{last}"
    );
    assert_eq!(received.lock().unwrap().len(), before);
    states.abort();
    bridge.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stop_while_a_controller_executes_sends_one_hold_and_nothing_else() {
    let port = free_port();
    let _router = open(&router_config(port)).await;
    let names = Chain::baxter(quill_bridge::Arm::Left)
        .unwrap()
        .joint_names()
        .to_vec();
    let robot = open(&client_config(port)).await;
    let node = Node {
        domain_id: 0,
        zid: robot.zid().to_string(),
        node_id: 0,
        namespace: "/".into(),
        name: "joint_trajectory_controller".into(),
    };
    let controller = Endpoint {
        kind: EntityKind::Subscriber,
        entity_id: 1,
        topic: "/joint_trajectory_controller/joint_trajectory".into(),
        type_name: JOINT_TRAJECTORY.into(),
        type_hash: type_hash(JOINT_TRAJECTORY).unwrap(),
    };
    let _token = robot
        .liveliness()
        .declare_token(controller.token(&node))
        .await
        .unwrap();
    // Everything on the controller's key, raw: whatever the bridge puts there must decode.
    let received = Arc::new(Mutex::new(Vec::new()));
    let seen = Arc::clone(&received);
    let _controller = robot
        .declare_subscriber(controller.any_hash_key(0))
        .callback(move |sample| {
            seen.lock()
                .unwrap()
                .push(sample.payload().to_bytes().to_vec())
        })
        .await
        .unwrap();
    // A robot that never moves: the bridge follows, the stop comes before the end.
    let state_session = robot.clone();
    let states_key = format!(
        "0/joint_states/sensor_msgs::msg::dds_::JointState_/{}",
        type_hash(JOINT_STATE).unwrap()
    );
    let state_names = names.clone();
    let states = tokio::spawn(async move {
        loop {
            let message = JointStateMessage {
                name: state_names.clone(),
                position: BAXTER_NEUTRAL.to_vec(),
                ..JointStateMessage::default()
            };
            state_session
                .put(&states_key, message.to_cdr())
                .await
                .unwrap();
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    });
    let config = BridgeConfig {
        zenoh_json5: Some(client_config(port)),
        ros2: Ros2Output {
            enabled: true,
            ..Ros2Output::default()
        },
        ..BridgeConfig::default()
    };
    let bridge = Bridge::start(config.clone(), open(&client_config(port)).await)
        .await
        .unwrap();
    let client = open(&client_config(port)).await;
    let keys = config.keys();
    let mut status = Collector::subscribe(&client, &keys.status()).await;
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let body = serde_json::to_string(&circle(201, 0.03, 2.0)).unwrap();
    client.put(keys.trajectory(), body).await.unwrap();
    let seen_states = status
        .until_state(&["executing", "rejected"], Duration::from_secs(30))
        .await;
    assert_eq!(
        seen_states.last().unwrap()["state"],
        "executing",
        "{seen_states:?}"
    );
    client.put(keys.stop(), "").await.unwrap();
    let seen_states = status
        .until_state(&["stopped", "done", "rejected"], Duration::from_secs(10))
        .await;
    let last = seen_states.last().unwrap();
    assert_eq!(last["state"], "stopped", "{seen_states:?}");
    assert_eq!(last["reason"], "stop requested");
    assert_eq!(last["trajectory"], "circle-201");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let later: Vec<_> = status.values();
    assert!(
        later.iter().all(|s| s["state"] != "stopped"),
        "one stopped event only: {later:?}"
    );
    let messages: Vec<JointTrajectoryMessage> = received
        .lock()
        .unwrap()
        .iter()
        .map(|bytes| JointTrajectoryMessage::from_cdr(bytes).unwrap())
        .collect();
    assert_eq!(messages.len(), 2, "the trajectory and the hold");
    assert!(messages[0].points.len() > 100);
    assert_eq!(messages[1].points.len(), 1);
    assert_eq!(messages[1].points[0].positions, BAXTER_NEUTRAL.to_vec());
    assert_eq!(messages[1].joint_names, names);
    states.abort();
    bridge.shutdown().await.unwrap();
}
