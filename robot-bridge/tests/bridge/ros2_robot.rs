//! The bridge against a robot that speaks only rmw_zenoh's wire format, written here from the
//! bridge's own message and graph types (the trajectory mode is tested against a third-party
//! client in `tests/tests/e2e/ros2_arm.rs`).
//!
//! - Streaming: the "robot" announces a forward position controller's subscription with an
//!   `@ros2_lv` token, moves to every `Float64MultiArray` it receives, and publishes its
//!   posture as CDR `JointState`s. The bridge streams a circle at the control rate and reports
//!   `done`; then, with nobody on the command topic, it refuses at once.
//! - A stop while a controller executes a trajectory: the controller's topic gets exactly the
//!   trajectory and one hold, both `JointTrajectory` messages, and the status one `stopped`.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use quill_bridge::config::{Ros2Mode, Ros2Output};
use quill_bridge::ros2::graph::{Endpoint, EntityKind, Node};
use quill_bridge::ros2::type_hash::{
    FLOAT64_MULTI_ARRAY, JOINT_STATE, JOINT_TRAJECTORY, type_hash,
};
use quill_bridge::ros2::{Float64MultiArrayMessage, JointStateMessage, JointTrajectoryMessage};
use quill_bridge::sim::BAXTER_NEUTRAL;
use quill_bridge::{Bridge, BridgeConfig, Chain, Keys};
use quill_testkit::{Collector, circle, client_config, free_port, open, router_config};

/// A ROS 2 robot on one session: its controller `node` subscribed to `topic` (announced by a
/// liveliness token), joint states published from `posture` at 100 Hz, and every sample the
/// controller's key received.
struct Robot {
    session: zenoh::Session,
    token: Option<zenoh::liveliness::LivelinessToken>,
    received: Arc<Mutex<Vec<Vec<u8>>>>,
    posture: Arc<Mutex<Vec<f64>>>,
    states: tokio::task::JoinHandle<()>,
    _controller: zenoh::pubsub::Subscriber<()>,
}

