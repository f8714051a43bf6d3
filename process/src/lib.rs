//! What Quill's programs (`quill`, `quill-server`, `quill-bridge`, `quill-viewer`) share as
//! command-line processes: the command line with its logging options, log set-up, where a
//! command's output goes, the one-line error exit and (feature `signals`) the stop signals.
//! It is a crate of its own, below every program and above no Quill crate, so that linking
//! it brings in nothing of learning, serving or robots: the bridge takes it without `lfd`,
//! and the lean `quill` binary without tokio.

/// A program's command line: the logging options and one of its subcommands `C`.
#[derive(Debug, clap::Parser)]
pub struct CommandLine<C: clap::Subcommand> {
    /// The logging options.
    #[command(flatten)]
    pub log: LogArgs,
    /// What to do.
    #[command(subcommand)]
    pub command: C,
}

impl<C: clap::Subcommand> CommandLine<C> {
    /// Parses the process's arguments for the program `name` at `version`, which `--help`
    /// describes as `about`; with a bad argument (or `--help`, `--version`) it prints clap's
    /// message and exits.
    pub fn parse_as(name: &'static str, version: &'static str, about: &'static str) -> Self {
        use clap::{CommandFactory, FromArgMatches};
        let mut command = Self::command()
            .name(name)
            .bin_name(name)
            .version(version)
            .about(about);
        let matches = command.get_matches_mut();
        Self::from_arg_matches(&matches).unwrap_or_else(|e| e.format(&mut command).exit())
    }
}

/// Parses the process's arguments as a [`CommandLine`] of the subcommand enum `$command`, for
/// the program `$name`, with the calling crate's version and description
/// ([`CommandLine::parse_as`]).
#[macro_export]
macro_rules! parse_command_line {
    ($command:ty, $name:expr) => {
        $crate::CommandLine::<$command>::parse_as(
            $name,
            env!("CARGO_PKG_VERSION"),
            env!("CARGO_PKG_DESCRIPTION"),
        )
    };
}

/// The `--log-format` option every program takes (flattened into its command line).
#[derive(Debug, Clone, clap::Args)]
pub struct LogArgs {
    /// Log format on standard error.
    #[arg(long, global = true, value_parser = ["text", "json"], default_value = "text")]
    pub log_format: String,
}

impl LogArgs {
    /// Starts logging in the chosen format; see [`init_logging`].
    pub fn init(&self, default_filter: &str) {
        init_logging(default_filter, self.log_format == "json");
    }
}

/// Logs to standard error, filtered by `QUILL_LOG` (an `EnvFilter` directive) or else by
/// `default_filter`; one JSON object per line with `json`.
pub fn init_logging(default_filter: &str, json: bool) {
    let filter = tracing_subscriber::EnvFilter::try_from_env("QUILL_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_filter));
    let logs = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(filter);
    if json {
        logs.json().init();
    } else {
        logs.init();
    }
}

/// Sets the allocator up for a process that does one piece of work and exits (`learn`):
/// memory it frees stays with the process, for its next allocations, instead of going back
/// to the system.
///
/// By default glibc returns a freed block above 128 KiB (at first; the threshold then
/// adapts) to the system, and trims the top of a heap once 128 KiB of it is free. The next
/// block of that size is then paged in afresh, and in a process with more than one thread
/// every return makes the kernel flush the other cores' address translations. A `learn` of
/// 永 (3 demos) allocated DTW cost bands of up to 250 KiB per pair of demos this way: 500 page
/// faults per run, 350 with this set-up, and the run 0.4–0.5 ms (4 %) faster (measured on
/// this repository's 2-core machine, 2026-12-21, 150–200 interleaved runs). Blocks of 32 MiB
/// and more are still mapped on their own and returned when freed, so a long-running server
/// should not call this; `learn`'s peak memory is unchanged. Says whether the allocator took
/// the set-up (always `false` off glibc).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // 32 MiB is the largest mapping threshold glibc accepts on 64-bit systems.
        const MAPPED_FROM_BYTES: libc::c_int = 32 << 20;
        const TRIM_FROM_BYTES: libc::c_int = 1 << 30;
        // SAFETY: `mallopt` only sets two of glibc's allocator parameters (under the
        // allocator's lock); no memory is touched, and a value it refuses leaves the default.
        #[allow(unsafe_code)]
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MAPPED_FROM_BYTES) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_FROM_BYTES) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

/// Writes a command's output `text` to the file `out`, or to standard output when there is
/// none; an error names the file.
pub fn write_output(out: Option<&std::path::Path>, text: &str) -> std::io::Result<()> {
    match out {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| std::io::Error::new(e.kind(), format!("writing {}: {e}", path.display()))),
        None => {
            println!("{text}");
            Ok(())
        }
    }
}

