//! The learning job runner: a persistent queue in the store, a bounded pool of workers that
//! claim jobs with a lease, run `lfd::learn` off the async runtime, report progress, obey
//! cancellation and a time limit, and hand a job back to the queue when the server stops.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use lfd::{Demo, DemoSet, Event, LearnError, Observer, Stage};
use tokio::sync::{Notify, broadcast, mpsc};

use crate::store::{JobState, Store, now_ms};

/// How long a claimed job stays ours without a heartbeat (ms).
const LEASE_MS: i64 = 30_000;
/// How often a running job renews its lease, saves progress and checks for cancellation.
const HEARTBEAT: Duration = Duration::from_secs(2);

/// A progress or state event of one job (the wire contract's), as sent to SSE clients and
/// published on Zenoh.
pub use quill_wire::{JobEvent, JobProgress};

/// The final event of an ended job, from its stored record (its progress keeps the
/// selection or the problem).
pub fn final_event(record: &crate::store::JobRecord) -> JobEvent {
    let progress = record.stored_progress();
    JobEvent::ended(&record.id, record.state, record.error.clone(), &progress)
}

/// The problem document of a job that failed because its demonstrations disagree.
fn disagreement_problem(detail: &str, groups: &[Vec<usize>]) -> quill_wire::api::Problem {
    quill_wire::api::Problem {
        kind: "https://quill.invalid/problems/demonstrations-disagree".into(),
        title: "The demonstrations disagree".into(),
        status: 422,
        detail: detail.into(),
        missing_glyphs: Vec::new(),
        groups: groups.to_vec(),
    }
}

/// Counters for `/metrics`.
#[derive(Debug, Default)]
pub struct JobMetrics {
    /// Jobs that succeeded in this process.
    pub succeeded: AtomicU64,
    /// Jobs that failed in this process.
    pub failed: AtomicU64,
    /// Jobs cancelled while running here.
    pub cancelled: AtomicU64,
    /// Total learning time (ms).
    pub learn_ms: AtomicU64,
}

/// Shared state of the runner.
#[derive(Debug)]
pub struct JobRunner {
    store: Store,
    owner: String,
    time_limit: Duration,
    /// What a skill's set may hold: the limits its demos were stored under.
    skill_limits: lfd::Limits,
    /// Wakes the workers: a job was queued or requeued, or the runner stops. Apart from
    /// `wake`, so that a job's wake-up cannot be taken by the sweeper (one `notify_one`
    /// wakes one waiter: when it was the sweeper, the job sat until the workers' 500 ms
    /// timeout).
    queued: Notify,
    /// Wakes the lease sweeper early (when the runner stops).
    wake: Notify,
    /// Threads each job learns on: the cores shared out among the workers (set by `spawn`).
    threads_per_job: std::sync::atomic::AtomicUsize,
    stopping: AtomicBool,
    running: Mutex<HashMap<String, Arc<AtomicBool>>>,
    channels: Mutex<HashMap<String, broadcast::Sender<JobEvent>>>,
    /// Every event also goes here (the Zenoh publisher), when set.
    sink: Mutex<Option<mpsc::UnboundedSender<JobEvent>>>,
    /// Counters.
    pub metrics: JobMetrics,
}

impl JobRunner {
    /// A runner for `store`, identified as `owner` in job leases, that builds each job's set
    /// under `skill_limits` (the limits the server stored the demos under).
    pub fn new(
        store: Store,
        owner: String,
        time_limit: Duration,
        skill_limits: lfd::Limits,
    ) -> Arc<Self> {
        Arc::new(JobRunner {
            store,
            owner,
            time_limit,
            skill_limits,
            queued: Notify::new(),
            wake: Notify::new(),
            threads_per_job: std::sync::atomic::AtomicUsize::new(1),
            stopping: AtomicBool::new(false),
            running: Mutex::new(HashMap::new()),
            channels: Mutex::new(HashMap::new()),
            sink: Mutex::new(None),
            metrics: JobMetrics::default(),
        })
    }

