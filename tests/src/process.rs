//! Quill's programs as separate processes for the cross-process tests: where the binaries
//! are (built once per test run, so a test never runs a stale one), children that are killed
//! when dropped and keep their logs, and signals.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The directory of this test binary's profile (`target/release` or `target/debug`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // target/{profile}/deps/{test}-{hash}
    exe.parent()
        .and_then(Path::parent)
        .expect("the test binary lives in target/{profile}/deps")
        .to_path_buf()
}

/// The path of Quill's program `name`, built with this test's profile the first time any
/// program is asked for: `cargo test -p quill-e2e` alone does not build other packages'
/// binaries, and an old binary left in `target/` would test old code. The build is the
/// workspace's test build (`cargo test --workspace --no-run`), which builds the programs for
/// their own packages' tests: under the README's `cargo test --workspace` it is a no-op with
/// the same features, where a plain `cargo build --bins` would resolve features differently
/// and build everything a second time.
pub fn binary(name: &str) -> PathBuf {
    static BUILT: OnceLock<()> = OnceLock::new();
    let dir = profile_dir();
    BUILT.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut build = Command::new(cargo);
        build
            .args(["test", "--workspace", "--no-run"])
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
        if dir.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        let status = build.status().expect("cargo runs");
        assert!(status.success(), "building Quill's binaries failed");
    });
    let path = dir.join(name);
    assert!(path.exists(), "{} was not built", path.display());
    path
}

/// A child process, killed (SIGKILL) when dropped, with stdout and stderr in a log file.
pub struct Child {
    pub name: String,
    child: std::process::Child,
    log: PathBuf,
}

impl Child {
    /// Starts Quill's program `program` with `args`, logging to `{dir}/{name}.log`.
    pub fn spawn(program: &str, name: &str, args: &[&str], dir: &Path) -> Child {
        let log = dir.join(format!("{name}.log"));
        let out = std::fs::File::create(&log).unwrap();
        let err = out.try_clone().unwrap();
        let child = Command::new(binary(program))
            .args(args)
            .current_dir(dir)
            .env("RUST_LOG", "info,zenoh=warn")
            .env(
                "ZENOH_RUNTIME",
                "(rx: (worker_threads: 1), app: (worker_threads: 1))",
            )
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        Child {
            name: name.to_string(),
            child,
            log,
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// What the process has written so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Sends `signal` (`INT`, `TERM`, `KILL`) with `kill(1)`.
    pub fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(self.pid().to_string())
            .status()
            .unwrap();
        assert!(status.success(), "kill -{signal} {}", self.pid());
    }

    /// Whether the process has exited (and how).
    pub fn exited(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().unwrap()
    }

    /// Waits up to `timeout` for the process to exit.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.exited() {
                return status;
            }
            assert!(
                Instant::now() < deadline,
                "{} did not exit within {timeout:?}; its log:\n{}",
                self.name,
                self.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Fails the test, showing this process's log, unless it is still running.
    pub fn assert_running(&mut self) {
        if let Some(status) = self.exited() {
            panic!("{} exited ({status}); its log:\n{}", self.name, self.log());
        }
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        if self.exited().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
