//! One module per server subcommand (`learn` and `rollout` are `quill_cli`'s).

pub mod serve;
