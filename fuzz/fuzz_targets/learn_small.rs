//! `learn` on arbitrary small valid demonstration sets (1–4 demos, 1–2 strokes, 1–3
//! dimensions, 8–40 samples, any model, K, alignment and iteration cap, positions and time
//! steps scaled by any power of ten from 1e-300 to 1e300): it either returns a skill with no
//! NaN anywhere that reads back and rolls out soundly, or a clear error.
#![no_main]

use arbitrary::Arbitrary;
use lfd::{
    Alignment, ComponentCount, Demo, DemoSet, LearnConfig, ModelKind, RolloutRequest, Skill, Stroke,
};
use libfuzzer_sys::fuzz_target;

#[derive(Arbitrary, Debug)]
struct Input {
    demos: u8,
    strokes: u8,
    dims: u8,
    samples: u8,
    gmm: bool,
    components: u8,
    align: u8,
    iterations: u8,
    seed: u8,
    /// Time steps, ms (cycled).
    steps: Vec<u16>,
    /// Positions, 0.1 mm (cycled; all zero when empty: a pen that never moves).
    values: Vec<i16>,
    /// Whether to scale positions and times by the powers of ten below.
    scaled: bool,
    /// The positions' power of ten, −300 to 300 (taken modulo 601).
    position_exponent: u16,
    /// The time steps' power of ten, −300 to 300 (taken modulo 601).
    time_exponent: u16,
}

/// 10^(e mod 601 − 300).
fn power_of_ten(e: u16) -> f64 {
    10f64.powi(i32::from(e % 601) - 300)
}

fn demo_set(input: &Input) -> Option<DemoSet> {
    let demos = 1 + usize::from(input.demos % 4);
    let strokes = 1 + usize::from(input.strokes % 2);
    let dims = 1 + usize::from(input.dims % 3);
    let mut step = input.steps.iter().cycle();
    let mut value = input.values.iter().cycle();
    let (position_scale, time_scale) = if input.scaled {
        (
            power_of_ten(input.position_exponent),
            power_of_ten(input.time_exponent),
        )
    } else {
        (1.0, 1.0)
    };
    let mut set = Vec::new();
    for d in 0..demos {
        let mut demo = Vec::new();
        for _ in 0..strokes {
            // Demos may differ in length, as real ones do.
            let n = 8 + (usize::from(input.samples) + 7 * d) % 33;
            let mut t = Vec::with_capacity(n);
            let mut p = Vec::with_capacity(n);
            let mut now = 0.0;
            for _ in 0..n {
                t.push(now);
                now += time_scale * 1e-3 * (1.0 + f64::from(step.next().map_or(9, |s| s % 1000)));
                p.push(
                    (0..dims)
                        .map(|_| position_scale * 1e-4 * f64::from(value.next().map_or(0, |v| *v)))
                        .collect(),
                );
            }
            demo.push(Stroke::new(t, p).ok()?);
        }
        set.push(Demo { strokes: demo });
    }
    DemoSet::new("fuzz", set).ok()
}

fn all_finite(skill: &Skill) -> bool {
    let finite = |rows: &[Vec<f64>]| rows.iter().flatten().all(|x| x.is_finite());
    skill.strokes.iter().all(|s| {
        s.duration.is_finite()
            && finite(&s.gmr.mean)
            && finite(&s.gmr.var)
            && s.gmr.var.iter().flatten().all(|v| *v >= 0.0)
            && finite(&s.rollout.p)
    })
}

fuzz_target!(|input: Input| {
    let Some(set) = demo_set(&input) else {
        return;
    };
    let config = LearnConfig {
        model: if input.gmm {
            ModelKind::Gmm
        } else {
            ModelKind::Ggmm
        },
        components: match input.components % 5 {
            0 => ComponentCount::Auto,
            k => ComponentCount::Fixed(usize::from(k)),
        },
        max_components: 3,
        align: match input.align % 3 {
            0 => Alignment::None,
            1 => Alignment::Normalize,
            _ => Alignment::Dtw,
        },
        iterations: 1 + usize::from(input.iterations % 50),
        restarts: 1,
        seed: u64::from(input.seed),
        ..LearnConfig::default()
    };
    match lfd::learn_with_threads(&set, &config, &lfd::Silent, 1) {
        Ok(skill) => {
            assert!(
                all_finite(&skill),
                "a learned skill holds a NaN or infinity"
            );
            let again = Skill::from_json(&skill.to_json()).expect("a learned skill reads back");
            assert_eq!(again.strokes.len(), skill.strokes.len());
            match skill.rollout(&RolloutRequest::default()) {
                Ok(trajectory) => quill_fuzz::assert_sound_trajectory(&trajectory, skill.dims),
                Err(e) => panic!("a learned skill must roll out with the defaults: {e}"),
            }
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