impl Robot {
    /// `moves`: the robot takes every `Float64MultiArray` as its new posture.
    async fn start(port: u16, node_name: &str, topic: &str, type_name: &str, moves: bool) -> Robot {
        let names = Chain::baxter(quill_bridge::Arm::Left)
            .unwrap()
            .joint_names()
            .to_vec();
        let session = open(&client_config(port)).await;
        let node = Node {
            domain_id: 0,
            zid: session.zid().to_string(),
            node_id: 0,
            namespace: "/".into(),
            name: node_name.into(),
        };
        let controller = Endpoint {
            kind: EntityKind::Subscriber,
            entity_id: 1,
            topic: topic.into(),
            type_name: type_name.into(),
            type_hash: type_hash(type_name).unwrap(),
        };
        let token = session
            .liveliness()
            .declare_token(controller.token(&node))
            .await
            .unwrap();
        let posture = Arc::new(Mutex::new(BAXTER_NEUTRAL.to_vec()));
        let received = Arc::new(Mutex::new(Vec::new()));
        let (sink, seen) = (Arc::clone(&posture), Arc::clone(&received));
        // Everything on the controller's key, raw: whatever the bridge puts there must decode.
        let subscriber = session
            .declare_subscriber(controller.any_hash_key(0))
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes().to_vec();
                assert!(
                    sample.attachment().is_some(),
                    "rmw_zenoh samples carry an attachment"
                );
                if moves {
                    *sink.lock().unwrap() =
                        Float64MultiArrayMessage::from_cdr(&bytes).unwrap().data;
                }
                seen.lock().unwrap().push(bytes);
            })
            .await
            .unwrap();
        let states_key = Endpoint {
            kind: EntityKind::Publisher,
            entity_id: 2,
            topic: "/joint_states".into(),
            type_name: JOINT_STATE.into(),
            type_hash: type_hash(JOINT_STATE).unwrap(),
        }
        .key(&node);
        let (report, state_session) = (Arc::clone(&posture), session.clone());
        let states = tokio::spawn(async move {
            loop {
                let message = JointStateMessage {
                    name: names.clone(),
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
        Robot {
            session,
            token: Some(token),
            received,
            posture,
            states,
            _controller: subscriber,
        }
    }

    fn received(&self) -> Vec<Vec<u8>> {
        self.received.lock().unwrap().clone()
    }
}

/// A bridge with `ros2` on the router at `port`, and a client collecting its status events,
/// both settled.
async fn bridge(port: u16, ros2: Ros2Output) -> (Bridge, zenoh::Session, Keys, Collector) {
    let config = BridgeConfig {
        zenoh_json5: Some(client_config(port)),
        ros2: Ros2Output {
            enabled: true,
            ..ros2
        },
        ..BridgeConfig::default()
    };
    let bridge = Bridge::start(config.clone(), open(&client_config(port)).await)
        .await
        .unwrap();
    let client = open(&client_config(port)).await;
    let keys = config.keys();
    let status = Collector::subscribe(&client, &keys.status()).await;
    tokio::time::sleep(Duration::from_millis(1200)).await;
    (bridge, client, keys, status)
}

/// The states in which the bridge is done with a trajectory.
const ENDED: &[&str] = &["done", "rejected", "stopped"];

/// Sends a circle of `samples` and waits for one of `states`.
async fn send_circle(
    client: &zenoh::Session,
    keys: &Keys,
    status: &mut Collector,
    samples: usize,
    states: &[&str],
) -> serde_json::Value {
    let body = serde_json::to_string(&circle(samples, 0.03, samples as f64 / 100.0)).unwrap();
    client.put(keys.trajectory(), body).await.unwrap();
    let seen = status.until_state(states, Duration::from_secs(30)).await;
    seen.last().cloned().unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn positions_stream_to_a_forward_position_controller() {
    let port = free_port();
    let _router = open(&router_config(port)).await;
    let topic = "/forward_position_controller/commands";
    let mut robot = Robot::start(
        port,
        "forward_position_controller",
        topic,
        FLOAT64_MULTI_ARRAY,
        true,
    )
    .await;
    let ros2 = Ros2Output {
        mode: Ros2Mode::Stream,
        command_topic: topic.into(),
        ..Ros2Output::default()
    };
    let (bridge, client, keys, mut status) = bridge(port, ros2).await;
    let last = send_circle(&client, &keys, &mut status, 201, ENDED).await;
    assert_eq!(last["state"], "done", "{last}");
    let commands = robot.received();
    assert!(commands.len() > 200, "{} position commands", commands.len());
    let limits = Chain::baxter(quill_bridge::Arm::Left)
        .unwrap()
        .limits()
        .to_vec();
    for command in &commands {
        let positions = Float64MultiArrayMessage::from_cdr(command).unwrap().data;
        assert_eq!(positions.len(), 7);
        for (q, limit) in positions.iter().zip(&limits) {
            assert!((limit.lower..=limit.upper).contains(q));
        }
    }
    assert_ne!(
        *robot.posture.lock().unwrap(),
        BAXTER_NEUTRAL.to_vec(),
        "the robot moved"
    );

    // Nobody on the command topic any more: refused at once, nothing streamed.
    drop(robot.token.take());
    tokio::time::sleep(Duration::from_millis(500)).await;
    let before = robot.received().len();
    let last = send_circle(&client, &keys, &mut status, 101, ENDED).await;
    assert_eq!(last["state"], "rejected", "{last}");
    assert!(
        last["reason"]
            .as_str()
            .unwrap()
            .contains("nobody subscribes to /forward_position_controller/commands"),
        "{last}"
    );
    assert_eq!(robot.received().len(), before);
    robot.states.abort();
    bridge.shutdown().await.unwrap();
    robot.session.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stop_while_a_controller_executes_sends_one_hold_and_nothing_else() {
    let port = free_port();
    let _router = open(&router_config(port)).await;
    // A robot that never moves: the bridge follows, and the stop comes before the end.
    let topic = "/joint_trajectory_controller/joint_trajectory";
    let robot = Robot::start(
        port,
        "joint_trajectory_controller",
        topic,
        JOINT_TRAJECTORY,
        false,
    )
    .await;
    let (bridge, client, keys, mut status) = bridge(port, Ros2Output::default()).await;
    let last = send_circle(&client, &keys, &mut status, 201, &["executing", "rejected"]).await;
    assert_eq!(last["state"], "executing", "{last}");
    client.put(keys.stop(), "").await.unwrap();
    let seen = status
        .until_state(&["stopped", "done", "rejected"], Duration::from_secs(10))
        .await;
    let last = seen.last().unwrap();
    assert_eq!(last["state"], "stopped", "{seen:?}");
    assert_eq!(last["reason"], "stop requested");
    assert_eq!(last["trajectory"], "circle-201");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let later: Vec<_> = status.values();
    assert!(
        later.iter().all(|s| s["state"] != "stopped"),
        "one stopped event only: {later:?}"
    );
    let messages: Vec<JointTrajectoryMessage> = robot
        .received()
        .iter()
        .map(|bytes| JointTrajectoryMessage::from_cdr(bytes).unwrap())
        .collect();
    assert_eq!(messages.len(), 2, "the trajectory and the hold");
    assert!(messages[0].points.len() > 100);
    assert_eq!(messages[1].points.len(), 1);
    assert_eq!(messages[1].points[0].positions, BAXTER_NEUTRAL.to_vec());
    let names = Chain::baxter(quill_bridge::Arm::Left).unwrap();
    assert_eq!(messages[1].joint_names, names.joint_names());
    robot.states.abort();
    bridge.shutdown().await.unwrap();
}
