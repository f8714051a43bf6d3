//! What every HTTP handler shares: storage, the job runner, demonstration intake, counters,
//! the model cache, the robots seen on Zenoh, and the Zenoh session once open.

use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex, OnceLock};

use lfd::Skill;

use crate::bus::Bus;
use crate::intake::Intake;
use crate::jobs::JobRunner;
use crate::robots::RobotRegistry;
use crate::store::Store;

/// The extractor of the shared state in handlers.
pub type Shared = axum::extract::State<Arc<AppState>>;

/// What every handler shares.
#[derive(Debug)]
pub struct AppState {
    /// Storage.
    pub store: Store,
    /// Learning jobs.
    pub runner: Arc<JobRunner>,
    /// Where uploads come in, with the upload and per-skill limits.
    pub intake: Intake,
    /// Most jobs waiting in the queue.
    pub max_queued_jobs: usize,
    /// HTTP requests served.
    pub requests: AtomicU64,
    /// Rollouts served.
    pub rollouts: AtomicU64,
    /// The Zenoh session, once open (absent when Zenoh is off).
    pub bus: OnceLock<Arc<Bus>>,
    /// Parsed models by skill, keyed by model id: a rollout then costs one small query
    /// instead of reading and parsing the whole skill document.
    pub models: Mutex<std::collections::HashMap<String, (String, Arc<Skill>)>>,
    /// The robots seen on Zenoh (empty when Zenoh is off).
    pub robots: Arc<RobotRegistry>,
    /// The writings composed here, with the rollout id of each part.
    pub writings: crate::writings::Writings,
    /// The rollouts sent to robots, for their continuations.
    pub sent: crate::sent::SentRollouts,
    /// How job recordings are made.
    pub recordings: Recordings,
}

/// How job recordings are made: by which viewer program, in which scratch folder.
#[derive(Debug, Clone)]
pub struct Recordings {
    /// The configured `quill-viewer` (else it is looked for; see
    /// [`crate::recording::find_viewer`]).
    pub viewer: Option<std::path::PathBuf>,
    /// Where the viewer's input and output are written while it runs.
    pub scratch: std::path::PathBuf,
}
