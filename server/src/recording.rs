//! A succeeded job's rerun recording (`GET /v1/jobs/{job}/recording`), made by the
//! `quill-viewer` program rather than in this process: the viewer owns recordings, and the
//! server's binary then links neither the viewer nor rerun (docs/architecture.md, Module
//! map). The server writes the skill and its demonstrations to a scratch folder, runs
//! `quill-viewer render` on them and serves the `.rrd` it writes.

use std::path::{Path, PathBuf};
use std::time::Duration;

use lfd::{Demo, DemoSet, Limits};

/// The viewer program's name, beside this program or on `PATH`.
pub const VIEWER_PROGRAM: &str = "quill-viewer";

/// The longest a recording may take to render. A default learn of 永 renders in well under a
/// second; a skill of 100 demos at 1 kHz in a few.
const RENDER_TIME_LIMIT: Duration = Duration::from_secs(120);

/// Why a recording could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// No viewer program to make it with.
    #[error(
        "this server cannot make recordings: {0}. Install quill-viewer beside quill-server \
         (cargo build --release -p quill-viewer), or name it with `viewer` in the \
         configuration (QUILL_VIEWER)"
    )]
    NoViewer(String),
    /// The viewer ran and failed, or could not be run.
    #[error("quill-viewer ({program}) failed: {message}")]
    Viewer {
        /// The program that was run.
        program: PathBuf,
        /// What went wrong, with what it said on standard error.
        message: String,
    },
    /// The scratch folder could not be written or read.
    #[error("recording scratch space {path}: {source}")]
    Scratch {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// The viewer to run: `configured` if given (it must exist), else `quill-viewer` beside this
/// program (or, for a test binary in `target/*/deps/`, one folder up), else on `PATH`.
pub fn find_viewer(configured: Option<&Path>) -> Result<PathBuf, RecordingError> {
    if let Some(path) = configured {
        return if path.is_file() {
            Ok(path.to_path_buf())
        } else {
            Err(RecordingError::NoViewer(format!(
                "the configured viewer {} does not exist",
                path.display()
            )))
        };
    }
    let name = format!("{VIEWER_PROGRAM}{}", std::env::consts::EXE_SUFFIX);
    let mut places = Vec::new();
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        if dir.file_name().is_some_and(|n| n == "deps")
            && let Some(up) = dir.parent()
        {
            places.push(up.to_path_buf());
        }
        places.insert(0, dir);
    }
    if let Some(path) = std::env::var_os("PATH") {
        places.extend(std::env::split_paths(&path));
    }
    places
        .iter()
        .map(|dir| dir.join(&name))
        .find(|candidate| candidate.is_file())
        .ok_or_else(|| {
            RecordingError::NoViewer(format!(
                "{VIEWER_PROGRAM} was found neither beside this program nor on PATH"
            ))
        })
}

/// The demonstration set the viewer is given: the stored demos that read as demos, as one
/// set when they form one (the same stroke count), else none (the skill alone is drawn).
fn demo_set_json(name: &str, demo_bodies: &[String]) -> Option<String> {
    let demos: Vec<Demo> = demo_bodies
        .iter()
        .filter_map(|body| Demo::from_json_with_limits(body, &Limits::unbounded()).ok())
        .collect();
    DemoSet::new(name.to_string(), demos).ok()?;
    let bodies: Vec<serde_json::Value> = demo_bodies
        .iter()
        .filter(|body| Demo::from_json_with_limits(body, &Limits::unbounded()).is_ok())
        .filter_map(|body| serde_json::from_str(body).ok())
        .collect();
    serde_json::to_string(&serde_json::json!({ "name": name, "demos": bodies })).ok()
}

/// Renders the recording of `skill_json` (with `demo_bodies`, the skill's stored demos) by
/// running `viewer` in a scratch folder under `scratch_root`; returns the `.rrd`'s bytes.
pub async fn render(
    viewer: &Path,
    skill_name: &str,
    skill_json: &str,
    demo_bodies: &[String],
    scratch_root: &Path,
) -> Result<Vec<u8>, RecordingError> {
    let dir = scratch_root.join(format!("recording-{}", uuid::Uuid::new_v4()));
    let scratch = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RecordingError::Scratch { path, source }
    };
    tokio::fs::create_dir_all(&dir)
        .await
        .map_err(scratch(&dir))?;
    let result = render_in(viewer, skill_name, skill_json, demo_bodies, &dir).await;
    // The scratch folder goes whatever happened; a leftover is only disk.
    let _ = tokio::fs::remove_dir_all(&dir).await;
    result
}

