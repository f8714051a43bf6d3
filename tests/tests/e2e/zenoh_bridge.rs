//! The bridge over real Zenoh sessions on loopback (a router, client sessions, the bridge and
//! the simulated Baxter): execution and the pen trace, stop, rejections, busy, liveliness and
//! the ROS1 output.

use std::time::{Duration, Instant};

use crate::rig::{Rig, distance_to_path};
use quill_bridge::Chain;
use quill_bridge::command::ros1_joint_command_key;
use quill_testkit::nearest_distance;
use quill_testkit::{Received, circle};

fn check_commands_within_limits(commands: &[Received], period: f64) {
    let chain = Chain::baxter(quill_bridge::Arm::Left).unwrap();
    let mut previous: Option<Vec<f64>> = None;
    for received in commands {
        let q: Vec<f64> = serde_json::from_value(received.value["positions"].clone()).unwrap();
        for (j, limit) in chain.limits().iter().enumerate() {
            assert!(
                q[j] >= limit.lower && q[j] <= limit.upper,
                "joint {j} at {}",
                q[j]
            );
            if let Some(p) = &previous {
                assert!(
                    (q[j] - p[j]).abs() <= limit.velocity * period + 1e-9,
                    "joint {j} too fast"
                );
            }
        }
        previous = Some(q);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_circle_is_executed_and_the_pen_trace_stays_within_a_millimetre() {
    let rig = Rig::robot(|_| {}).await;
    let keys = rig.bridge_config.keys();
    let mut status = rig.collect(&keys.status()).await;
    let mut pen = rig.collect(&keys.pen()).await;
    let mut commands = rig.collect(&keys.joint_command()).await;
    rig.settle().await;
    let trajectory = circle(301, 0.03, 3.0);
    rig.send(&trajectory).await;
    let seen = status
        .until_state(&["done", "rejected"], Duration::from_secs(30))
        .await;
    let last = seen.last().unwrap();
    assert_eq!(last["state"], "done", "{seen:?}");
    assert_eq!(seen[0]["state"], "accepted");
    assert!(seen.iter().any(|s| s["state"] == "executing"));
    assert_eq!(last["trajectory"], "circle-301");
    tokio::time::sleep(Duration::from_millis(200)).await;

    let trace: Vec<[f64; 2]> = pen
        .drain()
        .into_iter()
        .filter(|r| r.value["down"] == true)
        .map(|r| {
            [
                r.value["xy"][0].as_f64().unwrap(),
                r.value["xy"][1].as_f64().unwrap(),
            ]
        })
        .collect();
    assert!(trace.len() > 250, "{} pen-down samples", trace.len());
    let worst = trace
        .iter()
        .map(|p| distance_to_path(*p, &trajectory))
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "pen trace strays {worst} m from the path");
    // And the whole path was written: every requested point has the trace near it.
    for point in &trajectory.p {
        let nearest = nearest_distance([point[0], point[1]], &trace);
        assert!(
            nearest < 1e-3,
            "requested point {point:?} is {nearest} m from the trace"
        );
    }
    let commands = commands.drain();
    assert!(commands.len() > 300);
    check_commands_within_limits(&commands, 0.01);
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stop_holds_position_within_one_control_period() {
    let (rig, mut status, mut commands) = Rig::watched().await;
    rig.send(&circle(1001, 0.03, 10.0)).await;
    status
        .until_state(&["executing"], Duration::from_secs(20))
        .await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let sent_stop = Instant::now();
    rig.client
        .put(rig.bridge_config.keys().stop(), "")
        .await
        .unwrap();
    let seen = status
        .until_state(&["stopped"], Duration::from_secs(5))
        .await;
    assert_eq!(seen.last().unwrap()["reason"], "stop requested");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let all = commands.drain();
    let after: Vec<_> = all.iter().filter(|r| r.at > sent_stop).collect();
    assert!(!after.is_empty(), "a hold command follows the stop");
    // One control period (10 ms) plus loopback delivery: every command that arrives later
    // than that repeats the hold position with zero velocity.
    let hold_deadline = sent_stop + Duration::from_millis(10 + 40);
    let hold = after.last().unwrap().value["positions"].clone();
    for received in &after {
        if received.at > hold_deadline {
            assert_eq!(received.value["positions"], hold);
        }
    }
    assert!(
        after.last().unwrap().value["velocities"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v.as_f64() == Some(0.0))
    );
    let moving_after = after
        .iter()
        .filter(|r| r.value["positions"] != hold)
        .count();
    assert!(
        moving_after <= 2,
        "{moving_after} moving commands after the stop"
    );
    check_commands_within_limits(&all, 0.01);
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rejected_trajectories_move_nothing_and_say_why() {
    let (rig, mut status, mut commands) = Rig::watched().await;

    let mut far = circle(101, 0.03, 2.0);
    far.p[60] = vec![1.5, 1.5];
    rig.send(&far).await;
    let reason = status
        .reason_on(&["rejected", "done"], Duration::from_secs(20))
        .await;
    assert!(reason.contains("unreachable"), "{reason}");

    rig.client
        .put(
            rig.bridge_config.keys().trajectory(),
            "{\"format\": \"nope\"}",
        )
        .await
        .unwrap();
    let reason = status
        .reason_on(&["rejected"], Duration::from_secs(5))
        .await;
    assert!(reason.contains("bad input"), "{reason}");

    let mut nan_time = circle(11, 0.03, 1.0);
    nan_time.t[4] = nan_time.t[3];
    rig.send(&nan_time).await;
    let reason = status
        .reason_on(&["rejected"], Duration::from_secs(5))
        .await;
    assert!(reason.contains("t[4]"), "{reason}");

    tokio::time::sleep(Duration::from_millis(200)).await;
    assert!(commands.drain().is_empty(), "nothing moved");

    // Busy: a second trajectory while the first runs is rejected (default policy).
    rig.send(&circle(301, 0.03, 3.0)).await;
    status
        .until_state(&["accepted"], Duration::from_secs(20))
        .await;
    let mut second = circle(301, 0.02, 3.0);
    second.rollout = "second".into();
    rig.send(&second).await;
    let seen = status
        .until_state(&["rejected"], Duration::from_secs(5))
        .await;
    let last = seen.last().unwrap();
    assert_eq!(last["trajectory"], "second");
    assert!(last["reason"].as_str().unwrap().contains("busy"));
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn liveliness_and_ros1_bytes_when_enabled() {
    let rig = Rig::robot(|c| {
        c.ros1.enabled = true;
        c.ros1.namespace = "baxter_bridge".into();
    })
    .await;
    let keys = rig.bridge_config.keys();
    let mut ros1 = rig.collect(&ros1_joint_command_key("*", "left")).await;
    let mut status = rig.collect(&keys.status()).await;
    rig.settle().await;
    let replies = rig
        .client
        .liveliness()
        .get("quill/alive/bridge/**")
        .await
        .unwrap();
    let mut alive = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            alive.push(sample.key_expr().as_str().to_string());
        }
    }
    assert_eq!(alive, vec!["quill/alive/bridge/baxter-left".to_string()]);

    rig.send(&circle(101, 0.03, 1.0)).await;
    status.until_state(&["done"], Duration::from_secs(20)).await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    let frames = ros1.drain();
    assert!(frames.len() > 100, "{} ROS1 frames", frames.len());
    let (key, bytes) = (&frames[0].key, &frames[0].bytes);
    assert!(
        key.ends_with("/baxter_bridge/robot/limb/left/joint_command"),
        "{key}"
    );
    // mode 1, 7 positions, then 7 names: 4 + 4 + 56 + 4 + 7 × (4 + 7) bytes.
    assert_eq!(bytes.len(), 145);
    assert_eq!(&bytes[0..8], &[1, 0, 0, 0, 7, 0, 0, 0]);
    rig.stop().await;
}
