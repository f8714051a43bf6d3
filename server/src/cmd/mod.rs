//! One module per subcommand.

pub mod learn;
pub mod rollout;
pub mod serve;
