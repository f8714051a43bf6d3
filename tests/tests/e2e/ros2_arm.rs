//! The bridge driving a ROS 2 arm over rmw_zenoh's wire format, against a third-party ROS 2
//! client: `tests/ros2/fake_arm.py` is built on zenoh-ros2-sdk (pure Python over
//! eclipse-zenoh, with rosbags' CDR and its own type hashes from the shipped `.msg` files).
//! It publishes `/joint_states` for Baxter's left arm and executes every `JointTrajectory`
//! it receives on `/joint_trajectory_controller/joint_trajectory` by replaying its positions.
//!
//! The learned 永 rollout goes from the server over the router to the bridge, and on to the
//! fake arm as one trajectory; the status reaches `done` from the arm's own joint states. The
//! trajectory is checked independently: joint names, ≥ 100 points in increasing time, the
//! URDF's limits, and the hand path through the `k` crate's forward kinematics against that
//! of `quill-bridge ik` on the same rollout. Then the failures: states that stop (the bridge
//! stops and holds), a joint missing from the states (refused by name), and a controller
//! nobody runs (refused, not hung).
//!
//! The SDK's Python is named by `QUILL_ROS2_PYTHON` (`.ci/run` installs it); without it,
//! outside CI, these tests say so and return.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::rig::Rig;
use quill_bridge::config::Ros2Output;
use quill_bridge::{Bridge, BridgeConfig, Chain};
use quill_testkit::process::{Child, binary};
use quill_testkit::{
    Collector, TempDir, circle, client_config, open, run_to_success, workspace_root,
};

fn sdk_python() -> Option<PathBuf> {
    quill_testkit::python_from_env(
        "QUILL_ROS2_PYTHON",
        "zenoh-ros2-sdk's Python",
        "the ROS 2 arm tests do not run",
    )
}

/// Where the fake arm starts: away from Baxter's neutral posture, which `quill-bridge ik`
/// plans from, so that the bridge's plan (from the arm's joint states) and the offline one
/// differ in their move to the paper and in their IK warm starts, and only the pen-down
/// path must agree.
const START: [f64; 7] = [0.15, -0.45, -0.1, 0.85, 0.1, 1.1, -0.2];

/// The fake arm on the router at `port`, ready (its tokens and subscriber declared).
fn fake_arm(python: &Path, port: u16, dir: &TempDir, extra: &[&str]) -> (Child, PathBuf) {
    let chain = Chain::baxter(quill_bridge::Arm::Left).unwrap();
    let root = workspace_root();
    let out = dir.join("received.jsonl");
    let ready = dir.join("ready");
    let script = root.join("tests/ros2/fake_arm.py");
    let msgs = root.join("robot-bridge/ros2/msg");
    let router = format!("127.0.0.1:{port}");
    let joints = chain.joint_names().join(",");
    let positions = START
        .iter()
        .map(|q| q.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let mut args = vec![
        script.to_str().unwrap(),
        "--router",
        &router,
        "--msgs",
        msgs.to_str().unwrap(),
        "--joints",
        &joints,
        "--positions",
        &positions,
        "--out",
        out.to_str().unwrap(),
        "--ready",
        ready.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let mut child = Child::spawn_path(python, "fake_arm", &args, &dir.0);
    let started = Instant::now();
    while !ready.exists() {
        assert!(
            child.exited().is_none(),
            "the fake arm exited: {}",
            child.log()
        );
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the fake arm did not start: {}",
            child.log()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    (child, out)
}

/// The trajectories the fake arm received so far.
fn received(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out)
        .unwrap_or_default()
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect()
}

fn ros2_bridge_config(port: u16) -> BridgeConfig {
    BridgeConfig {
        zenoh_json5: Some(client_config(port)),
        ros2: Ros2Output {
            enabled: true,
            ..Ros2Output::default()
        },
        ..BridgeConfig::default()
    }
}

/// Every `@ros2_lv` liveliness token the router knows.
async fn graph(session: &zenoh::Session) -> Vec<String> {
    let replies = session
        .liveliness()
        .get("@ros2_lv/**")
        .timeout(Duration::from_secs(2))
        .await
        .unwrap();
    let mut tokens = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            tokens.push(sample.key_expr().to_string());
        }
    }
    tokens
}

