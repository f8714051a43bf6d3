//! Harness of Quill's end-to-end tests: a Zenoh router on a free loopback port, the skill
//! server and the robot bridge (with its simulated Baxter) as clients of it, HTTP helpers,
//! and collectors for Zenoh keys.
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

pub mod process;
pub mod site;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use quill_bridge::{Bridge, BridgeConfig, Simulator};
use quill_server::RunningServer;
use quill_server::config::ServerConfig;
use tokio::sync::mpsc;

/// A free loopback port (bound and released).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A router listening on `port` of 127.0.0.1, no scouting.
pub fn router_config(port: u16) -> String {
    format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
             scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
    )
}

/// A client of the router on `port`.
pub fn client_config(port: u16) -> String {
    format!(
        r#"{{ mode: "client", connect: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
             scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
    )
}

pub async fn open(json5: &str) -> zenoh::Session {
    zenoh::open(zenoh::Config::from_json5(json5).unwrap())
        .await
        .unwrap()
}

/// The shipped data file `name`.
pub fn data(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../data/{name}",
        std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
    ))
    .expect("data file")
}

/// A temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("quill-e2e-{tag}-{}", uuid::Uuid::new_v4().simple()));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Router, server, optional bridge + simulator, and a test client session.
pub struct World {
    pub port: u16,
    pub router: zenoh::Session,
    pub client: zenoh::Session,
    pub server: Option<RunningServer>,
    /// The server's HTTP side.
    pub api: site::Api,
    pub robot_session: Option<zenoh::Session>,
    pub bridge: Option<Bridge>,
    pub simulator: Option<Simulator>,
    pub bridge_config: BridgeConfig,
    _dir: TempDir,
}

impl World {
    pub async fn start(with_robot: bool) -> World {
        let port = free_port();
        let router = open(&router_config(port)).await;
        let dir = TempDir::new("world");
        let server = quill_server::start(ServerConfig {
            listen: "127.0.0.1:0".parse().unwrap(),
            data_dir: dir.0.clone(),
            zenoh_json5: Some(client_config(port)),
            ..ServerConfig::default()
        })
        .await
        .expect("server starts");
        let base = format!("http://{}", server.addr);
        let bridge_config = BridgeConfig {
            zenoh_json5: Some(client_config(port)),
            ..BridgeConfig::default()
        };
        let (robot_session, bridge, simulator) = if with_robot {
            let session = open(&client_config(port)).await;
            let simulator = Simulator::start(&bridge_config, session.clone(), None)
                .await
                .unwrap();
            let bridge = Bridge::start(bridge_config.clone(), session.clone())
                .await
                .unwrap();
            (Some(session), Some(bridge), Some(simulator))
        } else {
            (None, None, None)
        };
        let client = open(&client_config(port)).await;
        World {
            port,
            router,
            client,
            server: Some(server),
            api: site::Api {
                base,
                http: reqwest::Client::new(),
            },
            robot_session,
            bridge,
            simulator,
            bridge_config,
            _dir: dir,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.api.base)
    }

    pub async fn post(&self, path: &str, body: &str) -> (u16, serde_json::Value) {
        self.api.post(path, body).await
    }

    pub async fn get(&self, path: &str) -> (u16, serde_json::Value) {
        self.api.get(path).await
    }

    /// Creates a skill; returns its id.
    pub async fn skill(&self, name: &str) -> String {
        self.api.skill(name).await
    }

    /// Runs a learning job to the end; returns the job, which must have succeeded.
    pub async fn learn(&self, skill: &str, settings: &str) -> serde_json::Value {
        self.api.learn(skill, settings).await
    }

    /// Collects JSON payloads on `key`.
    pub async fn collect(&self, key: &str) -> Collector {
        Collector::subscribe(&self.client, key).await
    }

    pub async fn stop(mut self) {
        if let Some(bridge) = self.bridge.take() {
            bridge.shutdown().await.unwrap();
        }
        if let Some(simulator) = self.simulator.take() {
            simulator.shutdown().await.unwrap();
        }
        if let Some(session) = self.robot_session.take() {
            session.close().await.unwrap();
        }
        if let Some(server) = self.server.take() {
            server.shutdown().await;
        }
        self.client.close().await.unwrap();
        self.router.close().await.unwrap();
    }
}

