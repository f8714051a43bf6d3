//! The learned skill (architecture.md §2): what `learn` produces, the server stores and
//! serves, and a rollout is computed from.

use serde::{Deserialize, Serialize};

use crate::dmp::Dmp;
use crate::error::SkillError;
use crate::input::selection::Selection;
use crate::mixture::preprocess::Scaling;
use crate::skill::config::LearnConfig;

/// The skill document's format tag.
pub const SKILL_FORMAT: &str = "quill.skill/1";

/// A learned skill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skill {
    /// Always [`SKILL_FORMAT`].
    pub format: String,
    /// Name of the skill (from the demonstration set).
    pub name: String,
    /// Position dimension.
    pub dims: usize,
    /// Units of positions.
    #[serde(default = "default_units")]
    pub units: String,
    /// The settings it was learned with.
    pub config: LearnConfig,
    /// One entry per stroke.
    pub strokes: Vec<SkillStroke>,
    /// Pen-up moves between consecutive strokes.
    pub transitions: Vec<Transition>,
    /// Which demonstrations were learned from (absent in skills from before selection).
    #[serde(default)]
    pub selection: Selection,
    /// Measurements of the learning run.
    pub stats: Stats,
}

/// Writes `separator"key":value` (serde_json's compact form) to `out`.
fn put_field<T: Serialize + ?Sized>(
    out: &mut Vec<u8>,
    separator: u8,
    key: &str,
    value: &T,
) -> Result<(), serde_json::Error> {
    out.push(separator);
    serde_json::to_writer(&mut *out, key)?;
    out.push(b':');
    serde_json::to_writer(&mut *out, value)
}

fn default_units() -> String {
    "m".into()
}

/// What was learned for one stroke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkillStroke {
    /// Common duration of the stroke (s).
    pub duration: f64,
    /// How the demonstrations were aligned.
    pub alignment: AlignmentReport,
    /// One mixture per output coordinate, over (t, x_dim).
    pub mixtures: Vec<MixtureReport>,
    /// GMR mean and variance on the stroke's time grid.
    pub gmr: GmrCurve,
    /// The DMP fitted to the GMR mean.
    pub dmp: Dmp,
    /// The DMP's reproduction with the learned start, goal and duration.
    pub rollout: Path,
}

/// Alignment details of a stroke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlignmentReport {
    /// `none`, `normalize` or `dtw`.
    pub method: crate::align::Alignment,
    /// Index of the DTW reference (medoid) demonstration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_demo: Option<usize>,
}

/// A fitted mixture over (t, x_dim), reported in data units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixtureReport {
    /// Output coordinate.
    pub dim: usize,
    /// Log-likelihood of the data (data units: s and m).
    pub log_likelihood: f64,
    /// Bayesian information criterion (data units).
    pub bic: f64,
    /// EM iterations of the kept restart.
    pub iterations: usize,
    /// Whether EM met its tolerance before the iteration cap.
    pub converged: bool,
    /// Components removed as dead during fitting.
    pub removed_components: usize,
    /// Number of points fitted.
    pub points: usize,
    /// The map from data units to the space the mixture was fitted in (acag-spec §2).
    pub scaling: Scaling,
    /// Log-likelihood per EM iteration (data units).
    pub history: Vec<f64>,
    /// The components, in data units.
    pub components: Vec<ComponentReport>,
}

/// One component in data units (time in s, position in m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ComponentReport {
    /// A conventional Gaussian.
    Gaussian {
        /// Mixing weight.
        weight: f64,
        /// Mean `[t, x]`.
        mean: [f64; 2],
        /// Covariance `[[tt, tx], [tx, xx]]`.
        covariance: [[f64; 2]; 2],
    },
    /// An active curve axis Gaussian. Its geometry lives in the mixture's fitted space
    /// (`MixtureReport::scaling` maps it to data units: the AcaG is bent in that space, and
    /// an anisotropic rescaling would not keep it a parabola with a rigid frame); `vertex`
    /// and `axis` are given in data units for drawing.
    Acag {
        /// Mixing weight.
        weight: f64,
        /// Local frame (fitted space).
        frame: AcagFrame,
        /// Curvature coefficient of `v = a u² + b` (fitted space).
        a: f64,
        /// Offset of `v = a u² + b` (fitted space).
        b: f64,
        /// Variance of the arc length Σ1 (fitted space).
        sigma1: f64,
        /// Variance of the normal distance Σ2 (fitted space).
        sigma2: f64,
        /// The vertex (the centre of arc length) in data units `[t, x]`.
        vertex: [f64; 2],
        /// The bent principal axis from −2√Σ1 to +2√Σ1 of arc length, in data units.
        axis: Vec<[f64; 2]>,
        /// The tube is thick for its curvature (`2|a|√Σ2 > 0.5`, acag-spec §6.2).
        too_thick: bool,
    },
}

/// The local frame of an AcaG: `y = Q (ξ − T)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AcagFrame {
    /// T, the weighted mean.
    pub origin: [f64; 2],
    /// Rows of Q: e1 (major direction, forward in time) and e2.
    pub axes: [[f64; 2]; 2],
}

/// A regression curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GmrCurve {
    /// Query times (s, from the stroke's start).
    pub t: Vec<f64>,
    /// Mean position at each time: GMR's conditional mean, blended with the aligned
    /// demonstrations' mean by `aligned_mean_weight` (`lfd::aligned_mean`).
    pub mean: Vec<Vec<f64>>,
    /// Variance of each coordinate at each time (m²).
    pub var: Vec<Vec<f64>>,
}

