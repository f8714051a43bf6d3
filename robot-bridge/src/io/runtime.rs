//! The running bridge: one Zenoh session, subscribers for trajectories, stop requests and the
//! robot's joint states, the control loop that ticks the [`Executor`] at the control rate and
//! publishes joint commands (JSON, and ROS1 bytes from a second session when enabled) and
//! status events, and the liveliness token `{prefix}/alive/bridge/{robot}`. With a ROS 2 arm
//! (`[ros2]`), the joint states come from its `sensor_msgs/msg/JointState` topic, and a
//! checked plan goes to its controller: whole, then followed through the joint states by a
//! [`Follower`], or streamed as positions.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::{mpsc, watch};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;

use crate::error::{BridgeError, Rejection};
use crate::geometry::model::Chain;
use crate::geometry::plane::PlaneFrame;
use crate::io::config::{BridgeConfig, BusyPolicy, Keys, Ros2Mode};
use crate::io::ros2::link::Listeners;
use crate::io::ros2::{
    Follower, JointStateMessage, Outcome, Ros2Link, hold_message, replacement_message,
    trajectory_message,
};
use crate::io::stoppable::Stoppable;
use crate::io::writing::{Assembly, plan_writing};
use crate::planning::command::{JointState, ros1_joint_command_key, ros1_joint_states_key};
use crate::planning::executor::{Executor, State, StatusEvent};
use crate::planning::plan::{JointPlan, PlanSettings, plan};
use crate::planning::splice::{Splice, retime, splice_continuation, splice_plane};
use crate::planning::trajectory::{Trajectory, paper_trajectory};

/// The longest `state_timeout_s` a bridge takes, s.
pub const MAX_STATE_TIMEOUT_S: f64 = 60.0;

/// The robot's latest joint state as the bridge saw it.
#[derive(Debug, Clone)]
struct Latest {
    received: Instant,
    positions: Vec<f64>,
}

/// A running bridge; [`Bridge::shutdown`] stops it (holding position first if moving).
pub struct Bridge {
    running: Stoppable,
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
        let (chain, plane) = config.pen_chain_and_plane()?;
        if !(config.state_timeout_s.is_finite() && config.state_timeout_s > 0.0) {
            return Err(BridgeError::Config(
                "state_timeout_s must be positive".into(),
            ));
        }
        if config.state_timeout_s > MAX_STATE_TIMEOUT_S {
            return Err(BridgeError::Config(format!(
                "state_timeout_s is {}, over its limit of {MAX_STATE_TIMEOUT_S} s: a bridge \
                 that waits longer for a joint state cannot tell a silent robot from a slow one",
                crate::error::readable(config.state_timeout_s)
            )));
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
        let running = Stoppable::new(shutdown, task);
        Ok(Self { running })
    }

    /// Stops the bridge and waits for it.
    pub async fn shutdown(self) -> Result<(), BridgeError> {
        self.running.stop().await
    }

    /// Waits until the bridge stops by itself (it only does on a failure).
    pub async fn join(self) -> Result<(), BridgeError> {
        self.running.join().await
    }

    /// A sender that shuts the bridge down (for signal handlers).
    pub fn shutdown_handle(&self) -> watch::Sender<bool> {
        self.running.handle()
    }
}

