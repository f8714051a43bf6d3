//! `quill`: Quill's offline command line, `learn` and `rollout` without the server. It links
//! the learning core and nothing of HTTP, storage, Zenoh or recordings, so a `learn` of a
//! small set is not kept waiting for the start of a large binary.

use clap::Subcommand;
use quill_process::CommandLine;

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn a skill from a demonstration set (JSON or CSV) and write the skill JSON.
    Learn(quill_cli::learn::LearnArgs),
    /// Roll a skill file out to a trajectory file (what the server publishes on Zenoh).
    Rollout(quill_cli::rollout::RolloutArgs),
    /// Compose a text from a folder of skill files into the trajectories that write it.
    Write(quill_cli::write::WriteArgs),
}

fn main() {
    let cli = CommandLine::<Command>::parse_as(
        "quill",
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_DESCRIPTION"),
    );
    cli.log.init("warn");
    let result = match cli.command {
        Command::Learn(args) => quill_cli::learn::run(args),
        Command::Rollout(args) => quill_cli::rollout::run(args),
        Command::Write(args) => quill_cli::write::run(args),
    };
    quill_process::exit_on_error("quill", result);
}
