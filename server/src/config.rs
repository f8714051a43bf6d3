//! Server configuration: `quill.toml` with environment overrides (`QUILL_LISTEN`,
//! `QUILL_DATABASE`, `QUILL_DATA_DIR`, `QUILL_TOKENS`, `QUILL_WORKERS`).

use std::net::SocketAddr;
use std::path::PathBuf;

use serde::Deserialize;
use thiserror::Error;

/// A configuration problem.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this configuration.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range.
    #[error("invalid setting `{setting}`: {reason}")]
    Invalid {
        /// The setting.
        setting: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// An API token and what it may do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Token {
    /// The secret sent as `Authorization: Bearer SECRET`.
    pub secret: String,
    /// Whether it may change anything (otherwise only read).
    pub write: bool,
}

impl Token {
    /// Parses `SECRET` (read-write), `rw:SECRET` or `ro:SECRET`.
    pub fn parse(text: &str) -> Result<Token, ConfigError> {
        let (write, secret) = match text.split_once(':') {
            Some(("ro", s)) => (false, s),
            Some(("rw", s)) => (true, s),
            _ => (true, text),
        };
        if secret.len() < 8 {
            return Err(ConfigError::Invalid {
                setting: "tokens",
                reason: "a token must have at least 8 characters".into(),
            });
        }
        Ok(Token {
            secret: secret.to_string(),
            write,
        })
    }
}

/// Everything `serve` needs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServerConfig {
    /// HTTP listen address.
    pub listen: SocketAddr,
    /// Database URL (`sqlite://PATH` or `postgres://...`); a SQLite file in `data_dir` when
    /// absent.
    pub database: Option<String>,
    /// Directory for the embedded database.
    pub data_dir: PathBuf,
    /// API tokens (`SECRET`, `rw:SECRET`, `ro:SECRET`).
    pub tokens: Vec<String>,
    /// Concurrent learning jobs of this process.
    pub workers: usize,
    /// Longest a learning job may run (s).
    pub job_time_limit_s: f64,
    /// Largest request body (bytes).
    pub max_body_bytes: usize,
    /// Most samples in one upload.
    pub max_samples_per_upload: usize,
    /// Most demonstrations a skill may hold.
    pub max_demos_per_skill: usize,
    /// Most samples all of a skill's demonstrations may hold together (what one learning
    /// job reads).
    pub max_samples_per_skill: usize,
    /// Most jobs waiting in the queue; a job beyond it is refused with 503.
    pub max_queued_jobs: usize,
    /// Listen on a non-loopback address without tokens.
    pub insecure: bool,
    /// Zenoh: a JSON5 session configuration file, or `off`; absent = the built-in default
    /// (a router listening on tcp/127.0.0.1:7447, no multicast scouting).
    pub zenoh: Option<String>,
    /// Prefix of the Zenoh key space.
    pub zenoh_prefix: String,
    /// A JSON5 session configuration given in code (tests); wins over `zenoh`.
    #[serde(skip)]
    pub zenoh_json5: Option<String>,
    /// The `quill-viewer` program that makes job recordings; absent = `quill-viewer` beside
    /// this program, else on `PATH`.
    pub viewer: Option<PathBuf>,
}

/// The built-in Zenoh session configuration: a router listening on loopback only, with
/// multicast scouting off. The bridge, `teach` and the recorder connect to it as peers with
/// their defaults. Gossip stays on (it travels over the router's own links, never
/// multicast): with it the peers learn of each other through the router and connect
/// directly on loopback, so that what one publishes reaches the others (without it the
/// recorder heard the server's rollouts but none of the bridge's joint states).
pub const DEFAULT_ZENOH_CONFIG: &str = r#"{
  mode: "router",
  listen: { endpoints: ["tcp/127.0.0.1:7447"] },
  scouting: { multicast: { enabled: false }, gossip: { enabled: true } },
}"#;

impl ServerConfig {
    /// The limits one upload passes: the demonstration rules with this server's sample
    /// budget per upload.
    pub fn upload_limits(&self) -> lfd::Limits {
        let defaults = lfd::Limits::default();
        lfd::Limits {
            max_total_samples: self.max_samples_per_upload,
            max_demos: defaults.max_demos.min(self.max_demos_per_skill),
            ..defaults
        }
    }

