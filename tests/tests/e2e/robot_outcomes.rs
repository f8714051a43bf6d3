//! What a robot answers reaches the HTTP client: a rollout sent to the simulated Baxter gets
//! `accepted` with its report, or `rejected` with its reason (out of reach, busy) at the
//! address the 202 gives; `GET /v1/robots/{robot}` keeps the outcome apart from progress and
//! forgets it when a new bridge appears; `POST /v1/robots/{robot}/stop` stops the arm; and
//! `GET /v1/robots/{robot}/events` streams its status events and pen samples.

use std::time::{Duration, Instant};

use crate::rig::Rig;
use quill_bridge::Simulator;
use quill_testkit::open;
use quill_wire::api::{RolloutOutcome, Verdict};
use quill_wire::{BridgeState, PenSample, StatusEvent};

/// Sends a rollout of `skill` with `body` (which names the robot); returns the rollout id, which
/// the outcome path that the 202 gave names.
async fn send(rig: &Rig, skill: &str, body: serde_json::Value) -> String {
    let sent = rig.quill().rollout(skill, &body).await.unwrap();
    assert_eq!(sent.status, 202);
    let rollout = sent.body.rollout;
    assert_eq!(
        sent.location.as_deref(),
        Some(format!("/v1/robots/baxter-left/rollouts/{rollout}").as_str())
    );
    rollout
}

/// The outcome of `rollout`, waiting up to `wait` for the bridge's verdict.
async fn outcome(rig: &Rig, rollout: &str, wait: Option<u64>) -> RolloutOutcome {
    rig.quill()
        .rollout_outcome("baxter-left", rollout, wait.map(Duration::from_secs))
        .await
        .unwrap()
}

async fn wait_state(rig: &Rig, rollout: &str, state: BridgeState) -> RolloutOutcome {
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        let outcome = outcome(rig, rollout, None).await;
        if outcome.state == Some(state) {
            return outcome;
        }
        assert!(Instant::now() < deadline, "never {state:?}: {outcome:?}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The state of the robot's last outcome and of its last status, as the server tells them.
async fn last_outcome_and_status(rig: &Rig) -> (Option<StatusEvent>, Option<StatusEvent>) {
    let presence = rig.quill().robot("baxter-left").await.unwrap();
    (presence.outcome, presence.status)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_robot_s_verdict_reaches_the_http_client() {
    let mut rig = Rig::start(true).await;
    let skill = rig.api().learned_ren().await;
    rig.api().wait_bridge().await;
    rig.settle().await;

    // Out of reach: refused before anything moves, with the reason, at the 202's address.
    let far = send(
        &rig,
        &skill,
        serde_json::json!({"robot": "baxter-left", "origin": [3.0, 3.0]}),
    )
    .await;
    let refused = outcome(&rig, &far, Some(15)).await;
    assert_eq!(refused.verdict, Verdict::Rejected, "{refused:?}");
    assert!(!refused.reason.unwrap_or_default().is_empty());
    let (last, _) = last_outcome_and_status(&rig).await;
    assert_eq!(last.map(|e| e.state), Some(BridgeState::Rejected));

    // Accepted with its report; a second rollout meanwhile is refused as busy.
    let to_robot = serde_json::json!({"robot": "baxter-left"});
    let accepted = send(&rig, &skill, to_robot.clone()).await;
    let verdict = outcome(&rig, &accepted, Some(15)).await;
    assert_eq!(verdict.verdict, Verdict::Accepted, "{verdict:?}");
    assert!(verdict.report.as_ref().unwrap().points > 10, "{verdict:?}");
    let busy = send(&rig, &skill, to_robot).await;
    let verdict = outcome(&rig, &busy, Some(15)).await;
    assert_eq!(verdict.verdict, Verdict::Rejected, "{verdict:?}");
    assert!(
        verdict.reason.as_deref().unwrap().contains("busy"),
        "{verdict:?}"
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
    let pen: PenSample = serde_json::from_str(pen_line.strip_prefix("data: ").unwrap()).unwrap();
    assert!(pen.xy.iter().all(|x| x.is_finite()), "{pen:?}");
    drop(events);

    // Progress does not hide the outcome; a stop over HTTP stops the arm.
    let executing = wait_state(&rig, &accepted, BridgeState::Executing).await;
    assert_eq!(executing.verdict, Verdict::Accepted);
    let (last, status) = last_outcome_and_status(&rig).await;
    assert_eq!(status.map(|e| e.state), Some(BridgeState::Executing));
    assert_eq!(last.map(|e| e.trajectory), Some(busy.clone()));
    let stop = rig.quill().stop("baxter-left").await.unwrap();
    assert!(stop.alive, "{stop:?}");
    let stopped = wait_state(&rig, &accepted, BridgeState::Stopped).await;
    assert_eq!(stopped.rollout, accepted);
    let (last, _) = last_outcome_and_status(&rig).await;
    assert_eq!(last.map(|e| e.state), Some(BridgeState::Stopped));

    // Unknown rollouts, bad waits.
    let unknown = rig
        .quill()
        .rollout_outcome("baxter-left", "nope", None)
        .await;
    assert_eq!(unknown.unwrap_err().status(), Some(404));
    let too_long = rig
        .quill()
        .rollout_outcome("baxter-left", &accepted, Some(Duration::from_secs(31)))
        .await;
    assert_eq!(too_long.unwrap_err().status(), Some(422));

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
    let (last, status) = last_outcome_and_status(&rig).await;
    assert!(last.is_none() && status.is_none(), "{last:?} {status:?}");
    rig.stop().await;
}