/// Subscribers and shared state of one bridge.
struct Wiring {
    latest: Arc<Mutex<Option<Latest>>>,
    /// Why the last joint state was unusable (a joint missing, say), until a usable one comes.
    state_problem: Arc<Mutex<Option<String>>>,
    /// The ROS 2 node, when the arm speaks ROS 2.
    ros2: Option<Ros2Link>,
    stop: Arc<AtomicBool>,
    trajectories: mpsc::UnboundedReceiver<Vec<u8>>,
    /// The latest sheet pose a tracker sent, with when it came: newer ones replace older
    /// ones not yet taken, so that a fast tracker never queues work.
    planes: Newest<Vec<u8>>,
    /// The latest change of pace asked for, with when it came (coalesced as the poses are).
    speeds: Newest<Vec<u8>>,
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
        let state_problem = Arc::new(Mutex::new(None));
        let state_sink = Arc::clone(&latest);
        let problem_sink = Arc::clone(&state_problem);
        let state_names = names.clone();
        let mut subscribers = Vec::new();
        // A ROS 2 arm's joint states replace Quill's JSON ones.
        let ros2 = if config.ros2.enabled {
            let link = Ros2Link::declare(session, &config.ros2).await?;
            let topic = link.joint_states_topic().to_string();
            let states = session
                .declare_subscriber(link.joint_states_key())
                .callback(move |sample| {
                    let bytes = sample.payload().to_bytes();
                    let picked = JointStateMessage::from_cdr(&bytes)
                        .and_then(|state| state.positions_of(&state_names))
                        .map(|positions| (0.0, positions));
                    if let Ok(mut problem) = problem_sink.lock() {
                        *problem = picked
                            .as_ref()
                            .err()
                            .map(|e| format!("the last joint state on {topic}: {e}"));
                    }
                    record_state(&state_sink, picked);
                })
                .await
                .map_err(BridgeError::zenoh)?;
            subscribers.push(states);
            Some(link)
        } else {
            let states = session
                .declare_subscriber(keys.joint_states())
                .callback(move |sample| {
                    let bytes = sample.payload().to_bytes();
                    record_state(&state_sink, JointState::positions_of(&bytes, &state_names));
                })
                .await
                .map_err(BridgeError::zenoh)?;
            subscribers.push(states);
            None
        };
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
        let (poses, planes) = latest_on(session, keys.plane()).await?;
        let (paces, speeds) = latest_on(session, keys.adjust()).await?;
        subscribers.extend([stops, incoming, poses, paces]);
        let token = session
            .liveliness()
            .declare_token(keys.alive())
            .await
            .map_err(BridgeError::zenoh)?;
        Ok(Self {
            latest,
            state_problem,
            ros2,
            stop,
            trajectories,
            planes,
            speeds,
            _subscribers: subscribers,
            _token: token,
        })
    }
}

/// The latest payload on `key`, with when it came: a newer one replaces one not yet taken,
/// so that a fast publisher never queues work.
async fn latest_on(
    session: &zenoh::Session,
    key: String,
) -> Result<(zenoh::pubsub::Subscriber<()>, Newest<Vec<u8>>), BridgeError> {
    let (sender, latest) = watch::channel(None);
    let subscriber = session
        .declare_subscriber(key)
        .callback(move |sample| {
            let _ = sender.send(Some((
                Instant::now(),
                sample.payload().to_bytes().into_owned(),
            )));
        })
        .await
        .map_err(BridgeError::zenoh)?;
    Ok((subscriber, latest))
}

/// The receiving side of [`latest_on`].
type Newest<T> = watch::Receiver<Option<(Instant, T)>>;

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
    // Progress repeats every tick, so a lost one is replaced; any other state is said once
    // and ends or changes what the caller waits for, so it waits for room rather than drop.
    let congestion = match event.state {
        State::Executing => CongestionControl::Drop,
        _ => CongestionControl::Block,
    };
    if let Err(e) = session
        .put(keys.status(), body)
        .encoding(Encoding::APPLICATION_JSON)
        .congestion_control(congestion)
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

/// The rest of an executing plan being placed on a moved sheet: the plan's id and the result.
type Splicing = tokio::task::JoinHandle<(String, Result<Splice, Rejection>)>;

/// How far ahead of the next command a splice switches, s: time for the IK and the checks
/// of the new rest (a few milliseconds on the shipped skills), so that the arm never waits.
const SPLICE_LEAD_S: f64 = 0.1;

