//! What Quill's programs share as processes: the command line, logging and output (from
//! `quill_cli::process`, re-exported here), and the stop signals, which need tokio.

pub use quill_cli::process::{
    CommandLine, LogArgs, exit_on_error, init_logging, seconds_option, write_output,
};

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
