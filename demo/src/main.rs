//! `quill-demo`: the whole loop on embedded defaults (see [`demo`]). It is a program of its
//! own, above the server, the bridge and the viewer, which it runs together in one process,
//! so that the server's binary links none of the other two.

mod demo;

use clap::Parser;

/// The whole loop on embedded defaults: server, simulated robot, recording and figures.
#[derive(Debug, Parser)]
#[command(name = "quill-demo", version, about)]
struct Cli {
    /// The logging options.
    #[command(flatten)]
    log: quill_process::LogArgs,
    /// What to run.
    #[command(flatten)]
    demo: demo::DemoArgs,
}

fn main() {
    let cli = Cli::parse();
    // Zenoh warns about gossip being off, which is on purpose on loopback.
    cli.log.init("warn,zenoh=error");
    quill_process::exit_on_error("quill-demo", demo::run(cli.demo));
}
