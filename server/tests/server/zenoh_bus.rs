//! The server on real Zenoh sessions over loopback (multicast scouting off, explicit
//! 127.0.0.1 endpoints): rollouts arrive on the skill's and the robot's keys, the model and
//! demo-upload queryables answer, job progress is published, and the server's liveliness
//! token is visible.

use quill_wire::BridgeState;
use quill_wire::JobState;
use quill_wire::api::RobotPresence;

use std::time::Duration;

use crate::common::{Harness, TempDir, assert_problem, demo_count, get, post, skill_with_demos};
use zenoh::liveliness::LivelinessToken;

fn peer_config(listen: Option<u16>, connect: Option<u16>) -> String {
    let listen = listen.map_or(String::new(), |p| {
        format!(r#"listen: {{ endpoints: ["tcp/127.0.0.1:{p}"] }},"#)
    });
    let connect = connect.map_or(String::new(), |p| {
        format!(r#"connect: {{ endpoints: ["tcp/127.0.0.1:{p}"] }},"#)
    });
    format!(
        r#"{{ mode: "peer", {listen} {connect} scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
    )
}

async fn recv_json(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> serde_json::Value {
    let sample = tokio::time::timeout(Duration::from_secs(10), sub.recv_async())
        .await
        .expect("a sample within 10 s")
        .expect("subscriber open");
    serde_json::from_slice(&sample.payload().to_bytes()).expect("JSON payload")
}

/// The first reply of the queryable at `key` to `payload` (none: no payload) within 10 s:
/// `Ok` with an answer's bytes, `Err` with a refusal's.
async fn query(
    session: &zenoh::Session,
    key: String,
    payload: Option<&str>,
) -> Result<Vec<u8>, Vec<u8>> {
    let request = session.get(key);
    let replies = match payload {
        Some(p) => request.payload(p.to_string()).await,
        None => request.await,
    }
    .unwrap();
    let reply = tokio::time::timeout(Duration::from_secs(10), replies.recv_async())
        .await
        .unwrap()
        .unwrap();
    match reply.result() {
        Ok(sample) => Ok(sample.payload().to_bytes().to_vec()),
        Err(error) => Err(error.payload().to_bytes().to_vec()),
    }
}

/// A server whose Zenoh session listens on a free loopback port, and a session connected to
/// it.
async fn server_on_zenoh(tag: &str) -> (Harness, zenoh::Session) {
    let port = crate::common::free_port();
    let dir = TempDir::new(tag);
    let config = quill_server::config::ServerConfig {
        zenoh_json5: Some(peer_config(Some(port), None)),
        ..crate::common::config(&dir)
    };
    let h = Harness::with_config(Some(dir), config).await;
    let session = quill_testkit::open(&peer_config(None, Some(port))).await;
    (h, session)
}

/// A subscriber on the robot `baxter-left`'s trajectory key and one on skill `id`'s
/// rollouts: the two keys every rollout is published on.
async fn rollout_subscribers(
    session: &zenoh::Session,
    id: &str,
) -> (RolloutSubscriber, RolloutSubscriber) {
    let robot = session
        .declare_subscriber("quill/robots/baxter-left/trajectory")
        .await
        .unwrap();
    let rollouts = session
        .declare_subscriber(format!("quill/skills/{id}/rollouts"))
        .await
        .unwrap();
    (robot, rollouts)
}

type RolloutSubscriber =
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rollouts_models_demos_progress_and_liveliness_over_zenoh() {
    let (h, session) = server_on_zenoh("zenoh").await;
    let c = &h.client;

    // Liveliness: the server announces itself.
    let mut alive = Vec::new();
    for _ in 0..50 {
        let replies = session
            .liveliness()
            .get("quill/alive/server/*")
            .await
            .unwrap();
        alive.clear();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result() {
                alive.push(sample.key_expr().as_str().to_string());
            }
        }
        if !alive.is_empty() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(alive.len(), 1, "{alive:?}");

    let id = skill_with_demos(&h.quill, "u6c38_n3.json").await;
    let progress = session
        .declare_subscriber("quill/jobs/*/progress")
        .await
        .unwrap();
    let (robot, rollouts) = rollout_subscribers(&session, &id).await;
    // Declarations take a moment to reach the server's session.
    tokio::time::sleep(Duration::from_millis(1000)).await;

    let job = h.api.learn(&id, r#"{"components": 3}"#).await.id;
    let mut states = Vec::new();
    while let Ok(Ok(sample)) =
        tokio::time::timeout(Duration::from_secs(5), progress.recv_async()).await
    {
        let event: quill_wire::JobEvent =
            serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
        assert_eq!(
            sample.key_expr().as_str(),
            format!("quill/jobs/{job}/progress")
        );
        states.push(event.state.as_str().to_string());
        if event.state == JobState::Succeeded {
            break;
        }
    }
    assert_eq!(
        states.first().map(String::as_str),
        Some("running"),
        "{states:?}"
    );
    assert_eq!(
        states.last().map(String::as_str),
        Some("succeeded"),
        "{states:?}"
    );

    let (status, trajectory) = post(
        c,
        &h.url(&format!("/v1/skills/{id}/rollouts")),
        r#"{"robot": "baxter-left", "scale": 0.5}"#,
    )
    .await;
    assert_eq!(status, 202, "{trajectory}");
    assert_eq!(recv_json(&rollouts).await, trajectory);
    assert_eq!(recv_json(&robot).await, trajectory);

    // The model queryable.
    let model = query(&session, format!("quill/skills/{id}/model"), None)
        .await
        .expect("a model");
    let skill = lfd::Skill::from_json(std::str::from_utf8(&model).unwrap()).unwrap();
    assert_eq!(skill.strokes.len(), 5);

    // Uploading a demonstration through the demos queryable.
    let set: quill_wire::demo::Upload =
        serde_json::from_str(&crate::common::data("u6c38_n3.json")).unwrap();
    let one = serde_json::to_string(&set.demos.expect("a set")[0]).unwrap();
    let answer = query(&session, format!("quill/skills/{id}/demos"), Some(&one))
        .await
        .expect("accepted");
    let answer: quill_wire::api::DemoIds = serde_json::from_slice(&answer).unwrap();
    assert_eq!(answer.demos.len(), 1);
    assert_eq!(demo_count(&h, &id).await, 4);
    // A bad one is refused with the reason.
    let bad = r#"{"strokes": [{"t": [0, 1], "p": [[0, 0], [1, 1]]}]}"#;
    let refusal = query(&session, format!("quill/skills/{id}/demos"), Some(bad))
        .await
        .expect_err("refused");
    let refusal: quill_wire::api::Problem = serde_json::from_slice(&refusal).unwrap();
    assert_eq!(refusal.status, 422);
    assert!(refusal.detail.contains("at least 8"), "{refusal:?}");
    assert_eq!(demo_count(&h, &id).await, 4);

    drop((progress, rollouts, robot));
    session.close().await.unwrap();
    h.stop().await;
}

/// A rollout (73 KB for 永) is larger than one batch of Zenoh's transmit queue, and the
/// server sends it twice, to the robot and to the skill's key. Published under `Drop`, a
/// burst of them lost copies (2 of 30 on the robot's key in a run on an idle machine); every
/// one must arrive, on both keys.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_burst_of_rollouts_reaches_the_robot_whole() {
    let (h, session) = server_on_zenoh("zenoh-burst").await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u6c38_n3.json").await;
    h.api.learn(&id, r#"{"components": 3}"#).await;
    let (robot, rollouts) = rollout_subscribers(&session, &id).await;
    tokio::time::sleep(Duration::from_millis(1000)).await;

    let burst = 30;
    let url = h.url(&format!("/v1/skills/{id}/rollouts"));
    let requests = (0..burst).map(|_| post(c, &url, r#"{"robot": "baxter-left"}"#));
    let mut sent = std::collections::BTreeSet::new();
    for (status, rollout) in futures_util::future::join_all(requests).await {
        assert_eq!(status, 202, "{rollout}");
        assert!(
            rollout.to_string().len() > 65_535,
            "a rollout this small fits in one 64 KB batch and does not test the queue"
        );
        sent.insert(crate::common::typed::<quill_wire::Trajectory>(&rollout).rollout);
    }
    assert_eq!(sent.len(), burst, "every rollout has its own id");
    for (name, subscriber) in [("robot", &robot), ("skill", &rollouts)] {
        let mut received = std::collections::BTreeSet::new();
        while received.len() < burst {
            match tokio::time::timeout(Duration::from_secs(10), subscriber.recv_async()).await {
                Ok(Ok(sample)) => {
                    let rollout =
                        quill_wire::Trajectory::from_payload(&sample.payload().to_bytes());
                    received.insert(rollout.unwrap().rollout);
                }
                _ => break,
            }
        }
        assert_eq!(received, sent, "the {name} key missed rollouts");
    }

    drop((robot, rollouts));
    session.close().await.unwrap();
    h.stop().await;
}

/// Polls `GET /v1/robots/{robot}` until `check` holds, for up to 10 s.
async fn robot_until(
    h: &Harness,
    robot: &str,
    check: impl Fn(&RobotPresence) -> bool,
) -> RobotPresence {
    let mut last = None;
    for _ in 0..100 {
        match h.quill.robot(robot).await {
            Ok(presence) if check(&presence) => return presence,
            other => last = Some(other),
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("{robot} never matched; last seen {last:?}");
}

/// The state of the robot's last status, as the server reports it.
fn status_state(presence: &RobotPresence) -> Option<BridgeState> {
    presence.status.as_ref().map(|s| s.state)
}

/// A session on `json5` that says, as a bridge does, that `robot` is alive.
async fn bridge_peer(json5: &str, robot: &str) -> (zenoh::Session, LivelinessToken) {
    let session = quill_testkit::open(json5).await;
    let token = session
        .liveliness()
        .declare_token(format!("quill/alive/bridge/{robot}"))
        .await
        .unwrap();
    (session, token)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_server_tracks_bridges_by_liveliness_and_status() {
    let port = crate::common::free_port();
    // A bridge that was there before the server: it listens, the server connects to it.
    let (early, early_token) = bridge_peer(&peer_config(Some(port), None), "baxter-right").await;
    let dir = TempDir::new("robots");
    // Peers do not forward for each other, so the later bridge connects to the server's own
    // listener.
    let server_port = crate::common::free_port();
    let config = quill_server::config::ServerConfig {
        zenoh_json5: Some(peer_config(Some(server_port), Some(port))),
        ..crate::common::config(&dir)
    };
    let h = Harness::with_config(Some(dir), config).await;
    let c = &h.client;
    let right = robot_until(&h, "baxter-right", |p| p.alive).await;
    assert!(right.since_ms.is_some(), "{right:?}");

    // One that comes later, reports, and goes away.
    let (late, token) = bridge_peer(&peer_config(None, Some(server_port)), "baxter-left").await;
    robot_until(&h, "baxter-left", |p| p.alive).await;
    late.put(
        "quill/robots/baxter-left/status",
        r#"{"state": "executing", "trajectory": "r1", "progress": 0.5}"#,
    )
    .await
    .unwrap();
    // Not JSON: ignored, the last good status stays.
    late.put("quill/robots/baxter-left/status", "garbage")
        .await
        .unwrap();
    let presence = robot_until(&h, "baxter-left", |p| {
        status_state(p) == Some(BridgeState::Executing)
    })
    .await;
    assert_eq!(presence.status.map(|s| s.progress), Some(0.5));
    drop(token);
    let gone = robot_until(&h, "baxter-left", |p| !p.alive).await;
    assert!(gone.gone_ms.unwrap() >= gone.since_ms.unwrap());
    assert_eq!(status_state(&gone), Some(BridgeState::Executing));

    let list = h.quill.robots().await.unwrap();
    let names: Vec<&str> = list.robots.iter().map(|r| r.robot.as_str()).collect();
    assert_eq!(names, vec!["baxter-left", "baxter-right"]);
    assert_problem(
        &get(c, &h.url("/v1/robots/baxter-middle")).await,
        404,
        "baxter-middle",
    );

    drop(early_token);
    late.close().await.unwrap();
    h.stop().await;
    early.close().await.unwrap();
}

/// `continue: {rollout, t}`: the rollout sent to a robot rolled on from `t` with a moved goal
/// and sent to the same robot under the same id; what cannot be continued is a problem that
/// says why.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rollout_sent_to_a_robot_is_continued_under_its_own_id() {
    let (h, session) = server_on_zenoh("zenoh-continue").await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u53e3_n3.json").await;
    h.api.learn(&id, "{}").await;
    let (robot, _rollouts) = rollout_subscribers(&session, &id).await;
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let url = h.url(&format!("/v1/skills/{id}/rollouts"));
    let (status, sent) = post(c, &url, r#"{"robot": "baxter-left"}"#).await;
    assert_eq!(status, 202, "{sent}");
    let sent: quill_wire::Trajectory = crate::common::typed(&sent);
    let first = robot.recv_async().await.unwrap();
    let first = quill_wire::Trajectory::from_payload(&first.payload().to_bytes()).unwrap();
    assert!(first.continues.is_none());

    let stroke = sent.pen_down_runs()[0].clone();
    let half = stroke.start + stroke.len() / 2;
    let end = sent.xy(stroke.end - 1);
    let strokes = sent.pen_down_runs().len();
    let mut goals = vec![serde_json::Value::Null; strokes];
    goals[0] = serde_json::json!([end[0] + 0.01, end[1]]);
    let change = |extra: serde_json::Value| {
        let mut body = serde_json::json!({
            "continue": {"rollout": sent.rollout, "t": sent.t[half]},
            "goal": goals,
        });
        if let (Some(body), Some(extra)) = (body.as_object_mut(), extra.as_object()) {
            body.extend(extra.clone());
        }
        body.to_string()
    };
    let (status, continued) = post(c, &url, &change(serde_json::json!({}))).await;
    assert_eq!(status, 202, "{continued}");
    let continued: quill_wire::Trajectory = crate::common::typed(&continued);
    assert_eq!(continued.rollout, sent.rollout);
    let continues = continued.continues.clone().unwrap();
    assert_eq!(
        (continues.rollout.as_str(), continues.t),
        (sent.rollout.as_str(), sent.t[half])
    );
    assert_eq!(
        continued.p[0], sent.p[half],
        "it starts where the rollout is"
    );
    let reached = continued.xy(stroke.end - 1 - half);
    assert!(
        (reached[0] - end[0] - 0.01).abs() < 1e-3,
        "the stroke ends at {reached:?}, not 1 cm over from {end:?}"
    );
    let arrived = robot.recv_async().await.unwrap();
    let arrived = quill_wire::Trajectory::from_payload(&arrived.payload().to_bytes()).unwrap();
    assert_eq!(arrived, continued, "the robot gets the continuation");

    // What cannot be continued.
    let unknown = serde_json::json!({"continue": {"rollout": "nobody", "t": 0.5}}).to_string();
    assert_problem(&post(c, &url, &unknown).await, 422, "not sent to a robot");
    let slower = change(serde_json::json!({"duration": 2.0}));
    assert_problem(&post(c, &url, &slower).await, 422, "cannot change");
    let elsewhere = change(serde_json::json!({"robot": "panda"}));
    assert_problem(&post(c, &url, &elsewhere).await, 422, "runs on baxter-left");
    let between = serde_json::json!({
        "continue": {"rollout": sent.rollout, "t": sent.t[stroke.end + 1]},
    })
    .to_string();
    assert_problem(&post(c, &url, &between).await, 422, "pen-up move");

    drop(robot);
    session.close().await.unwrap();
    h.stop().await;
}
