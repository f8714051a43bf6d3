//! Quill Studio in headless Chromium: `studio/studio_test.py` (Playwright for Python, with
//! Debian's Chromium) draws, learns, writes on the simulated Baxter, feeds the page bad
//! input and tries a read-only token, all through the browser's own input; this test runs
//! it against the programs this build made and keeps its figures and screenshot.

use std::path::PathBuf;
use std::process::Command;

/// The Python with Playwright (`QUILL_STUDIO_PYTHON`, which `.ci/run` sets to its venv's);
/// `None` outside CI when it is not set.
fn python() -> Option<PathBuf> {
    quill_testkit::python_from_env(
        "QUILL_STUDIO_PYTHON",
        "a Python with playwright",
        "the Studio is not tested in a browser",
    )
}

#[test]
fn the_studio_teaches_learns_and_writes_in_chromium() {
    let Some(python) = python() else {
        return;
    };
    let server = quill_testkit::process::binary("quill-server");
    for program in ["quill", "quill-bridge"] {
        quill_testkit::process::binary(program);
    }
    let bin = server.parent().unwrap().to_path_buf();
    let root = quill_testkit::workspace_root();
    let out = quill_testkit::TempDir::new("studio");
    let script = root.join("server/tests/studio/studio_test.py");
    let output = Command::new(python)
        .arg(&script)
        .arg(&bin)
        .arg(&root)
        .arg(&out.0)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stdout}\n{stderr}");
    let figures = quill_testkit::json_file(out.join("studio.json"));
    eprintln!("{figures:#}");
    assert!(figures["samples"]["fraction"].as_f64().unwrap() >= 0.99);
    assert!(figures["mean_drawn_worst_px"].as_f64().unwrap() <= 1.0);
    let png = std::fs::read(out.join("studio.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );
    // `QUILL_STUDIO_FIGURE=docs/figures/studio.png` keeps the screenshot for the docs.
    if let Ok(keep) = std::env::var("QUILL_STUDIO_FIGURE") {
        std::fs::write(root.join(keep), &png).unwrap();
    }
}