/// The command-line option `--{option}`, given in seconds, as a `Duration`: it must be
/// positive, finite and within what a `Duration` holds (a value like 1e300 is not); the error
/// names the option.
pub fn seconds_option(option: &str, seconds: f64) -> anyhow::Result<std::time::Duration> {
    if !(seconds.is_finite() && seconds > 0.0) {
        anyhow::bail!("--{option} must be positive, got {seconds}");
    }
    std::time::Duration::try_from_secs_f64(seconds).map_err(|_| {
        anyhow::anyhow!("--{option} must be a finite number of seconds, got {seconds:e}")
    })
}

/// `text` without the source locations some libraries append to their messages (Zenoh's
/// read `... at /root/.cargo/registry/src/.../config.rs:123.`): a place in a dependency's
/// source tells a user nothing and reads like the user's own path.
pub fn without_source_locations(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(" at ") {
        let after = &rest[at + 4..];
        let token_end = after.find(char::is_whitespace).unwrap_or(after.len());
        let token = &after[..token_end];
        // `path.rs:LINE` and what closes the sentence around it (`.`, `].`, `),`).
        let suffix = token.rsplit_once(".rs:").and_then(|(_, tail)| {
            let digits = tail.len() - tail.trim_start_matches(|c: char| c.is_ascii_digit()).len();
            let suffix = &tail[digits..];
            (digits > 0 && suffix.chars().all(|c| ".,;:)]}".contains(c))).then_some(suffix)
        });
        if let Some(suffix) = suffix {
            out.push_str(&rest[..at]);
            // Keep what closes the sentence; a lone full stop only once.
            let suffix = if suffix.len() > 1 {
                suffix.trim_start_matches('.')
            } else {
                suffix
            };
            if !(suffix == "." && out.ends_with('.')) {
                out.push_str(suffix);
            }
            rest = &after[token_end..];
        } else {
            out.push_str(&rest[..at + 4]);
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// Ends the program `name` after its command: on an error, prints it with its causes on one
/// line of standard error (`name: reason: cause`, as architecture.md §3 promises) and exits
/// with status 1; on success, returns (and the program exits with 0).
pub fn exit_on_error(name: &str, result: anyhow::Result<()>) {
    if let Err(error) = result {
        let message = without_source_locations(&format!("{error:#}"));
        eprintln!("{name}: {}", message.replace('\n', " "));
        std::process::exit(1);
    }
}

/// Returns at SIGINT, or at SIGTERM (what systemd and `docker stop` send).
#[cfg(feature = "signals")]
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

#[cfg(test)]
mod tests {
    use super::{seconds_option, without_source_locations};

    #[test]
    fn source_locations_of_dependencies_are_left_out() {
        let zenoh = "No such file or directory (os error 2) at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/zenoh-config-1.10.2/src/lib.rs:848. - Caused by x";
        assert_eq!(
            without_source_locations(zenoh),
            "No such file or directory (os error 2). - Caused by x"
        );
        let bracketed = "[127.0.0.1:7447: Address already in use (os error 98) at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/zenoh-link-commons-1.10.2/src/tcp.rs:61.].";
        assert_eq!(
            without_source_locations(bracketed),
            "[127.0.0.1:7447: Address already in use (os error 98)]."
        );
        let plain = "look at the file skill.json at line 3";
        assert_eq!(without_source_locations(plain), plain);
    }

    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[test]
    fn after_the_set_up_a_large_block_comes_from_the_heap() {
        // glibc counts the blocks it maps on their own; by default one of 16 MiB is one.
        #[allow(unsafe_code)]
        let mapped_blocks = || unsafe { libc::mallinfo2() }.hblks;
        assert!(super::keep_freed_memory(), "glibc refused the set-up");
        let before = mapped_blocks();
        let block = vec![1u8; 16 << 20];
        let during = mapped_blocks();
        assert_eq!(
            block.iter().map(|&b| usize::from(b)).sum::<usize>(),
            16 << 20
        );
        assert_eq!(during, before, "the 16 MiB block was mapped on its own");
    }

    #[test]
    fn a_seconds_option_is_a_duration_or_an_error_naming_the_option() {
        assert_eq!(
            seconds_option("idle", 2.5).ok(),
            Some(std::time::Duration::from_millis(2500))
        );
        for (seconds, expected) in [
            (0.0, "--idle must be positive, got 0"),
            (-2.0, "--idle must be positive, got -2"),
            (f64::NAN, "--idle must be positive, got NaN"),
            (f64::INFINITY, "--idle must be positive, got inf"),
            (
                1e300,
                "--idle must be a finite number of seconds, got 1e300",
            ),
        ] {
            let message = seconds_option("idle", seconds)
                .expect_err("refused")
                .to_string();
            assert_eq!(message, expected);
        }
    }
}
