//! The bridge driving a robot that speaks only ROS1, as a real Baxter behind
//! `zenoh-bridge-ros1` does: the "robot" here reads `baxter_core_msgs/JointCommand` bodies
//! from the ROS1 key and answers with `sensor_msgs/JointState` bodies on the ROS1 joint-states
//! key — no JSON anywhere on the robot's side. The bridge executes a circle from those states,
//! splices a second one onto a moved sheet exactly as in its JSON commands, and stops when
//! the states cease.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use quill_bridge::command::{ros1_joint_command_key, ros1_joint_states_key};
use quill_bridge::sim::BAXTER_NEUTRAL;
use quill_bridge::{Bridge, BridgeConfig, Chain};
use quill_testkit::{circle, client_config, free_port, open, router_config};

/// `baxter_core_msgs/JointCommand` body → (mode, positions, names).
fn read_joint_command(b: &[u8]) -> (i32, Vec<f64>, Vec<String>) {
    let u32_at = |at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    let mode = i32::from_le_bytes(b[0..4].try_into().unwrap());
    let n = u32_at(4);
    let positions = (0..n)
        .map(|i| f64::from_le_bytes(b[8 + 8 * i..16 + 8 * i].try_into().unwrap()))
        .collect();
    let mut at = 8 + 8 * n;
    let count = u32_at(at);
    at += 4;
    let mut names = Vec::new();
    for _ in 0..count {
        let len = u32_at(at);
        names.push(String::from_utf8(b[at + 4..at + 4 + len].to_vec()).unwrap());
        at += 4 + len;
    }
    assert_eq!(at, b.len(), "trailing bytes in a JointCommand");
    (mode, positions, names)
}

