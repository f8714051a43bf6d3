//! Quill's programs as separate processes — `quill-server serve`, `quill-bridge run --sim`,
//! `quill-viewer record` — joined by a Zenoh router on loopback (in this test process) and
//! driven over HTTP, as a site would run them: the whole loop with the bridge started after
//! the server, a router restart in the middle, and a bridge killed while it writes.

use std::time::{Duration, Instant};

use crate::rig::{pen_trace, worst_distance};
use quill_testkit::process::Child;
use quill_testkit::rerun_read_back;
use quill_testkit::site::Site;
use quill_wire::BridgeState;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_whole_loop_runs_across_processes_with_the_bridge_started_after_the_server() {
    let site = Site::start("loop").await;
    let (mut server, api) = site.server();
    api.wait_up(&mut server).await;
    let skill = api.learned_yong().await;
    let robots = api.quill.robots().await.unwrap();
    assert!(robots.robots.is_empty(), "no bridge yet: {robots:?}");

    // The bridge and the recorder start after the server has learned.
    let mut bridge = site.bridge();
    let recording = site.dir().join("live.rrd");
    let mut recorder = Child::spawn(
        "quill-viewer",
        "recorder",
        &[
            "record",
            "--zenoh",
            &site.zenoh_file,
            "--out",
            recording.to_str().unwrap(),
        ],
        site.dir(),
    );
    let seen_after = api.wait_bridge().await;
    eprintln!("the server saw the bridge after {seen_after:?}");
    bridge.assert_running();
    recorder.assert_running();

    let mut status = site.collect("quill/robots/baxter-left/status").await;
    let mut pen = site.collect("quill/robots/baxter-left/pen").await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (rollout, _) = api.roll_out_done(&skill, "baxter-left", &mut status).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let trace = pen_trace(&mut pen);
    assert!(trace.len() > 100, "{} pen-down samples", trace.len());
    let worst = worst_distance(&trace, &rollout);
    assert!(worst < 1e-3, "the pen strays {worst} m from the rollout");
    eprintln!(
        "{} pen samples, worst {:.3} mm from the rollout",
        trace.len(),
        worst * 1e3
    );

    // The server's view of the robot carries the bridge's last status.
    let presence = api.quill.robot("baxter-left").await.unwrap();
    let last = presence.status.as_ref().map(|s| s.state);
    assert_eq!(last, Some(BridgeState::Done), "{presence:?}");

    recorder.signal("INT");
    let exit = recorder.wait(Duration::from_secs(20));
    assert!(exit.success(), "recorder: {exit}\n{}", recorder.log());
    let bytes = std::fs::read(&recording).unwrap();
    assert!(bytes.len() > 10_000, "{} bytes recorded", bytes.len());
    if let Some(entities) = rerun_read_back(&recording) {
        let pen_rows = entities["/live/robots/baxter-left/pen"]["rows"]
            .as_u64()
            .unwrap();
        assert!(pen_rows > 100, "{pen_rows} pen rows in the recording");
        assert!(entities[&format!("/live/skills/{skill}/rollout")]["rows"].as_u64() == Some(1));
        assert!(
            entities["/live/robots/baxter-left/joints/left_s0"]["rows"]
                .as_u64()
                .unwrap()
                > 100
        );
    }

    bridge.terminate_cleanly(Duration::from_secs(20));
    api.wait_robot("baxter-left", false, Duration::from_secs(10))
        .await;
    server.terminate_cleanly(Duration::from_secs(30));
    site.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_outlive_a_router_restart_and_a_killed_bridge_is_reported_gone() {
    let mut site = Site::start("faults").await;
    let (mut server, api) = site.server();
    let mut bridge = site.bridge();
    api.wait_up(&mut server).await;
    let skill = api.learned_yong().await;
    api.wait_bridge().await;

    // The router goes away and comes back on the same port: the server reports the robot
    // gone, then back once the clients have reconnected.
    let before = api.quill.robot("baxter-left").await.unwrap();
    let since_before = before.since_ms.unwrap();
    site.restart_router(Duration::from_millis(500)).await;
    let restarted = Instant::now();
    // Back means a new token seen after the restart, not the old one never noticed gone.
    loop {
        let presence = api.quill.robot("baxter-left").await.unwrap();
        if presence.alive && presence.since_ms.unwrap() > since_before {
            break;
        }
        assert!(
            restarted.elapsed() < Duration::from_secs(60),
            "the robot never came back after the router restart: {presence:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    eprintln!(
        "robot back {:?} after the router restart",
        restarted.elapsed()
    );
    server.assert_running();
    bridge.assert_running();

    // The test's own session reconnects too; give its subscriptions time to reach the router.
    let mut status = site.collect("quill/robots/baxter-left/status").await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    // A small, quick 永 after the restart still arrives and is written.
    let small = serde_json::json!({"robot": "baxter-left", "scale": 0.5, "duration": 0.6});
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut posted = Vec::new();
    let event = loop {
        let sent = api.quill.rollout(&skill, &small).await.unwrap();
        assert_eq!(sent.status, 202);
        posted.push(serde_json::Value::from(sent.body.rollout));
        // The server's publisher may still be rejoining the new router: retry until the
        // bridge acknowledges a rollout.
        match status.next(Duration::from_secs(5)).await {
            Some(event) => break event,
            _ => assert!(
                Instant::now() < deadline,
                "no rollout reached the bridge after the router restart"
            ),
        }
    };
    assert!(posted.contains(&event["trajectory"]), "{event}");
    let seen = status
        .until_state(&["done", "stopped"], Duration::from_secs(60))
        .await;
    let done = seen.last().unwrap();
    assert_eq!(done["state"], "done", "{seen:?}");
    assert!(posted.contains(&done["trajectory"]), "{done}");
    eprintln!("{} rollout(s) posted before one arrived", posted.len());

    // Killed while writing: the router drops the bridge's session and the server says so.
    let rollout = api.send_rollout(&skill, "baxter-left").await;
    loop {
        let seen = status
            .until_state(&["executing", "rejected"], Duration::from_secs(30))
            .await;
        let last = seen.last().unwrap();
        assert_eq!(last["state"], "executing", "{seen:?}");
        if last["trajectory"] == rollout.rollout.as_str() {
            break;
        }
    }
    bridge.signal("KILL");
    bridge.wait(Duration::from_secs(10));
    let gone_after = api
        .wait_robot("baxter-left", false, Duration::from_secs(30))
        .await;
    eprintln!("robot reported gone {gone_after:?} after SIGKILL");
    let presence = api.quill.robot("baxter-left").await.unwrap();
    assert!(presence.gone_ms.is_some(), "{presence:?}");
    let last = presence.status.as_ref().map(|s| s.state);
    assert_eq!(last, Some(BridgeState::Executing), "{presence:?}");

    server.terminate_cleanly(Duration::from_secs(30));
    site.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn quill_bridge_sheet_slides_the_sheet_as_a_tracker_reports_it() {
    use quill_bridge::{Arm, BridgeConfig, WritingPlane};
    let site = Site::start("sheet").await;
    let config = BridgeConfig::for_arm(Arm::Left);
    let mut poses = site.collect(&config.keys().plane()).await;
    let zenoh = site.zenoh_file.clone();
    let output = tokio::task::spawn_blocking(move || {
        quill_testkit::run_to_success(
            std::process::Command::new(quill_testkit::process::binary("quill-bridge")).args([
                "sheet",
                "--zenoh",
                &zenoh,
                "--shift-m",
                "0.02,0.01",
                "--turn-deg",
                "10",
                "--slide-s",
                "0.5",
                "--rate-hz",
                "30",
            ]),
        )
    })
    .await
    .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let sent: Vec<quill_wire::PlanePose> = poses
        .values()
        .into_iter()
        .map(|v| serde_json::from_value(v).unwrap())
        .collect();
    assert_eq!(sent.len(), 15, "{sent:?}");
    let target = WritingPlane::default().moved([0.02, 0.01], 10f64.to_radians());
    let last = &sent[sent.len() - 1];
    let expected = target.pose();
    for (a, b) in last
        .origin_m
        .iter()
        .chain(&last.x_axis)
        .chain(&last.y_axis)
        .zip(
            expected
                .origin_m
                .iter()
                .chain(&expected.x_axis)
                .chain(&expected.y_axis),
        )
    {
        assert!((a - b).abs() < 1e-12, "{last:?} is not {expected:?}");
    }
    // It slides: each pose farther from where the sheet lay.
    let start = WritingPlane::default().origin_m;
    let away: Vec<f64> = sent
        .iter()
        .map(|p| {
            (0..3)
                .map(|i| (p.origin_m[i] - start[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    assert!(away.windows(2).all(|w| w[1] > w[0]), "{away:?}");
    let printed: quill_wire::PlanePose =
        serde_json::from_slice(&output.stdout).expect("the last pose on standard output");
    assert_eq!(&printed, last);

    // A shift that is not two numbers is refused before anything is sent.
    let zenoh = site.zenoh_file.clone();
    let refused = tokio::task::spawn_blocking(move || {
        quill_testkit::run_to_failure(
            std::process::Command::new(quill_testkit::process::binary("quill-bridge")).args([
                "sheet",
                "--zenoh",
                &zenoh,
                "--shift-m",
                "0.02",
            ]),
        )
    })
    .await
    .unwrap();
    assert!(refused.contains("--shift-m takes two numbers"), "{refused}");
    assert!(poses.values().is_empty());
}
