//! `rollout SKILL.json` (`quill rollout`, `quill-server rollout`): a skill file rolled out
//! offline to a trajectory file (the same payload the server publishes on Zenoh), for
//! `quill-bridge ik` and the viewer.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use lfd::{RolloutRequest, Skill};

/// Arguments of `rollout`.
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// The skill JSON (`quill.skill/1`).
    pub skill: PathBuf,
    /// Where to write the trajectory (`quill.trajectory/1`); standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where the skill's origin goes on the paper, m: `x,y`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub origin: Option<Vec<f64>>,
    /// Uniform scale.
    #[arg(long, allow_negative_numbers = true)]
    pub scale: Option<f64>,
    /// Rotation about the origin, rad.
    #[arg(long, allow_negative_numbers = true)]
    pub rotation: Option<f64>,
    /// How fast and how finely.
    #[command(flatten)]
    pub timing: crate::TimingArgs,
}

/// Runs the subcommand.
pub fn run(args: RolloutArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.skill)
        .with_context(|| format!("reading {}", args.skill.display()))?;
    let skill = Skill::from_json(&text).with_context(|| args.skill.display().to_string())?;
    let request = RolloutRequest {
        origin: args.origin,
        scale: args.scale,
        rotation: args.rotation,
        duration: args.timing.duration,
        dt: args.timing.dt,
        ..RolloutRequest::default()
    };
    let mut trajectory = skill.rollout(&request)?;
    trajectory.rollout = "offline".into();
    let body = serde_json::to_string(&trajectory)?;
    quill_process::write_output(args.out.as_deref(), &body)?;
    Ok(())
}