/// JSON payloads received on one key.
pub struct Collector {
    pub rx: mpsc::UnboundedReceiver<serde_json::Value>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl Collector {
    /// Subscribes `session` to `key`; payloads that are not JSON arrive as `null`.
    pub async fn subscribe(session: &zenoh::Session, key: &str) -> Collector {
        let (tx, rx) = mpsc::unbounded_channel();
        let subscriber = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let value = serde_json::from_slice(&sample.payload().to_bytes())
                    .unwrap_or(serde_json::Value::Null);
                let _ = tx.send(value);
            })
            .await
            .unwrap();
        Collector {
            rx,
            _subscriber: subscriber,
        }
    }

    pub fn drain(&mut self) -> Vec<serde_json::Value> {
        let mut out = Vec::new();
        while let Ok(value) = self.rx.try_recv() {
            out.push(value);
        }
        out
    }

    /// Waits for a payload whose `state` is one of `states`; returns all seen.
    pub async fn until_state(
        &mut self,
        states: &[&str],
        timeout: Duration,
    ) -> Vec<serde_json::Value> {
        let deadline = Instant::now() + timeout;
        let mut seen = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match tokio::time::timeout(left, self.rx.recv()).await {
                Ok(Some(value)) => {
                    let done = states.iter().any(|s| value["state"] == *s);
                    seen.push(value);
                    if done {
                        return seen;
                    }
                }
                _ => panic!("no state in {states:?} within {timeout:?}; saw {seen:?}"),
            }
        }
    }
}

/// The pen-down samples of the simulator's pen trace collected so far, m on the paper.
pub fn pen_trace(pen: &mut Collector) -> Vec<[f64; 2]> {
    pen.drain()
        .into_iter()
        .filter(|p| p["down"] == true)
        .map(|p| serde_json::from_value(p["xy"].clone()).unwrap())
        .collect()
}

/// The farthest `trace` strays from the whole requested path of `rollout` (pen-up moves
/// included: where a stroke ends moving, the pen lifts off along them), m.
pub fn worst_distance(trace: &[[f64; 2]], rollout: &serde_json::Value) -> f64 {
    let path: Vec<[f64; 2]> = serde_json::from_value(rollout["p"].clone()).unwrap();
    let everywhere = vec![true; path.len()];
    trace
        .iter()
        .map(|p| distance_to_polyline(*p, &path, &everywhere))
        .fold(0.0, f64::max)
}

/// Distance from `point` to the polyline through consecutive points of `path` for which
/// `keep` holds at both ends, m.
pub fn distance_to_polyline(point: [f64; 2], path: &[[f64; 2]], keep: &[bool]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 1..path.len() {
        if !(keep[i] && keep[i - 1]) {
            continue;
        }
        let (a, b) = (path[i - 1], path[i]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length2 = dx * dx + dy * dy;
        let u = if length2 > 0.0 {
            (((point[0] - a[0]) * dx + (point[1] - a[1]) * dy) / length2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (x, y) = (a[0] + u * dx, a[1] + u * dy);
        best = best.min(((point[0] - x).powi(2) + (point[1] - y).powi(2)).sqrt());
    }
    best
}

/// `rerun rrd verify` on `file`, then its entity summary (`{path: {rows, static,
/// timelines}}`) from rerun's own reader, with the rerun-sdk Python that `QUILL_RERUN_PYTHON`
/// names (`.ci/run` installs it). `None` outside CI when it is not set.
pub fn rerun_read_back(file: &std::path::Path) -> Option<serde_json::Value> {
    let python = match std::env::var("QUILL_RERUN_PYTHON") {
        Ok(p) if !p.is_empty() => PathBuf::from(p),
        _ => {
            assert!(
                std::env::var("CI").is_err(),
                "QUILL_RERUN_PYTHON must name rerun-sdk's Python under CI"
            );
            eprintln!("QUILL_RERUN_PYTHON is not set: the recording is not read back");
            return None;
        }
    };
    let verify = std::process::Command::new(python.with_file_name("rerun"))
        .args(["rrd", "verify"])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify: {}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let out = std::process::Command::new(&python)
        .arg(format!(
            "{}/../scripts/rrd-summary.py",
            std::env::var("CARGO_MANIFEST_DIR")
                .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
        ))
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rrd-summary: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}