    /// Starts `workers` worker tasks and the lease sweeper.
    pub fn spawn(self: &Arc<Self>, workers: usize) -> Vec<tokio::task::JoinHandle<()>> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        self.threads_per_job
            .store((cores / workers.max(1)).max(1), Ordering::Relaxed);
        let mut handles: Vec<_> = (0..workers)
            .map(|_| {
                let runner = Arc::clone(self);
                tokio::spawn(async move { runner.work().await })
            })
            .collect();
        let sweeper = Arc::clone(self);
        handles.push(tokio::spawn(async move {
            while !sweeper.stopping.load(Ordering::Relaxed) {
                match sweeper.store.recover(now_ms(), false).await {
                    Ok(n) if n > 0 => {
                        tracing::warn!(
                            jobs = n,
                            "requeued jobs whose server stopped renewing them"
                        );
                        sweeper.queued.notify_waiters();
                    }
                    Ok(_) => {}
                    Err(e) => tracing::warn!(error = %e, "lease sweep failed"),
                }
                // Woken early by `stop`.
                let _ = tokio::time::timeout(Duration::from_secs(5), sweeper.wake.notified()).await;
            }
        }));
        handles
    }

    /// Wakes a worker: a job was queued.
    pub fn notify(&self) {
        self.queued.notify_one();
    }

    /// Subscribes to a job's events.
    pub fn subscribe(&self, job: &str) -> broadcast::Receiver<JobEvent> {
        self.channel(job).subscribe()
    }

    /// The broadcast channel of a job's events, made on first use.
    fn channel(&self, job: &str) -> broadcast::Sender<JobEvent> {
        let mut channels = self.channels.lock().unwrap_or_else(|e| e.into_inner());
        channels
            .entry(job.to_string())
            .or_insert_with(|| broadcast::channel(256).0)
            .clone()
    }

    /// Sends every job event to `sink` as well.
    pub fn set_sink(&self, sink: mpsc::UnboundedSender<JobEvent>) {
        *self.sink.lock().unwrap_or_else(|e| e.into_inner()) = Some(sink);
    }

    fn sink(&self) -> Option<mpsc::UnboundedSender<JobEvent>> {
        self.sink.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn publish(&self, event: JobEvent) {
        if let Some(sink) = self.sink() {
            let _ = sink.send(event.clone());
        }
        let channels = self.channels.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(tx) = channels.get(&event.job) {
            let _ = tx.send(event);
        }
    }

    /// Asks a job running in this process to stop.
    pub fn cancel_local(&self, job: &str) {
        let running = self.running.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(flag) = running.get(job) {
            flag.store(true, Ordering::Relaxed);
        }
    }

    /// Stops claiming jobs and asks running ones to stop; they return to the queue.
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::Relaxed);
        let running = self.running.lock().unwrap_or_else(|e| e.into_inner());
        for flag in running.values() {
            flag.store(true, Ordering::Relaxed);
        }
        drop(running);
        self.queued.notify_waiters();
        self.wake.notify_waiters();
    }

    async fn work(self: Arc<Self>) {
        while !self.stopping.load(Ordering::Relaxed) {
            let claimed = self.store.claim_job(&self.owner, now_ms() + LEASE_MS).await;
            match claimed {
                Ok(Some(job)) => self.run(job).await,
                Ok(None) => {
                    let _ =
                        tokio::time::timeout(Duration::from_millis(500), self.queued.notified())
                            .await;
                }
                Err(e) => {
                    tracing::warn!(error = %e, "claiming a job failed");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
    }

    async fn run(&self, job: crate::store::JobRecord) {
        let id = job.id.clone();
        let cancel = Arc::new(AtomicBool::new(false));
        {
            let mut running = self.running.lock().unwrap_or_else(|e| e.into_inner());
            running.insert(id.clone(), Arc::clone(&cancel));
            // A stop that came between the claim and this line did not see the job in
            // `running`; under the lock, its `stopping` is visible here, so the job still goes
            // back to the queue instead of running to the end through the shutdown.
            if self.stopping.load(Ordering::Relaxed) {
                cancel.store(true, Ordering::Relaxed);
            }
        }
        self.publish(JobEvent::state(&id, JobState::Running, None));
        tracing::info!(job = %id, skill = %job.skill, attempt = job.attempts, "job started");

        let outcome = self.learn(&job, Arc::clone(&cancel)).await;
        let stopping = self.stopping.load(Ordering::Relaxed);
        let mut progress = JobProgress::default();
        let (state, error, model) = match outcome {
            Ok((skill, done)) => {
                progress = done;
                (JobState::Succeeded, None, Some(skill))
            }
            Err(LearnFailure::Disagreement { message, groups }) => {
                progress.problem = Some(disagreement_problem(&message, &groups));
                (JobState::Failed, Some(message), None)
            }
            Err(LearnFailure::Cancelled) if stopping => {
                // Shutting down: the job goes back to the queue and runs again later.
                if let Err(e) = self.store.requeue(&id, &self.owner).await {
                    tracing::warn!(job = %id, error = %e, "could not requeue job");
                }
                self.publish(JobEvent::state(&id, JobState::Queued, None));
                self.forget(&id);
                return;
            }
            Err(LearnFailure::Cancelled) => (
                JobState::Cancelled,
                Some("cancelled while running".to_string()),
                None,
            ),
            Err(LearnFailure::TimeLimit) => (
                JobState::Failed,
                Some(format!(
                    "stopped at the time limit of {:.0} s",
                    self.time_limit.as_secs_f64()
                )),
                None,
            ),
            Err(LearnFailure::Error(message)) => (JobState::Failed, Some(message), None),
        };
        let counter = match state {
            JobState::Succeeded => &self.metrics.succeeded,
            JobState::Cancelled => &self.metrics.cancelled,
            _ => &self.metrics.failed,
        };
        counter.fetch_add(1, Ordering::Relaxed);
        // Kept with the job: what its final event says, read back by `final_event`.
        let stored = serde_json::to_value(&progress).unwrap_or_default();
        match self
            .store
            .finish_job(
                &id,
                &self.owner,
                state,
                error.as_deref(),
                &stored,
                model.as_deref(),
            )
            .await
        {
            Ok(true) => tracing::info!(job = %id, state = state.as_str(), "job ended"),
            Ok(false) => tracing::warn!(job = %id, "job was taken from this server (lease lost)"),
            Err(e) => tracing::error!(job = %id, error = %e, "could not record the job's end"),
        }
        self.publish(JobEvent::ended(&id, state, error, &progress));
        self.forget(&id);
    }

    fn forget(&self, id: &str) {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(id);
        self.channels
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(id);
    }

    async fn learn(
        &self,
        job: &crate::store::JobRecord,
        cancel: Arc<AtomicBool>,
    ) -> Result<(String, JobProgress), LearnFailure> {
        let config = lfd::CheckedConfig::from_stored(&job.config)
            .map_err(|e| LearnFailure::Error(format!("stored config is invalid: {e}")))?;
        let bodies = self
            .store
            .demo_bodies(&job.skill)
            .await
            .map_err(|e| LearnFailure::Error(e.to_string()))?;
        let demos = bodies
            .iter()
            .map(|b| Demo::from_json_with_limits(b, &lfd::Limits::unbounded()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| LearnFailure::Error(format!("a stored demo is invalid: {e}")))?;
        let name = self
            .store
            .get_skill(&job.skill)
            .await
            .ok()
            .flatten()
            .map_or_else(|| job.skill.clone(), |s| s.name);
        let set = DemoSet::with_limits(name, demos, &self.skill_limits)
            .map_err(|e| LearnFailure::Error(e.to_string()))?;
        let observer = Arc::new(JobObserver {
            job: job.id.clone(),
            cancel,
            deadline: Instant::now() + self.time_limit,
            timed_out: AtomicBool::new(false),
            mixtures_done: AtomicU64::new(0),
            totals: Totals {
                mixtures: (set.stroke_count() * set.dims()) as u64,
                strokes: set.stroke_count(),
                iterations: config.iterations,
            },
            latest: Mutex::new(JobEvent::state(&job.id, JobState::Running, None)),
            sink: self.sink(),
            sender: self.channel(&job.id),
        });
        let started = Instant::now();
        let worker_observer = Arc::clone(&observer);
        // The workers share the cores out (a lone worker learns on all of them): learning
        // never takes more cores than there are, and the requests, which are short, share
        // them through the scheduler. With one thread, 100 demos took 570 ms from submission
        // to `succeeded` on two cores.
        let threads = self.threads_per_job.load(Ordering::Relaxed);
        let mut task = tokio::task::spawn_blocking(move || {
            lfd::learn_with_threads(&set, &config, worker_observer.as_ref(), threads)
        });
        let result = loop {
            tokio::select! {
                result = &mut task => break result,
                _ = tokio::time::sleep(HEARTBEAT) => {
                    let progress = observer.latest();
                    match self.store.heartbeat(&job.id, &self.owner, now_ms() + LEASE_MS, &progress).await {
                        Ok(true) => observer.cancel.store(true, Ordering::Relaxed),
                        Ok(false) => {}
                        Err(e) => tracing::warn!(job = %job.id, error = %e, "heartbeat failed"),
                    }
                }
            }
        };
        self.metrics
            .learn_ms
            .fetch_add(started.elapsed().as_millis() as u64, Ordering::Relaxed);
        match result {
            // The whole of what was done, with the selection, in the final event: a client
            // that starts following a quick job only after it has ended still sees its size.
            Ok(Ok(skill)) => Ok((
                skill.to_json(),
                JobProgress {
                    mixtures_done: Some(observer.totals.mixtures),
                    mixtures_total: Some(observer.totals.mixtures),
                    strokes_total: Some(observer.totals.strokes),
                    iterations_max: Some(observer.totals.iterations),
                    selection: Some(serde_json::to_value(&skill.selection).unwrap_or_default()),
                    ..JobProgress::default()
                },
            )),
            Ok(Err(LearnError::Disagreement { groups, reason })) => {
                let message = LearnError::Disagreement {
                    groups: groups.clone(),
                    reason,
                }
                .to_string();
                Err(LearnFailure::Disagreement { message, groups })
            }
            Ok(Err(LearnError::Cancelled)) if observer.timed_out.load(Ordering::Relaxed) => {
                Err(LearnFailure::TimeLimit)
            }
            Ok(Err(LearnError::Cancelled)) => Err(LearnFailure::Cancelled),
            Ok(Err(e)) => Err(LearnFailure::Error(e.to_string())),
            Err(e) => Err(LearnFailure::Error(format!(
                "learning stopped unexpectedly: {e}"
            ))),
        }
    }
}

enum LearnFailure {
    Cancelled,
    TimeLimit,
    /// The demonstrations are not one motion (a 422-style failure: the input's fault).
    Disagreement {
        message: String,
        groups: Vec<Vec<usize>>,
    },
    Error(String),
}

/// What a job does in all, sent with every progress event so that a client can show how
/// far it has come.
struct Totals {
    mixtures: u64,
    strokes: usize,
    iterations: usize,
}

/// Forwards learning progress to SSE subscribers and checks cancellation and the deadline.
struct JobObserver {
    job: String,
    cancel: Arc<AtomicBool>,
    deadline: Instant,
    timed_out: AtomicBool,
    mixtures_done: AtomicU64,
    totals: Totals,
    latest: Mutex<JobEvent>,
    sink: Option<mpsc::UnboundedSender<JobEvent>>,
    sender: broadcast::Sender<JobEvent>,
}

impl JobObserver {
    fn latest(&self) -> serde_json::Value {
        let latest = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        serde_json::to_value(&*latest).unwrap_or(serde_json::Value::Null)
    }
}

impl Observer for JobObserver {
    fn event(&self, event: &Event) {
        let mut e = JobEvent::state(&self.job, JobState::Running, None);
        e.progress.mixtures_total = Some(self.totals.mixtures);
        e.progress.strokes_total = Some(self.totals.strokes);
        e.progress.iterations_max = Some(self.totals.iterations);
        e.progress.mixtures_done = Some(self.mixtures_done.load(Ordering::Relaxed));
        match event {
            Event::Stage { stroke, stage } => {
                e.progress.stage = Some(stage.name().to_string());
                e.progress.stroke = Some(*stroke);
            }
            Event::EmIteration {
                stroke,
                dim,
                iteration,
                log_likelihood,
                ..
            } => {
                // Every iteration would flood subscribers; every fifth is plenty to follow.
                if iteration % 5 != 1 {
                    return;
                }
                e.progress.stage = Some(Stage::Mixture.name().to_string());
                e.progress.stroke = Some(*stroke);
                e.progress.dim = Some(*dim);
                e.progress.iteration = Some(*iteration);
                e.progress.log_likelihood = Some(*log_likelihood);
            }
            Event::MixtureDone { stroke, dim } => {
                e.progress.stage = Some(Stage::Mixture.name().to_string());
                e.progress.stroke = Some(*stroke);
                e.progress.dim = Some(*dim);
                e.progress.mixtures_done =
                    Some(self.mixtures_done.fetch_add(1, Ordering::Relaxed) + 1);
            }
        }
        if let Ok(mut latest) = self.latest.lock() {
            *latest = e.clone();
        }
        if let Some(sink) = &self.sink {
            let _ = sink.send(e.clone());
        }
        let _ = self.sender.send(e);
    }

    fn cancelled(&self) -> bool {
        if Instant::now() > self.deadline {
            self.timed_out.store(true, Ordering::Relaxed);
            return true;
        }
        self.cancel.load(Ordering::Relaxed)
    }
}
