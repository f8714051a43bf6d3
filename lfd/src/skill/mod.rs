//! The skill: what learning produces (`model`), the settings it is learned with (`config`), the
//! pipeline that learns it from demonstrations (`learn`) and tells how far it has come
//! (`progress`), and rolling it out under a new start, goal, scale and speed (`rollout`).

pub mod config;
pub mod continuation;
pub mod learn;
pub mod model;
pub mod progress;
pub mod rollout;

pub use model::{
    AcagFrame, AlignmentReport, ComponentReport, GmrCurve, MixtureReport, Path, SKILL_FORMAT,
    Skill, SkillStroke, Stats, Transition,
};
