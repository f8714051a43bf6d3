//! `quill-server`: Quill's skill server. This binary is a thin shell over the library
//! crates; each subcommand lives in its own module under `cmd/`.

mod cmd;

use clap::{Parser, Subcommand};

/// Quill: learn robot skills from several demonstrations and serve them.
#[derive(Debug, Parser)]
#[command(name = "quill-server", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn a skill from a demonstration set (JSON or CSV) and write the skill JSON.
    Learn(cmd::learn::LearnArgs),
}

fn main() {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("QUILL_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .init();
    let result = match cli.command {
        Command::Learn(args) => cmd::learn::run(args),
    };
    if let Err(error) = result {
        // One line, as architecture.md §3 promises.
        eprintln!("quill-server: {}", format!("{error:#}").replace('\n', " "));
        std::process::exit(1);
    }
}