/// A `sensor_msgs/JointState` body as Baxter publishes it (more joints than one arm).
fn joint_state_body(seq: u32, names: &[String], positions: &[f64]) -> Vec<u8> {
    let mut b = Vec::new();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap();
    b.extend_from_slice(&seq.to_le_bytes());
    b.extend_from_slice(&(now.as_secs() as u32).to_le_bytes());
    b.extend_from_slice(&now.subsec_nanos().to_le_bytes());
    b.extend_from_slice(&4u32.to_le_bytes());
    b.extend_from_slice(b"base");
    let mut all: Vec<String> = vec!["head_pan".into()];
    all.extend(names.iter().cloned());
    let mut values = vec![0.0];
    values.extend_from_slice(positions);
    b.extend_from_slice(&(all.len() as u32).to_le_bytes());
    for name in &all {
        b.extend_from_slice(&(name.len() as u32).to_le_bytes());
        b.extend_from_slice(name.as_bytes());
    }
    for array in [&values[..], &vec![0.0; values.len()][..], &[][..]] {
        b.extend_from_slice(&(array.len() as u32).to_le_bytes());
        for v in array {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_ros1_only_robot_is_driven_from_its_own_joint_states() {
    let port = free_port();
    let router = open(&router_config(port)).await;
    let config = BridgeConfig {
        zenoh_json5: Some(client_config(port)),
        ros1: quill_bridge::config::Ros1Output {
            enabled: true,
            namespace: "*".into(),
        },
        ..BridgeConfig::default()
    };
    let chain = Chain::baxter(quill_bridge::Arm::Left).unwrap();
    let names = chain.joint_names().to_vec();
    let keys = config.keys();

    // The ROS1 robot: holds the last commanded posture and reports it at 100 Hz.
    let robot = open(&client_config(port)).await;
    let posture = Arc::new(Mutex::new(BAXTER_NEUTRAL.to_vec()));
    let commands = Arc::new(Mutex::new(Vec::new()));
    let (sink, seen) = (Arc::clone(&posture), Arc::clone(&commands));
    let command_names = names.clone();
    let _commands_in = robot
        .declare_subscriber(ros1_joint_command_key("*", "left"))
        .callback(move |sample| {
            let (mode, positions, names) = read_joint_command(&sample.payload().to_bytes());
            // Only well-formed position commands for this arm move the robot.
            if mode == 1 && names == command_names {
                *sink.lock().unwrap() = positions.clone();
            }
            seen.lock().unwrap().push((mode, names, positions));
        })
        .await
        .unwrap();
    // zenoh-bridge-ros1 puts each ROS1 message on its own concrete key.
    let states_key =
        ros1_joint_states_key("zenoh_bridge").replace('*', "0123456789abcdef0123456789abcdef");
    let publishing = Arc::new(std::sync::atomic::AtomicBool::new(true));
    let (report, running) = (Arc::clone(&posture), Arc::clone(&publishing));
    let state_session = robot.clone();
    let state_names = names.clone();
    let states = tokio::spawn(async move {
        let mut seq = 0;
        while running.load(std::sync::atomic::Ordering::SeqCst) {
            let q = report.lock().unwrap().clone();
            state_session
                .put(&states_key, joint_state_body(seq, &state_names, &q))
                .await
                .unwrap();
            seq += 1;
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    });

    let bridge_session = open(&client_config(port)).await;
    let bridge = Bridge::start(config.clone(), bridge_session.clone())
        .await
        .unwrap();
    let client = open(&client_config(port)).await;
    let mut status = quill_testkit::Collector::subscribe(&client, &keys.status()).await;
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
    let received = commands.lock().unwrap().clone();
    assert!(
        received.len() > 150,
        "{} ROS1 joint commands reached the robot",
        received.len()
    );
    for (mode, command_names, positions) in &received {
        assert_eq!(*mode, 1, "position mode");
        assert_eq!(command_names, &names);
        assert_eq!(positions.len(), 7);
    }
    let moved = {
        let q = posture.lock().unwrap();
        q.iter()
            .zip(BAXTER_NEUTRAL)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    assert!(
        moved > 0.05,
        "the arm ended {moved} rad from neutral: it never moved"
    );

    // The sheet moved while it writes: the splice comes out in the ROS1 bytes command for
    // command as in the JSON ones.
    let mut json_commands =
        quill_testkit::Collector::subscribe(&client, &keys.joint_command()).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    commands.lock().unwrap().clear();
    let mut spliced = circle(401, 0.03, 4.0);
    spliced.rollout = "spliced".into();
    client
        .put(keys.trajectory(), serde_json::to_string(&spliced).unwrap())
        .await
        .unwrap();
    loop {
        let event = tokio::time::timeout(Duration::from_secs(20), status.rx.recv())
            .await
            .expect("the circle runs")
            .unwrap();
        assert!(event.value["state"] != "rejected", "{}", event.value);
        if event.value["state"] == "executing"
            && event.value["progress"].as_f64().unwrap_or_default() >= 0.4
        {
            break;
        }
    }
    let moved_sheet = quill_bridge::WritingPlane::default().moved([0.01, 0.005], 0.1);
    client
        .put(
            keys.plane(),
            serde_json::to_string(&moved_sheet.pose()).unwrap(),
        )
        .await
        .unwrap();
    let seen_states = status
        .until_state(&["done", "rejected", "stopped"], Duration::from_secs(30))
        .await;
    assert!(
        seen_states.iter().any(|v| v["state"] == "adjusted"),
        "{seen_states:?}"
    );
    assert_eq!(seen_states.last().unwrap()["state"], "done");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let json: Vec<Vec<f64>> = json_commands
        .values()
        .into_iter()
        .map(|c| serde_json::from_value(c["positions"].clone()).unwrap())
        .collect();
    let ros1: Vec<Vec<f64>> = commands
        .lock()
        .unwrap()
        .iter()
        .map(|(_, _, positions)| positions.clone())
        .collect();
    assert!(json.len() > 300, "{} JSON commands", json.len());
    assert_eq!(ros1.len(), json.len());
    assert!(ros1 == json, "the ROS1 commands differ from the JSON ones");
    // Back on the configured sheet for what follows.
    client
        .put(
            keys.plane(),
            serde_json::to_string(&quill_bridge::WritingPlane::default().pose()).unwrap(),
        )
        .await
        .unwrap();

    // The robot's states stop while it writes: the bridge stops rather than run blind.
    client
        .put(
            keys.trajectory(),
            serde_json::to_string(&{
                let mut long = circle(601, 0.03, 6.0);
                long.rollout = "long".into();
                long
            })
            .unwrap(),
        )
        .await
        .unwrap();
    status
        .until_state(&["executing"], Duration::from_secs(20))
        .await;
    publishing.store(false, std::sync::atomic::Ordering::SeqCst);
    states.await.unwrap();
    let seen_states = status
        .until_state(&["stopped", "done"], Duration::from_secs(10))
        .await;
    let last = seen_states.last().unwrap();
    assert_eq!(last["state"], "stopped", "{seen_states:?}");
    assert_eq!(last["trajectory"], "long");

    bridge.shutdown().await.unwrap();
    bridge_session.close().await.unwrap();
    client.close().await.unwrap();
    robot.close().await.unwrap();
    router.close().await.unwrap();
}
