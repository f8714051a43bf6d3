//! The learning core's integration tests, one binary with a module per area: whole learns on
//! the shipped data (`pipeline`), the generalized mixture (`generalized`), magnitudes far from
//! any robot's (`magnitudes`), rollouts and demo selection. `common` reads the shipped data and
//! scores a skill against its clean reference path.
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

mod common;
mod continuation;

mod generalized;
mod magnitudes;
mod pipeline;
mod rollout;
mod selection;
