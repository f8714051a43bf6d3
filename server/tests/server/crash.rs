//! A real `quill-server serve` process killed with SIGKILL in the middle of a learning job:
//! after a restart the job runs again and succeeds, and nothing uploaded is missing.

use quill_wire::JobState;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{TempDir, get, post, skill_with_demos, wait_for_job};

fn spawn(dir: &TempDir, port: u16) -> Child {
    Command::new(env!("CARGO_BIN_EXE_quill-server"))
        .args([
            "serve",
            "--listen",
            &format!("127.0.0.1:{port}"),
            "--data-dir",
        ])
        .arg(&dir.0)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("server starts")
}

async fn wait_healthy(client: &reqwest::Client, base: &str) {
    let started = Instant::now();
    while client.get(format!("{base}/healthz")).send().await.is_err() {
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "server did not come up"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_interrupted_by_sigkill_runs_again_after_restart() {
    let dir = TempDir::new("crash");
    let port = crate::common::free_port();
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    let quill = quill_client::Client::with_http(base.clone(), client.clone());
    let mut server = spawn(&dir, port);
    wait_healthy(&client, &base).await;
    let id = skill_with_demos(&quill, "u6c38_n7.json").await;
    // Slow enough to be caught running.
    let (status, job) = post(
        &client,
        &format!("{base}/v1/skills/{id}/jobs"),
        r#"{"components": "auto", "restarts": 4}"#,
    )
    .await;
    assert_eq!(status, 202);
    let job = crate::common::typed::<quill_wire::api::Job>(&job).id;
    let quill = quill_client::Client::with_http(base.clone(), client.clone());
    let started = Instant::now();
    loop {
        let record = quill.job(&job).await.unwrap();
        if record.state == JobState::Running {
            break;
        }
        assert_eq!(record.state, JobState::Queued);
        assert!(started.elapsed() < Duration::from_secs(20));
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    server.kill().expect("SIGKILL");
    server.wait().expect("reaped");

    let mut server = spawn(&dir, port);
    wait_healthy(&client, &base).await;
    let demos = quill.demos(&id).await.unwrap();
    assert_eq!(demos.len(), 7, "every acknowledged demo is still there");
    let done = wait_for_job(&quill, &job, Duration::from_secs(300)).await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    assert_eq!(
        done.attempts, 2,
        "it ran once before the kill and once after"
    );
    assert_eq!(
        get(&client, &format!("{base}/v1/skills/{id}/model"))
            .await
            .0,
        200
    );
    server.kill().expect("stop");
    let _ = server.wait();
}
