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

pub mod acag;
pub mod align;
pub mod aligned_mean;
pub mod capacity;
pub mod config;
pub mod coreset;
pub mod demo;
mod demo_csv;
pub mod dmp;
pub mod em;
pub mod end_pin;
pub mod error;
mod fastmath;
mod gather;
pub mod gaussian;
pub mod geometry;
pub mod gmr;
pub mod kmeans;
pub mod learn;
pub mod mixture;
pub mod overrelax;
pub mod parabola;
mod placement;
pub mod preprocess;
pub mod progress;
pub mod random;
pub mod rate;
pub mod rest;
pub mod rollout;
mod schedule;
pub mod selection;
pub mod skill;
mod vectorised;
pub mod writing;

pub use align::Alignment;
pub use config::{CheckedConfig, ComponentCount, LearnConfig, ModelKind};
pub use demo::{Demo, DemoSet, Limits, Stroke, demos_from_json};
pub use dmp::{BasisCount, Dmp, DmpForm, DmpRunner, DmpSettings, Integration, WeightFit};
pub use error::{DemoError, LearnError, SkillError};
pub use learn::{learn, learn_with, learn_with_threads};
pub use progress::{Event, Observer, Stage};
pub use rollout::{RolloutRequest, Trajectory};
pub use selection::{Selection, SelectionMode};
pub use skill::Skill;
