//! Demo CSV (architecture.md §1, `demo,stroke,t,x,y`): any text either parses into a set that
//! reads back the same from its JSON, or gives an error that says why.
#![no_main]

use lfd::DemoSet;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match DemoSet::from_csv("fuzz", text) {
        Ok(set) => {
            let again = DemoSet::from_json(&set.to_json()).expect("a written set reads back");
            assert_eq!(again.demos, set.demos);
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