/// Every part of a writing planned, in order.
type WritingPlanning = tokio::task::JoinHandle<Vec<(String, Result<JointPlan, Rejection>)>>;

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
    let mut plane = plane;
    let mut sheet = config.plane.clone();
    let mut splicing: Option<Splicing> = None;
    // The latest sheet pose and change of pace not taken yet: taken, one at a time, once no
    // splice is being computed.
    let mut waiting_pose: Option<(Instant, Vec<u8>)> = None;
    let mut planes_open = true;
    let mut waiting_speed: Option<(Instant, Vec<u8>)> = None;
    let mut speeds_open = true;
    // The latest continuation of the running rollout not taken yet (a newer one replaces it).
    let mut waiting_continuation: Option<(Instant, Trajectory)> = None;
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
    // A writing's parts: gathered, then planned together, then run one after the other.
    let mut assembly: Option<Assembly> = None;
    let mut writing_planning: Option<WritingPlanning> = None;
    let mut writing_ready: VecDeque<(String, JointPlan)> = VecDeque::new();
    // A trajectory a ROS 2 controller executes, when it was sent, and its plan (what a
    // splice replaces).
    let mut following: Option<Followed> = None;
    let ros2_mode = config.ros2.enabled.then_some(config.ros2.mode);
    let mut counter = 0u64;
    let mut ticker = tokio::time::interval(period);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    tracing::info!(robot = %config.robot, rate_hz = config.plan.control_rate_hz, "bridge running");

    let latest_state = |wiring: &Wiring| wiring.latest.lock().ok().and_then(|l| l.clone());
    let state_problem = |wiring: &Wiring| wiring.state_problem.lock().ok().and_then(|p| p.clone());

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
                // A continuation of the running rollout is spliced into it, not queued.
                if trajectory.continues.is_some() {
                    waiting_continuation = Some((Instant::now(), trajectory));
                    continue;
                }
                // A later part of the writing being gathered joins it, whatever else runs.
                if let (Some(gathering), Some(part)) = (assembly.as_mut(), trajectory.writing.as_ref())
                    && part.writing == gathering.writing()
                {
                    match gathering.add(id.clone(), trajectory) {
                        Err(rejection) => publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await,
                        Ok(()) if gathering.is_complete() => {
                            if let Some(complete) = assembly.take() {
                                let ids = complete.ids();
                                let parts = complete.into_parts();
                                writing_planning = start_planning(&latest_state(&wiring), state_problem(&wiring), state_timeout, &chain, &plane, &config, (&session, &keys), &ids,
                                    move |chain, plane, posture, settings| plan_writing(chain, plane, &parts, posture, settings)).await;
                            }
                        }
                        Ok(()) => {}
                    }
                    continue;
                }
                let busy = executor.is_busy() || planning.is_some() || following.is_some()
                    || assembly.is_some() || writing_planning.is_some() || !writing_ready.is_empty();
                if trajectory.writing.as_ref().is_some_and(|p| p.parts > 1) {
                    // A writing in parts is never queued: it is checked whole, from the
                    // posture the arm is in when its last part arrives.
                    if busy {
                        let running = busy_with(&executor, following.as_ref());
                        publish_status(&session, &keys, &StatusEvent::rejected(&id, Rejection::Busy(running))).await;
                        continue;
                    }
                    match Assembly::begin(id.clone(), trajectory) {
                        Ok(gathering) => assembly = Some(gathering),
                        Err(rejection) => publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await,
                    }
                    continue;
                }
                if busy {
                    match config.busy {
                        BusyPolicy::Reject => {
                            let running = busy_with(&executor, following.as_ref());
                            publish_status(&session, &keys, &StatusEvent::rejected(&id, Rejection::Busy(running))).await;
                        }
                        BusyPolicy::Queue => {
                            publish_status(&session, &keys, &StatusEvent::new(State::Queued, &id, 0.0)).await;
                            queue.push_back((id, trajectory));
                        }
                    }
                    continue;
                }
                planning = start_planning(&latest_state(&wiring), state_problem(&wiring), state_timeout, &chain, &plane, &config, (&session, &keys), std::slice::from_ref(&id),
                    { let id = id.clone(); move |chain, plane, posture, settings| (id, plan(chain, plane, &trajectory, posture, settings)) }).await;
            }
            changed = wiring.planes.changed(), if planes_open => {
                planes_open = changed.is_ok();
                if planes_open {
                    waiting_pose = wiring.planes.borrow_and_update().clone();
                }
            }
            changed = wiring.speeds.changed(), if speeds_open => {
                speeds_open = changed.is_ok();
                if speeds_open {
                    waiting_speed = wiring.speeds.borrow_and_update().clone();
                }
            }
            spliced = finish(&mut splicing), if splicing.is_some() => {
                splicing = None;
                let event = match spliced {
                    Ok((id, Ok(splice))) => {
                        let result = match (following.as_mut(), wiring.ros2.as_mut()) {
                            (Some(followed), Some(link)) if followed.follower.id() == id => {
                                splice_followed(followed, link, &session, &config, splice).await
                            }
                            _ => executor.splice(&id, splice),
                        };
                        result.unwrap_or_else(|rejection| StatusEvent::adjust_refused(&id, rejection))
                    }
                    Ok((id, Err(rejection))) => StatusEvent::adjust_refused(&id, rejection),
                    Err(e) => StatusEvent::adjust_refused(executor.running_id().unwrap_or_default(), format!("the splice failed: {e}")),
                };
                publish_status(&session, &keys, &event).await;
            }
            planned = finish(&mut writing_planning), if writing_planning.is_some() => {
                writing_planning = None;
                match planned {
                    Ok(plans) => {
                        let refused = plans.iter().any(|(_, result)| result.is_err());
                        let mut plans = plans.into_iter();
                        if refused {
                            for (id, result) in plans {
                                if let Err(rejection) = result {
                                    publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await;
                                }
                            }
                        } else if let Some((first, Ok(plan))) = plans.next() {
                            for (id, result) in plans {
                                if let Ok(plan) = result {
                                    publish_status(&session, &keys, &StatusEvent::new(State::Queued, &id, 0.0)).await;
                                    writing_ready.push_back((id, plan));
                                }
                            }
                            planning = Some(tokio::spawn(async move { (first, Ok(plan)) }));
                        }
                    }
                    Err(e) => tracing::error!(error = %e, "planning task failed"),
                }
            }
            finished = finish(&mut planning), if planning.is_some() => {
                planning = None;
                match finished {
                    Ok((id, Ok(plan))) => {
                        let listened = match wiring.ros2.as_ref() {
                            Some(link) => controller_listens(link, &session).await,
                            None => Ok(()),
                        };
                        if let Err(rejection) = listened {
                            publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await;
                        } else if let (Some(Ros2Mode::Trajectory), Some(link)) = (ros2_mode, wiring.ros2.as_mut()) {
                            following = hand_over(link, &session, &keys, &config, &id, plan).await;
                        } else {
                            match executor.start(&id, plan) {
                                Ok(event) => publish_status(&session, &keys, &event).await,
                                Err(rejection) => publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await,
                            }
                        }
                    }
                    Ok((id, Err(rejection))) => publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await,
                    Err(e) => tracing::error!(error = %e, "planning task failed"),
                }
            }
            _ = ticker.tick() => {
                if wiring.stop.swap(false, Ordering::SeqCst) {
                    // A followed trajectory is the controller's to stop (the hold below); the
                    // executor holds in every other case, idle included, as it always has.
                    if following.is_none() {
                        executor.request_stop("stop requested");
                    }
                    let waiting: Vec<String> = queue.drain(..).map(|(id, _)| id)
                        .chain(writing_ready.drain(..).map(|(id, _)| id))
                        .chain(assembly.take().map(|a| a.ids()).unwrap_or_default())
                        .collect();
                    for id in waiting {
                        publish_status(&session, &keys, &StatusEvent { reason: Some("stop requested".into()), ..StatusEvent::new(State::Stopped, &id, 0.0) }).await;
                    }
                    if let Some(p) = writing_planning.take() {
                        p.abort();
                    }
                    if let Some(p) = planning.take() {
                        p.abort();
                    }
                    if let Some(Followed { follower, sent, .. }) = following.take() {
                        hold(&mut wiring, &session, &keys, &chain, &follower, sent, "stop requested").await;
                    }
                } else if executor.is_busy() || following.is_some() {
                    let fresh = latest_state(&wiring).is_some_and(|l| l.received.elapsed() <= state_timeout);
                    if !fresh {
                        let reason = format!("the robot's joint state is older than {} s", config.state_timeout_s);
                        if executor.is_busy() {
                            executor.request_stop(&reason);
                        }
                        if let Some(Followed { follower, sent, .. }) = following.take() {
                            hold(&mut wiring, &session, &keys, &chain, &follower, sent, &reason).await;
                        }
                    }
                }
                let mut followed_to_the_end = false;
                if let Some(Followed { follower, sent, .. }) = following.as_mut()
                    && let Some(measured) = latest_state(&wiring)
                {
                    let (outcome, events) = follower.tick(sent.elapsed().as_secs_f64(), &measured.positions);
                    for event in &events {
                        publish_status(&session, &keys, event).await;
                    }
                    match outcome {
                        Outcome::Running => {}
                        Outcome::Done => {
                            following = None;
                            followed_to_the_end = true;
                        }
                        Outcome::Stopped(_) => following = None,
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
                    if ros2_mode == Some(Ros2Mode::Stream)
                        && let Some(link) = wiring.ros2.as_mut()
                        && let Err(e) = link.send_positions(&session, &command.positions).await
                    {
                        tracing::warn!(error = %e, "ROS 2 position command not published");
                    }
                }
                let done = followed_to_the_end || tick.events.iter().any(|e| e.state == State::Done);
                for event in &tick.events {
                    publish_status(&session, &keys, event).await;
                }
                if assembly.as_ref().is_some_and(Assembly::is_overdue)
                    && let Some(overdue) = assembly.take()
                {
                    let rejection = Rejection::Writing(overdue.missing());
                    for id in overdue.ids() {
                        publish_status(&session, &keys, &StatusEvent::rejected(&id, &rejection)).await;
                    }
                }
                // The next part of a writing starts on the tick its predecessor ends: it was
                // planned from that one's last posture.
                if done && planning.is_none() && let Some((id, plan)) = writing_ready.pop_front() {
                    planning = Some(tokio::spawn(async move { (id, Ok(plan)) }));
                } else if done && planning.is_none() && let Some((id, trajectory)) = queue.pop_front() {
                    planning = start_planning(&latest_state(&wiring), state_problem(&wiring), state_timeout, &chain, &plane, &config, (&session, &keys), std::slice::from_ref(&id),
                    { let id = id.clone(); move |chain, plane, posture, settings| (id, plan(chain, plane, &trajectory, posture, settings)) }).await;
                }
            }
        }
        // A sheet pose or a change of pace that came is taken once no splice is being
        // computed (the pose first: it changes where the rest is written).
        if splicing.is_none()
            && (waiting_pose.is_some() || waiting_speed.is_some() || waiting_continuation.is_some())
        {
            let adjusting = Adjusting {
                executor: &executor,
                following: following
                    .as_ref()
                    .map(|f| (f.follower.id(), &f.plan, f.next())),
                chain: &chain,
                settings: &config.plan,
                session: &session,
                keys: &keys,
            };
            if let Some(pose) = waiting_pose.take() {
                splicing = take_sheet_pose(pose, &mut sheet, &mut plane, &adjusting).await;
            } else if let Some(continuation) = waiting_continuation.take() {
                splicing = take_continuation(continuation, &plane, &adjusting).await;
            } else if let Some(speed) = waiting_speed.take() {
                splicing = take_speed(speed, &adjusting).await;
            }
        }
    }
    if let Some(Followed { follower, sent, .. }) = following.take() {
        hold(
            &mut wiring,
            &session,
            &keys,
            &chain,
            &follower,
            sent,
            "bridge shutting down",
        )
        .await;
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

/// Refuses a plan when nobody on the ROS 2 side would receive it.
async fn controller_listens(link: &Ros2Link, session: &zenoh::Session) -> Result<(), Rejection> {
    match link.listeners(session).await {
        Ok(Listeners::Present(_)) => Ok(()),
        Ok(Listeners::None) => Err(Rejection::NoController(format!(
            "nobody subscribes to {} on ROS domain {}: is the controller loaded and active, and the bridge on the robot's Zenoh router?",
            link.output_topic(),
            link.domain_id()
        ))),
        Ok(Listeners::OtherHashes(hashes)) => Err(Rejection::NoController(format!(
            "the subscribers of {} expect type hash {}, this bridge sends {} (another ROS 2 distribution?)",
            link.output_topic(),
            hashes.join(", "),
            link.output_type_hash()
        ))),
        Err(e) => Err(Rejection::NoController(format!(
            "could not ask the ROS graph who subscribes to {}: {e}",
            link.output_topic()
        ))),
    }
}

/// Sends a checked plan whole to the ROS 2 controller and starts following it.
async fn hand_over(
    link: &mut Ros2Link,
    session: &zenoh::Session,
    keys: &Keys,
    config: &BridgeConfig,
    id: &str,
    plan: JointPlan,
) -> Option<Followed> {
    let message = trajectory_message(&plan);
    if let Err(e) = link.send_trajectory(session, &message).await {
        let rejection = Rejection::NoController(format!("the trajectory was not published: {e}"));
        publish_status(session, keys, &StatusEvent::rejected(id, &rejection)).await;
        return None;
    }
    let sent = Instant::now();
    let event = StatusEvent {
        report: Some(plan.report.clone()),
        ..StatusEvent::new(State::Accepted, id, 0.0)
    };
    publish_status(session, keys, &event).await;
    Some(Followed {
        follower: follower_of(id, &plan, config),
        sent,
        plan,
    })
}

/// A trajectory a ROS 2 controller executes: who follows it through the joint states, when
/// it was sent, and its plan (what a splice replaces).
struct Followed {
    follower: Follower,
    sent: Instant,
    plan: JointPlan,
}

impl Followed {
    /// The next command the controller has not reached yet: command `k` is at `(k + 1)`
    /// periods after receipt.
    fn next(&self) -> usize {
        (self.sent.elapsed().as_secs_f64() / self.plan.period_s).ceil() as usize
    }
}

/// Who follows `plan` through the joint states, to its last point.
fn follower_of(id: &str, plan: &JointPlan, config: &BridgeConfig) -> Follower {
    let last = plan.positions.last().cloned().unwrap_or_default();
    let duration_s = plan.positions.len() as f64 * plan.period_s;
    Follower::new(
        id,
        last,
        duration_s,
        config.ros2.reach_tolerance_rad,
        config.ros2.execution_grace_s,
    )
}

/// Switches the trajectory the ROS 2 controller executes to `splice`: the followed plan's
/// rest replaced, and the controller sent a replacement whose first point is the switch's
/// command at its own time (`joint_trajectory_controller` replaces the running trajectory
/// from there). Refused, with nothing sent, when the controller is already past the switch.
async fn splice_followed(
    followed: &mut Followed,
    link: &mut Ros2Link,
    session: &zenoh::Session,
    config: &BridgeConfig,
    splice: Splice,
) -> Result<StatusEvent, Rejection> {
    let next = followed.next();
    if next > splice.from {
        return Err(Rejection::Adjust(format!(
            "the switch at command {} came after the controller reached command {next}",
            splice.from
        )));
    }
    let (from, report) = (splice.from, splice.report.clone());
    let mut plan = followed.plan.clone();
    plan.splice_in(splice)?;
    let first_at_s = (from + 1) as f64 * plan.period_s - followed.sent.elapsed().as_secs_f64();
    let message = replacement_message(&plan, from, first_at_s);
    link.send_trajectory(session, &message)
        .await
        .map_err(|e| Rejection::NoController(format!("the replacement was not published: {e}")))?;
    let id = followed.follower.id().to_string();
    followed.follower = follower_of(&id, &plan, config);
    let progress = next as f64 / plan.positions.len().max(1) as f64;
    followed.plan = plan;
    Ok(StatusEvent {
        splice: Some(report),
        ..StatusEvent::new(State::Adjusted, &id, progress)
    })
}

/// Stops a followed trajectory: the controller gets a trajectory that holds the arm where its
/// last joint state put it, and the status says why.
async fn hold(
    wiring: &mut Wiring,
    session: &zenoh::Session,
    keys: &Keys,
    chain: &Chain,
    follower: &Follower,
    sent: Instant,
    reason: &str,
) {
    let measured = wiring.latest.lock().ok().and_then(|l| l.clone());
    if let (Some(link), Some(measured)) = (wiring.ros2.as_mut(), measured) {
        let message = hold_message(chain.joint_names(), &measured.positions);
        if let Err(e) = link.send_trajectory(session, &message).await {
            tracing::error!(error = %e, "the hold trajectory was not published");
        }
    }
    let event = StatusEvent {
        reason: Some(reason.to_string()),
        ..StatusEvent::new(
            State::Stopped,
            follower.id(),
            follower.progress(sent.elapsed().as_secs_f64()),
        )
    };
    publish_status(session, keys, &event).await;
}

/// What taking a sheet pose or a change of pace needs of the running bridge.
struct Adjusting<'a> {
    executor: &'a Executor,
    /// The trajectory a ROS 2 controller follows, if any: its id, its plan and the next
    /// command the controller has not reached.
    following: Option<(&'a str, &'a JointPlan, usize)>,
    chain: &'a Chain,
    settings: &'a PlanSettings,
    session: &'a zenoh::Session,
    keys: &'a Keys,
}

