//! A Quill site on loopback for the cross-process tests and the reliability runs: a Zenoh
//! router (in this process, or a process of its own that can be killed), the client
//! configuration the programs read, Quill's programs as child processes, and the HTTP side of
//! a server process.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::process::Child;
use crate::{Collector, TempDir, client_config, data, free_port, open, router_config};

/// The HTTP side of a server process.
pub struct Api {
    pub base: String,
    pub http: reqwest::Client,
    /// The typed client of the same server: what a test reads a response through.
    pub quill: quill_client::Client,
}

impl Api {
    /// The HTTP side of the server at `base`.
    pub fn new(base: String, http: reqwest::Client) -> Api {
        Api {
            quill: quill_client::Client::with_http(base.clone(), http.clone()),
            base,
            http,
        }
    }

    /// Sends a request; the body, when present, as JSON. The response body is parsed as JSON
    /// when it is JSON, otherwise kept as a string.
    pub async fn request(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<&str>,
    ) -> (u16, serde_json::Value) {
        self.try_request(method, path, body)
            .await
            .unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// Like [`Api::request`], with transport errors (a server that is down) as `Err`.
    pub async fn try_request(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<&str>,
    ) -> Result<(u16, serde_json::Value), reqwest::Error> {
        let mut request = self.http.request(method, format!("{}{path}", self.base));
        if let Some(body) = body {
            request = request
                .header("content-type", "application/json")
                .body(body.to_string());
        }
        crate::http::answer(request.send().await?).await
    }

    pub async fn get(&self, path: &str) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::GET, path, None).await
    }

    pub async fn post(&self, path: &str, body: &str) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::POST, path, Some(body)).await
    }

    /// Creates a skill; returns its id.
    pub async fn skill(&self, name: &str) -> String {
        let skill = self
            .quill
            .create_skill(&quill_wire::api::CreateSkill {
                name: name.into(),
                ..Default::default()
            })
            .await
            .unwrap_or_else(|e| panic!("creating skill {name}: {e}"));
        skill.id
    }

    /// Waits for `/healthz` to answer.
    pub async fn wait_up(&self, server: &mut Child) {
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

    /// Waits until job `job` ends; returns it.
    pub async fn wait_job(&self, job: &str, timeout: Duration) -> quill_wire::api::Job {
        self.quill
            .wait_for_job(job, timeout)
            .await
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Uploads the shipped demos `file` to a new skill `name` and learns it with `settings`;
    /// returns the skill id.
    pub async fn learned(&self, name: &str, file: &str, settings: &str) -> String {
        let skill = self.skill(name).await;
        self.upload_and_learn(&skill, file, settings).await;
        skill
    }

    /// Uploads the shipped demos `file` to a new skill that writes `glyph` (named after it)
    /// and learns it on the defaults; returns the skill id.
    pub async fn learned_glyph(&self, glyph: &str, file: &str) -> String {
        let skill = self
            .quill
            .create_skill(&quill_wire::api::CreateSkill {
                name: glyph.into(),
                glyph: Some(glyph.into()),
                config: None,
            })
            .await
            .unwrap_or_else(|e| panic!("creating skill {glyph}: {e}"));
        assert_eq!(skill.glyph.as_deref(), Some(glyph), "{skill:?}");
        self.upload_and_learn(&skill.id, file, "{}").await;
        skill.id
    }

    async fn upload_and_learn(&self, skill: &str, file: &str, settings: &str) {
        self.quill
            .upload_demos(skill, &data(file))
            .await
            .unwrap_or_else(|e| panic!("uploading {file}: {e}"));
        self.learn(skill, settings).await;
    }

    /// Runs a learning job of `skill` with `settings` to the end; returns the job, which
    /// must have succeeded.
    pub async fn learn(&self, skill: &str, settings: &str) -> quill_wire::api::Job {
        let settings: serde_json::Value =
            serde_json::from_str(settings).unwrap_or_else(|e| panic!("settings {settings}: {e}"));
        let job = self
            .quill
            .start_job_with(skill, &settings)
            .await
            .unwrap_or_else(|e| panic!("{e}"));
        let job = self.wait_job(&job.id, Duration::from_secs(120)).await;
        assert_eq!(job.state, quill_wire::JobState::Succeeded, "{job:?}");
        job
    }

    /// Uploads the shipped 永 demos to a new skill and learns it; returns the skill id.
    pub async fn learned_yong(&self) -> String {
        self.learned("永", "u6c38_n3.json", "{}").await
    }

    /// The shipped 人 demos (3) learned quickly (a Gaussian mixture of 3): a skill for runs
    /// that need one, not its quality.
    pub async fn learned_ren(&self) -> String {
        self.learned(
            "人",
            "u4eba_n3.json",
            r#"{"model": "gmm", "components": 3}"#,
        )
        .await
    }

    /// Rolls `skill` out to `robot` (the server publishes it on the robot's trajectory key),
    /// which the server must accept for it (202); returns the rollout document.
    pub async fn send_rollout(&self, skill: &str, robot: &str) -> quill_wire::Trajectory {
        let sent = self
            .quill
            .rollout(skill, &serde_json::json!({ "robot": robot }))
            .await
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(sent.status, 202, "{:?}", sent.location);
        sent.body
    }

    /// Rolls `skill` out to `robot` (the server publishes it on the robot's trajectory key)
    /// and waits on `status` for the bridge's final state, which must be `done` for this
    /// rollout; returns the rollout document and the status events seen.
    pub async fn roll_out_done(
        &self,
        skill: &str,
        robot: &str,
        status: &mut Collector,
    ) -> (quill_wire::Trajectory, Vec<serde_json::Value>) {
        let rollout = self.send_rollout(skill, robot).await;
        let seen = status
            .until_state(&["done", "rejected", "stopped"], Duration::from_secs(90))
            .await;
        let last = seen.last().unwrap();
        assert_eq!(last["state"], "done", "{seen:?}");
        assert_eq!(last["trajectory"], rollout.rollout.as_str());
        (rollout, seen)
    }

    /// Waits (30 s at most) until the server reports the site's bridge, `baxter-left`, alive;
    /// returns the time that took.
    pub async fn wait_bridge(&self) -> Duration {
        self.wait_robot("baxter-left", true, Duration::from_secs(30))
            .await
    }

    /// Waits until the server reports `robot` alive (`true`) or gone (`false`); returns the
    /// time that took.
    pub async fn wait_robot(&self, robot: &str, alive: bool, timeout: Duration) -> Duration {
        let started = Instant::now();
        loop {
            let presence = self.quill.robot(robot).await;
            if presence.as_ref().is_ok_and(|p| p.alive == alive) {
                return started.elapsed();
            }
            assert!(
                started.elapsed() < timeout,
                "the server does not report {robot} alive={alive} within {timeout:?}: {presence:?}"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

/// Where the site's router runs.
enum Router {
    /// A session of this process, closed and reopened to restart it.
    InProcess(Option<zenoh::Session>),
    /// A process of its own (`program router --port P`), killed with SIGKILL to restart it.
    Process { program: PathBuf, child: Child },
}

/// A site on loopback: the router, this process's own client session, and a directory with
/// the client configuration the programs read.
pub struct Site {
    pub port: u16,
    router: Router,
    pub client: zenoh::Session,
    dir: TempDir,
    pub zenoh_file: String,
}

impl Site {
    /// A site whose router is a session of this process.
    pub async fn start(tag: &str) -> Site {
        let port = free_port();
        let router = Router::InProcess(Some(open(&router_config(port)).await));
        Self::around(TempDir::new(tag), port, router).await
    }

    /// A site whose router is the process `program router --port P` (the reliability runs
    /// re-execute themselves), so that it can be killed outright.
    pub async fn with_router_process(tag: &str, program: PathBuf) -> Site {
        let port = free_port();
        let dir = TempDir::new(tag);
        let mut child = Self::spawn_router(&program, port, &dir.0);
        wait_listening(&mut child, port).await;
        Self::around(dir, port, Router::Process { program, child }).await
    }

    fn spawn_router(program: &Path, port: u16, dir: &Path) -> Child {
        Child::spawn_path(
            program,
            "router",
            &["router", "--port", &port.to_string()],
            dir,
        )
    }

    async fn around(dir: TempDir, port: u16, router: Router) -> Site {
        let zenoh_file = dir.0.join("zenoh-client.json5");
        std::fs::write(&zenoh_file, client_config(port)).unwrap();
        let client = open(&client_config(port)).await;
        Site {
            port,
            router,
            client,
            zenoh_file: zenoh_file.display().to_string(),
            dir,
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir.0
    }

    /// `quill-server serve` on a free port with its data under the site's directory, as a
    /// client of the router (or with Zenoh off).
    pub fn server(&self) -> (Child, Api) {
        self.server_on(free_port(), true)
    }

    /// `quill-server serve` on `http_port`, with the site's data directory, so that a
    /// restarted server finds what the last one stored.
    pub fn server_on(&self, http_port: u16, zenoh: bool) -> (Child, Api) {
        let listen = format!("127.0.0.1:{http_port}");
        let data_dir = self.dir().join("server-data");
        let zenoh = if zenoh {
            self.zenoh_file.as_str()
        } else {
            "off"
        };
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
                zenoh,
            ],
            self.dir(),
        );
        let api = Api::new(
            format!("http://{listen}"),
            reqwest::Client::builder()
                .timeout(Duration::from_secs(60))
                .build()
                .unwrap(),
        );
        (child, api)
    }

    /// `quill-bridge run --sim` for Baxter's left arm.
    pub fn bridge(&self) -> Child {
        self.bridge_with(&["--sim"])
    }

    /// `quill-bridge run` with `args` added.
    pub fn bridge_with(&self, args: &[&str]) -> Child {
        let mut all = vec!["run", "--zenoh", &self.zenoh_file];
        all.extend_from_slice(args);
        Child::spawn("quill-bridge", "bridge", &all, self.dir())
    }

    /// Collects JSON payloads on `key` through this process's own session.
    pub async fn collect(&self, key: &str) -> Collector {
        Collector::subscribe(&self.client, key).await
    }

    /// Stops the router (closes it, or kills its process) and starts a new one on the same
    /// port after `down`.
    pub async fn restart_router(&mut self, down: Duration) {
        match &mut self.router {
            Router::InProcess(router) => {
                if let Some(router) = router.take() {
                    router.close().await.unwrap();
                }
                tokio::time::sleep(down).await;
                let deadline = Instant::now() + Duration::from_secs(10);
                loop {
                    match zenoh::open(zenoh::Config::from_json5(&router_config(self.port)).unwrap())
                        .await
                    {
                        Ok(session) => {
                            *router = Some(session);
                            return;
                        }
                        Err(e) => {
                            assert!(Instant::now() < deadline, "the router cannot restart: {e}");
                            tokio::time::sleep(Duration::from_millis(200)).await;
                        }
                    }
                }
            }
            Router::Process { program, child } => {
                child.signal("KILL");
                child.wait(Duration::from_secs(10));
                tokio::time::sleep(down).await;
                *child = Self::spawn_router(program, self.port, &self.dir.0);
                wait_listening(child, self.port).await;
            }
        }
    }

    pub async fn stop(mut self) {
        self.client.close().await.unwrap();
        if let Router::InProcess(router) = &mut self.router
            && let Some(router) = router.take()
        {
            router.close().await.unwrap();
        }
    }
}

/// Waits until `router` accepts connections on `port`.
async fn wait_listening(router: &mut Child, port: u16) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        router.assert_running();
        assert!(Instant::now() < deadline, "the router does not listen");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
