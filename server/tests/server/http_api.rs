//! The HTTP API over real TCP with a real SQLite file: the whole flow, every route's
//! errors, authorisation, cancellation, time limits and deletion.

use crate::common::problem_of;
use quill_wire::JobState;
use quill_wire::api::WritingState;

use std::time::Duration;

use crate::common::{
    Harness, TempDir, assert_problem, demo_count, docs_page, get, post, skill_with_demos,
    submit_job, wait_for_job,
};
use futures_util::StreamExt;
use reqwest::Method;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn upload_learn_follow_fetch_and_roll_out() {
    let h = Harness::start("flow").await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u6c38_n3.json").await;
    let demos = h.quill.demos(&id).await.unwrap();
    assert_eq!(demos.len(), 3);
    assert_eq!(demos[0].strokes, 5);
    // One stored demo comes back as uploaded: the first demo of the file, stroke by stroke.
    let stored = h.quill.demo(&id, &demos[0].id).await.unwrap();
    let file: quill_wire::demo::Upload =
        serde_json::from_str(&crate::common::data("u6c38_n3.json")).unwrap();
    let file_demos = file.demos.expect("a set");
    let uploaded = &file_demos[0].strokes;
    assert_eq!(stored.strokes.len(), 5);
    assert_eq!(stored.strokes[2].t, uploaded[2].t);
    assert_eq!(stored.strokes[2].p, uploaded[2].p);
    let missing = h.quill.demo(&id, "nope").await;
    assert_eq!(missing.unwrap_err().status(), Some(404));

    let response = c
        .post(h.url(&format!("/v1/skills/{id}/jobs")))
        .header("content-type", "application/json")
        .body(r#"{"components": 4, "restarts": 2}"#)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let location = response.headers()["location"].to_str().unwrap().to_string();
    assert!(location.starts_with("/v1/jobs/"));
    let job: quill_wire::api::Job = response.json().await.unwrap();
    let config: lfd::LearnConfig = serde_json::from_value(job.config.clone()).unwrap();
    assert_eq!(config.components, lfd::ComponentCount::Fixed(4));

    // Follow the server-sent events to the end.
    let events = c
        .get(h.url(&format!("{location}/events")))
        .send()
        .await
        .unwrap();
    assert_eq!(events.headers()["content-type"], "text/event-stream");
    let mut stream = events.bytes_stream();
    let mut text = String::new();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    while let Ok(Some(chunk)) = tokio::time::timeout_at(deadline, stream.next()).await {
        text += &String::from_utf8_lossy(&chunk.unwrap());
        if text.contains("\"state\":\"succeeded\"") || text.contains("\"state\":\"failed\"") {
            break;
        }
    }
    assert!(text.contains("\"state\":\"succeeded\""), "events: {text}");
    let done = wait_for_job(&h.quill, &job.id, Duration::from_secs(10)).await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    assert_eq!(done.attempts, 1);

    // The finished job's rerun recording: an .rrd stream (rerun's magic bytes) big enough to
    // hold the demos and the mixtures (the viewer's tests read such files with rerun itself).
    let recording = c
        .get(h.url(&format!("/v1/jobs/{}/recording", job.id)))
        .send()
        .await
        .unwrap();
    assert_eq!(recording.status().as_u16(), 200);
    assert_eq!(recording.headers()["content-type"], "application/x-rerun");
    let bytes = recording.bytes().await.unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "starts with {:?}", &bytes[..8]);
    assert!(bytes.len() > 100_000, "{} bytes", bytes.len());

    // Made by the viewer program, which leaves nothing behind in its scratch folder.
    let leftovers = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| {
            e.file_name().to_string_lossy().starts_with("recording-")
                && e.path().join("skill.json").exists()
        })
        .count();
    assert_eq!(
        leftovers, 0,
        "recording scratch folders left in the temp dir"
    );

    let (status, model) = get(c, &h.url(&format!("/v1/skills/{id}/model"))).await;
    assert_eq!(status, 200);
    let skill = lfd::Skill::from_json(&model.to_string()).expect("a skill");
    assert_eq!(skill.strokes.len(), 5);
    assert_eq!(skill.config.components, lfd::ComponentCount::Fixed(4));

    // With Zenoh off no robot can be reached: said, not pretended.
    let (status, problem) = post(
        c,
        &h.url(&format!("/v1/skills/{id}/rollouts")),
        r#"{"origin": [0.1, 0.2], "scale": 1.2, "robot": "baxter-left"}"#,
    )
    .await;
    assert_eq!(status, 409, "{problem}");
    assert!(
        problem_of(&problem).detail.contains("--zenoh off"),
        "{problem}"
    );
    let (status, trajectory) = post(
        c,
        &h.url(&format!("/v1/skills/{id}/rollouts")),
        r#"{"origin": [0.1, 0.2], "scale": 1.2}"#,
    )
    .await;
    assert_eq!(status, 200, "{trajectory}");
    let trajectory: quill_wire::Trajectory = crate::common::typed(&trajectory);
    assert_eq!(trajectory.format, "quill.trajectory/1");
    assert_eq!(trajectory.skill, id);
    let t = &trajectory.t;
    assert_eq!(t.len(), trajectory.p.len());
    assert!(trajectory.pen_down.iter().any(|down| !down));
    let expected = skill
        .rollout(&lfd::RolloutRequest {
            origin: Some(vec![0.1, 0.2]),
            scale: Some(1.2),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(t.len(), expected.t.len());
    assert_eq!(trajectory.p[10][0], expected.p[10][0]);

    let (_, metrics) = get(c, &h.url("/metrics")).await;
    let metrics = metrics.as_str().unwrap().to_string();
    assert!(metrics.contains("quill_rollouts_total 1"), "{metrics}");
    assert!(
        metrics.contains("quill_jobs{state=\"succeeded\"} 1"),
        "{metrics}"
    );
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn errors_are_problem_details_with_the_right_status() {
    let dir = TempDir::new("errors");
    let config = quill_server::config::ServerConfig {
        max_body_bytes: 64 * 1024,
        ..crate::common::config(&dir)
    };
    let h = Harness::with_config(Some(dir), config).await;
    let c = &h.client;
    let (status, body) = get(c, &h.url("/v1/skills/nope")).await;
    assert_eq!((status, problem_of(&body).status), (404, 404));
    let r = c.get(h.url("/v1/jobs/nope")).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 404);
    assert_eq!(r.headers()["content-type"], "application/problem+json");
    assert_eq!(get(c, &h.url("/v2/whatever")).await.0, 404);

    assert_eq!(post(c, &h.url("/v1/skills"), "{not json").await.0, 400);
    assert_eq!(
        post(c, &h.url("/v1/skills"), r#"{"name": ""}"#).await.0,
        422
    );
    assert_eq!(
        post(c, &h.url("/v1/skills"), r#"{"name": "a", "colour": 1}"#)
            .await
            .0,
        422
    );
    assert_problem(
        &post(
            c,
            &h.url("/v1/skills"),
            r#"{"name": "a", "config": {"components": 0}}"#,
        )
        .await,
        422,
        "components",
    );
    // Only JSON objects: serde would read an array into a struct field by field.
    for body in [r#"["a"]"#, r#"{"name": "a", "config": []}"#, "null", "3"] {
        let (status, problem) = post(c, &h.url("/v1/skills"), body).await;
        assert_eq!(status, 422, "{body}: {problem}");
        assert!(problem_of(&problem).detail.contains("object"), "{problem}");
    }
    let r = c
        .post(h.url("/v1/skills"))
        .header("content-type", "text/plain")
        .body("name=a")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 415);

    let (_, skill) = post(c, &h.url("/v1/skills"), r#"{"name": "s"}"#).await;
    let id = &crate::common::typed::<quill_wire::api::Skill>(&skill).id;
    let demos = h.url(&format!("/v1/skills/{id}/demos"));
    // A job before any demo.
    assert_eq!(
        post(c, &h.url(&format!("/v1/skills/{id}/jobs")), "{}")
            .await
            .0,
        409
    );
    // A bad sample, named precisely.
    let bad = r#"{"strokes": [{"t": [0, 0.01, 0.02, 0.02, 0.04, 0.05, 0.06, 0.07], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]}]}"#;
    let (status, body) = post(c, &demos, bad).await;
    assert_eq!(status, 422);
    assert!(
        problem_of(&body).detail.starts_with("demo.strokes[0].t[3]"),
        "{body}"
    );
    let set = r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]}]}, {"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,"x"]]}]}]}"#;
    assert_eq!(post(c, &demos, set).await.0, 400);
    assert_eq!(post(c, &demos, r#"{"something": 1}"#).await.0, 422);
    // Too large.
    let huge = format!(
        r#"{{"strokes": [{{"t": [{}]}}]}}"#,
        vec!["0"; 40_000].join(",")
    );
    let (status, body) = post(c, &demos, &huge).await;
    assert_eq!(status, 413, "{body}");
    // A pen held still (a tap on a page): refused, naming the stroke and the place.
    let still = r#"{"strokes": [{"t": [0,1,2,3,4,5,6,7,8,9], "p": [[4,6],[4,6],[4,6],[4,6],[4,6],[4,6],[4,6],[4,6],[4,6],[4,6]]}]}"#;
    assert_problem(
        &post(c, &demos, still).await,
        422,
        "demo.strokes[0]: the pen does not move: all 10 samples are at [4.0, 6.0]",
    );
    // One good demo, then one with a different stroke count.
    let good = r#"{"strokes": [{"t": [0,1,2,3,4,5,6,7,8,9], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0],[8,0],[9,1]]}]}"#;
    assert_eq!(post(c, &demos, good).await.0, 201);
    let two = r#"{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]}, {"t": [0,1,2,3,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]}]}"#;
    let (status, body) = post(c, &demos, two).await;
    assert_eq!(status, 409, "{body}");
    // CSV uploads are accepted.
    let mut csv = String::from("demo,stroke,t,x,y\n");
    for i in 0..10 {
        csv += &format!("a,0,{i},{i},{}\n", i % 3);
    }
    let r = c
        .post(&demos)
        .header("content-type", "text/csv")
        .body(csv)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 201);
    let r = c
        .post(&demos)
        .header("content-type", "image/png")
        .body("x")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 415);
    // Bad job overrides and rollouts before a model.
    assert_eq!(
        post(
            c,
            &h.url(&format!("/v1/skills/{id}/jobs")),
            r#"{"iterations": -1}"#
        )
        .await
        .0,
        422
    );
    assert_eq!(
        post(c, &h.url(&format!("/v1/skills/{id}/jobs")), r#"[1]"#)
            .await
            .0,
        422
    );
    assert_eq!(
        post(c, &h.url(&format!("/v1/skills/{id}/rollouts")), "{}")
            .await
            .0,
        409
    );
    assert_eq!(
        post(
            c,
            &h.url(&format!("/v1/skills/{id}/rollouts")),
            r#"{"robot": "a/b"}"#
        )
        .await
        .0,
        422
    );
    assert_eq!(
        post(
            c,
            &h.url(&format!("/v1/skills/{id}/rollouts")),
            "[null, null]"
        )
        .await
        .0,
        422
    );
    // The skill exists but has nothing learned yet: a conflict with its state, as a rollout.
    assert_eq!(
        get(c, &h.url(&format!("/v1/skills/{id}/model"))).await.0,
        409
    );
    let r = c
        .delete(h.url(&format!("/v1/skills/{id}/demos/nope")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 404);
    let r = c.put(h.url("/v1/skills")).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 405);
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tokens_guard_every_route_but_the_operational_ones() {
    let dir = TempDir::new("auth");
    let config = quill_server::config::ServerConfig {
        tokens: vec!["rw:writer-secret-1".into(), "ro:reader-secret-1".into()],
        ..crate::common::config(&dir)
    };
    let h = Harness::with_config(Some(dir), config).await;
    let c = &h.client;
    let skills = h.url("/v1/skills");
    let r = c.get(&skills).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 401);
    assert_eq!(r.headers()["www-authenticate"], "Bearer");
    // (method, token, status): a wrong token, a reader and a writer.
    let attempts = [
        (Method::GET, "wrong-secret-0", 401),
        (Method::GET, "reader-secret-1", 200),
        (Method::POST, "reader-secret-1", 403),
        (Method::POST, "writer-secret-1", 201),
    ];
    for (method, token, status) in attempts {
        let mut request = c.request(method.clone(), &skills).bearer_auth(token);
        if method == Method::POST {
            request = request
                .header("content-type", "application/json")
                .body(r#"{"name": "x"}"#);
        }
        let r = request.send().await.unwrap();
        assert_eq!(r.status().as_u16(), status, "{method} with {token}");
    }
    for open in ["/healthz", "/readyz", "/metrics"] {
        assert_eq!(
            c.get(h.url(open)).send().await.unwrap().status().as_u16(),
            200,
            "{open}"
        );
    }
    h.stop().await;
}

#[test]
fn a_public_address_needs_tokens() {
    let config = quill_server::config::ServerConfig {
        listen: "0.0.0.0:0".parse().unwrap(),
        ..Default::default()
    };
    let err = config.check().expect_err("refused");
    assert!(err.to_string().contains("--insecure"), "{err}");
    let insecure = quill_server::config::ServerConfig {
        insecure: true,
        ..config
    };
    assert!(insecure.check().is_ok());
}

#[test]
fn a_job_time_limit_past_what_a_timer_holds_is_refused() {
    for limit in [1e300, f64::INFINITY, f64::NAN, 0.0, -1.0] {
        let config = quill_server::config::ServerConfig {
            job_time_limit_s: limit,
            ..Default::default()
        };
        let err = config.check().expect_err("refused").to_string();
        assert!(err.contains("job_time_limit_s"), "{limit}: {err}");
        assert!(err.contains("at most 1000000"), "{limit}: {err}");
    }
    let config = quill_server::config::ServerConfig {
        job_time_limit_s: 1e6,
        ..Default::default()
    };
    assert!(config.check().is_ok());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jobs_can_be_cancelled_and_are_stopped_at_the_time_limit() {
    let dir = TempDir::new("cancel");
    let config = quill_server::config::ServerConfig {
        job_time_limit_s: 0.3,
        ..crate::common::config(&dir)
    };
    let h = Harness::with_config(Some(dir), config).await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u6c38_n7.json").await;
    // Slow on purpose: BIC over 1..=10 with many restarts.
    let slow = r#"{"components": "auto", "restarts": 20, "tolerance_abs": 0}"#;
    let (status, job) = post(c, &h.url(&format!("/v1/skills/{id}/jobs")), slow).await;
    assert_eq!(status, 202);
    let job_id = &crate::common::typed::<quill_wire::api::Job>(&job).id;
    let done = wait_for_job(&h.quill, job_id, Duration::from_secs(30)).await;
    assert_eq!(done.state, JobState::Failed);
    assert!(
        done.error.as_deref().unwrap().contains("time limit"),
        "{done:?}"
    );
    // A failed job has no recording, and says why.
    assert_problem(
        &get(c, &h.url(&format!("/v1/jobs/{job_id}/recording"))).await,
        409,
        "failed",
    );
    let (status, _) = get(c, &h.url("/v1/jobs/nope/recording")).await;
    assert_eq!(status, 404);
    h.stop().await;

    let h = Harness::start("cancel2").await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u6c38_n7.json").await;
    let (_, running) = post(c, &h.url(&format!("/v1/skills/{id}/jobs")), slow).await;
    let (_, queued) = post(c, &h.url(&format!("/v1/skills/{id}/jobs")), slow).await;
    let running = crate::common::typed::<quill_wire::api::Job>(&running).id;
    let queued = crate::common::typed::<quill_wire::api::Job>(&queued).id;
    // Wait until the first runs, then cancel both.
    for _ in 0..200 {
        if h.quill.job(&running).await.unwrap().state == JobState::Running {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let r = c
        .post(h.url(&format!("/v1/jobs/{queued}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    let r = c
        .post(h.url(&format!("/v1/jobs/{running}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 202);
    let a = wait_for_job(&h.quill, &running, Duration::from_secs(30)).await;
    let b = wait_for_job(&h.quill, &queued, Duration::from_secs(5)).await;
    assert_eq!(a.state, JobState::Cancelled, "{a:?}");
    assert_eq!(b.state, JobState::Cancelled, "{b:?}");
    assert_eq!(b.attempts, 0, "a job cancelled in the queue never ran");
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deleting_a_skill_removes_its_demos_jobs_and_models() {
    let h = Harness::start("delete").await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u4eba_n3.json").await;
    let job = h.api.learn(&id, "{}").await.id;
    let demos = h.quill.demos(&id).await.unwrap();
    let first = &demos[0].id;
    let r = c
        .delete(h.url(&format!("/v1/skills/{id}/demos/{first}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 204);
    assert_eq!(demo_count(&h, &id).await, 2);
    let r = c
        .delete(h.url(&format!("/v1/skills/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 204);
    assert_eq!(get(c, &h.url(&format!("/v1/skills/{id}"))).await.0, 404);
    assert_eq!(get(c, &h.url(&format!("/v1/jobs/{job}"))).await.0, 404);
    assert_eq!(
        get(c, &h.url(&format!("/v1/skills/{id}/model"))).await.0,
        404
    );
    assert!(
        h.server
            .as_ref()
            .unwrap()
            .store
            .demo_bodies(&id)
            .await
            .unwrap()
            .is_empty()
    );
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn everything_survives_a_graceful_restart() {
    let dir = TempDir::new("restart");
    let config = crate::common::config(&dir);
    let h = Harness::with_config(None, config.clone()).await;
    let id = skill_with_demos(&h.quill, "u4eba_n3.json").await;
    let job = submit_job(&h, &id, "{}").await;
    wait_for_job(&h.quill, &job, Duration::from_secs(30)).await;
    h.stop().await;
    let h = Harness::with_config(Some(dir), config).await;
    let (status, skill) = get(&h.client, &h.url(&format!("/v1/skills/{id}"))).await;
    assert_eq!(status, 200, "{skill}");
    assert_eq!(demo_count(&h, &id).await, 3);
    assert_eq!(h.quill.job(&job).await.unwrap().state, JobState::Succeeded);
    assert_eq!(
        get(&h.client, &h.url(&format!("/v1/skills/{id}/model")))
            .await
            .0,
        200
    );
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_openapi_document_lists_every_route_and_the_docs_page_serves_it() {
    let h = Harness::start("openapi").await;
    let (status, doc) = get(&h.client, &h.url("/openapi.json")).await;
    assert_eq!(status, 200);
    assert!(
        doc["openapi"].as_str().unwrap().starts_with("3.1"),
        "{}",
        doc["openapi"]
    );
    let routes = [
        ("post", "/v1/skills"),
        ("get", "/v1/skills"),
        ("get", "/v1/skills/{id}"),
        ("patch", "/v1/skills/{id}"),
        ("delete", "/v1/skills/{id}"),
        ("post", "/v1/skills/{id}/demos"),
        ("get", "/v1/skills/{id}/demos"),
        ("get", "/v1/skills/{id}/demos/{demo}"),
        ("delete", "/v1/skills/{id}/demos/{demo}"),
        ("post", "/v1/skills/{id}/jobs"),
        ("get", "/v1/jobs/{job}"),
        ("post", "/v1/jobs/{job}/cancel"),
        ("get", "/v1/jobs/{job}/events"),
        ("get", "/v1/jobs/{job}/recording"),
        ("get", "/v1/skills/{id}/model"),
        ("post", "/v1/skills/{id}/rollouts"),
        ("post", "/v1/writings"),
        ("get", "/v1/writings/{writing}"),
        ("get", "/v1/robots"),
        ("get", "/v1/robots/{robot}"),
        ("get", "/v1/robots/{robot}/rollouts/{rollout}"),
        ("post", "/v1/robots/{robot}/stop"),
        ("post", "/v1/robots/{robot}/adjust"),
        ("get", "/v1/robots/{robot}/events"),
        ("get", "/healthz"),
        ("get", "/readyz"),
        ("get", "/metrics"),
        ("get", "/openapi.json"),
    ];
    let paths = doc["paths"].as_object().unwrap();
    let documented: usize = paths.values().map(|p| p.as_object().unwrap().len()).sum();
    assert_eq!(documented, routes.len(), "documented operations: {paths:?}");
    for (method, path) in routes {
        assert!(
            doc["paths"][path][method].is_object(),
            "{method} {path} is not documented"
        );
        // And the route really exists: anything but the router's own 404/405.
        let response = h
            .client
            .request(
                method.to_uppercase().parse().unwrap(),
                h.url(
                    &path
                        .replace("{id}", "x")
                        .replace("{job}", "x")
                        .replace("{demo}", "x")
                        .replace("{robot}", "x")
                        .replace("{writing}", "x"),
                ),
            )
            .header("content-type", "application/json")
            .body("{}")
            .send()
            .await
            .unwrap();
        let text = response.text().await.unwrap();
        assert!(
            !text.contains("no such route") && !text.contains("does not take that method"),
            "{method} {path}: {text}"
        );
    }
    let page = docs_page(&h).await;
    assert!(
        page.contains("\"openapi\":\"3.1"),
        "the docs page embeds the document"
    );
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graceful_stop_hands_a_running_job_back_to_the_queue() {
    let dir = TempDir::new("requeue");
    let config = crate::common::config(&dir);
    let h = Harness::with_config(None, config.clone()).await;
    let id = skill_with_demos(&h.quill, "u6c38_n7.json").await;
    let job = submit_job(&h, &id, r#"{"components": "auto", "restarts": 4}"#).await;
    for _ in 0..500 {
        if h.quill.job(&job).await.unwrap().state == JobState::Running {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    h.stop().await;
    let h = Harness::with_config(Some(dir), config).await;
    let done = wait_for_job(&h.quill, &job, Duration::from_secs(120)).await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    assert_eq!(
        done.attempts, 2,
        "stopped once while running, then run again: {done:?}"
    );
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_without_the_viewer_says_how_to_get_recordings() {
    let dir = crate::common::TempDir::new("no-viewer");
    let missing = dir.0.join("no-such-quill-viewer");
    let config = quill_server::config::ServerConfig {
        viewer: Some(missing.clone()),
        ..crate::common::config(&dir)
    };
    let h = Harness::with_config(Some(dir), config).await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u6c38_n3.json").await;
    let (status, job) = post(c, &h.url(&format!("/v1/skills/{id}/jobs")), "{}").await;
    assert_eq!(status, 202, "{job}");
    let job_id = &crate::common::typed::<quill_wire::api::Job>(&job).id;
    let done = wait_for_job(&h.quill, job_id, Duration::from_secs(30)).await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    // The skill is there; only its recording cannot be made here, and the answer says why
    // and what to do.
    let (status, _) = get(c, &h.url(&format!("/v1/skills/{id}/model"))).await;
    assert_eq!(status, 200);
    let answer = get(c, &h.url(&format!("/v1/jobs/{job_id}/recording"))).await;
    assert_problem(&answer, 503, &missing.display().to_string());
    assert_problem(&answer, 503, "QUILL_VIEWER");
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_text_is_written_with_the_latest_learned_skill_of_each_glyph_and_every_missing_glyph_is_named()
 {
    let h = Harness::start("writings").await;
    let c = &h.client;
    let yong = h.api.learned_glyph("永", "u6c38_n3.json").await;
    let kou = h.api.learned_glyph("口", "u53e3_n3.json").await;

    // Every glyph without a learned skill, in the text's order, once each; nothing composed.
    let missing = post(c, &h.url("/v1/writings"), r#"{"text": "永人口x人"}"#).await;
    assert_problem(&missing, 422, "'人', 'x'");
    assert_eq!(problem_of(&missing.1).missing_glyphs, ["人", "x"]);
    // A skill without a model does not write its glyph either.
    let (status, unlearned) =
        post(c, &h.url("/v1/skills"), r#"{"name": "ren", "glyph": "人"}"#).await;
    assert_eq!(status, 201, "{unlearned}");
    let still = post(c, &h.url("/v1/writings"), r#"{"text": "人"}"#).await;
    assert_eq!(problem_of(&still.1).missing_glyphs, ["人"], "{}", still.1);

    let request = r#"{"text": "永 口\n口", "layout": {"origin": [0.02, 0.2], "box": 0.03}}"#;
    let answer = h
        .quill
        .write(&serde_json::from_str::<serde_json::Value>(request).unwrap())
        .await
        .unwrap();
    assert_eq!(answer.status, 200);
    let written = answer.body;
    let parts = &written.parts;
    assert_eq!(parts.len(), 1);
    assert_eq!(parts[0].format, "quill.trajectory/1");
    // The bridge is told which writing it is, and where each character goes.
    let place = parts[0].writing.as_ref().unwrap();
    assert_eq!(place.parts, 1);
    assert_eq!(place.characters[2].glyph, "口");
    let characters = &written.characters;
    let glyphs: Vec<char> = characters.iter().map(|c| c.placed.glyph).collect();
    assert_eq!(glyphs, ['永', '口', '口']);
    // The space advanced one box (3 cm + 5 mm), the line break went down one line (4 cm).
    let corner = |k: usize, d: usize| characters[k].placed.box_min[d];
    assert!(
        (corner(1, 0) - corner(0, 0) - 0.07).abs() < 1e-9,
        "{written:?}"
    );
    assert!(
        (corner(0, 1) - corner(2, 1) - 0.04).abs() < 1e-9,
        "{written:?}"
    );
    assert_eq!(characters[0].skill, yong);
    assert_eq!(characters[1].skill, kou);
    let stored = h.quill.writing(&written.writing).await.unwrap();
    assert_eq!(stored.state, WritingState::Composed);
    assert_eq!(stored.text, "永 口\n口");
    assert_eq!(stored.parts[0].rollout, parts[0].rollout);
    assert_eq!(stored.characters, written.characters);

    // The latest learned skill of a glyph writes it, unless the request names one.
    let newer = h.api.learned_glyph("永", "u6c38_n7.json").await;
    let quill = &h.quill;
    let first_skill = |request: serde_json::Value| async move {
        let answer = quill.write(&request).await.unwrap();
        assert_eq!(answer.status, 200);
        answer.body.characters[0].skill.clone()
    };
    assert_eq!(first_skill(serde_json::json!({"text": "永"})).await, newer);
    let named = serde_json::json!({"text": "永", "skills": {"永": yong}});
    assert_eq!(first_skill(named).await, yong);
    // A skill's glyph can be changed: 口's skill now writes 人 (and no longer 口).
    let response = c
        .patch(h.url(&format!("/v1/skills/{kou}")))
        .header("content-type", "application/json")
        .body(r#"{"glyph": "人"}"#)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    let listed = h.quill.skills(Some("人")).await.unwrap();
    assert!(listed.iter().any(|s| s.id == kou), "{listed:?}");
    assert_eq!(first_skill(serde_json::json!({"text": "人"})).await, kou);
    let gone = post(c, &h.url("/v1/writings"), r#"{"text": "口"}"#).await;
    assert_eq!(problem_of(&gone.1).missing_glyphs, ["口"]);

    // What is wrong with a request is said.
    for (body, word) in [
        (r#"{"text": ""}"#, "1 to 2000"),
        (
            r#"{"text": "永", "skills": {"永口": "x"}}"#,
            "one character",
        ),
        (
            r#"{"text": "永", "skills": {"永": "nope"}}"#,
            "no such skill",
        ),
        (r#"{"text": "永", "layout": {"box": -1}}"#, "`box`"),
        (r#"{"text": "永", "layout": {"size": 1}}"#, "size"),
        (r#"{"text": "永", "duration": 1000}"#, "duration"),
        (r#"{"text": "永", "robot": "a b"}"#, "`robot`"),
        (r#"{"text": "   "}"#, "no character"),
    ] {
        assert_problem(&post(c, &h.url("/v1/writings"), body).await, 422, word);
    }
    assert_problem(
        &post(
            c,
            &h.url("/v1/writings"),
            r#"{"text": "永", "robot": "r1"}"#,
        )
        .await,
        409,
        "Zenoh is off",
    );
    let (status, _) = get(c, &h.url("/v1/writings/nope")).await;
    assert_eq!(status, 404);
    for (body, status, word) in [
        (r#"{}"#, 422, "glyph"),
        (r#"{"glyph": "\u0007"}"#, 422, "control"),
    ] {
        let response = c
            .patch(h.url(&format!("/v1/skills/{kou}")))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .unwrap();
        assert_eq!(response.status().as_u16(), status, "{body}");
        let text = response.text().await.unwrap();
        assert!(text.contains(word), "{text}");
    }
    let response = c
        .patch(h.url("/v1/skills/nope"))
        .header("content-type", "application/json")
        .body(r#"{"glyph": null}"#)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 404);
    h.stop().await;
}
