//! `quill-server`: Quill's skill server. This binary is a thin shell over the library
//! crates: `serve` lives under `cmd/`, `learn` and `rollout` in `quill_cli` (which the lean
//! `quill` binary runs too). The whole loop on embedded defaults is `quill-demo` (`demo/`),
//! a program above the server, the bridge and the viewer, so that this one links neither
//! of the other two.

mod cmd;

use clap::Subcommand;
use quill_process::CommandLine;

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn a skill from a demonstration set (JSON or CSV) and write the skill JSON.
    Learn(quill_cli::learn::LearnArgs),
    /// Serve the HTTP API, storage and learning jobs until SIGINT or SIGTERM.
    Serve(cmd::serve::ServeArgs),
    /// Roll a skill file out to a trajectory file (what the server publishes on Zenoh).
    Rollout(quill_cli::rollout::RolloutArgs),
    /// Compose a text from a folder of skill files into the trajectories that write it.
    Write(quill_cli::write::WriteArgs),
}

fn main() {
    let cli = CommandLine::<Command>::parse_as(
        "quill-server",
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_DESCRIPTION"),
    );
    let default_level = match cli.command {
        Command::Serve(_) => "info",
        Command::Learn(_) | Command::Rollout(_) | Command::Write(_) => "warn",
    };
    cli.log.init(default_level);
    let result = match cli.command {
        Command::Learn(args) => quill_cli::learn::run(args),
        Command::Serve(args) => cmd::serve::run(args),
        Command::Rollout(args) => quill_cli::rollout::run(args),
        Command::Write(args) => quill_cli::write::run(args),
    };
    quill_process::exit_on_error("quill-server", result);
}
