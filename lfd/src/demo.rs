//! Demonstrations: the input of learning (architecture.md §1), parsed from JSON or CSV and
//! validated once, so that everything downstream can rely on finite, strictly increasing time
//! and positions of one fixed dimension.

use serde::{Deserialize, Serialize};

use crate::error::DemoError;

/// The fewest samples a stroke may have (architecture.md §1).
pub const MIN_SAMPLES_PER_STROKE: usize = 8;

/// Upper bounds on what one demonstration set may contain, so that no input can demand
/// unbounded memory or time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// Most demonstrations in a set.
    pub max_demos: usize,
    /// Most strokes in a demonstration.
    pub max_strokes: usize,
    /// Most samples in one stroke.
    pub max_samples_per_stroke: usize,
    /// Most samples in the whole set.
    pub max_total_samples: usize,
    /// Largest position dimension.
    pub max_dims: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_demos: 200,
            max_strokes: 64,
            max_samples_per_stroke: 20_000,
            max_total_samples: 500_000,
            max_dims: 8,
        }
    }
}

impl Limits {
    /// No size limits: only the structural rules apply.
    pub fn unbounded() -> Self {
        Limits {
            max_demos: usize::MAX,
            max_strokes: usize::MAX,
            max_samples_per_stroke: usize::MAX,
            max_total_samples: usize::MAX,
            max_dims: usize::MAX,
        }
    }
}

/// One continuous (pen-down) segment of a demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    t: Vec<f64>,
    p: Vec<f64>,
    dims: usize,
}

impl Stroke {
    /// Builds a stroke from time stamps (s) and positions (m), validating it as a stroke of
    /// demo 0.
    pub fn new(t: Vec<f64>, p: Vec<Vec<f64>>) -> Result<Self, DemoError> {
        let raw = RawStroke { t, p };
        let mut dims = None;
        raw.validate("strokes[0]", &mut dims, &Limits::default())
    }

    /// Time stamps in seconds, strictly increasing.
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Always false for a validated stroke (it has at least [`MIN_SAMPLES_PER_STROKE`]).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Position dimension.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Position of sample `i` (m).
    pub fn point(&self, i: usize) -> &[f64] {
        &self.p[i * self.dims..(i + 1) * self.dims]
    }

    /// Coordinate `dim` of every sample.
    pub fn coordinate(&self, dim: usize) -> impl Iterator<Item = f64> + '_ {
        self.p.iter().skip(dim).step_by(self.dims).copied()
    }

    /// All positions, row-major (`len() × dims()`).
    pub fn positions_flat(&self) -> &[f64] {
        &self.p
    }

    /// Duration from the first to the last sample (s).
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    fn to_raw(&self) -> RawStroke {
        RawStroke {
            t: self.t.clone(),
            p: self.p.chunks(self.dims).map(<[f64]>::to_vec).collect(),
        }
    }
}

/// One demonstration: its strokes in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// The strokes, in writing order.
    pub strokes: Vec<Stroke>,
}

impl Demo {
    /// Parses and validates a single demonstration, `{"strokes": [...]}`.
    pub fn from_json(text: &str) -> Result<Self, DemoError> {
        Self::from_json_with_limits(text, &Limits::default())
    }

    /// Like [`Demo::from_json`] with explicit limits.
    pub fn from_json_with_limits(text: &str, limits: &Limits) -> Result<Self, DemoError> {
        let raw: RawDemo = serde_json::from_str(text).map_err(|e| DemoError::from_json(&e))?;
        let mut dims = None;
        let mut total = 0;
        raw.validate("demo", &mut dims, limits, &mut total)
    }

    /// Position dimension of the demo.
    pub fn dims(&self) -> usize {
        self.strokes.first().map_or(0, Stroke::dims)
    }

    /// Serializes the demo as `{"strokes": [...]}` with `p` arrays.
    pub fn to_json(&self) -> String {
        serde_json::to_string(&self.to_raw()).unwrap_or_default()
    }

    fn to_raw(&self) -> RawDemo {
        RawDemo {
            strokes: self.strokes.iter().map(Stroke::to_raw).collect(),
        }
    }
}

/// A set of demonstrations of one skill: every demo has the same strokes in the same order
/// and every position the same dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    /// Name of the skill (e.g. "永").
    pub name: String,
    /// Units of the positions (metres unless said otherwise).
    pub units: String,
    /// The demonstrations.
    pub demos: Vec<Demo>,
}

