//! Quill's offline command line: `learn` (a demonstration set to a skill) and `rollout` (a
//! skill to a trajectory), which need nothing of the server, with the process set-up
//! every Quill program shares (`quill_process`). The `quill` binary runs these two commands alone;
//! `quill-server` offers the same two beside `serve`.

pub mod learn;
pub mod rollout;
pub mod write;
