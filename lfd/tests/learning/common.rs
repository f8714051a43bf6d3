//! Shared helpers of the `lfd` integration tests: the shipped data and the fidelity metric of
//! `score.py` (symmetric mean closest-point distance to the clean reference path).

#![allow(dead_code, clippy::expect_used, clippy::unwrap_used)]

use lfd::{DemoSet, Skill};

/// The text of a file in `data/`.
pub fn data(name: &str) -> String {
    let path = format!(
        "{}/../data/{name}",
        std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A shipped demonstration set.
pub fn demos(name: &str) -> DemoSet {
    DemoSet::from_json(&data(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The reference strokes (`reference.strokes[k].xy`) of a shipped set.
pub fn reference(name: &str) -> Vec<Vec<[f64; 2]>> {
    let v: serde_json::Value = serde_json::from_str(&data(name)).expect("JSON");
    v["reference"]["strokes"]
        .as_array()
        .expect("reference strokes")
        .iter()
        .map(|s| {
            s["xy"]
                .as_array()
                .expect("xy")
                .iter()
                .map(|p| [p[0].as_f64().expect("x"), p[1].as_f64().expect("y")])
                .collect()
        })
        .collect()
}

/// Symmetric mean closest-point distance between two polylines (m), as `score.py` computes.
pub fn symmetric_distance(path: &[[f64; 2]], reference: &[[f64; 2]]) -> f64 {
    let one = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter()
            .map(|&p| lfd::geometry::distance_to_polyline(p, b))
            .sum::<f64>()
            / a.len() as f64
    };
    0.5 * (one(path, reference) + one(reference, path))
}

/// `score.py`'s `summary.ratio` of a skill's rollout: mean path error over strokes divided
/// by the mean error of the demonstrations themselves.
pub fn ratio(set_name: &str, skill: &Skill) -> f64 {
    let set = demos(set_name);
    let refs = reference(set_name);
    let mut learned = 0.0;
    let mut demo = 0.0;
    for (k, r) in refs.iter().enumerate() {
        let path: Vec<[f64; 2]> = skill.strokes[k]
            .rollout
            .p
            .iter()
            .map(|p| [p[0], p[1]])
            .collect();
        learned += symmetric_distance(&path, r);
        let mut d = 0.0;
        for demo_k in set.demos.iter().map(|d| &d.strokes[k]) {
            let pts: Vec<[f64; 2]> = (0..demo_k.len())
                .map(|i| [demo_k.point(i)[0], demo_k.point(i)[1]])
                .collect();
            d += symmetric_distance(&pts, r);
        }
        demo += d / set.demos.len() as f64;
    }
    learned / demo
}
