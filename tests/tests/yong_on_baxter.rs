//! The whole loop in one process over real Zenoh sessions and real HTTP: the shipped 永
//! demonstrations are uploaded to the server, learned, and rolled out for `baxter-left`; the
//! server publishes the rollout on `quill/robots/baxter-left/trajectory`; the bridge plans it
//! and the simulated Baxter writes it; the pen trace stays within 1 mm of the requested path.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::time::Duration;

use quill_testkit::rig::{Rig, pen_trace, worst_distance};
use quill_testkit::{data, nearest_distance};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_learned_yong_rollout_is_written_by_the_simulated_baxter_within_a_millimetre() {
    let world = Rig::start(true).await;
    let skill = world.skill("永").await;
    let (status, body) = world
        .post(&format!("/v1/skills/{skill}/demos"), &data("u6c38_n3.json"))
        .await;
    assert_eq!(status, 201, "{body}");
    world.learn(&skill, "{}").await;

    let keys = world.bridge_config.keys();
    let mut status = world.collect(&keys.status()).await;
    let mut pen = world.collect(&keys.pen()).await;
    // Subscriptions take a moment to reach the router.
    tokio::time::sleep(Duration::from_millis(1200)).await;

    let (rollout, seen) = world
        .api()
        .roll_out_done(&skill, "baxter-left", &mut status)
        .await;
    let accepted = seen.iter().find(|s| s["state"] == "accepted").unwrap();
    eprintln!("plan report: {}", accepted["report"]);
    assert!(accepted["report"]["max_ik_error_m"].as_f64().unwrap() < 1e-4);
    tokio::time::sleep(Duration::from_millis(200)).await;

    let path: Vec<[f64; 2]> = serde_json::from_value(rollout["p"].clone()).unwrap();
    let down: Vec<bool> = serde_json::from_value(rollout["pen_down"].clone()).unwrap();
    let trace = pen_trace(&mut pen);
    assert!(trace.len() > 100, "{} pen-down samples", trace.len());
    let worst = worst_distance(&trace, &rollout);
    assert!(worst < 1e-3, "the pen strays {worst} m from the rollout");
    for (point, _) in path.iter().zip(&down).filter(|(_, d)| **d) {
        let nearest = nearest_distance(*point, &trace);
        assert!(
            nearest < 1e-3,
            "rollout point {point:?} left unwritten ({nearest} m)"
        );
    }
    world.stop().await;
}
