//! `write TEXT --skills DIR` (`quill write`): a text composed offline from skill files into
//! the trajectories that write it (`lfd::writing`), for `quill-bridge ik`, the viewer or a
//! robot.
//!
//! The skill for a character is found among the skill files of `--skills`: a file whose
//! skill's `name` is that character, or whose file name is it (`永.json`) or its code point
//! as the shipped sets spell it (`u6c38.json`, `u6c38_n3.skill.json`). When several match,
//! the most recently written file is used.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use lfd::Skill;
use lfd::writing::{Composition, Direction, Layout, Timing};
use serde::Serialize;

/// Arguments of `write`.
#[derive(Debug, Args)]
pub struct WriteArgs {
    /// The text: its characters, spaces (one box each) and `\n` line breaks.
    pub text: String,
    /// The folder of skill files (`quill.skill/1` JSON) to write it with.
    #[arg(long)]
    pub skills: PathBuf,
    /// Where to write the composed text (`quill.writing/1`); standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The first box's top-left corner on the paper (top-right for `--vertical`), m: `x,y`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub origin: Option<Vec<f64>>,
    /// A character's box, m.
    #[arg(long = "box", allow_negative_numbers = true)]
    pub box_m: Option<f64>,
    /// The gap between boxes, m.
    #[arg(long, allow_negative_numbers = true)]
    pub spacing: Option<f64>,
    /// From one line (or column) to the next, m.
    #[arg(long, allow_negative_numbers = true)]
    pub line_height: Option<f64>,
    /// Wrap lines (or columns) longer than this, m.
    #[arg(long, allow_negative_numbers = true)]
    pub max_width: Option<f64>,
    /// Columns top to bottom, right to left, instead of lines.
    #[arg(long)]
    pub vertical: bool,
    /// How fast and how finely.
    #[command(flatten)]
    pub timing: crate::TimingArgs,
}

/// The composed text as `quill write` writes it.
#[derive(Debug, Serialize)]
struct Written<'a> {
    format: &'static str,
    text: &'a str,
    layout: &'a Layout,
    parts: &'a [lfd::Trajectory],
    characters: &'a [lfd::writing::PlacedCharacter],
}

/// The character a skill file writes, if its skill's name or its file name says.
fn glyph_of(path: &Path, skill: &Skill) -> Option<char> {
    let single = |text: &str| {
        let mut chars = text.chars();
        match (chars.next(), chars.next()) {
            (Some(c), None) => Some(c),
            _ => None,
        }
    };
    if let Some(c) = single(&skill.name) {
        return Some(c);
    }
    let stem = path.file_name()?.to_str()?.split('.').next()?;
    single(stem).or_else(|| {
        let code = stem.strip_prefix('u')?.split('_').next()?;
        char::from_u32(u32::from_str_radix(code, 16).ok()?)
    })
}

/// Every skill of `dir` by the character it writes (the newest file where several do).
fn skills_by_glyph(dir: &Path) -> Result<HashMap<char, (Skill, PathBuf)>> {
    let mut found: HashMap<char, (Skill, PathBuf, std::time::SystemTime)> = HashMap::new();
    let entries = std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    for entry in entries {
        let path = entry?.path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        // Other JSON (demonstration sets, trajectories) may sit beside the skills.
        let Ok(skill) = Skill::from_json(&text) else {
            continue;
        };
        let Some(glyph) = glyph_of(&path, &skill) else {
            continue;
        };
        let written = std::fs::metadata(&path)
            .and_then(|m| m.modified())
            .unwrap_or(std::time::UNIX_EPOCH);
        if found.get(&glyph).is_none_or(|(_, _, seen)| written > *seen) {
            found.insert(glyph, (skill, path, written));
        }
    }
    if found.is_empty() {
        bail!(
            "{} holds no skill file that names its character (a skill named `永`, or a file \
             `永.json` or `u6c38.json`)",
            dir.display()
        );
    }
    Ok(found
        .into_iter()
        .map(|(g, (s, p, _))| (g, (s, p)))
        .collect())
}

/// The layout the arguments give, over the defaults.
fn layout_of(args: &WriteArgs) -> Result<Layout> {
    let mut layout = Layout::default();
    if let Some(origin) = &args.origin {
        let [x, y] = origin[..] else {
            bail!("--origin takes two numbers, x,y (m)");
        };
        layout.origin = [x, y];
    }
    if let Some(box_m) = args.box_m {
        layout.box_m = box_m;
        // Lines follow a larger box unless told otherwise.
        layout.line_height = layout.line_height.max(box_m * 4.0 / 3.0);
    }
    if let Some(spacing) = args.spacing {
        layout.spacing = spacing;
    }
    if let Some(line_height) = args.line_height {
        layout.line_height = line_height;
    }
    layout.max_width = args.max_width;
    if args.vertical {
        layout.direction = Direction::Vertical;
    }
    Ok(layout)
}

/// Runs the subcommand.
pub fn run(args: WriteArgs) -> Result<()> {
    let skills = skills_by_glyph(&args.skills)?;
    let layout = layout_of(&args)?;
    let timing = Timing {
        duration: args.timing.duration,
        dt: args.timing.dt,
    };
    let composition: Composition = lfd::writing::compose(
        &args.text,
        &layout,
        |glyph| skills.get(&glyph).map(|(skill, _)| skill),
        timing,
    )?;
    let body = serde_json::to_string(&Written {
        format: lfd::writing::WRITING_FORMAT,
        text: &args.text,
        layout: &layout,
        parts: &composition.parts,
        characters: &composition.characters,
    })?;
    quill_process::write_output(args.out.as_deref(), &body)?;
    let seconds: f64 = composition
        .parts
        .iter()
        .map(|p| p.t.last().copied().unwrap_or(0.0))
        .sum();
    let lines = composition
        .characters
        .iter()
        .map(|c| c.line)
        .max()
        .map_or(0, |l| l + 1);
    eprintln!(
        "composed {:?}: {} characters on {lines} line(s), {} part(s), {seconds:.1} s of writing{}",
        args.text,
        composition.characters.len(),
        composition.parts.len(),
        args.out
            .as_ref()
            .map(|p| format!(" -> {}", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_names_its_character_by_skill_name_file_name_or_code_point() {
        let text = include_str!("../../data/u4eba_n3.json");
        let set = lfd::DemoSet::from_json(text).expect("the shipped set");
        let mut skill = lfd::learn(&set, &Default::default()).expect("it learns");
        skill.name = "yong".into();
        assert_eq!(glyph_of(Path::new("d/永.json"), &skill), Some('永'));
        assert_eq!(
            glyph_of(Path::new("d/u6c38_n3.skill.json"), &skill),
            Some('永')
        );
        assert_eq!(glyph_of(Path::new("d/yong.json"), &skill), None);
        skill.name = "口".into();
        assert_eq!(glyph_of(Path::new("d/whatever.json"), &skill), Some('口'));
    }
}
