//! The running bridge: one Zenoh session, subscribers for trajectories, stop requests and the
//! robot's joint states, the control loop that ticks the [`Executor`] at the control rate and
//! publishes joint commands (JSON, and ROS1 bytes from a second session when enabled) and
//! status events, and the liveliness token `{prefix}/alive/bridge/{robot}`.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::{mpsc, watch};
use zenoh::bytes::Encoding;

use crate::command::{JointState, ros1_joint_command_key, ros1_joint_states_key};
use crate::config::{BridgeConfig, BusyPolicy, Keys};
use crate::error::{BridgeError, Rejection};
use crate::executor::{Executor, State, StatusEvent};
use crate::model::Chain;
use crate::plan::{JointPlan, plan};
use crate::plane::PlaneFrame;
use crate::trajectory::{Trajectory, paper_trajectory};

/// The robot's latest joint state as the bridge saw it.
#[derive(Debug, Clone)]
struct Latest {
    received: Instant,
    positions: Vec<f64>,
}

/// A running bridge; [`Bridge::shutdown`] stops it (holding position first if moving).
pub struct Bridge {
    shutdown: watch::Sender<bool>,
    task: tokio::task::JoinHandle<Result<(), BridgeError>>,
}

impl Bridge {
    /// Declares everything on `session` and starts the control loop. The session stays the
    /// caller's to close (a simulator may share it). With ROS1 output enabled, the bridge
    /// opens a second session from `config.zenoh_config()` for those bytes.
    pub async fn start(config: BridgeConfig, session: zenoh::Session) -> Result<Self, BridgeError> {
        config
            .plan
            .validate()
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        let chain = config
            .pen_chain()
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        let plane = config
            .plane
            .frame()
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        if !(config.state_timeout_s.is_finite() && config.state_timeout_s > 0.0) {
            return Err(BridgeError::Config(
                "state_timeout_s must be positive".into(),
            ));
        }
        // The ROS1 bytes go out from a session of their own, as zenoh-bridge-ros1 expects.
        let ros1_session = if config.ros1.enabled {
            let ros1_config = config.zenoh_config().map_err(BridgeError::Config)?;
            Some(zenoh::open(ros1_config).await.map_err(BridgeError::zenoh)?)
        } else {
            None
        };
        let (shutdown, stop_rx) = watch::channel(false);
        let wiring = Wiring::declare(&session, &config, &chain).await?;
        let task = tokio::spawn(run(
            session,
            ros1_session,
            config,
            chain,
            plane,
            wiring,
            stop_rx,
        ));
        Ok(Self { shutdown, task })
    }

    /// Stops the bridge and waits for it.
    pub async fn shutdown(self) -> Result<(), BridgeError> {
        let _ = self.shutdown.send(true);
        self.task
            .await
            .map_err(|e| BridgeError::Zenoh(e.to_string()))?
    }

    /// Waits until the bridge stops by itself (it only does on a failure).
    pub async fn join(self) -> Result<(), BridgeError> {
        self.task
            .await
            .map_err(|e| BridgeError::Zenoh(e.to_string()))?
    }

    /// A sender that shuts the bridge down (for signal handlers).
    pub fn shutdown_handle(&self) -> watch::Sender<bool> {
        self.shutdown.clone()
    }
}

/// Subscribers and shared state of one bridge.
struct Wiring {
    latest: Arc<Mutex<Option<Latest>>>,
    stop: Arc<AtomicBool>,
    trajectories: mpsc::UnboundedReceiver<Vec<u8>>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl Wiring {
    async fn declare(
        session: &zenoh::Session,
        config: &BridgeConfig,
        chain: &Chain,
    ) -> Result<Self, BridgeError> {
        let keys = config.keys();
        let latest = Arc::new(Mutex::new(None));
        let stop = Arc::new(AtomicBool::new(false));
        let (trajectory_tx, trajectories) = mpsc::unbounded_channel();

        let names = chain.joint_names().to_vec();
        let state_sink = Arc::clone(&latest);
        let json_names = names.clone();
        let states = session
            .declare_subscriber(keys.joint_states())
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                record_state(&state_sink, JointState::positions_of(&bytes, &json_names));
            })
            .await
            .map_err(BridgeError::zenoh)?;
        let mut subscribers = vec![states];
        // A real Baxter's `/robot/joint_states`, as zenoh-bridge-ros1 carries it.
        if config.ros1.enabled {
            let ros1_sink = Arc::clone(&latest);
            let ros1_states = session
                .declare_subscriber(ros1_joint_states_key(&config.ros1.namespace))
                .callback(move |sample| {
                    let bytes = sample.payload().to_bytes();
                    let picked = JointState::from_ros1(&bytes).and_then(|s| s.pick(&names));
                    record_state(&ros1_sink, picked);
                })
                .await
                .map_err(BridgeError::zenoh)?;
            subscribers.push(ros1_states);
        }
        let stop_flag = Arc::clone(&stop);
        let stops = session
            .declare_subscriber(keys.stop())
            .callback(move |_| stop_flag.store(true, Ordering::SeqCst))
            .await
            .map_err(BridgeError::zenoh)?;
        let incoming = session
            .declare_subscriber(keys.trajectory())
            .callback(move |sample| {
                let _ = trajectory_tx.send(sample.payload().to_bytes().into_owned());
            })
            .await
            .map_err(BridgeError::zenoh)?;
        subscribers.extend([stops, incoming]);
        let token = session
            .liveliness()
            .declare_token(keys.alive())
            .await
            .map_err(BridgeError::zenoh)?;
        Ok(Self {
            latest,
            stop,
            trajectories,
            _subscribers: subscribers,
            _token: token,
        })
    }
}