impl DemoSet {
    /// Builds a set from already validated demonstrations, checking that they agree in
    /// stroke count and dimension.
    pub fn new(name: impl Into<String>, demos: Vec<Demo>) -> Result<Self, DemoError> {
        let set = DemoSet {
            name: name.into(),
            units: "m".into(),
            demos,
        };
        set.check_consistency(&Limits::default())?;
        Ok(set)
    }

    /// Parses and validates a demonstration set (architecture.md §1) with default limits.
    pub fn from_json(text: &str) -> Result<Self, DemoError> {
        Self::from_json_with_limits(text, &Limits::default())
    }

    /// Parses and validates a demonstration set with explicit limits.
    pub fn from_json_with_limits(text: &str, limits: &Limits) -> Result<Self, DemoError> {
        let raw: RawSet = serde_json::from_str(text).map_err(|e| DemoError::from_json(&e))?;
        raw.validate(limits)
    }

    /// Parses a CSV demonstration set: header `demo,stroke,t,x,y` (more position columns
    /// allowed: `z`, or `p0,p1,...`), one sample per row, rows of a stroke in time order.
    pub fn from_csv(name: &str, text: &str) -> Result<Self, DemoError> {
        Self::from_csv_with_limits(name, text, &Limits::default())
    }

    /// Like [`DemoSet::from_csv`] with explicit limits.
    pub fn from_csv_with_limits(
        name: &str,
        text: &str,
        limits: &Limits,
    ) -> Result<Self, DemoError> {
        crate::demo_csv::parse(name, text, limits)
    }

    /// Position dimension of the set.
    pub fn dims(&self) -> usize {
        self.demos.first().map_or(0, Demo::dims)
    }

    /// Number of strokes of every demo.
    pub fn stroke_count(&self) -> usize {
        self.demos.first().map_or(0, |d| d.strokes.len())
    }

    /// Total number of samples.
    pub fn total_samples(&self) -> usize {
        self.demos
            .iter()
            .flat_map(|d| &d.strokes)
            .map(Stroke::len)
            .sum()
    }

    /// Serializes the set (architecture.md §1, with `p` arrays).
    pub fn to_json(&self) -> String {
        let raw = RawSet {
            name: Some(self.name.clone()),
            units: Some(self.units.clone()),
            demos: self.demos.iter().map(Demo::to_raw).collect(),
        };
        serde_json::to_string(&raw).unwrap_or_default()
    }

    /// Checks the cross-demo rules: at least one demo, equal stroke counts, one dimension,
    /// and the size limits.
    pub fn check_consistency(&self, limits: &Limits) -> Result<(), DemoError> {
        let first = self.demos.first().ok_or(DemoError::NoDemos)?;
        check_limit("demos in the set", self.demos.len(), limits.max_demos)?;
        let expected = first.strokes.len();
        let dims = first.dims();
        for (i, demo) in self.demos.iter().enumerate() {
            if demo.strokes.len() != expected {
                return Err(DemoError::StrokeCountMismatch {
                    location: format!("demos[{i}].strokes"),
                    expected,
                    found: demo.strokes.len(),
                });
            }
            if let Some((k, s)) = demo
                .strokes
                .iter()
                .enumerate()
                .find(|(_, s)| s.dims != dims)
            {
                return Err(DemoError::DimensionMismatch {
                    location: format!("demos[{i}].strokes[{k}].p[0]"),
                    expected: dims,
                    found: s.dims,
                });
            }
        }
        check_limit(
            "samples in the set",
            self.total_samples(),
            limits.max_total_samples,
        )
    }
}

fn check_limit(what: &str, found: usize, limit: usize) -> Result<(), DemoError> {
    if found > limit {
        return Err(DemoError::TooLarge {
            what: what.to_string(),
            limit,
            found,
        });
    }
    Ok(())
}

/// The JSON shape before validation. Unknown fields (`pen_up`, `meta`, `reference`, ...)
/// are ignored by serde, as architecture.md §1 requires.
#[derive(Serialize, Deserialize)]
struct RawSet {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    units: Option<String>,
    demos: Vec<RawDemo>,
}

#[derive(Serialize, Deserialize)]
struct RawDemo {
    strokes: Vec<RawStroke>,
}

