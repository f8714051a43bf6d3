//! `quill-server serve`: the HTTP API, storage and learning jobs, until SIGINT or SIGTERM.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use quill_server::config::ServerConfig;

/// Arguments of `serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Configuration file (TOML); `QUILL_*` environment variables override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Listen address.
    #[arg(long)]
    pub listen: Option<SocketAddr>,
    /// Database URL: sqlite://PATH (default: a file in the data directory) or postgres://...
    #[arg(long)]
    pub database: Option<String>,
    /// Directory of the embedded database.
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
    /// Concurrent learning jobs.
    #[arg(long)]
    pub workers: Option<usize>,
    /// Zenoh session configuration (JSON5 file), or `off`.
    #[arg(long)]
    pub zenoh: Option<String>,
    /// Allow a non-loopback listen address without API tokens.
    #[arg(long)]
    pub insecure: bool,
}

/// Runs `serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => ServerConfig::from_file(path)?,
        None => ServerConfig::default(),
    }
    .with_env()?;
    if let Some(listen) = args.listen {
        config.listen = listen;
    }
    if let Some(database) = args.database {
        config.database = Some(database);
    }
    if let Some(dir) = args.data_dir {
        config.data_dir = dir;
    }
    if let Some(workers) = args.workers {
        config.workers = workers;
    }
    if let Some(zenoh) = args.zenoh {
        config.zenoh = Some(zenoh);
    }
    config.insecure |= args.insecure;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let server = quill_server::start(config).await?;
        println!("quill-server listening on http://{}", server.addr);
        quill_process::shutdown_signal().await;
        tracing::info!("shutting down: running jobs return to the queue");
        server.shutdown().await;
        Ok(())
    })
}