async fn render_in(
    viewer: &Path,
    skill_name: &str,
    skill_json: &str,
    demo_bodies: &[String],
    dir: &Path,
) -> Result<Vec<u8>, RecordingError> {
    let scratch = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RecordingError::Scratch { path, source }
    };
    let skill_path = dir.join("skill.json");
    let out = dir.join("recording.rrd");
    tokio::fs::write(&skill_path, skill_json)
        .await
        .map_err(scratch(&skill_path))?;
    let demo_set = {
        let name = skill_name.to_string();
        let bodies = demo_bodies.to_vec();
        tokio::task::spawn_blocking(move || demo_set_json(&name, &bodies))
            .await
            .ok()
            .flatten()
    };
    let mut command = std::process::Command::new(viewer);
    command
        .arg("render")
        .arg(&skill_path)
        .arg("--out")
        .arg(&out);
    if let Some(set) = demo_set {
        let demos_path = dir.join("demos.json");
        tokio::fs::write(&demos_path, set)
            .await
            .map_err(scratch(&demos_path))?;
        command.arg("--demos").arg(&demos_path);
    }
    let program = viewer.to_path_buf();
    let log = dir.join("viewer.log");
    // A blocking thread waits on the child (tokio's own process support would need a
    // feature that rebuilds every crate on tokio for this one call).
    tokio::task::spawn_blocking(move || run_viewer(command, &program, &log))
        .await
        .map_err(|e| RecordingError::Viewer {
            program: viewer.to_path_buf(),
            message: e.to_string(),
        })??;
    tokio::fs::read(&out).await.map_err(scratch(&out))
}

/// Runs the viewer to its end, within [`RENDER_TIME_LIMIT`] (then it is killed), its
/// standard error into `log`.
fn run_viewer(
    mut command: std::process::Command,
    program: &Path,
    log: &Path,
) -> Result<(), RecordingError> {
    let failed = |message: String| RecordingError::Viewer {
        program: program.to_path_buf(),
        message,
    };
    let stderr = std::fs::File::create(log).map_err(|source| RecordingError::Scratch {
        path: log.to_path_buf(),
        source,
    })?;
    let mut child = command
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(stderr)
        .spawn()
        .map_err(|e| failed(format!("could not be started: {e}")))?;
    let deadline = std::time::Instant::now() + RENDER_TIME_LIMIT;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if std::time::Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(5));
            }
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(failed(format!(
                    "took longer than {} s",
                    RENDER_TIME_LIMIT.as_secs()
                )));
            }
            Err(e) => return Err(failed(e.to_string())),
        }
    };
    if status.success() {
        return Ok(());
    }
    let said = std::fs::read_to_string(log).unwrap_or_default();
    let last = said
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("");
    Err(failed(format!("{status}: {last}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_configured_viewer_that_does_not_exist_is_named() {
        let error = find_viewer(Some(Path::new("/nonexistent/quill-viewer"))).unwrap_err();
        let text = error.to_string();
        assert!(text.contains("/nonexistent/quill-viewer"), "{text}");
        assert!(text.contains("QUILL_VIEWER"), "{text}");
    }

    #[test]
    fn demos_that_do_not_form_a_set_are_left_out() {
        let shipped: serde_json::Value =
            serde_json::from_str(include_str!("../../data/u6c38_n3.json")).unwrap();
        let demo = |k: usize| shipped["demos"][k].to_string();
        let set = demo_set_json("x", &[demo(0), "not json".into(), demo(1)]).unwrap();
        let parsed: serde_json::Value = serde_json::from_str(&set).unwrap();
        assert_eq!(parsed["demos"].as_array().map(Vec::len), Some(2));
        assert_eq!(parsed["name"], "x");
        // One stroke fewer: no longer one set with the others.
        let mut short: serde_json::Value = shipped["demos"][2].clone();
        short["strokes"].as_array_mut().unwrap().pop();
        assert!(demo_set_json("x", &[demo(0), short.to_string()]).is_none());
    }
}