    /// The limits a skill's whole set passes: what the store accepts for one skill is what
    /// its learning jobs apply, so a set the server took is never refused by its own worker.
    pub fn skill_limits(&self) -> lfd::Limits {
        lfd::Limits {
            max_total_samples: self.max_samples_per_skill,
            max_demos: self.max_demos_per_skill,
            ..lfd::Limits::default()
        }
    }
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            listen: SocketAddr::from(([127, 0, 0, 1], 8080)),
            database: None,
            data_dir: PathBuf::from("quill-data"),
            tokens: Vec::new(),
            workers: 1,
            job_time_limit_s: 600.0,
            max_body_bytes: 16 << 20,
            max_samples_per_upload: 200_000,
            max_demos_per_skill: 200,
            max_samples_per_skill: 1_000_000,
            max_queued_jobs: 1000,
            insecure: false,
            zenoh: None,
            zenoh_prefix: "quill".into(),
            zenoh_json5: None,
            viewer: None,
        }
    }
}

impl ServerConfig {
    /// Reads a TOML file over the defaults.
    pub fn from_file(path: &std::path::Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Applies `QUILL_*` environment variables.
    pub fn with_env(mut self) -> Result<Self, ConfigError> {
        if let Ok(v) = std::env::var("QUILL_LISTEN") {
            self.listen = v.parse().map_err(|_| ConfigError::Invalid {
                setting: "listen",
                reason: format!("`{v}` is not an address like 127.0.0.1:8080"),
            })?;
        }
        if let Ok(v) = std::env::var("QUILL_DATABASE") {
            self.database = Some(v);
        }
        if let Ok(v) = std::env::var("QUILL_DATA_DIR") {
            self.data_dir = PathBuf::from(v);
        }
        if let Ok(v) = std::env::var("QUILL_TOKENS") {
            self.tokens = v
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect();
        }
        if let Ok(v) = std::env::var("QUILL_ZENOH") {
            self.zenoh = Some(v);
        }
        if let Ok(v) = std::env::var("QUILL_VIEWER") {
            self.viewer = Some(PathBuf::from(v));
        }
        if let Ok(v) = std::env::var("QUILL_WORKERS") {
            self.workers = v.parse().map_err(|_| ConfigError::Invalid {
                setting: "workers",
                reason: format!("`{v}` is not a whole number"),
            })?;
        }
        Ok(self)
    }

    /// Checks ranges and parses the tokens.
    pub fn check(&self) -> Result<Vec<Token>, ConfigError> {
        let bad = |setting, reason: &str| {
            Err(ConfigError::Invalid {
                setting,
                reason: reason.to_string(),
            })
        };
        if !(1..=64).contains(&self.workers) {
            return bad("workers", "must be between 1 and 64");
        }
        if !(self.job_time_limit_s > 0.0 && self.job_time_limit_s <= 1e6) {
            return bad(
                "job_time_limit_s",
                "must be a positive number of seconds, at most 1000000 (11.6 days)",
            );
        }
        if self.max_body_bytes < 1024 {
            return bad("max_body_bytes", "must be at least 1024");
        }
        let min_samples = lfd::input::demo::MIN_SAMPLES_PER_STROKE;
        if self.max_samples_per_upload < min_samples {
            return bad(
                "max_samples_per_upload",
                "must hold at least one stroke (8 samples)",
            );
        }
        if self.max_samples_per_skill < self.max_samples_per_upload {
            return bad(
                "max_samples_per_skill",
                "must be at least max_samples_per_upload",
            );
        }
        if self.max_demos_per_skill == 0 {
            return bad("max_demos_per_skill", "must be at least 1");
        }
        if self.max_queued_jobs == 0 {
            return bad("max_queued_jobs", "must be at least 1");
        }
        let tokens = self
            .tokens
            .iter()
            .map(|t| Token::parse(t))
            .collect::<Result<Vec<_>, _>>()?;
        if !self.listen.ip().is_loopback() && tokens.is_empty() && !self.insecure {
            return bad(
                "listen",
                "a non-loopback address needs API tokens (tokens or QUILL_TOKENS), or --insecure",
            );
        }
        Ok(tokens)
    }

    /// The Zenoh session configuration to use, or `None` when Zenoh is off.
    pub fn zenoh_config(&self) -> Result<Option<String>, ConfigError> {
        if let Some(json5) = &self.zenoh_json5 {
            return Ok(Some(json5.clone()));
        }
        match self.zenoh.as_deref() {
            None => Ok(Some(DEFAULT_ZENOH_CONFIG.to_string())),
            Some("off") => Ok(None),
            Some(path) => {
                std::fs::read_to_string(path)
                    .map(Some)
                    .map_err(|source| ConfigError::Read {
                        path: PathBuf::from(path),
                        source,
                    })
            }
        }
    }

    /// The database URL to open.
    pub fn database_url(&self) -> String {
        self.database
            .clone()
            .unwrap_or_else(|| format!("sqlite://{}", self.data_dir.join("quill.sqlite").display()))
    }
}
