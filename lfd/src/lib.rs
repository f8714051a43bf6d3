//! Quill's learning core: from several imperfect, time-misaligned demonstrations to one
//! smooth skill.
//!
//! Per stroke and output coordinate, a mixture over (time, position) is fitted by EM
//! (acag-spec §7–8), Gaussian mixture regression (§9) gives a mean trajectory with variance,
//! and a dynamic movement primitive (§13) fitted to it lets the skill generalise to a new
//! start, goal, scale and duration.
//!
//! ```
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/u4eba_n3.json")).unwrap();
//! let demos = lfd::DemoSet::from_json(&text).unwrap();
//! let skill = lfd::learn(&demos, &lfd::LearnConfig::default()).unwrap();
//! let trajectory = skill.rollout(&lfd::RolloutRequest::default()).unwrap();
//! assert_eq!(trajectory.t.len(), trajectory.p.len());
//! ```
//!
//! This crate is pure computation: no I/O, no async, no networking.

// The stages (a learn runs input → align → mixture → regression → dmp, and `skill` holds the
// pipeline and its result; architecture.md's module map has them). Each is public for the
// benchmarks, the fuzz targets and readers of the mathematics; what a user needs is
// re-exported below.
pub mod align;
pub mod dmp;
pub mod input;
pub mod mixture;
pub mod regression;
pub mod skill;
pub mod writing;

pub mod error;
pub mod geometry;
pub mod random;
mod runtime;

pub use align::Alignment;
pub use dmp::{BasisCount, Dmp, DmpForm, DmpRunner, DmpSettings, Integration, WeightFit};
pub use error::{DemoError, LearnError, SkillError};
pub use input::demo::{Demo, DemoSet, Limits, Stroke, demos_from_json};
pub use input::selection::{Selection, SelectionMode};
pub use skill::Skill;
pub use skill::config::{CheckedConfig, ComponentCount, LearnConfig, ModelKind};
pub use skill::learn::{learn, learn_with, learn_with_threads};
pub use skill::progress::{Event, Observer, Silent, Stage};
pub use skill::rollout::{RolloutRequest, Trajectory};
