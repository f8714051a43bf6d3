//! Quill's programs as separate processes for the cross-process tests: where the binaries
//! are (rebuilt first when older than their sources, so a test never runs a stale one),
//! children that are killed when dropped and keep their logs, and signals.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The directory of this test binary's profile (`target/release` or `target/debug`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // A test is target/{profile}/deps/{test}-{hash}; a program is target/{profile}/{name}.
    let dir = exe.parent().expect("the binary lives in a directory");
    if dir.file_name().is_some_and(|n| n == "deps") {
        dir.parent().expect("target/{profile}/deps").to_path_buf()
    } else {
        dir.to_path_buf()
    }
}

/// Quill's programs, by file name.
const PROGRAMS: [&str; 5] = [
    "quill",
    "quill-server",
    "quill-bridge",
    "quill-viewer",
    "quill-demo",
];

/// What the programs are built from, relative to the workspace root.
const SOURCES: [&str; 20] = [
    "Cargo.lock",
    "Cargo.toml",
    "lfd",
    "client/src",
    "client/Cargo.toml",
    "process/src",
    "process/Cargo.toml",
    "cli/src",
    "cli/Cargo.toml",
    "wire/src",
    "wire/Cargo.toml",
    "server",
    "robot-bridge/src",
    "robot-bridge/robots",
    "robot-bridge/ros2",
    "robot-bridge/Cargo.toml",
    "viewer/src",
    "viewer/Cargo.toml",
    "demo/src",
    "demo/Cargo.toml",
];

fn newest(path: &Path) -> Option<std::time::SystemTime> {
    let meta = std::fs::metadata(path).ok()?;
    if !meta.is_dir() {
        return meta.modified().ok();
    }
    std::fs::read_dir(path)
        .ok()?
        .filter_map(Result::ok)
        .filter(|e| e.file_name() != "tests" && e.file_name() != "benches")
        .filter_map(|e| newest(&e.path()))
        .max()
}

/// Whether every program exists and is newer than every source it is built from.
fn programs_are_fresh(dir: &Path, root: &Path) -> bool {
    let Some(sources) = SOURCES.iter().filter_map(|s| newest(&root.join(s))).max() else {
        return false;
    };
    PROGRAMS.iter().all(|program| {
        std::fs::metadata(dir.join(program))
            .and_then(|m| m.modified())
            .is_ok_and(|built| built >= sources)
    })
}

/// The path of Quill's program `name`. Under the README's `cargo test --workspace` the
/// programs were built by the same command (their own packages' tests need them), so they
/// are used as they are. Under `cargo test -p quill-e2e`, or after an edit, they are missing
/// or older than their sources, and the workspace's test build is run first, so that a test
/// never runs an old program.
pub fn binary(name: &str) -> PathBuf {
    static CHECKED: OnceLock<()> = OnceLock::new();
    let dir = profile_dir();
    let root = PathBuf::from(format!(
        "{}/..",
        std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
    ));
    CHECKED.get_or_init(|| {
        if programs_are_fresh(&dir, &root) {
            return;
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut build = Command::new(cargo);
        build
            .args(["test", "--workspace", "--no-run"])
            .current_dir(&root);
        if dir.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        // What cargo set for this test process only: build scripts that watch these would
        // otherwise rerun and rebuild half the tree.
        for (key, _) in std::env::vars_os() {
            let key = key.to_string_lossy().into_owned();
            let from_cargo = key == "OUT_DIR"
                || key == "CARGO_MANIFEST_DIR"
                || key == "CARGO_MANIFEST_PATH"
                || key == "CARGO_CRATE_NAME"
                || key == "CARGO_PRIMARY_PACKAGE"
                || key == "CARGO_TARGET_TMPDIR"
                || key.starts_with("CARGO_PKG_")
                || key.starts_with("CARGO_BIN_");
            if from_cargo {
                build.env_remove(&key);
            }
        }
        // Its list of test executables is noise here; the errors of a failed build are not.
        let output = build.output().expect("cargo runs");
        assert!(
            output.status.success(),
            "building Quill's programs failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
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
        Self::spawn_path(&binary(program), name, args, dir)
    }

    /// Starts the program at `path` with `args`, logging to `{dir}/{name}.log`.
    pub fn spawn_path(path: &Path, name: &str, args: &[&str], dir: &Path) -> Child {
        let program = path.display();
        let log = dir.join(format!("{name}.log"));
        let out = std::fs::File::create(&log).unwrap();
        let err = out.try_clone().unwrap();
        let child = Command::new(path)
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

    /// Sends SIGTERM and waits up to `timeout` for a clean exit; fails the test, showing
    /// the log, on any other ending.
    pub fn terminate_cleanly(&mut self, timeout: Duration) {
        self.signal("TERM");
        let status = self.wait(timeout);
        assert!(
            status.success(),
            "{} ended with {status}; its log:\n{}",
            self.name,
            self.log()
        );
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
