//! What a robot answers reaches the HTTP client: a rollout sent to the simulated Baxter gets
//! `accepted` with its report, or `rejected` with its reason (out of reach, busy) at the
//! address the 202 gives; `GET /v1/robots/{robot}` keeps the outcome apart from progress and
//! forgets it when a new bridge appears; `POST /v1/robots/{robot}/stop` stops the arm; and
//! `GET /v1/robots/{robot}/events` streams its status events and pen samples.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::time::{Duration, Instant};

use quill_bridge::Simulator;
use quill_testkit::open;
use quill_testkit::rig::Rig;

/// Sends a rollout of `skill` with `body` (which names the robot); returns the rollout id and
/// the outcome path that the 202 gave.
async fn send(rig: &Rig, skill: &str, body: &str) -> (String, String) {
    let response = rig
        .api()
        .http
        .post(rig.url(&format!("/v1/skills/{skill}/rollouts")))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 202);
    let location = response.headers()["location"].to_str().unwrap().to_string();
    let trajectory: serde_json::Value = response.json().await.unwrap();
    let rollout = trajectory["rollout"].as_str().unwrap().to_string();
    assert_eq!(
        location,
        format!("/v1/robots/baxter-left/rollouts/{rollout}")
    );
    (rollout, location)
}

async fn wait_state(rig: &Rig, path: &str, state: &str) -> serde_json::Value {
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        let (_, outcome) = rig.get(path).await;
        if outcome["state"] == state {
            return outcome;
        }
        assert!(Instant::now() < deadline, "never {state}: {outcome}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_robot_s_verdict_reaches_the_http_client() {
    let mut rig = Rig::start(true).await;
    let skill = rig.api().learned_ren().await;
    rig.api().wait_bridge().await;
    rig.settle().await;

    // Out of reach: refused before anything moves, with the reason, at the 202's address.
    let (_, far) = send(
        &rig,
        &skill,
        r#"{"robot": "baxter-left", "origin": [3.0, 3.0]}"#,
    )
    .await;
    let (code, outcome) = rig.get(&format!("{far}?wait=15")).await;
    assert_eq!(code, 200, "{outcome}");
    assert_eq!(outcome["verdict"], "rejected", "{outcome}");
    let reason = outcome["reason"].as_str().unwrap();
    assert!(!reason.is_empty(), "{outcome}");
    let (_, presence) = rig.get("/v1/robots/baxter-left").await;
    assert_eq!(presence["outcome"]["state"], "rejected", "{presence}");

    // Accepted with its report; a second rollout meanwhile is refused as busy.
    let (first, accepted) = send(&rig, &skill, r#"{"robot": "baxter-left"}"#).await;
    let (_, outcome) = rig.get(&format!("{accepted}?wait=15")).await;
    assert_eq!(outcome["verdict"], "accepted", "{outcome}");
    assert!(
        outcome["report"]["points"].as_u64().unwrap() > 10,
        "{outcome}"
    );
    let (_, busy) = send(&rig, &skill, r#"{"robot": "baxter-left"}"#).await;
    let (_, outcome) = rig.get(&format!("{busy}?wait=15")).await;
    assert_eq!(outcome["verdict"], "rejected", "{outcome}");
    assert!(
        outcome["reason"].as_str().unwrap().contains("busy"),
        "{outcome}"
    );

    // The event stream: the robot as it stands, then its status and its pen while it moves.
    let mut events = rig
        .api()
        .http
        .get(rig.url("/v1/robots/baxter-left/events"))
        .send()
        .await
        .unwrap();
    assert_eq!(events.status(), 200);
    assert!(
        events.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream")
    );
    let mut text = String::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while !(text.contains("event: presence")
        && text.contains("event: pen")
        && text.contains("event: status"))
    {
        assert!(Instant::now() < deadline, "events so far: {text}");
        let chunk = tokio::time::timeout(Duration::from_secs(10), events.chunk())
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        text.push_str(&String::from_utf8_lossy(&chunk));
    }
    let pen_line = text
        .lines()
        .skip_while(|l| *l != "event: pen")
        .nth(1)
        .unwrap();
    let pen: serde_json::Value =
        serde_json::from_str(pen_line.strip_prefix("data: ").unwrap()).unwrap();
    assert!(pen["xy"][0].as_f64().unwrap().is_finite(), "{pen}");
    assert!(pen["down"].is_boolean(), "{pen}");
    drop(events);

    // Progress does not hide the outcome; a stop over HTTP stops the arm.
    let executing = wait_state(&rig, &accepted, "executing").await;
    assert_eq!(executing["verdict"], "accepted");
    let (_, presence) = rig.get("/v1/robots/baxter-left").await;
    assert_eq!(presence["status"]["state"], "executing", "{presence}");
    assert_eq!(
        presence["outcome"]["trajectory"],
        busy.rsplit('/').next().unwrap(),
        "{presence}"
    );
    let (code, stop) = rig.post("/v1/robots/baxter-left/stop", "").await;
    assert_eq!(code, 202, "{stop}");
    assert_eq!(stop["alive"], true, "{stop}");
    let stopped = wait_state(&rig, &accepted, "stopped").await;
    assert_eq!(stopped["rollout"], first.as_str());
    let (_, presence) = rig.get("/v1/robots/baxter-left").await;
    assert_eq!(presence["outcome"]["state"], "stopped", "{presence}");

    // Unknown rollouts, bad waits.
    let (code, _) = rig.get("/v1/robots/baxter-left/rollouts/nope").await;
    assert_eq!(code, 404);
    let (code, problem) = rig.get(&format!("{accepted}?wait=31")).await;
    assert_eq!(code, 422, "{problem}");

    // A new bridge process starts with a clean slate: no `stopped` from the last one.
    rig.bridge.take().unwrap().shutdown().await.unwrap();
    rig.simulator.take().unwrap().shutdown().await.unwrap();
    rig.robot_session.take().unwrap().close().await.unwrap();
    rig.api()
        .wait_robot("baxter-left", false, Duration::from_secs(30))
        .await;
    let session = open(&quill_testkit::client_config(rig.port)).await;
    let (simulator, bridge) = Simulator::with_bridge(&rig.bridge_config, session.clone())
        .await
        .unwrap();
    rig.robot_session = Some(session);
    rig.simulator = Some(simulator);
    rig.bridge = Some(bridge);
    rig.api().wait_bridge().await;
    let (_, presence) = rig.get("/v1/robots/baxter-left").await;
    assert!(presence["outcome"].is_null(), "{presence}");
    assert!(presence["status"].is_null(), "{presence}");
    rig.stop().await;
}
