//! What Quill's three programs (`quill-server`, `quill-bridge`, `quill-viewer`) share as
//! processes: log set-up and the stop signals. It lives in this crate because every program
//! links it.

/// The `--log-format` option every program takes (flattened into its command line).
#[derive(Debug, Clone, clap::Args)]
pub struct LogArgs {
    /// Log format on standard error.
    #[arg(long, global = true, value_parser = ["text", "json"], default_value = "text")]
    pub log_format: String,
}

impl LogArgs {
    /// Starts logging in the chosen format; see [`init_logging`].
    pub fn init(&self, default_filter: &str) {
        init_logging(default_filter, self.log_format == "json");
    }
}

/// Logs to standard error, filtered by `QUILL_LOG` (an `EnvFilter` directive) or else by
/// `default_filter`; one JSON object per line with `json`.
pub fn init_logging(default_filter: &str, json: bool) {
    let filter = tracing_subscriber::EnvFilter::try_from_env("QUILL_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_filter));
    let logs = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(filter);
    if json {
        logs.json().init();
    } else {
        logs.init();
    }
}

/// Returns at SIGINT, or at SIGTERM (what systemd and `docker stop` send).
pub async fn shutdown_signal() {
    let interrupt = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut terminate) => {
                tokio::select! {
                    _ = interrupt => {}
                    _ = terminate.recv() => {}
                }
            }
            Err(_) => {
                let _ = interrupt.await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = interrupt.await;
    }
}
