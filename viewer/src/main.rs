//! `quill-viewer`: `render` turns a skill (with its demos and a robot's joint trajectory) into
//! a rerun recording and PNG figures; `record` records the live Zenoh key space.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use lfd::{DemoSet, Skill};
use quill_bridge::{BridgeConfig, JointTrajectory};
use quill_viewer::figures::write_figures;
use quill_viewer::record::{log_all, pen_runs, requested_runs};

/// Quill's viewer.
#[derive(Debug, Parser)]
#[command(name = "quill-viewer", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Write a recording (and figures) of a skill, its demos and a robot's motion.
    Render {
        /// The skill JSON (`quill.skill/1`), or a writing (`quill write`'s output, or the
        /// answer of `POST /v1/writings`): its boxes, strokes and pen-up moves.
        skill: PathBuf,
        /// The demonstrations it was learned from.
        #[arg(long)]
        demos: Option<PathBuf>,
        /// A joint trajectory (`quill.joints/1`, from `quill-bridge ik`).
        #[arg(long)]
        joints: Option<PathBuf>,
        /// The `.rrd` to write.
        #[arg(long)]
        out: PathBuf,
        /// A directory for the PNG figures.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Record the live Zenoh key space into an `.rrd` until stopped.
    Record {
        /// Zenoh configuration (JSON5); a loopback peer to 127.0.0.1:7447 by default.
        #[arg(long)]
        zenoh: Option<PathBuf>,
        /// Key prefix.
        #[arg(long, default_value = "quill")]
        prefix: String,
        /// The `.rrd` to write.
        #[arg(long)]
        out: PathBuf,
        /// Stop after this many seconds (else at SIGINT or SIGTERM).
        #[arg(long)]
        duration: Option<f64>,
    },
}

fn read(path: &PathBuf) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
}

fn main() {
    quill_process::init_logging("info", false);
    let result = match Cli::parse().command {
        Command::Render {
            skill,
            demos,
            joints,
            out,
            png,
        } => render(skill, demos, joints, out, png),
        Command::Record {
            zenoh,
            prefix,
            out,
            duration,
        } => record(zenoh, prefix, out, duration),
    };
    quill_process::exit_on_error("quill-viewer", result);
}

fn render(
    skill: PathBuf,
    demos: Option<PathBuf>,
    joints: Option<PathBuf>,
    out: PathBuf,
    png: Option<PathBuf>,
) -> Result<()> {
    let text = read(&skill)?;
    let writing = quill_viewer::writing::WritingDocument::from_json(&text)
        .with_context(|| skill.display().to_string())?;
    if let Some(writing) = writing {
        if demos.is_some() || png.is_some() {
            bail!(
                "{} is a writing: --demos and --png are for a skill (render each character's skill for those)",
                skill.display()
            );
        }
        return render_writing(&writing, joints, &out);
    }
    let skill_value = Skill::from_json(&text).with_context(|| skill.display().to_string())?;
    let demos = match demos {
        Some(path) => {
            // Drawn as they are: the bounds that keep learning total are not the viewer's
            // to enforce (the server hands it demos that it stored under its own limits).
            let text = read(&path)?;
            Some(
                DemoSet::from_json_with_limits(&text, &lfd::Limits::unbounded())
                    .with_context(|| path.display().to_string())?,
            )
        }
        None => None,
    };
    let robot = read_robot(joints)?;
    let started = std::time::Instant::now();
    let rec = rerun::RecordingStreamBuilder::new("quill")
        .save(&out)
        .with_context(|| format!("creating {}", out.display()))?;
    let summary = log_all(
        &rec,
        Some(&skill_value),
        demos.as_ref(),
        robot.as_ref().map(|(j, c, p)| (j, c, p)),
    )?;
    rec.flush_blocking()?;
    drop(rec);
    let size = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "wrote {} ({} bytes, {:.0} ms): {} demo strokes, {} components, {} skill strokes, {} joint samples",
        out.display(),
        size,
        started.elapsed().as_secs_f64() * 1e3,
        summary.demo_strokes,
        summary.components,
        summary.skill_strokes,
        summary.joint_samples
    );
    if let Some(dir) = png {
        let trace = robot.as_ref().map(|(joints, chain, plane)| {
            (requested_runs(&skill_value), pen_runs(joints, chain, plane))
        });
        let trace_refs = trace.as_ref().map(|(r, w)| (r.as_slice(), w.as_slice()));
        let files = write_figures(&dir, &skill_value, demos.as_ref(), trace_refs)?;
        for file in files {
            eprintln!("wrote {}", file.display());
        }
    }
    println!(
        "open it with: rerun {} (rerun 0.36.3: pip install rerun-sdk==0.36.3, see docs/viewer.md)",
        out.display()
    );
    Ok(())
}

/// A joint trajectory with the pen chain and the paper it was planned for.
fn read_robot(
    joints: Option<PathBuf>,
) -> Result<
    Option<(
        JointTrajectory,
        quill_bridge::Chain,
        quill_bridge::PlaneFrame,
    )>,
> {
    let Some(path) = joints else {
        return Ok(None);
    };
    let joints = JointTrajectory::from_json(read(&path)?.as_bytes())
        .with_context(|| path.display().to_string())?;
    let mut config = BridgeConfig::default();
    config.model.arm = joints.arm.parse()?;
    let chain = config.pen_chain()?;
    let plane = config.plane.frame()?;
    Ok(Some((joints, chain, plane)))
}

/// `render` of a writing: its boxes, strokes and moves, and the robot's motion if given.
fn render_writing(
    writing: &quill_viewer::writing::WritingDocument,
    joints: Option<PathBuf>,
    out: &std::path::Path,
) -> Result<()> {
    let robot = read_robot(joints)?;
    let rec = rerun::RecordingStreamBuilder::new("quill")
        .save(out)
        .with_context(|| format!("creating {}", out.display()))?;
    let drawn = quill_viewer::writing::log_writing(&rec, writing)?;
    let summary = log_all(&rec, None, None, robot.as_ref().map(|(j, c, p)| (j, c, p)))?;
    rec.flush_blocking()?;
    drop(rec);
    eprintln!(
        "wrote {}: {} character boxes, {} strokes, {} pen-up moves, {} joint samples",
        out.display(),
        drawn.boxes,
        drawn.strokes,
        drawn.moves,
        summary.joint_samples
    );
    println!(
        "open it with: rerun {} (rerun 0.36.3: pip install rerun-sdk==0.36.3, see docs/viewer.md)",
        out.display()
    );
    Ok(())
}

fn record(
    zenoh: Option<PathBuf>,
    prefix: String,
    out: PathBuf,
    duration: Option<f64>,
) -> Result<()> {
    let config = match zenoh {
        Some(path) => quill_bridge::config::read_zenoh_file(&path).map_err(anyhow::Error::msg)?,
        None => zenoh::Config::from_json5(quill_bridge::config::DEFAULT_ZENOH_CONFIG)
            .map_err(|e| anyhow::anyhow!("{e}"))?,
    };
    let duration = duration
        .map(|d| quill_process::seconds_option("duration", d))
        .transpose()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let (stop, stop_rx) = tokio::sync::watch::channel(false);
        tokio::spawn(async move {
            quill_process::shutdown_signal().await;
            let _ = stop.send(true);
        });
        let counts = quill_viewer::live::record(config, &prefix, &out, duration, stop_rx).await?;
        eprintln!("recorded {counts:?} into {}", out.display());
        Ok(())
    })
}