fn record_state(
    sink: &Mutex<Option<Latest>>,
    picked: Result<(f64, Vec<f64>), crate::error::PayloadError>,
) {
    match picked {
        Ok((_, positions)) => {
            if let Ok(mut latest) = sink.lock() {
                *latest = Some(Latest {
                    received: Instant::now(),
                    positions,
                });
            }
        }
        Err(e) => tracing::debug!(error = %e, "ignored a joint state"),
    }
}

async fn publish_status(session: &zenoh::Session, keys: &Keys, event: &StatusEvent) {
    let body = serde_json::to_string(event).unwrap_or_default();
    match event.state {
        State::Rejected | State::Stopped => {
            tracing::warn!(state = ?event.state, trajectory = %event.trajectory, reason = ?event.reason, "status")
        }
        State::Executing => {}
        _ => tracing::info!(state = ?event.state, trajectory = %event.trajectory, "status"),
    }
    if let Err(e) = session
        .put(keys.status(), body)
        .encoding(Encoding::APPLICATION_JSON)
        .await
    {
        tracing::warn!(error = %e, "status not published");
    }
}

/// An id for status events: the rollout's id, else the skill's, else a counter.
fn trajectory_id(trajectory: &Trajectory, counter: &mut u64) -> String {
    *counter += 1;
    if !trajectory.rollout.is_empty() {
        trajectory.rollout.clone()
    } else if !trajectory.skill.is_empty() {
        format!("{}#{counter}", trajectory.skill)
    } else {
        format!("trajectory#{counter}")
    }
}

type Planning = tokio::task::JoinHandle<(String, Result<JointPlan, Rejection>)>;