impl Adjusting<'_> {
    /// The executing trajectory (on the executor, or followed on a ROS 2 controller): its
    /// id, its plan and its next command.
    fn running(&self) -> Option<(&str, &JointPlan, usize)> {
        self.executor.running_plan().or(self.following)
    }

    /// Says why a change was refused; the old plan goes on.
    async fn refuse(&self, reason: String) {
        let running = self.running().map(|(id, _, _)| id).unwrap_or_default();
        let event = StatusEvent::adjust_refused(running, reason);
        publish_status(self.session, self.keys, &event).await;
    }

    /// Computes `work` over the rest of the executing plan, from [`SPLICE_LEAD_S`] ahead of
    /// its next command, off the control loop; none when nothing executes.
    fn splice_rest(
        &self,
        work: impl FnOnce(&Chain, &JointPlan, usize, &PlanSettings) -> Result<Splice, Rejection>
        + Send
        + 'static,
    ) -> Option<Splicing> {
        let (id, plan, next) = self.running()?;
        let from = next + (SPLICE_LEAD_S / plan.period_s).ceil() as usize;
        let (id, plan) = (id.to_string(), plan.clone());
        let (chain, settings) = (self.chain.clone(), self.settings.clone());
        Some(tokio::task::spawn_blocking(move || {
            (id, work(&chain, &plan, from, &settings))
        }))
    }
}

