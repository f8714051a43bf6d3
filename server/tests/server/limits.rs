//! Every limit on work that could otherwise grow without bound, each hit over real HTTP
//! against a real SQLite file: body size, samples per upload, demos and samples per skill,
//! components and iterations, concurrent and queued jobs, and rollout length. (The job time
//! limit is hit in `http_api.rs`, with cancellation.)

use crate::common::problem_of;
use quill_wire::JobState;

use serde_json::json;
use std::time::{Duration, Instant};

use crate::common::{
    Harness, TempDir, assert_problem, post, skill_with_demos, submit_job, wait_for_job,
};

/// One demonstration of one stroke with `n` samples.
fn demo(n: usize) -> String {
    let t: Vec<String> = (0..n).map(|i| format!("{}", i as f64 * 0.01)).collect();
    let p: Vec<String> = (0..n)
        .map(|i| format!("[{}, 0]", i as f64 * 1e-3))
        .collect();
    format!(
        r#"{{"strokes": [{{"t": [{}], "p": [{}]}}]}}"#,
        t.join(","),
        p.join(",")
    )
}

async fn limited(
    tag: &str,
    change: impl FnOnce(&mut quill_server::config::ServerConfig),
) -> Harness {
    let dir = TempDir::new(tag);
    let mut config = crate::common::config(&dir);
    change(&mut config);
    Harness::with_config(Some(dir), config).await
}

