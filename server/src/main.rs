//! `quill-server`: Quill's skill server. This binary is a thin shell over the library
//! crates: `serve` lives under `cmd/`, `learn` and `rollout` in `quill_cli` (which the lean
//! `quill` binary runs too). The whole loop on embedded defaults is `quill-demo` (`demo/`),
//! a program above the server, the bridge and the viewer, so that this one links neither
//! of the other two.

mod cmd;

use clap::Subcommand;

#[derive(Debug, Subcommand)]
enum Command {
    /// Serve the HTTP API, storage and learning jobs until SIGINT or SIGTERM.
    Serve(cmd::serve::ServeArgs),
    #[command(flatten)]
    Offline(quill_cli::OfflineCommand),
}

fn main() {
    let cli = quill_process::parse_command_line!(Command, "quill-server");
    let default_level = match cli.command {
        Command::Serve(_) => "info",
        Command::Offline(_) => "warn",
    };
    cli.log.init(default_level);
    let result = match cli.command {
        Command::Serve(args) => cmd::serve::run(args),
        Command::Offline(command) => command.run(),
    };
    quill_process::exit_on_error("quill-server", result);
}
