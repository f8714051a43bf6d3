//! One module per subcommand.

pub mod demo;
pub mod learn;
pub mod rollout;
pub mod serve;
