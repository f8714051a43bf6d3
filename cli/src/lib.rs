//! Quill's offline command line: `learn` (a demonstration set to a skill) and `rollout` (a
//! skill to a trajectory), which need nothing of the server, with the process set-up
//! every Quill program shares (`quill_process`). The `quill` binary runs these two commands alone;
//! `quill-server` offers the same two beside `serve`.

pub mod learn;
pub mod rollout;
pub mod write;

/// The offline commands: what `quill` runs alone, and `quill-server` beside `serve`.
#[derive(Debug, clap::Subcommand)]
pub enum OfflineCommand {
    /// Learn a skill from a demonstration set (JSON or CSV) and write the skill JSON.
    Learn(learn::LearnArgs),
    /// Roll a skill file out to a trajectory file (what the server publishes on Zenoh).
    Rollout(rollout::RolloutArgs),
    /// Compose a text from a folder of skill files into the trajectories that write it.
    Write(write::WriteArgs),
}

impl OfflineCommand {
    /// Runs the command to its end.
    pub fn run(self) -> anyhow::Result<()> {
        match self {
            OfflineCommand::Learn(args) => learn::run(args),
            OfflineCommand::Rollout(args) => rollout::run(args),
            OfflineCommand::Write(args) => write::run(args),
        }
    }
}

/// The timing options `rollout` and `write` share.
#[derive(Debug, Clone, clap::Args)]
pub struct TimingArgs {
    /// Duration factor (2 = twice as slow).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Sample period, s.
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
}