async fn new_skill(h: &Harness) -> String {
    let (status, skill) = post(&h.client, &h.url("/v1/skills"), r#"{"name": "limits"}"#).await;
    assert_eq!(status, 201, "{skill}");
    crate::common::typed::<quill_wire::api::Skill>(&skill).id
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_are_bounded_in_bytes_samples_demos_and_samples_per_skill() {
    let h = limited("upload-limits", |c| {
        c.max_body_bytes = 8 * 1024;
        c.max_samples_per_upload = 100;
        c.max_demos_per_skill = 3;
        c.max_samples_per_skill = 250;
    })
    .await;
    let id = new_skill(&h).await;
    let demos = h.url(&format!("/v1/skills/{id}/demos"));
    let c = &h.client;

    // Bytes: refused before it is parsed, whatever it holds.
    assert_problem(
        &post(c, &demos, &" ".repeat(9 * 1024)).await,
        413,
        "max_body_bytes",
    );
    // Samples in one upload.
    assert_problem(&post(c, &demos, &demo(101)).await, 413, "100");
    assert_eq!(post(c, &demos, &demo(100)).await.0, 201);
    assert_eq!(post(c, &demos, &demo(100)).await.0, 201);
    // Samples of the whole skill: 200 stored, 60 more would be 260 > 250.
    assert_problem(
        &post(c, &demos, &demo(60)).await,
        413,
        "max_samples_per_skill",
    );
    assert_eq!(post(c, &demos, &demo(50)).await.0, 201);
    // Demos of the skill: three stored.
    assert_problem(&post(c, &demos, &demo(8)).await, 413, "max_demos_per_skill");
    // Nothing refused was stored, nothing stored was lost.
    let listed = h.quill.demos(&id).await.unwrap();
    let samples: Vec<i64> = listed.iter().map(|d| d.samples).collect();
    assert_eq!(samples, vec![100, 100, 50]);
    h.stop().await;
}

/// One demonstration of `strokes` strokes of `n` samples each at 1 kHz, each stroke an arc
/// shifted by `shift` (m), so that demos differ a little as real ones do.
fn long_demo(strokes: usize, n: usize, shift: f64) -> String {
    let stroke = |k: usize| {
        let t: Vec<String> = (0..n).map(|i| format!("{:.3}", i as f64 * 1e-3)).collect();
        let p: Vec<String> = (0..n)
            .map(|i| {
                let s = i as f64 / (n - 1) as f64;
                format!(
                    "[{:.5},{:.5}]",
                    0.05 * s + 0.01 * k as f64 + shift,
                    0.02 * (std::f64::consts::PI * s).sin() + shift
                )
            })
            .collect();
        format!(r#"{{"t":[{}],"p":[{}]}}"#, t.join(","), p.join(","))
    };
    let strokes: Vec<String> = (0..strokes).map(stroke).collect();
    format!(r#"{{"strokes":[{}]}}"#, strokes.join(","))
}

/// The limits a skill's uploads pass are the limits its jobs apply: three uploads of
/// 200,000 samples (the default per-upload limit) make a 600,000-sample skill, within the
/// default 1,000,000 per skill but over the learning library's own default of 500,000. The
/// job must learn it, not fail on a limit the server never told the uploader about.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_skill_the_server_accepted_is_learned_under_the_same_limits() {
    let h = Harness::start("skill-limits").await;
    let defaults = quill_server::config::ServerConfig::default();
    assert!(
        3 * defaults.max_samples_per_upload <= defaults.max_samples_per_skill
            && 3 * defaults.max_samples_per_upload > lfd::Limits::default().max_total_samples,
        "the test needs a skill over lfd's default and within the server's"
    );
    let id = new_skill(&h).await;
    let demos = h.url(&format!("/v1/skills/{id}/demos"));
    for upload in 0..3 {
        let body = long_demo(10, 20_000, upload as f64 * 1e-3);
        let (status, answer) = post(&h.client, &demos, &body).await;
        assert_eq!(status, 201, "upload {upload}: {answer}");
    }
    let listed = h.quill.demos(&id).await.unwrap();
    let stored: i64 = listed.iter().map(|d| d.samples).sum();
    assert_eq!(stored, 600_000);
    // Every demo, linear alignment and a fixed capacity keep the job short; the set's size,
    // not the method, is what is under test.
    let job = submit_job(
        &h,
        &id,
        r#"{"selection": "all", "align": "normalize", "components": 3, "dmp": {"basis": 30}}"#,
    )
    .await;
    let done = wait_for_job(&h.quill, &job, Duration::from_secs(300)).await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    let model = lfd::Skill::from_json(&h.quill.model(&id).await.unwrap()).unwrap();
    assert_eq!(model.strokes.len(), 10);
    assert_eq!(model.stats.demos, 3, "{:?}", model.stats);
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn learning_settings_are_bounded() {
    let h = Harness::start("setting-limits").await;
    let id = skill_with_demos(&h.quill, "u4eba_n3.json").await;
    let jobs = h.url(&format!("/v1/skills/{id}/jobs"));
    for (overrides, setting) in [
        (json!({"components": 65}), "components"),
        (json!({"components": 0}), "components"),
        (json!({"max_components": 65}), "max_components"),
        (json!({"iterations": 10001}), "iterations"),
        (json!({"restarts": 101}), "restarts"),
        (json!({"gmr_dt": 0.00001}), "gmr_dt"),
        (json!({"dmp": {"basis": 100000}}), "basis"),
    ] {
        let (status, body) = post(&h.client, &jobs, &overrides.to_string()).await;
        assert_eq!(status, 422, "{overrides}: {body}");
        assert!(
            problem_of(&body).detail.contains(setting),
            "{overrides}: {body}"
        );
    }
    // The same bounds hold for a skill's own settings.
    let (status, body) = post(
        &h.client,
        &h.url("/v1/skills"),
        r#"{"name": "x", "config": {"iterations": 0}}"#,
    )
    .await;
    assert_eq!(status, 422, "{body}");
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jobs_run_one_per_worker_and_the_queue_is_bounded() {
    let h = limited("job-limits", |c| {
        c.workers = 1;
        c.max_queued_jobs = 3;
    })
    .await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u4eba_n7.json").await;
    let jobs = h.url(&format!("/v1/skills/{id}/jobs"));
    // Slow enough to overlap: K chosen by BIC over 1..=6 with the generalized mixture.
    let slow = r#"{"components": "auto", "max_components": 6}"#;
    let mut accepted = Vec::new();
    let mut refused = None;
    for _ in 0..6 {
        let r = c
            .post(&jobs)
            .header("content-type", "application/json")
            .body(slow)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        let retry = r.headers().get("retry-after").cloned();
        let body: serde_json::Value = r.json().await.unwrap();
        match status {
            202 => accepted.push(crate::common::typed::<quill_wire::api::Job>(&body).id),
            503 => {
                refused = Some((body, retry));
                break;
            }
            other => panic!("{other}: {body}"),
        }
    }
    let (body, retry) = refused.expect("the fifth job at the latest is refused");
    assert!(
        problem_of(&body).detail.contains("max_queued_jobs"),
        "{body}"
    );
    assert_eq!(retry.unwrap(), "10");
    // At most one running at any moment with one worker; all of them end.
    assert!(accepted.len() >= 3, "{accepted:?}");
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let mut running = 0;
        let mut ended = 0;
        for job in &accepted {
            let state = h.quill.job(job).await.unwrap().state;
            if state == JobState::Running {
                running += 1;
            } else if state.is_final() {
                ended += 1;
            }
        }
        assert!(running <= 1, "{running} jobs running with one worker");
        if ended == accepted.len() {
            break;
        }
        assert!(Instant::now() < deadline, "jobs still running");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    for job in &accepted {
        let record = wait_for_job(&h.quill, job, Duration::from_secs(1)).await;
        assert_eq!(record.state, JobState::Succeeded, "{record:?}");
    }
    // With the queue drained, jobs are accepted again.
    assert_eq!(post(c, &jobs, "{}").await.0, 202);
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rollouts_are_bounded_in_length() {
    let h = Harness::start("rollout-limits").await;
    let c = &h.client;
    let id = skill_with_demos(&h.quill, "u4eba_n3.json").await;
    let (_, job) = post(
        c,
        &h.url(&format!("/v1/skills/{id}/jobs")),
        r#"{"model": "gmm", "components": 3}"#,
    )
    .await;
    let job = &crate::common::typed::<quill_wire::api::Job>(&job).id;
    let record = wait_for_job(&h.quill, job, Duration::from_secs(60)).await;
    assert_eq!(record.state, JobState::Succeeded, "{record:?}");
    let rollouts = h.url(&format!("/v1/skills/{id}/rollouts"));
    assert_problem(
        &post(c, &rollouts, r#"{"duration": 100, "dt": 0.0001}"#).await,
        422,
        "100000",
    );
    // Just inside the limit is served, and is what the bridge accepts.
    let (status, body) = post(c, &rollouts, r#"{"dt": 0.001, "duration": 10}"#).await;
    assert_eq!(status, 200, "{body}");
    let samples = crate::common::typed::<quill_wire::Trajectory>(&body)
        .t
        .len();
    assert!(
        (10_000..=lfd::skill::rollout::MAX_ROLLOUT_SAMPLES).contains(&samples),
        "{samples} samples"
    );
    h.stop().await;
}