/// The hand's position at each posture, through the `k` crate's forward kinematics of the
/// shipped URDF (independent of the bridge's own kinematics).
fn hand_path(names: &[String], positions: &[Vec<f64>]) -> Vec<[f64; 3]> {
    let urdf = workspace_root().join("robot-bridge/robots/baxter.urdf");
    let chain = k::Chain::<f64>::from_urdf_file(&urdf).unwrap();
    let hand = chain.find("left_hand").unwrap();
    let arm = k::SerialChain::from_end(hand);
    let movable: Vec<String> = arm
        .iter_joints()
        .filter(|j| j.is_movable())
        .map(|j| j.name.clone())
        .collect();
    positions
        .iter()
        .map(|q| {
            let values: Vec<f64> = movable
                .iter()
                .map(|m| names.iter().position(|n| n == m).map_or(0.0, |i| q[i]))
                .collect();
            arm.set_joint_positions(&values).unwrap();
            let t = arm.end_transform().translation.vector;
            [t.x, t.y, t.z]
        })
        .collect()
}

fn distance_to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ap = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let length2 = ab.iter().map(|x| x * x).sum::<f64>();
    let s = if length2 > 0.0 {
        (ab.iter().zip(&ap).map(|(x, y)| x * y).sum::<f64>() / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (0..3)
        .map(|i| (ap[i] - s * ab[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_learned_yong_rollout_reaches_a_ros2_arm_as_one_joint_trajectory() {
    let Some(python) = sdk_python() else { return };
    let world = Rig::start(false).await;
    let dir = TempDir::new("ros2-arm");
    let (mut arm, out) = fake_arm(&python, world.port, &dir, &[]);
    let config = ros2_bridge_config(world.port);
    let session = open(&client_config(world.port)).await;
    let bridge = Bridge::start(config.clone(), session.clone())
        .await
        .unwrap();
    let keys = config.keys();
    let mut status = Collector::subscribe(&world.client, &keys.status()).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;

    // The bridge is a node of the robot's ROS graph, with its publisher and subscriber.
    let tokens = graph(&world.client).await;
    let zid = session.zid().to_string();
    let node = tokens
        .iter()
        .find(|t| t.contains("/NN/") && t.contains(&zid))
        .unwrap_or_else(|| panic!("no node token of the bridge among {tokens:#?}"));
    assert!(node.ends_with("/quill_bridge"), "{node}");
    assert!(
        tokens.iter().any(|t| t.contains(&zid)
            && t.contains("/MP/")
            && t.contains("%joint_trajectory_controller%joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/RIHS01_")),
        "{tokens:#?}"
    );
    assert!(
        tokens.iter().any(|t| t.contains(&zid)
            && t.contains("/MS/")
            && t.contains("%joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13ee3a3")),
        "{tokens:#?}"
    );

    let skill = world.api().learned_yong().await;
    let sent = Instant::now();
    let (rollout, seen) = world
        .api()
        .roll_out_done(&skill, "baxter-left", &mut status)
        .await;
    assert!(seen.iter().any(|s| s["state"] == "executing"), "{seen:?}");

    let trajectories = received(&out);
    assert_eq!(trajectories.len(), 1, "one trajectory, no hold");
    let trajectory = &trajectories[0];
    let received_after = trajectory["received_at"].as_f64().unwrap()
        - (std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64()
            - sent.elapsed().as_secs_f64());
    assert!(
        received_after < 30.0,
        "received {received_after} s after the rollout"
    );
    eprintln!("received {received_after:.2} s after the rollout request");

    // Names, points, time.
    let chain = Chain::baxter(quill_bridge::Arm::Left).unwrap();
    let names: Vec<String> = serde_json::from_value(trajectory["joint_names"].clone()).unwrap();
    assert_eq!(names, chain.joint_names());
    assert!(names.iter().all(|n| n.starts_with("left_")) && names.len() == 7);
    let t: Vec<f64> = serde_json::from_value(trajectory["t"].clone()).unwrap();
    let positions: Vec<Vec<f64>> = serde_json::from_value(trajectory["positions"].clone()).unwrap();
    assert!(t.len() >= 100, "{} points", t.len());
    assert!(t.windows(2).all(|w| w[1] > w[0]), "time increases strictly");
    // The URDF's limits, position and velocity, between consecutive points.
    let limits = chain.limits();
    for (k, q) in positions.iter().enumerate() {
        assert_eq!(q.len(), 7);
        for (j, (value, limit)) in q.iter().zip(limits).enumerate() {
            assert!(
                (limit.lower..=limit.upper).contains(value),
                "point {k}: {} = {value} outside [{}, {}]",
                names[j],
                limit.lower,
                limit.upper
            );
            if k > 0 {
                let speed = (value - positions[k - 1][j]).abs() / (t[k] - t[k - 1]);
                assert!(
                    speed <= limit.velocity,
                    "point {k}: {} at {speed} rad/s (limit {})",
                    names[j],
                    limit.velocity
                );
            }
        }
    }
    // The pen-down hand path of `quill-bridge ik` on the same rollout lies on this one.
    let rollout_file = dir.join("rollout.json");
    std::fs::write(&rollout_file, serde_json::to_vec(&rollout).unwrap()).unwrap();
    let joints_file = dir.join("joints.json");
    run_to_success(
        std::process::Command::new(binary("quill-bridge"))
            .arg("ik")
            .arg(&rollout_file)
            .arg("--out")
            .arg(&joints_file),
    );
    let offline: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&joints_file).unwrap()).unwrap();
    let offline_names: Vec<String> = serde_json::from_value(offline["names"].clone()).unwrap();
    let offline_positions: Vec<Vec<f64>> =
        serde_json::from_value(offline["positions"].clone()).unwrap();
    let pen_down: Vec<bool> = serde_json::from_value(offline["pen_down"].clone()).unwrap();
    let expected = hand_path(&offline_names, &offline_positions);
    let sent_path = hand_path(&names, &positions);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for (point, _) in expected.iter().zip(&pen_down).filter(|(_, d)| **d) {
        let nearest = sent_path
            .windows(2)
            .map(|w| distance_to_segment(*point, w[0], w[1]))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(nearest);
        checked += 1;
    }
    assert!(checked > 100, "{checked} pen-down points");
    assert!(
        worst < 5e-4,
        "the hand strays {worst} m from the offline plan's path"
    );
    eprintln!(
        "{checked} pen-down points, worst {:.3} µm from the sent path",
        worst * 1e6
    );

    bridge.shutdown().await.unwrap();
    arm.assert_running();
    world.stop().await;
}

/// A rig with a server but without a simulated robot, the fake arm started with `extra`
/// options, and a bridge driving it over ROS 2.
struct FaultyArm {
    world: Rig,
    _arm: Child,
    /// What the arm received.
    out: PathBuf,
    bridge: Bridge,
    config: BridgeConfig,
    _dir: TempDir,
}

impl FaultyArm {
    async fn start(python: &Path, tag: &str, extra: &[&str]) -> FaultyArm {
        let world = Rig::start(false).await;
        let dir = TempDir::new(tag);
        let (arm, out) = fake_arm(python, world.port, &dir, extra);
        let config = ros2_bridge_config(world.port);
        let session = open(&client_config(world.port)).await;
        let bridge = Bridge::start(config.clone(), session).await.unwrap();
        FaultyArm {
            world,
            _arm: arm,
            out,
            bridge,
            config,
            _dir: dir,
        }
    }

    /// Sends a small circle to the bridge, asserts that it ends in `state`, and returns the
    /// reason the bridge gives.
    async fn circle_ends_in(&self, state: &str) -> String {
        let keys = self.config.keys();
        let mut status = Collector::subscribe(&self.world.client, &keys.status()).await;
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let body = serde_json::to_string(&circle(201, 0.03, 3.0)).unwrap();
        quill_testkit::put_whole(&self.world.client, &keys.trajectory(), body)
            .await
            .unwrap();
        let seen = status
            .until_state(&["done", "rejected", "stopped"], Duration::from_secs(60))
            .await;
        let last = seen.last().unwrap();
        assert_eq!(last["state"], state, "{last}");
        last["reason"].as_str().unwrap().to_string()
    }

    async fn stop(self) {
        self.bridge.shutdown().await.unwrap();
        self.world.stop().await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn joint_states_that_stop_stop_the_arm_where_it_is() {
    let Some(python) = sdk_python() else { return };
    let arm = FaultyArm::start(&python, "ros2-stale", &["--stale-after", "1.5"]).await;
    let reason = arm.circle_ends_in("stopped").await;
    assert!(reason.contains("older than"), "{reason}");
    // The plan, then the hold: one point where the states last put the arm, at rest. The
    // status may come before the arm has read the hold.
    let started = Instant::now();
    while received(&arm.out).len() < 2 && started.elapsed() < Duration::from_secs(5) {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let trajectories = received(&arm.out);
    assert_eq!(trajectories.len(), 2, "the plan and the hold");
    let hold = &trajectories[1];
    assert_eq!(hold["positions"].as_array().unwrap().len(), 1);
    assert!(
        hold["velocities"][0]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v.as_f64() == Some(0.0))
    );
    arm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_joint_missing_from_the_states_is_refused_by_name() {
    let Some(python) = sdk_python() else { return };
    let arm = FaultyArm::start(&python, "ros2-missing", &["--missing", "left_w2"]).await;
    let reason = arm.circle_ends_in("rejected").await;
    assert!(
        reason.contains("/joint_states") && reason.contains("left_w2 is missing"),
        "{reason}"
    );
    assert!(received(&arm.out).is_empty(), "nothing was sent");
    arm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_controller_nobody_runs_is_reported_not_waited_for() {
    let Some(python) = sdk_python() else { return };
    let arm = FaultyArm::start(&python, "ros2-no-controller", &["--no-controller"]).await;
    let started = Instant::now();
    let reason = arm.circle_ends_in("rejected").await;
    assert!(
        reason.contains("nobody subscribes to /joint_trajectory_controller/joint_trajectory"),
        "{reason}"
    );
    assert!(started.elapsed() < Duration::from_secs(20));
    assert!(received(&arm.out).is_empty());
    arm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sheet_moved_while_a_ros2_arm_writes_replaces_its_running_trajectory() {
    let Some(python) = sdk_python() else { return };
    let rig = FaultyArm::start(&python, "ros2-splice", &[]).await;
    let (world, keys) = (&rig.world, rig.config.keys());
    let mut status = Collector::subscribe(&world.client, &keys.status()).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let skill = world.api().learned_yong().await;
    let rollout = world.api().send_rollout(&skill, "baxter-left").await;

    let moved = quill_bridge::WritingPlane::default().moved([0.02, 0.01], 10f64.to_radians());
    let mut seen = Vec::new();
    let mut sent = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let event = tokio::time::timeout(left, status.rx.recv())
            .await
            .unwrap_or_else(|_| panic!("no end; saw {seen:?}"))
            .unwrap();
        let state = event.value["state"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        let progress = event.value["progress"].as_f64().unwrap_or_default();
        if state != "executing" {
            seen.push(event.value.clone());
        }
        assert!(
            !["rejected", "stopped", "adjust_refused"].contains(&state.as_str()),
            "{seen:?}"
        );
        if sent.is_none() && state == "executing" && progress >= 0.4 {
            let body = serde_json::to_string(&moved.pose()).unwrap();
            world.client.put(keys.plane(), body).await.unwrap();
            sent = Some(Instant::now());
        }
        if state == "done" {
            break;
        }
    }
    let adjusted = seen
        .iter()
        .find(|v| v["state"] == "adjusted")
        .unwrap_or_else(|| panic!("no splice: {seen:?}"));
    let splice: quill_wire::SpliceReport =
        serde_json::from_value(adjusted["splice"].clone()).unwrap();
    assert_eq!(adjusted["trajectory"], rollout.rollout.as_str());
    assert_eq!(seen.last().unwrap()["trajectory"], rollout.rollout.as_str());

    // The controller got the whole trajectory, then the replacement of its rest, whose first
    // point is the switch a little ahead of its receipt.
    let trajectories = received(&rig.out);
    assert_eq!(trajectories.len(), 2, "the trajectory and its replacement");
    let replacement = &trajectories[1];
    let t: Vec<f64> = serde_json::from_value(replacement["t"].clone()).unwrap();
    let positions: Vec<Vec<f64>> =
        serde_json::from_value(replacement["positions"].clone()).unwrap();
    eprintln!(
        "splice {splice:?}; the replacement's first point {:.3} s after receipt, {} points",
        t[0],
        t.len()
    );
    assert!(t[0] > 0.0 && t[0] <= 0.2, "first point at {} s", t[0]);
    assert_eq!(positions.len(), splice.commands);
    assert!(t.windows(2).all(|w| w[1] > w[0]));
    let first: Vec<Vec<f64>> =
        serde_json::from_value(trajectories[0]["positions"].clone()).unwrap();
    let (old_end, new_end) = (&first[first.len() - 1], &positions[positions.len() - 1]);
    let moved_by = old_end
        .iter()
        .zip(new_end)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        moved_by > 1e-2,
        "the replacement ends where the old one did"
    );
    // The pen, through the bridge's kinematics, writes on the moved sheet: every point on
    // the paper lies on the rollout placed there. `done` came from the arm's own joint states
    // reaching the replacement's last point.
    let chain = Chain::baxter(quill_bridge::Arm::Left)
        .unwrap()
        .with_tool(quill_bridge::PenTool::default().tool_frame());
    let frame = moved.frame().unwrap();
    let on_paper: Vec<[f64; 2]> = positions
        .iter()
        .map(|q| {
            let tip = chain.tool_pose(q);
            frame.to_paper(&quill_bridge::nalgebra::Point3::from(
                tip.translation.vector,
            ))
        })
        .filter(|(_, height)| height.abs() < 1e-4)
        .map(|(xy, _)| xy)
        .skip((splice.blend_s * 100.0).ceil() as usize)
        .collect();
    assert!(
        on_paper.len() > 100,
        "{} points on the paper",
        on_paper.len()
    );
    let worst = crate::rig::worst_distance(&on_paper, &rollout);
    eprintln!("worst {worst} m from the path on the moved sheet");
    assert!(worst < 1e-3, "{worst} m from the moved path");
    rig.stop().await;
}
