//! The in-process rig: a Zenoh router on a free loopback port with a test client, and, as a
//! test asks, the skill server (its SQLite database in the rig's temporary directory) and the
//! robot bridge driving a simulated Baxter, all clients of that router. [`Rig::stop`] tears
//! them down in order: bridge, simulator, robot session, server, client, router.

use std::time::Duration;

use quill_bridge::{Bridge, BridgeConfig, Simulator, Trajectory};
use quill_server::RunningServer;
use quill_server::config::ServerConfig;

use quill_testkit::site::Api;
use quill_testkit::{
    Collector, TempDir, client_config, distance_to_polyline, free_port, open, router_config,
};

/// Router and test client, with the server and the simulated robot when asked for.
pub struct Rig {
    pub port: u16,
    pub router: zenoh::Session,
    pub client: zenoh::Session,
    pub server: Option<RunningServer>,
    /// The server's HTTP side (when there is a server).
    api: Option<Api>,
    pub robot_session: Option<zenoh::Session>,
    pub bridge: Option<Bridge>,
    pub simulator: Option<Simulator>,
    /// The bridge's configuration (a client of the router), also when no bridge runs.
    pub bridge_config: BridgeConfig,
    _dir: TempDir,
}

impl Rig {
    /// Router, server and, `with_robot`, a bridge driving a simulated Baxter.
    pub async fn start(with_robot: bool) -> Rig {
        Rig::assemble(true, with_robot, |_| {}).await
    }

    /// Router and a bridge driving a simulated Baxter on the default configuration as
    /// `adjust` changes it; no server.
    pub async fn robot(adjust: impl FnOnce(&mut BridgeConfig)) -> Rig {
        Rig::assemble(false, true, adjust).await
    }

    /// [`Rig::robot`] on the default configuration, collecting the bridge's status events and
    /// joint commands, settled.
    pub async fn watched() -> (Rig, Collector, Collector) {
        let rig = Rig::robot(|_| {}).await;
        let keys = rig.bridge_config.keys();
        let status = rig.collect(&keys.status()).await;
        let commands = rig.collect(&keys.joint_command()).await;
        rig.settle().await;
        (rig, status, commands)
    }

    async fn assemble(
        with_server: bool,
        with_robot: bool,
        adjust: impl FnOnce(&mut BridgeConfig),
    ) -> Rig {
        let port = free_port();
        let router = open(&router_config(port)).await;
        let dir = TempDir::new("rig");
        let (server, api) = if with_server {
            let server = quill_server::start(ServerConfig {
                listen: "127.0.0.1:0".parse().unwrap(),
                data_dir: dir.0.clone(),
                zenoh_json5: Some(client_config(port)),
                ..ServerConfig::default()
            })
            .await
            .expect("server starts");
            let api = Api::new(format!("http://{}", server.addr), reqwest::Client::new());
            (Some(server), Some(api))
        } else {
            (None, None)
        };
        let mut bridge_config = BridgeConfig {
            zenoh_json5: Some(client_config(port)),
            ..BridgeConfig::default()
        };
        adjust(&mut bridge_config);
        let (robot_session, bridge, simulator) = if with_robot {
            let session = open(&client_config(port)).await;
            let (simulator, bridge) = Simulator::with_bridge(&bridge_config, session.clone())
                .await
                .unwrap();
            (Some(session), Some(bridge), Some(simulator))
        } else {
            (None, None, None)
        };
        let client = open(&client_config(port)).await;
        Rig {
            port,
            router,
            client,
            server,
            api,
            robot_session,
            bridge,
            simulator,
            bridge_config,
            _dir: dir,
        }
    }

    /// The typed client of the rig's server.
    pub fn quill(&self) -> &quill_client::Client {
        &self.api().quill
    }

    /// The server's HTTP side; a rig started without a server has none.
    pub fn api(&self) -> &Api {
        self.api.as_ref().expect("this rig runs no server")
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.api().base)
    }

    /// A rig with the simulated `arm` (its shipped robot name, model and writing plane;
    /// Baxter's left when none) and a skill that has learned the shipped 永; the rig and the
    /// skill's id.
    async fn with_learned_yong_on(arm: Option<quill_bridge::Arm>) -> (Rig, String) {
        let world = Rig::assemble(true, true, |config| {
            if let Some(arm) = arm {
                *config = BridgeConfig {
                    zenoh_json5: config.zenoh_json5.take(),
                    ..BridgeConfig::for_arm(arm)
                };
            }
        })
        .await;
        let skill = world.skill("永").await;
        world
            .quill()
            .upload_demos(&skill, &quill_testkit::data("u6c38_n3.json"))
            .await
            .unwrap();
        world.learn(&skill, "{}").await;
        (world, skill)
    }

    /// [`Rig::with_learned_yong_on`] Baxter, collecting the robot's status events, pen samples
    /// and joint commands, settled.
    pub async fn watching_learned_yong() -> (Rig, String, Watch) {
        Rig::watching_learned_yong_on(None).await
    }

    /// [`Rig::watching_learned_yong`] with the simulated `arm` (Baxter's left when none).
    pub async fn watching_learned_yong_on(arm: Option<quill_bridge::Arm>) -> (Rig, String, Watch) {
        let (world, skill) = Rig::with_learned_yong_on(arm).await;
        let keys = world.bridge_config.keys();
        let watch = Watch {
            status: world.collect(&keys.status()).await,
            pen: world.collect(&keys.pen()).await,
            commands: world.collect(&keys.joint_command()).await,
        };
        world.settle().await;
        (world, skill, watch)
    }

    /// Creates a skill; returns its id.
    pub async fn skill(&self, name: &str) -> String {
        self.api().skill(name).await
    }

    /// Runs a learning job to the end; returns the job, which must have succeeded.
    pub async fn learn(&self, skill: &str, settings: &str) -> quill_wire::api::Job {
        self.api().learn(skill, settings).await
    }

    /// Collects JSON payloads on `key`.
    pub async fn collect(&self, key: &str) -> Collector {
        Collector::subscribe(&self.client, key).await
    }

    /// Waits until the bridge has seen joint states and subscriptions have propagated.
    pub async fn settle(&self) {
        tokio::time::sleep(Duration::from_millis(1200)).await;
    }

    /// Puts `trajectory` on the bridge's trajectory key, as the server does (waiting for room
    /// in the transmit queue rather than dropping it).
    pub async fn send(&self, trajectory: &Trajectory) {
        let body = serde_json::to_string(trajectory).unwrap();
        let key = self.bridge_config.keys().trajectory();
        quill_testkit::put_whole(&self.client, &key, body)
            .await
            .unwrap();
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

/// What a test hears from the simulated robot.
pub struct Watch {
    pub status: Collector,
    pub pen: Collector,
    pub commands: Collector,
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
pub fn worst_distance(trace: &[[f64; 2]], rollout: &Trajectory) -> f64 {
    let path: Vec<[f64; 2]> = (0..rollout.t.len()).map(|i| rollout.xy(i)).collect();
    let everywhere = vec![true; path.len()];
    trace
        .iter()
        .map(|p| distance_to_polyline(*p, &path, &everywhere))
        .fold(0.0, f64::max)
}

/// Distance from `point` to the polyline through the pen-down samples of `path`, m.
pub fn distance_to_path(point: [f64; 2], path: &Trajectory) -> f64 {
    let xy: Vec<[f64; 2]> = (0..path.t.len()).map(|i| path.xy(i)).collect();
    distance_to_polyline(point, &xy, &path.pen_down)
}
