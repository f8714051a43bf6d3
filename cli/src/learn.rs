//! `learn DEMOS.json` (`quill learn`, `quill-server learn`): learn a skill offline and write
//! its JSON.

use std::io::Write;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lfd::{
    Alignment, ComponentCount, DemoSet, Event, LearnConfig, ModelKind, Observer, SelectionMode,
};

/// Arguments of `learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// Demonstration set: JSON (architecture.md §1) or CSV (`demo,stroke,t,x,y`).
    pub demos: PathBuf,
    /// Where to write the skill JSON; standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Mixture model per output coordinate.
    #[arg(long, value_parser = parse_model)]
    pub model: Option<ModelKind>,
    /// Components per mixture: `data` (the default: as many as the demonstrations
    /// resolve), a number, or `auto` (BIC over 1..=10).
    #[arg(long)]
    pub components: Option<ComponentCount>,
    /// Which demonstrations to learn from when they are not one motion: `largest` (the
    /// default), `all`, or `refuse`.
    #[arg(long, value_parser = parse_selection)]
    pub selection: Option<SelectionMode>,
    /// EM iteration cap.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Time alignment of the demonstrations.
    #[arg(long, value_parser = parse_align)]
    pub align: Option<Alignment>,
    /// Further settings as a JSON object over the defaults, e.g. '{"dmp": {"basis": 40}}'.
    #[arg(long)]
    pub config: Option<String>,
    /// Indent the JSON output.
    #[arg(long)]
    pub pretty: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_model(s: &str) -> Result<ModelKind, String> {
    match s {
        "gmm" => Ok(ModelKind::Gmm),
        "ggmm" => Ok(ModelKind::Ggmm),
        _ => Err(format!("`{s}` is not a model; use `gmm` or `ggmm`")),
    }
}

fn parse_selection(s: &str) -> Result<SelectionMode, String> {
    match s {
        "largest" => Ok(SelectionMode::Largest),
        "all" => Ok(SelectionMode::All),
        "refuse" => Ok(SelectionMode::Refuse),
        _ => Err(format!(
            "`{s}` is not a selection; use `largest`, `all` or `refuse`"
        )),
    }
}

fn parse_align(s: &str) -> Result<Alignment, String> {
    match s {
        "none" => Ok(Alignment::None),
        "normalize" => Ok(Alignment::Normalize),
        "dtw" => Ok(Alignment::Dtw),
        _ => Err(format!(
            "`{s}` is not an alignment; use `none`, `normalize` or `dtw`"
        )),
    }
}

/// Shows EM progress on standard error, but only once learning has run for a moment: quick
/// runs stay quiet. It also writes each stroke's JSON as soon as the stroke is learned, on
/// the thread that learned it, while the other strokes still learn: the skill's JSON is
/// then put together from them (on 永 with 3 demos, writing the whole skill's JSON at the
/// end took 0.37 ms of a 10.8 ms run, all of it after the learning).
struct Progress {
    bar: Mutex<Option<ProgressBar>>,
    started: std::time::Instant,
    mixtures: u64,
    /// Whether to show the bar (not with `--quiet`).
    show: bool,
    /// Each stroke's compact JSON once it is learned; none are made for `--pretty`.
    strokes_json: Vec<OnceLock<String>>,
}

impl Observer for Progress {
    fn stroke_learned(&self, stroke: usize, learned: &lfd::skill::SkillStroke) {
        // A stroke left out here is serialized with the skill instead.
        if let (Some(slot), Ok(json)) = (
            self.strokes_json.get(stroke),
            serde_json::to_string(learned),
        ) {
            let _ = slot.set(json);
        }
    }

