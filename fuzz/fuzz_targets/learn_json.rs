//! `learn` on whatever demonstration JSON intake accepts, of every magnitude (the seeds
//! hold 永 with one coordinate at 1e200 m, which once panicked the alignment, at 1e100 m,
//! and a stray at 999 m): it gives a skill with no NaN that rolls out, or a clear error,
//! never a panic.
#![no_main]

use lfd::{DemoSet, LearnConfig, RolloutRequest};
use libfuzzer_sys::fuzz_target;

/// Sets larger than this are left out: a learn per input must stay a few milliseconds.
const MOST_SAMPLES: usize = 4000;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let set = match DemoSet::from_json(text) {
        Ok(set) => set,
        Err(e) => return quill_fuzz::assert_clear_error(&e.to_string()),
    };
    if set.total_samples() > MOST_SAMPLES {
        return;
    }
    let config = LearnConfig {
        iterations: 30,
        restarts: 1,
        ..LearnConfig::default()
    };
    match lfd::learn_with_threads(&set, &config, &lfd::Silent, 1) {
        Ok(skill) => {
            for stroke in &skill.strokes {
                assert!(stroke.gmr.mean.iter().flatten().all(|x| x.is_finite()));
                assert!(stroke.rollout.p.iter().flatten().all(|x| x.is_finite()));
            }
            match skill.rollout(&RolloutRequest::default()) {
                Ok(trajectory) => quill_fuzz::assert_sound_trajectory(&trajectory, skill.dims),
                Err(e) => panic!("a learned skill must roll out with the defaults: {e}"),
            }
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
