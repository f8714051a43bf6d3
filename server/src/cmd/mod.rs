//! One module per subcommand.

pub mod learn;