/// Takes a sheet pose a tracker sent: from now on the sheet lies there (for every plan to
/// come), and the rest of the executing plan, if any, is placed on it. Returns the splice
/// being computed; a pose that cannot be used, or a plan that cannot be spliced, is said in
/// an `adjust_refused` event and changes nothing.
async fn take_sheet_pose(
    (received, payload): (Instant, Vec<u8>),
    sheet: &mut crate::geometry::plane::WritingPlane,
    plane: &mut PlaneFrame,
    adjusting: &Adjusting<'_>,
) -> Option<Splicing> {
    let (moved, frame) = match sheet.placed_by(&payload) {
        Ok(placed) => placed,
        Err(reason) => {
            adjusting.refuse(format!("sheet pose: {reason}")).await;
            return None;
        }
    };
    *sheet = moved;
    *plane = frame;
    adjusting.splice_rest(move |chain, plan, from, settings| {
        splice_plane(chain, plan, from, &frame, settings, received)
    })
}

/// Takes a continuation of the executing rollout (a trajectory whose `continues` names it):
/// the rest of its plan replaced from the continuation's switch on, on the sheet where it
/// lies now. Returns the splice being computed; a continuation of a rollout that is not
/// executing, or that cannot be spliced, is said in an `adjust_refused` event under the
/// continuation's rollout id.
async fn take_continuation(
    (received, continuation): (Instant, Trajectory),
    plane: &PlaneFrame,
    adjusting: &Adjusting<'_>,
) -> Option<Splicing> {
    let rollout = continuation.rollout.clone();
    let running = adjusting.running().map(|(id, _, _)| id);
    let refusal = if running != Some(rollout.as_str()) {
        match running {
            Some(other) => format!("rollout {rollout} is not executing ({other} is)"),
            None => format!("rollout {rollout} is not executing"),
        }
    } else {
        let frame = *plane;
        match adjusting.splice_rest(move |chain, plan, from, settings| {
            splice_continuation(chain, plan, from, &continuation, &frame, settings, received)
        }) {
            Some(splicing) => return Some(splicing),
            None => format!("rollout {rollout} is not executing"),
        }
    };
    let event = StatusEvent::adjust_refused(&rollout, refusal);
    publish_status(adjusting.session, adjusting.keys, &event).await;
    None
}