#[derive(Serialize, Deserialize)]
pub(crate) struct RawStroke {
    pub(crate) t: Vec<f64>,
    #[serde(alias = "xy")]
    pub(crate) p: Vec<Vec<f64>>,
}

impl RawSet {
    fn validate(self, limits: &Limits) -> Result<DemoSet, DemoError> {
        if self.demos.is_empty() {
            return Err(DemoError::NoDemos);
        }
        check_limit("demos in the set", self.demos.len(), limits.max_demos)?;
        let mut dims = None;
        let mut total = 0;
        let mut demos = Vec::with_capacity(self.demos.len());
        for (i, raw) in self.demos.into_iter().enumerate() {
            demos.push(raw.validate(&format!("demos[{i}]"), &mut dims, limits, &mut total)?);
        }
        let set = DemoSet {
            name: self.name.unwrap_or_else(|| "skill".into()),
            units: self.units.unwrap_or_else(|| "m".into()),
            demos,
        };
        set.check_consistency(limits)?;
        Ok(set)
    }
}

impl RawDemo {
    fn validate(
        self,
        location: &str,
        dims: &mut Option<usize>,
        limits: &Limits,
        total: &mut usize,
    ) -> Result<Demo, DemoError> {
        if self.strokes.is_empty() {
            return Err(DemoError::NoStrokes {
                location: location.to_string(),
            });
        }
        check_limit(
            &format!("strokes in {location}"),
            self.strokes.len(),
            limits.max_strokes,
        )?;
        let mut strokes = Vec::with_capacity(self.strokes.len());
        for (k, raw) in self.strokes.into_iter().enumerate() {
            *total += raw.t.len();
            check_limit("samples in the set", *total, limits.max_total_samples)?;
            strokes.push(raw.validate(&format!("{location}.strokes[{k}]"), dims, limits)?);
        }
        Ok(Demo { strokes })
    }
}

impl RawStroke {
    pub(crate) fn validate(
        self,
        location: &str,
        dims: &mut Option<usize>,
        limits: &Limits,
    ) -> Result<Stroke, DemoError> {
        check_limit(
            &format!("samples in {location}"),
            self.t.len().max(self.p.len()),
            limits.max_samples_per_stroke,
        )?;
        if self.t.len() != self.p.len() {
            return Err(DemoError::LengthMismatch {
                location: location.to_string(),
                times: self.t.len(),
                positions: self.p.len(),
            });
        }
        if self.t.len() < MIN_SAMPLES_PER_STROKE {
            return Err(DemoError::TooFewSamples {
                location: location.to_string(),
                found: self.t.len(),
                minimum: MIN_SAMPLES_PER_STROKE,
            });
        }
        for (j, &t) in self.t.iter().enumerate() {
            if !t.is_finite() {
                return Err(DemoError::NonFinite {
                    location: format!("{location}.t[{j}]"),
                    value: t.to_string(),
                });
            }
            if j > 0 && t <= self.t[j - 1] {
                return Err(DemoError::NonIncreasingTime {
                    location: format!("{location}.t[{j}]"),
                    previous: self.t[j - 1],
                    current: t,
                });
            }
        }
        let expected = match *dims {
            Some(d) => d,
            None => {
                let d = self.p[0].len();
                if d == 0 {
                    return Err(DemoError::EmptyPosition {
                        location: format!("{location}.p[0]"),
                    });
                }
                check_limit("position dimension", d, limits.max_dims)?;
                *dims = Some(d);
                d
            }
        };
        let mut flat = Vec::with_capacity(self.p.len() * expected);
        for (j, point) in self.p.iter().enumerate() {
            if point.len() != expected {
                return Err(if point.is_empty() {
                    DemoError::EmptyPosition {
                        location: format!("{location}.p[{j}]"),
                    }
                } else {
                    DemoError::DimensionMismatch {
                        location: format!("{location}.p[{j}]"),
                        expected,
                        found: point.len(),
                    }
                });
            }
            for (c, &x) in point.iter().enumerate() {
                if !x.is_finite() {
                    return Err(DemoError::NonFinite {
                        location: format!("{location}.p[{j}][{c}]"),
                        value: x.to_string(),
                    });
                }
            }
            flat.extend_from_slice(point);
        }
        Ok(Stroke {
            t: self.t,
            p: flat,
            dims: expected,
        })
    }
}
