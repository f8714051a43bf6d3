//! Rollout requests (architecture.md §4, §5) against a real learned skill: whatever origin,
//! scale, rotation, duration, starts, goals and step arrive, the answer is a sound
//! trajectory or a clear error.
#![no_main]

use lfd::RolloutRequest;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(request) = serde_json::from_slice::<RolloutRequest>(data) else {
        return;
    };
    let skill = quill_fuzz::small_skill();
    match skill.rollout(&request) {
        Ok(trajectory) => quill_fuzz::assert_sound_trajectory(&trajectory, skill.dims),
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