/// Takes a change of pace: the rest of the executing plan, if any, re-timed from a little
/// ahead of now. Returns the splice being computed; a message that cannot be used, or a plan
/// that cannot be re-timed, is said in an `adjust_refused` event.
async fn take_speed(
    (received, payload): (Instant, Vec<u8>),
    adjusting: &Adjusting<'_>,
) -> Option<Splicing> {
    let refusal = match quill_wire::Adjust::from_payload(&payload) {
        Err(e) => e.to_string(),
        Ok(adjust) => match adjusting.splice_rest(move |chain, plan, from, settings| {
            retime(chain, plan, from, adjust.speed, settings, received)
        }) {
            Some(splicing) => return Some(splicing),
            None => "no trajectory is executing".into(),
        },
    };
    adjusting.refuse(refusal).await;
    None
}

/// The result of a background task, when there is one; never, when there is none (so that a
/// `select!` branch over it waits on the others).
async fn finish<T>(
    task: &mut Option<tokio::task::JoinHandle<T>>,
) -> Result<T, tokio::task::JoinError> {
    match task {
        Some(task) => task.await,
        None => std::future::pending().await,
    }
}

/// What keeps the bridge busy, for a `busy` refusal: the executing trajectory, the one a
/// ROS 2 controller follows, or else planning.
fn busy_with(executor: &Executor, following: Option<&Followed>) -> String {
    executor
        .running_id()
        .or(following.map(|f| f.follower.id()))
        .unwrap_or("(planning)")
        .to_string()
}

