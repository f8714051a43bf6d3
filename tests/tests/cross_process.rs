//! Quill's programs as separate processes — `quill-server serve`, `quill-bridge run --sim`,
//! `quill-viewer record` — joined by a Zenoh router on loopback (in this test process) and
//! driven over HTTP, as a site would run them: the whole loop with the bridge started after
//! the server, a router restart in the middle, and a bridge killed while it writes.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::path::Path;
use std::time::{Duration, Instant};

use quill_e2e::process::Child;
use quill_e2e::{
    Collector, TempDir, client_config, data, free_port, open, pen_trace, rerun_read_back,
    router_config, worst_distance,
};

/// The HTTP side of the server process.
struct Api {
    base: String,
    http: reqwest::Client,
}

impl Api {
    async fn request(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<&str>,
    ) -> (u16, serde_json::Value) {
        let mut request = self.http.request(method, format!("{}{path}", self.base));
        if let Some(body) = body {
            request = request
                .header("content-type", "application/json")
                .body(body.to_string());
        }
        let response = request.send().await.unwrap();
        let status = response.status().as_u16();
        let text = response.text().await.unwrap();
        (
            status,
            serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
        )
    }

    async fn get(&self, path: &str) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::GET, path, None).await
    }

    async fn post(&self, path: &str, body: &str) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::POST, path, Some(body)).await
    }

    /// Waits for `/healthz` to answer.
    async fn wait_up(&self, server: &mut Child) {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            server.assert_running();
            if let Ok(r) = self.http.get(format!("{}/healthz", self.base)).send().await
                && r.status().is_success()
            {
                return;
            }
            assert!(Instant::now() < deadline, "the server never answered");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Uploads the shipped 永 demos to a new skill and learns it; returns the skill id.
    async fn learned_yong(&self) -> String {
        let (status, skill) = self.post("/v1/skills", r#"{"name": "永"}"#).await;
        assert_eq!(status, 201, "{skill}");
        let skill = skill["id"].as_str().unwrap().to_string();
        let (status, body) = self
            .post(&format!("/v1/skills/{skill}/demos"), &data("u6c38_n3.json"))
            .await;
        assert_eq!(status, 201, "{body}");
        let (status, job) = self.post(&format!("/v1/skills/{skill}/jobs"), "{}").await;
        assert_eq!(status, 202, "{job}");
        let job = job["id"].as_str().unwrap().to_string();
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let (_, record) = self.get(&format!("/v1/jobs/{job}")).await;
            match record["state"].as_str() {
                Some("succeeded") => return skill,
                Some("failed" | "cancelled") => panic!("the job ended {record}"),
                _ => {}
            }
            assert!(Instant::now() < deadline, "job still {}", record["state"]);
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Waits until the server reports `robot` alive (`true`) or gone (`false`); returns the
    /// time that took.
    async fn wait_robot(&self, robot: &str, alive: bool, timeout: Duration) -> Duration {
        let started = Instant::now();
        loop {
            let (status, presence) = self.get(&format!("/v1/robots/{robot}")).await;
            if status == 200 && presence["alive"] == alive {
                return started.elapsed();
            }
            assert!(
                started.elapsed() < timeout,
                "the server does not report {robot} alive={alive} within {timeout:?}: {status} {presence}"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

/// A site on loopback: the router in this process, the test's own client session, and a
/// directory with the client configuration the programs read.
struct Site {
    port: u16,
    router: Option<zenoh::Session>,
    client: zenoh::Session,
    dir: TempDir,
    zenoh_file: String,
}

impl Site {
    async fn start(tag: &str) -> Site {
        let port = free_port();
        let router = open(&router_config(port)).await;
        let dir = TempDir::new(tag);
        let zenoh_file = dir.0.join("zenoh-client.json5");
        std::fs::write(&zenoh_file, client_config(port)).unwrap();
        let client = open(&client_config(port)).await;
        Site {
            port,
            router: Some(router),
            client,
            zenoh_file: zenoh_file.display().to_string(),
            dir,
        }
    }

    fn dir(&self) -> &Path {
        &self.dir.0
    }

    fn server(&self) -> (Child, Api) {
        let http_port = free_port();
        let listen = format!("127.0.0.1:{http_port}");
        let data_dir = self.dir().join("server-data");
        let child = Child::spawn(
            "quill-server",
            "server",
            &[
                "serve",
                "--listen",
                &listen,
                "--data-dir",
                data_dir.to_str().unwrap(),
                "--zenoh",
                &self.zenoh_file,
            ],
            self.dir(),
        );
        let api = Api {
            base: format!("http://{listen}"),
            http: reqwest::Client::new(),
        };
        (child, api)
    }

    fn bridge(&self) -> Child {
        Child::spawn(
            "quill-bridge",
            "bridge",
            &["run", "--sim", "--zenoh", &self.zenoh_file],
            self.dir(),
        )
    }

    /// Collects JSON payloads on `key` through the test's own session.
    async fn collect(&self, key: &str) -> Collector {
        Collector::subscribe(&self.client, key).await
    }

    /// Stops the router and starts a new one on the same port.
    async fn restart_router(&mut self) {
        if let Some(router) = self.router.take() {
            router.close().await.unwrap();
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match zenoh::open(zenoh::Config::from_json5(&router_config(self.port)).unwrap()).await {
                Ok(router) => {
                    self.router = Some(router);
                    return;
                }
                Err(e) => {
                    assert!(Instant::now() < deadline, "the router cannot restart: {e}");
                    tokio::time::sleep(Duration::from_millis(200)).await;
                }
            }
        }
    }

    async fn stop(mut self) {
        self.client.close().await.unwrap();
        if let Some(router) = self.router.take() {
            router.close().await.unwrap();
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_whole_loop_runs_across_processes_with_the_bridge_started_after_the_server() {
    let site = Site::start("loop").await;
    let (mut server, api) = site.server();
    api.wait_up(&mut server).await;
    let skill = api.learned_yong().await;
    let (_, robots) = api.get("/v1/robots").await;
    assert_eq!(robots["robots"], serde_json::json!([]), "no bridge yet");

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
    let seen_after = api
        .wait_robot("baxter-left", true, Duration::from_secs(30))
        .await;
    eprintln!("the server saw the bridge after {seen_after:?}");
    bridge.assert_running();
    recorder.assert_running();

    let mut status = site.collect("quill/robots/baxter-left/status").await;
    let mut pen = site.collect("quill/robots/baxter-left/pen").await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (code, rollout) = api
        .post(
            &format!("/v1/skills/{skill}/rollouts"),
            r#"{"robot": "baxter-left"}"#,
        )
        .await;
    assert_eq!(code, 200, "{rollout}");
    let seen = status
        .until_state(&["done", "rejected", "stopped"], Duration::from_secs(90))
        .await;
    assert_eq!(seen.last().unwrap()["state"], "done", "{seen:?}");
    assert_eq!(seen.last().unwrap()["trajectory"], rollout["rollout"]);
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
    let (_, presence) = api.get("/v1/robots/baxter-left").await;
    assert_eq!(presence["status"]["state"], "done", "{presence}");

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

    bridge.signal("TERM");
    assert!(
        bridge.wait(Duration::from_secs(20)).success(),
        "{}",
        bridge.log()
    );
    api.wait_robot("baxter-left", false, Duration::from_secs(10))
        .await;
    server.signal("TERM");
    assert!(
        server.wait(Duration::from_secs(30)).success(),
        "{}",
        server.log()
    );
    site.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_outlive_a_router_restart_and_a_killed_bridge_is_reported_gone() {
    let mut site = Site::start("faults").await;
    let (mut server, api) = site.server();
    let mut bridge = site.bridge();
    api.wait_up(&mut server).await;
    let skill = api.learned_yong().await;
    api.wait_robot("baxter-left", true, Duration::from_secs(30))
        .await;

    // The router goes away and comes back on the same port: the server reports the robot
    // gone, then back once the clients have reconnected.
    let (_, before) = api.get("/v1/robots/baxter-left").await;
    let since_before = before["since_ms"].as_i64().unwrap();
    site.restart_router().await;
    let restarted = Instant::now();
    // Back means a new token seen after the restart, not the old one never noticed gone.
    loop {
        let (_, presence) = api.get("/v1/robots/baxter-left").await;
        if presence["alive"] == true && presence["since_ms"].as_i64().unwrap() > since_before {
            break;
        }
        assert!(
            restarted.elapsed() < Duration::from_secs(60),
            "the robot never came back after the router restart: {presence}"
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
    let small = r#"{"robot": "baxter-left", "scale": 0.5, "duration": 0.6}"#;
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut posted = Vec::new();
    let event = loop {
        let (code, rollout) = api
            .post(&format!("/v1/skills/{skill}/rollouts"), small)
            .await;
        assert_eq!(code, 200, "{rollout}");
        posted.push(rollout["rollout"].clone());
        // The server's publisher may still be rejoining the new router: retry until the
        // bridge acknowledges a rollout.
        match tokio::time::timeout(Duration::from_secs(5), status.rx.recv()).await {
            Ok(Some(event)) => break event,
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
    let (code, rollout) = api
        .post(
            &format!("/v1/skills/{skill}/rollouts"),
            r#"{"robot": "baxter-left"}"#,
        )
        .await;
    assert_eq!(code, 200, "{rollout}");
    loop {
        let seen = status
            .until_state(&["executing", "rejected"], Duration::from_secs(30))
            .await;
        let last = seen.last().unwrap();
        assert_eq!(last["state"], "executing", "{seen:?}");
        if last["trajectory"] == rollout["rollout"] {
            break;
        }
    }
    bridge.signal("KILL");
    bridge.wait(Duration::from_secs(10));
    let gone_after = api
        .wait_robot("baxter-left", false, Duration::from_secs(30))
        .await;
    eprintln!("robot reported gone {gone_after:?} after SIGKILL");
    let (_, presence) = api.get("/v1/robots/baxter-left").await;
    assert!(presence["gone_ms"].as_i64().is_some(), "{presence}");
    assert_eq!(presence["status"]["state"], "executing", "{presence}");

    server.signal("TERM");
    assert!(
        server.wait(Duration::from_secs(30)).success(),
        "{}",
        server.log()
    );
    site.stop().await;
}
