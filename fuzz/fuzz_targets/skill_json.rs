//! The skill JSON reader (architecture.md §2): a document it accepts must roll out without a
//! panic, into a sound trajectory or a clear error; anything else is a clear error.
#![no_main]

use lfd::{RolloutRequest, Skill};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Skill::from_json(text) {
        Ok(skill) => match skill.rollout(&RolloutRequest::default()) {
            Ok(trajectory) => quill_fuzz::assert_sound_trajectory(&trajectory, skill.dims),
            Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
        },
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
