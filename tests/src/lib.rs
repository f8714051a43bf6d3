//! Harness of Quill's end-to-end tests: the rig (a Zenoh router on a free loopback port, the
//! skill server and the robot bridge with its simulated Baxter as clients of it) and HTTP
//! helpers, on top of what every test site shares (`quill_testkit`, re-exported here).
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

pub mod process;
pub mod site;

use quill_bridge::{Bridge, BridgeConfig, Simulator};
use quill_server::RunningServer;
use quill_server::config::ServerConfig;
pub use quill_testkit::{
    Collector, TempDir, client_config, data, distance_to_polyline, free_port, nearest_distance,
    open, rerun_read_back, router_config, workspace_root,
};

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

/// The pen-down samples of the simulator's pen trace collected so far, m on the paper.
pub fn pen_trace(pen: &mut Collector) -> Vec<[f64; 2]> {
    pen.values()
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
