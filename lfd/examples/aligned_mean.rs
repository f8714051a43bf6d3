//! The demonstrations' time-aligned mean per stroke, written in the skill's shape so that
//! bench/peers/score.py scores it (the floor a time-sampled skill can reach).
//!   cargo run --release -p quill-lfd --example aligned_mean -- DEMOS.json > mean.json
use lfd::DemoSet;
use lfd::align::{Alignment, align};
use lfd::mixture::capacity::pointwise;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: aligned_mean DEMOS.json")?;
    let set = DemoSet::from_json(&std::fs::read_to_string(path)?)?;
    let band: f64 = std::env::args().nth(2).map_or(Ok(0.2), |b| b.parse())?;
    let mut strokes = Vec::new();
    for k in 0..set.stroke_count() {
        let parts: Vec<_> = set.demos.iter().map(|d| &d.strokes[k]).collect();
        let aligned = align(&parts, Alignment::Dtw, band);
        let curves: Vec<_> = (0..set.dims()).map(|d| pointwise(&aligned, d)).collect();
        let p: Vec<Vec<f64>> = (0..curves[0].t.len())
            .map(|i| curves.iter().map(|c| c.mean[i]).collect())
            .collect();
        strokes.push(serde_json::json!({"rollout": {"t": curves[0].t, "p": p}}));
    }
    println!("{}", serde_json::json!({ "strokes": strokes }));
    Ok(())
}