async fn run(
    session: zenoh::Session,
    ros1_session: Option<zenoh::Session>,
    config: BridgeConfig,
    chain: Chain,
    plane: PlaneFrame,
    mut wiring: Wiring,
    mut shutdown: watch::Receiver<bool>,
) -> Result<(), BridgeError> {
    let keys = config.keys();
    let period = Duration::from_secs_f64(1.0 / config.plan.control_rate_hz);
    let state_timeout = Duration::from_secs_f64(config.state_timeout_s);
    let ros1_key = ros1_joint_command_key(&config.ros1.namespace, config.model.arm.name());
    let mut executor = Executor::new(
        chain.joint_names().to_vec(),
        chain.limits(),
        period.as_secs_f64(),
        &chain.mid_range(),
    );
    let mut queue: VecDeque<(String, Trajectory)> = VecDeque::new();
    let mut planning: Option<Planning> = None;
    let mut counter = 0u64;
    let mut ticker = tokio::time::interval(period);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    tracing::info!(robot = %config.robot, rate_hz = config.plan.control_rate_hz, "bridge running");

    let latest_state = |wiring: &Wiring| wiring.latest.lock().ok().and_then(|l| l.clone());

    loop {
        tokio::select! {
            _ = shutdown.changed() => break,
            payload = wiring.trajectories.recv() => {
                let Some(payload) = payload else { break };
                let trajectory = match paper_trajectory(&payload) {
                    Ok(t) => t,
                    Err(e) => {
                        counter += 1;
                        let event = StatusEvent::rejected("", Rejection::Payload(e.to_string()));
                        publish_status(&session, &keys, &event).await;
                        continue;
                    }
                };
                let id = trajectory_id(&trajectory, &mut counter);
                if executor.is_busy() || planning.is_some() {
                    match config.busy {
                        BusyPolicy::Reject => {
                            let running = executor.running_id().unwrap_or("(planning)").to_string();
                            publish_status(&session, &keys, &StatusEvent::rejected(&id, Rejection::Busy(running))).await;
                        }
                        BusyPolicy::Queue => {
                            publish_status(&session, &keys, &StatusEvent::new(State::Queued, &id, 0.0)).await;
                            queue.push_back((id, trajectory));
                        }
                    }
                    continue;
                }
                planning = start_planning(&latest_state(&wiring), state_timeout, &chain, &plane, &config, id, trajectory, &session, &keys).await;
            }
            finished = wait_for(&mut planning), if planning.is_some() => {
                planning = None;
                match finished {
                    Ok((id, Ok(plan))) => match executor.start(&id, plan) {
                        Ok(event) => publish_status(&session, &keys, &event).await,
                        Err(rejection) => publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await,
                    },
                    Ok((id, Err(rejection))) => publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await,
                    Err(e) => tracing::error!(error = %e, "planning task failed"),
                }
            }
            _ = ticker.tick() => {
                if wiring.stop.swap(false, Ordering::SeqCst) {
                    executor.request_stop("stop requested");
                    for (id, _) in queue.drain(..) {
                        publish_status(&session, &keys, &StatusEvent { reason: Some("stop requested".into()), ..StatusEvent::new(State::Stopped, &id, 0.0) }).await;
                    }
                    if let Some(p) = planning.take() {
                        p.abort();
                    }
                } else if executor.is_busy() {
                    let fresh = latest_state(&wiring).is_some_and(|l| l.received.elapsed() <= state_timeout);
                    if !fresh {
                        executor.request_stop(&format!("the robot's joint state is older than {} s", config.state_timeout_s));
                    }
                }
                let tick = executor.tick();
                if let Some(command) = &tick.command {
                    let body = serde_json::to_string(command).unwrap_or_default();
                    if let Err(e) = session.put(keys.joint_command(), body).encoding(Encoding::APPLICATION_JSON).await {
                        tracing::warn!(error = %e, "joint command not published");
                    }
                    if let Some(ros1) = &ros1_session
                        && let Err(e) = ros1.put(&ros1_key, command.to_ros1()).await
                    {
                        tracing::warn!(error = %e, "ROS1 joint command not published");
                    }
                }
                let done = tick.events.iter().any(|e| e.state == State::Done);
                for event in &tick.events {
                    publish_status(&session, &keys, event).await;
                }
                if done && planning.is_none() && let Some((id, trajectory)) = queue.pop_front() {
                    planning = start_planning(&latest_state(&wiring), state_timeout, &chain, &plane, &config, id, trajectory, &session, &keys).await;
                }
            }
        }
    }
    if executor.is_busy() {
        executor.request_stop("bridge shutting down");
        let tick = executor.tick();
        if let Some(command) = tick.command {
            let body = serde_json::to_string(&command).unwrap_or_default();
            let _ = session
                .put(keys.joint_command(), body)
                .encoding(Encoding::APPLICATION_JSON)
                .await;
        }
        for event in &tick.events {
            publish_status(&session, &keys, event).await;
        }
    }
    drop(wiring);
    if let Some(ros1) = ros1_session {
        let _ = ros1.close().await;
    }
    Ok(())
}

/// The planning task's result; pending forever when none runs (that branch is disabled then).
async fn wait_for(
    planning: &mut Option<Planning>,
) -> Result<(String, Result<JointPlan, Rejection>), tokio::task::JoinError> {
    match planning {
        Some(task) => task.await,
        None => std::future::pending().await,
    }
}

/// Plans on a blocking thread from the latest fresh joint state; a missing or stale state is
/// a rejection.
#[allow(clippy::too_many_arguments)]
async fn start_planning(
    latest: &Option<Latest>,
    state_timeout: Duration,
    chain: &Chain,
    plane: &PlaneFrame,
    config: &BridgeConfig,
    id: String,
    trajectory: Trajectory,
    session: &zenoh::Session,
    keys: &Keys,
) -> Option<Planning> {
    let posture = match latest {
        Some(l) if l.received.elapsed() <= state_timeout => l.positions.clone(),
        Some(_) => {
            let rejection = Rejection::NoState(format!(
                "the last joint state is older than {} s",
                config.state_timeout_s
            ));
            publish_status(session, keys, &StatusEvent::rejected(&id, &rejection)).await;
            return None;
        }
        None => {
            let rejection = Rejection::NoState(format!(
                "no joint state received on {}",
                keys.joint_states()
            ));
            publish_status(session, keys, &StatusEvent::rejected(&id, &rejection)).await;
            return None;
        }
    };
    let (chain, plane, settings) = (chain.clone(), *plane, config.plan.clone());
    Some(tokio::task::spawn_blocking(move || {
        let result = plan(&chain, &plane, &trajectory, &posture, &settings);
        (id, result)
    }))
}
