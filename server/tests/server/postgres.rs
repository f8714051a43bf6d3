//! The same server on PostgreSQL: the whole flow, and two servers sharing one queue without
//! ever running a job twice.

use quill_wire::JobState;

use std::time::Duration;

use crate::common::{
    Harness, TempDir, demo_count, get, post, skill_with_demos, submit_job, wait_for_job,
};
use reqwest::Method;

async fn server_on(url: &str, tag: &str) -> Harness {
    let dir = TempDir::new(tag);
    let config = quill_server::config::ServerConfig {
        database: Some(url.to_string()),
        ..crate::common::config(&dir)
    };
    Harness::with_config(Some(dir), config).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_whole_flow_on_postgresql_survives_a_restart() {
    let Some(url) = crate::common::fresh_postgres().await else {
        return;
    };
    let h = server_on(&url, "pg-flow").await;
    let id = skill_with_demos(&h.quill, "u4eba_n3.json").await;
    let done = h.api.learn(&id, r#"{"components": 3}"#).await;
    let job = done.id.clone();
    let (status, trajectory) = post(
        &h.client,
        &h.url(&format!("/v1/skills/{id}/rollouts")),
        "{}",
    )
    .await;
    assert_eq!(status, 200, "{trajectory}");
    h.stop().await;
    let h = server_on(&url, "pg-flow-2").await;
    assert_eq!(demo_count(&h, &id).await, 3);
    assert_eq!(
        get(&h.client, &h.url(&format!("/v1/skills/{id}/model")))
            .await
            .0,
        200
    );
    let r = h.send(Method::DELETE, &format!("/v1/skills/{id}")).await;
    assert_eq!(r.status().as_u16(), 204);
    assert_eq!(
        get(&h.client, &h.url(&format!("/v1/jobs/{job}"))).await.0,
        404
    );
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_servers_share_one_queue_and_run_each_job_once() {
    let Some(url) = crate::common::fresh_postgres().await else {
        return;
    };
    let a = server_on(&url, "pg-a").await;
    let b = server_on(&url, "pg-b").await;
    let id = skill_with_demos(&a.quill, "u6c38_n3.json").await;
    let mut jobs = Vec::new();
    for i in 0..8 {
        // Submitted through both servers.
        let h = if i % 2 == 0 { &a } else { &b };
        jobs.push(submit_job(h, &id, r#"{"components": 3}"#).await);
    }
    for job in &jobs {
        let done = wait_for_job(&a.quill, job, Duration::from_secs(120)).await;
        assert_eq!(done.state, JobState::Succeeded, "{done:?}");
        assert_eq!(done.attempts, 1, "job {job} ran more than once: {done:?}");
    }
    let succeeded = |text: &serde_json::Value| -> u64 {
        text.as_str()
            .unwrap()
            .lines()
            .find_map(|l| l.strip_prefix("quill_jobs_succeeded_total "))
            .unwrap()
            .parse()
            .unwrap()
    };
    let (_, ma) = get(&a.client, &a.url("/metrics")).await;
    let (_, mb) = get(&b.client, &b.url("/metrics")).await;
    assert_eq!(
        succeeded(&ma) + succeeded(&mb),
        8,
        "every job ran exactly once across the two servers"
    );
    a.stop().await;
    b.stop().await;
}
