//! The bridge's middle layer, planning: reading the trajectory payload, turning it into a
//! checked joint plan, the safety checks, the joint commands and the executor that steps a
//! plan into them. No clock, no network; it imports geometry and nothing from I/O.

pub mod command;
pub mod executor;
pub mod plan;
pub mod safety;
pub mod splice;
pub mod trajectory;
