//! Quill's skill server: storage, learning jobs and the HTTP API, started by
//! `quill-server serve` (and by tests, in-process, on a loopback port).

pub mod api;
pub mod auth;
pub mod bus;
pub mod config;
pub mod intake;
pub mod jobs;
pub mod problem;
pub mod recording;
pub mod robots;
pub mod sent;
pub mod state;
pub mod store;
pub mod writings;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::time::Duration;

use thiserror::Error;
use tokio::sync::watch;

use crate::config::{ConfigError, ServerConfig};
use crate::intake::Intake;
use crate::jobs::JobRunner;
use crate::state::AppState;
use crate::store::{Backend, Store, StoreError};

/// Why the server could not start.
#[derive(Debug, Error)]
pub enum StartError {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The database could not be opened.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The data directory or socket could not be set up.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The HTTP address could not be listened on (the cause is in the message, once).
    #[error("cannot listen for HTTP on {addr}: {reason}{hint}")]
    Listen {
        /// The address asked for.
        addr: SocketAddr,
        /// What the system said.
        reason: String,
        /// What to change.
        hint: &'static str,
    },
    /// The Zenoh session could not be opened.
    // Not a `#[from]` source: the message already holds Zenoh's, which a one-line report of
    // the error's causes would otherwise print twice.
    #[error("{0}{hint}", hint = zenoh_hint(&.0.0))]
    Bus(bus::BusError),
}

impl From<bus::BusError> for StartError {
    fn from(error: bus::BusError) -> Self {
        StartError::Bus(error)
    }
}

/// What to change when Zenoh cannot open: most often another server (or a Zenoh router)
/// already listens on the default endpoint.
fn zenoh_hint(message: &str) -> &'static str {
    if message.contains("in use") || message.contains("bind") {
        "; another quill-server or Zenoh router already listens there: stop it, give --zenoh a configuration with another `listen` endpoint (deploy/zenoh/ has examples), or run without Zenoh with --zenoh off"
    } else {
        ""
    }
}

/// A running server.
#[derive(Debug)]
pub struct RunningServer {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// Its store.
    pub store: Store,
    runner: Arc<JobRunner>,
    state: Arc<AppState>,
    stop: watch::Sender<bool>,
    http: tokio::task::JoinHandle<()>,
    workers: Vec<tokio::task::JoinHandle<()>>,
}

impl RunningServer {
    /// Stops gracefully: no new requests or jobs; running jobs return to the queue; the
    /// store is closed.
    pub async fn shutdown(self) {
        let _ = self.stop.send(true);
        self.runner.stop();
        let _ = self.http.await;
        for worker in self.workers {
            let _ = tokio::time::timeout(Duration::from_secs(30), worker).await;
        }
        if let Some(bus) = self.state.bus.get() {
            bus.close().await;
        }
        self.store.close().await;
    }
}

/// Opens the store, recovers interrupted jobs, starts the workers and the HTTP listener.
pub async fn start(config: ServerConfig) -> Result<RunningServer, StartError> {
    let tokens = config.check()?;
    let url = config.database_url();
    if url.starts_with("sqlite:") && config.database.is_none() {
        std::fs::create_dir_all(&config.data_dir)?;
    }
    let store = Store::open(&url).await?;
    // An embedded store has one server: whatever was running died with the last process.
    // A shared store waits for leases to expire (the runner's sweeper).
    if store.backend() == Backend::Sqlite {
        let recovered = store.recover(store::now_ms(), true).await?;
        if recovered > 0 {
            tracing::warn!(
                jobs = recovered,
                "requeued jobs interrupted by the last stop"
            );
        }
    }
    let zenoh = config.zenoh_config()?;
    let server_id = store::new_id();
    let owner = format!("server-{server_id}");
    let runner = JobRunner::new(
        store.clone(),
        owner,
        Duration::from_secs_f64(config.job_time_limit_s),
        config.skill_limits(),
    );
    let workers = runner.spawn(config.workers);
    let state = Arc::new(AppState {
        store: store.clone(),
        runner: Arc::clone(&runner),
        intake: Intake {
            store: store.clone(),
            upload_limits: config.upload_limits(),
            skill_limits: config.skill_limits(),
        },
        max_queued_jobs: config.max_queued_jobs,
        requests: AtomicU64::new(0),
        rollouts: AtomicU64::new(0),
        bus: std::sync::OnceLock::new(),
        models: std::sync::Mutex::new(std::collections::HashMap::new()),
        robots: Arc::new(robots::RobotRegistry::default()),
        writings: writings::Writings::default(),
        sent: sent::SentRollouts::default(),
        recordings: state::Recordings {
            viewer: config.viewer.clone(),
            scratch: std::env::temp_dir(),
        },
    });
    if let Some(json5) = zenoh {
        let (sink, events) = tokio::sync::mpsc::unbounded_channel();
        runner.set_sink(sink);
        let bus = bus::Bus::open(
            &json5,
            &config.zenoh_prefix,
            &server_id,
            state.intake.clone(),
            Arc::clone(&state.robots),
            events,
        )
        .await?;
        let _ = state.bus.set(Arc::new(bus));
    }
    let shared = Arc::clone(&state);
    let mut router = api::router(state, config.max_body_bytes, !tokens.is_empty());
    let state = shared;
    if !tokens.is_empty() {
        router = router.layer(axum::middleware::from_fn_with_state(
            Arc::new(tokens),
            auth::require_token,
        ));
    }
    let listener = tokio::net::TcpListener::bind(config.listen)
        .await
        .map_err(|e| StartError::Listen {
            addr: config.listen,
            hint: if e.kind() == std::io::ErrorKind::AddrInUse {
                "; another program (an earlier quill-server?) has it: stop it, or choose another address with --listen, e.g. --listen 127.0.0.1:8081"
            } else {
                ""
            },
            reason: e.to_string(),
        })?;
    let addr = listener.local_addr()?;
    let (stop, mut stopped) = watch::channel(false);
    let http = tokio::spawn(async move {
        let shutdown = async move {
            let _ = stopped.wait_for(|s| *s).await;
        };
        if let Err(e) = axum::serve(listener, router)
            .with_graceful_shutdown(shutdown)
            .await
        {
            tracing::error!(error = %e, "HTTP server failed");
        }
    });
    tracing::info!(%addr, database = %redact(&url), "quill-server listening");
    Ok(RunningServer {
        addr,
        store,
        runner,
        state,
        stop,
        http,
        workers,
    })
}

/// A database URL without its password, for logs.
fn redact(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            format!("{}://***@{}", &url[..scheme], &url[at + 1..])
        }
        _ => url.to_string(),
    }
}
