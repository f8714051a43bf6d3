//! Demo JSON (architecture.md §1): any bytes either parse into a demonstration set (or one
//! demonstration) that survives a round trip unchanged, or give an error that says why.
#![no_main]

use lfd::{Demo, DemoSet};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match DemoSet::from_json(text) {
        Ok(set) => {
            let again = DemoSet::from_json(&set.to_json()).expect("a written set reads back");
            assert_eq!(again, set);
            assert!(set.total_samples() > 0);
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
    match Demo::from_json(text) {
        Ok(demo) => {
            let again = Demo::from_json(&demo.to_json()).expect("a written demo reads back");
            assert_eq!(again, demo);
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
