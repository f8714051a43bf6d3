//! Benchmark: recording the 永 skill with its three demos into an in-memory `.rrd` (target:
//! under 50 ms), and the size of the file.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use lfd::{DemoSet, LearnConfig, learn};

fn recording(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/u6c38_n3.json"
    ))
    .unwrap();
    let demos = DemoSet::from_json(&text).unwrap();
    let skill = learn(&demos, &LearnConfig::default()).unwrap();
    let (bytes, _) = quill_viewer::render_bytes(Some(&skill), Some(&demos), None).unwrap();
    println!(
        "recording of the 永 skill with 3 demos: {} bytes",
        bytes.len()
    );
    c.bench_function("record/yong_skill_with_demos", |b| {
        b.iter(|| {
            quill_viewer::render_bytes(Some(&skill), Some(&demos), None)
                .unwrap()
                .0
                .len()
        })
    });
}

criterion_group!(benches, recording);
criterion_main!(benches);
