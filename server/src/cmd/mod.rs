//! One module per subcommand.

pub mod learn;
pub mod serve;