/// The latest joint state's positions, unless there is none or it is older than
/// `state_timeout`.
fn fresh_posture(
    latest: &Option<Latest>,
    problem: Option<String>,
    state_timeout: Duration,
    config: &BridgeConfig,
    keys: &Keys,
) -> Result<Vec<f64>, Rejection> {
    let states_source = if config.ros2.enabled {
        config.ros2.joint_states_topic.clone()
    } else {
        keys.joint_states()
    };
    match latest {
        Some(l) if l.received.elapsed() <= state_timeout => Ok(l.positions.clone()),
        Some(_) => Err(Rejection::NoState(match problem {
            Some(problem) => format!(
                "no usable joint state for {} s: {problem}",
                config.state_timeout_s
            ),
            None => format!(
                "the last joint state on {states_source} is older than {} s",
                config.state_timeout_s
            ),
        })),
        None => Err(Rejection::NoState(match problem {
            Some(problem) => problem,
            None => format!("no joint state received on {states_source}"),
        })),
    }
}

/// Runs `work` (a plan, or every part of a writing) on a blocking thread from the latest
/// fresh joint state; a missing or stale state rejects every one of `ids` instead.
#[allow(clippy::too_many_arguments)]
async fn start_planning<T: Send + 'static>(
    latest: &Option<Latest>,
    problem: Option<String>,
    state_timeout: Duration,
    chain: &Chain,
    plane: &PlaneFrame,
    config: &BridgeConfig,
    (session, keys): (&zenoh::Session, &Keys),
    ids: &[String],
    work: impl FnOnce(&Chain, &PlaneFrame, &[f64], &PlanSettings) -> T + Send + 'static,
) -> Option<tokio::task::JoinHandle<T>> {
    let posture = match fresh_posture(latest, problem, state_timeout, config, keys) {
        Ok(posture) => posture,
        Err(rejection) => {
            for id in ids {
                publish_status(session, keys, &StatusEvent::rejected(id, &rejection)).await;
            }
            return None;
        }
    };
    let (chain, plane, settings) = (chain.clone(), *plane, config.plan.clone());
    Some(tokio::task::spawn_blocking(move || {
        work(&chain, &plane, &posture, &settings)
    }))
}
