//! `quill`: Quill's offline command line, `learn` and `rollout` without the server. It links
//! the learning core and nothing of HTTP, storage, Zenoh or recordings, so a `learn` of a
//! small set is not kept waiting for the start of a large binary.

fn main() {
    let cli = quill_process::parse_command_line!(quill_cli::OfflineCommand, "quill");
    cli.log.init("warn");
    quill_process::exit_on_error("quill", cli.command.run());
}