/// A timed path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Path {
    /// Times (s).
    pub t: Vec<f64>,
    /// Positions.
    pub p: Vec<Vec<f64>>,
}

/// A pen-up move from the end of stroke `from` to the start of stroke `to`, learned from
/// the demonstrations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Stroke it leaves.
    pub from: usize,
    /// Stroke it reaches.
    pub to: usize,
    /// Mean time between the two strokes (s).
    pub duration: f64,
    /// Mean displacement from the end of `from` to the start of `to` (m).
    pub offset: Vec<f64>,
}

/// Measurements of a learning run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Wall time of `learn` (ms).
    pub learn_ms: f64,
    /// Demonstrations used.
    pub demos: usize,
    /// Samples used.
    pub samples: usize,
}

impl Skill {
    /// How many mixture components the skill holds in all: every stroke's, every output
    /// coordinate's.
    pub fn component_count(&self) -> usize {
        self.strokes
            .iter()
            .flat_map(|s| &s.mixtures)
            .map(|m| m.components.len())
            .sum()
    }

    /// How many of those components are AcaGs.
    pub fn acag_count(&self) -> usize {
        self.strokes
            .iter()
            .flat_map(|s| &s.mixtures)
            .flat_map(|m| &m.components)
            .filter(|c| matches!(c, ComponentReport::Acag { .. }))
            .count()
    }

    /// Serializes to JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// [`Skill::to_json`], from the JSON of the strokes made beforehand: `strokes[k]` is
    /// `serde_json::to_string(&self.strokes[k])`, for instance from an
    /// [`crate::Observer::stroke_learned`] on the threads that learned them. The text is
    /// [`Skill::to_json`]'s, to the byte; with a count of strokes that does not match, it is
    /// [`Skill::to_json`].
    pub fn to_json_with_strokes(&self, strokes: &[String]) -> String {
        if strokes.len() != self.strokes.len() {
            return self.to_json();
        }
        // The fields in the struct's order, as its derived `Serialize` writes them (a test
        // holds the two to the byte).
        let mut out = Vec::with_capacity(strokes.iter().map(|s| s.len() + 1).sum::<usize>() + 4096);
        let fields = (|| {
            put_field(&mut out, b'{', "format", &self.format)?;
            put_field(&mut out, b',', "name", &self.name)?;
            put_field(&mut out, b',', "dims", &self.dims)?;
            put_field(&mut out, b',', "units", &self.units)?;
            put_field(&mut out, b',', "config", &self.config)?;
            out.extend_from_slice(b",\"strokes\":[");
            for (k, stroke) in strokes.iter().enumerate() {
                if k > 0 {
                    out.push(b',');
                }
                out.extend_from_slice(stroke.as_bytes());
            }
            out.push(b']');
            put_field(&mut out, b',', "transitions", &self.transitions)?;
            put_field(&mut out, b',', "selection", &self.selection)?;
            put_field(&mut out, b',', "stats", &self.stats)?;
            out.push(b'}');
            Ok::<(), serde_json::Error>(())
        })();
        match fields {
            Ok(()) => String::from_utf8(out).unwrap_or_else(|_| self.to_json()),
            Err(_) => self.to_json(),
        }
    }

    /// Serializes to indented JSON.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads a skill document and checks that it can be rolled out.
    pub fn from_json(text: &str) -> Result<Self, SkillError> {
        let skill: Skill = serde_json::from_str(text).map_err(|e| SkillError::Json {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        skill.check()?;
        Ok(skill)
    }

    /// Consistency checks a rollout relies on.
    pub fn check(&self) -> Result<(), SkillError> {
        let bad = |m: String| Err(SkillError::Invalid(m));
        if self.format != SKILL_FORMAT {
            return bad(format!(
                "format is `{}`, expected `{SKILL_FORMAT}`",
                self.format
            ));
        }
        if self.dims == 0 || self.strokes.is_empty() {
            return bad("a skill needs at least one stroke and one dimension".into());
        }
        if self.transitions.len() + 1 != self.strokes.len() {
            return bad(format!(
                "{} strokes need {} transitions, found {}",
                self.strokes.len(),
                self.strokes.len() - 1,
                self.transitions.len()
            ));
        }
        for (k, s) in self.strokes.iter().enumerate() {
            let d = &s.dmp;
            let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
            if d.start.len() != self.dims
                || d.goal.len() != self.dims
                || d.weights.len() != self.dims
                || d.centres.len() != d.widths.len()
                || d.centres.len() < 2
                || d.weights
                    .iter()
                    .any(|w| w.len() != d.centres.len() || !finite(w))
                || !finite(&d.start)
                || !finite(&d.goal)
                || !finite(&d.centres)
                || !finite(&d.widths)
                || !(d.tau > 0.0 && d.tau.is_finite())
                || !(d.stiffness > 0.0 && d.stiffness.is_finite())
                || !(d.damping > 0.0 && d.damping.is_finite())
                || !(d.alpha > 0.0 && d.alpha.is_finite())
            {
                return bad(format!("strokes[{k}].dmp is inconsistent or not finite"));
            }
        }
        for (k, t) in self.transitions.iter().enumerate() {
            if t.from != k
                || t.to != k + 1
                || t.offset.len() != self.dims
                || !(t.duration >= 0.0 && t.duration.is_finite())
            {
                return bad(format!("transitions[{k}] is inconsistent"));
            }
        }
        Ok(())
    }
}
