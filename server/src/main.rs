//! `quill-server`: Quill's skill server. This binary is a thin shell over the library
//! crates: `serve` and `demo` live in their own modules under `cmd/`, `learn` and `rollout`
//! in `quill_cli` (which the lean `quill` binary runs too).

mod cmd;

use clap::Subcommand;
use quill_process::CommandLine;

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole loop on embedded defaults: server, simulated Baxter, recording and figures.
    Demo(cmd::demo::DemoArgs),
    /// Learn a skill from a demonstration set (JSON or CSV) and write the skill JSON.
    Learn(quill_cli::learn::LearnArgs),
    /// Serve the HTTP API, storage and learning jobs until SIGINT or SIGTERM.
    Serve(cmd::serve::ServeArgs),
    /// Roll a skill file out to a trajectory file (what the server publishes on Zenoh).
    Rollout(quill_cli::rollout::RolloutArgs),
}

fn main() {
    let cli = CommandLine::<Command>::parse_as(
        "quill-server",
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_DESCRIPTION"),
    );
    let default_level = match cli.command {
        Command::Serve(_) => "info",
        // Zenoh warns about gossip being off, which is on purpose on loopback.
        Command::Demo(_) => "warn,zenoh=error",
        Command::Learn(_) | Command::Rollout(_) => "warn",
    };
    cli.log.init(default_level);
    let result = match cli.command {
        Command::Learn(args) => quill_cli::learn::run(args),
        Command::Demo(args) => cmd::demo::run(args),
        Command::Serve(args) => cmd::serve::run(args),
        Command::Rollout(args) => quill_cli::rollout::run(args),
    };
    quill_process::exit_on_error("quill-server", result);
}
