//! Quill's programs with their defaults only, as a newcomer starts them on one machine, in
//! an order where each one starts before what it needs: `quill-viewer record` first, then
//! `quill-bridge run --sim`, then `quill-server serve`, then `quill-bridge teach`. Each must
//! hear the others: the bridge writes what the server sends, the recorder records the
//! arm's joint states, pen and status, `teach` records the arm and uploads to the server,
//! and the robot's verdict reaches the HTTP client.
//!
//! The defaults are fixed addresses (HTTP on 127.0.0.1:8080, Zenoh on 127.0.0.1:7447):
//! this is the one test that uses them.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use quill_testkit::process::Child;
use quill_testkit::site::Api;
use quill_testkit::{TempDir, rerun_read_back};
use quill_wire::BridgeState;
use quill_wire::api::Verdict;

/// The defaults' ports must be free, or the programs would meet something else.
fn assert_free(port: u16) {
    if let Err(e) = std::net::TcpListener::bind(("127.0.0.1", port)) {
        panic!("this test needs 127.0.0.1:{port}, the programs' default, free: {e}");
    }
}

/// Waits until `child`'s log contains `text`.
fn wait_for_log(child: &mut Child, text: &str, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while !child.log().contains(text) {
        child.assert_running();
        assert!(
            Instant::now() < deadline,
            "no {text:?} within {timeout:?}:\n{}",
            child.log()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The counts in the recorder's last line, `recorded {"joint_states": 10, ...} into FILE`.
fn recorded_counts(log: &str) -> BTreeMap<String, u64> {
    let line = log
        .lines()
        .rfind(|l| l.starts_with("recorded "))
        .unwrap_or_else(|| panic!("no summary in the recorder's log:\n{log}"));
    let map = &line["recorded ".len()..line.rfind(" into ").unwrap()];
    serde_json::from_str(map).unwrap_or_else(|e| panic!("{map}: {e}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_program_hears_the_others_with_its_defaults_in_any_start_order() {
    assert_free(8080);
    assert_free(7447);
    let dir = TempDir::new("defaults");
    let recording = dir.join("live.rrd");

    // The recorder and the bridge start before any server: they wait for it and say so.
    let mut recorder = Child::spawn(
        "quill-viewer",
        "recorder",
        &["record", "--out", recording.to_str().unwrap()],
        &dir.0,
    );
    let mut bridge = Child::spawn("quill-bridge", "bridge", &["run", "--sim"], &dir.0);
    for child in [&mut bridge, &mut recorder] {
        wait_for_log(child, "no quill-server on Zenoh", Duration::from_secs(20));
    }

    let mut server = Child::spawn("quill-server", "server", &["serve"], &dir.0);
    let api = Api::new(
        "http://127.0.0.1:8080".into(),
        reqwest::Client::builder()
            .timeout(Duration::from_secs(60))
            .build()
            .unwrap(),
    );
    api.wait_up(&mut server).await;
    for child in [&mut bridge, &mut recorder] {
        wait_for_log(child, "connected to quill-server", Duration::from_secs(30));
    }
    api.wait_bridge().await;
    let skill = api.learned_ren().await;

    // `teach` records the simulated arm while it writes, into a skill of its own.
    let taught = api.skill("人 taught").await;
    let mut teacher = Child::spawn(
        "quill-bridge",
        "teach",
        &["teach", "--skill", &taught, "--duration", "60"],
        &dir.0,
    );
    wait_for_log(
        &mut teacher,
        "connected to quill-server",
        Duration::from_secs(30),
    );

    let rollout = api.send_rollout(&skill, "baxter-left").await.rollout;
    let outcome = api
        .quill
        .rollout_outcome("baxter-left", &rollout, Some(Duration::from_secs(20)))
        .await
        .unwrap();
    assert_eq!(outcome.verdict, Verdict::Accepted, "{outcome:?}");
    let report = outcome.report.as_ref().unwrap();
    assert!(report.duration_s > 0.5, "{outcome:?}");
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        let outcome = api
            .quill
            .rollout_outcome("baxter-left", &rollout, None)
            .await
            .unwrap();
        if outcome.state == Some(BridgeState::Done) {
            break;
        }
        assert!(Instant::now() < deadline, "not done: {outcome:?}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    // Progress no longer hides what the robot last said.
    let presence = api.quill.robot("baxter-left").await.unwrap();
    let last = presence.outcome.as_ref().map(|o| o.state);
    assert_eq!(last, Some(BridgeState::Done), "{presence:?}");

    // Teaching ends on Ctrl-C and uploads what the arm wrote.
    tokio::time::sleep(Duration::from_millis(500)).await;
    teacher.signal("INT");
    let exit = teacher.wait(Duration::from_secs(30));
    let log = teacher.log();
    assert!(exit.success(), "teach: {exit}\n{log}");
    assert!(!log.contains("no joint states were recorded"), "{log}");
    let demos = api.quill.demos(&taught).await.unwrap();
    assert_eq!(demos.len(), 1, "{demos:?}");
    assert_eq!(demos[0].strokes, 2, "人 has two strokes: {demos:?}");
    let demo = api.quill.demo(&taught, &demos[0].id).await.unwrap();
    assert_eq!(demo.strokes.len(), 2, "{demo:?}");

    // The recorder heard the arm, the pen, the bridge's status and the server's rollout.
    recorder.signal("INT");
    let exit = recorder.wait(Duration::from_secs(30));
    assert!(exit.success(), "recorder: {exit}\n{}", recorder.log());
    let counts = recorded_counts(&recorder.log());
    for (kind, least) in [
        ("joint_states", 100),
        ("pen", 100),
        ("status", 3),
        ("rollouts", 1),
    ] {
        let found = counts.get(kind).copied().unwrap_or(0);
        assert!(
            found >= least,
            "{found} {kind} recorded (at least {least}): {counts:?}"
        );
    }
    if let Some(entities) = rerun_read_back(&recording) {
        let rows = |path: &str| entities[path]["rows"].as_u64().unwrap_or(0);
        assert!(rows("/live/robots/baxter-left/pen") > 100, "{entities}");
        assert!(
            rows("/live/robots/baxter-left/joints/left_s0") > 100,
            "{entities}"
        );
        assert!(rows("/live/robots/baxter-left/status") >= 3, "{entities}");
    }

    bridge.terminate_cleanly(Duration::from_secs(20));
    server.terminate_cleanly(Duration::from_secs(30));
}