    fn event(&self, event: &Event) {
        if !self.show {
            return;
        }
        let Ok(mut bar) = self.bar.lock() else { return };
        if bar.is_none() && self.started.elapsed() > Duration::from_millis(300) {
            let b =
                ProgressBar::with_draw_target(Some(self.mixtures), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} learning [{bar:30}] {pos}/{len} mixtures {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            *bar = Some(b);
        }
        let Some(b) = bar.as_ref() else { return };
        match event {
            Event::MixtureDone { .. } => b.inc(1),
            Event::EmIteration {
                stroke,
                dim,
                components,
                iteration,
                log_likelihood,
                ..
            } => b.set_message(format!(
                "stroke {stroke} dim {dim} K={components} iteration {iteration} LL {log_likelihood:.1}"
            )),
            Event::Stage { .. } => {}
        }
    }
}

/// The one line `learn` prints on standard error when it is done: what was learned from
/// what, and where it went.
pub fn summary(skill: &lfd::Skill, demos_given: usize, out: Option<&std::path::Path>) -> String {
    let components = skill.component_count();
    let acag = skill.acag_count();
    let strokes = skill.strokes.len();
    let place = out.map_or_else(
        || "standard output".to_string(),
        |p| p.display().to_string(),
    );
    format!(
        "learned {:?}: {strokes} stroke{}, {components} components ({acag} AcaG), from {} of {demos_given} demos, in {:.1} ms -> {place}",
        skill.name,
        if strokes == 1 { "" } else { "s" },
        skill.stats.demos,
        skill.stats.learn_ms,
    )
}

/// Runs `learn`.
pub fn run(args: LearnArgs) -> anyhow::Result<()> {
    // The set-up only speeds the run up; where it is not taken, the run is as before.
    let _ = quill_process::keep_freed_memory();
    let text = std::fs::read_to_string(&args.demos)
        .with_context(|| format!("cannot read {}", args.demos.display()))?;
    let is_csv = args
        .demos
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let set = if is_csv {
        let name = args
            .demos
            .file_stem()
            .map_or_else(|| "skill".into(), |s| s.to_string_lossy().into_owned());
        DemoSet::from_csv(&name, &text)
    } else {
        DemoSet::from_json(&text)
    }
    .with_context(|| format!("{}", args.demos.display()))?;

    let mut config = LearnConfig::default();
    if let Some(extra) = &args.config {
        let value: serde_json::Value =
            serde_json::from_str(extra).context("--config is not a JSON object")?;
        config = config.with_overrides(&value)?;
    }
    if let Some(m) = args.model {
        config.model = m;
    }
    if let Some(c) = args.components {
        config.components = c;
    }
    if let Some(s) = args.selection {
        config.selection = s;
    }
    if let Some(i) = args.iterations {
        config.iterations = i;
    }
    if let Some(a) = args.align {
        config.align = a;
    }
    config.check()?;

    let progress = Progress {
        bar: Mutex::new(None),
        started: std::time::Instant::now(),
        mixtures: (set.stroke_count() * set.dims()) as u64,
        show: !args.quiet,
        strokes_json: if args.pretty {
            Vec::new()
        } else {
            (0..set.stroke_count()).map(|_| OnceLock::new()).collect()
        },
    };
    let skill = lfd::learn_with(&set, &config, &progress)?;
    if let Ok(Some(bar)) = progress.bar.lock().map(|mut b| b.take()) {
        bar.finish_and_clear();
    }
    for e in &skill.selection.excluded {
        eprintln!("set aside demo {}: {}", e.demo, e.detail);
    }
    if !args.quiet {
        eprintln!("{}", summary(&skill, set.demos.len(), args.out.as_deref()));
    }
    let json = if args.pretty {
        skill.to_json_pretty()
    } else {
        // Where a stroke's JSON is missing, the count does not match and the skill is
        // serialized whole.
        let strokes: Option<Vec<String>> = progress
            .strokes_json
            .into_iter()
            .map(OnceLock::into_inner)
            .collect();
        skill.to_json_with_strokes(&strokes.unwrap_or_default())
    };
    match &args.out {
        Some(path) => std::fs::File::create(path)
            .and_then(|mut file| {
                file.write_all(json.as_bytes())?;
                file.write_all(b"\n")
            })
            .with_context(|| format!("cannot write {}", path.display()))?,
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(json.as_bytes())?;
            out.write_all(b"\n")?;
        }
    }
    // The process ends once this returns: freeing the skill's thousands of small vectors
    // one by one would only delay that (the system takes the memory back at once).
    std::mem::forget((skill, set, text, json));
    Ok(())
}
