//! Finite numbers of every magnitude, from 1e-300 to 1e300, in positions and times: intake
//! rejects what no robot or recording reaches with an error naming the value's place, and
//! the learner turns everything it accepts into a skill or an error, never a panic.

use lfd::{DemoError, DemoSet, LearnConfig, LearnError, RolloutRequest};
use proptest::prelude::*;

/// A set of `demos` demos of one or two strokes, a wavy line per stroke, as JSON: positions
/// `offset + scale × shape`, times `time_scale × k / 100` from `time_offset`.
fn set_json(
    demos: usize,
    strokes: usize,
    scale: f64,
    offset: f64,
    time_scale: f64,
    time_offset: f64,
) -> String {
    let mut out = Vec::new();
    for d in 0..demos {
        let mut strokes_json = Vec::new();
        for k in 0..strokes {
            let n = 24 + 3 * d;
            let t: Vec<String> = (0..n)
                .map(|i| {
                    format!(
                        "{:e}",
                        time_offset + time_scale * (i as f64 + 40.0 * k as f64) / 100.0
                    )
                })
                .collect();
            let p: Vec<String> = (0..n)
                .map(|i| {
                    let u = i as f64 / (n - 1) as f64;
                    let x = offset + scale * (u + 0.01 * d as f64);
                    let y = offset + scale * (0.3 * (6.0 * u + k as f64).sin() + 0.005 * d as f64);
                    format!("[{x:e}, {y:e}]")
                })
                .collect();
            strokes_json.push(format!(
                r#"{{"t": [{}], "p": [{}]}}"#,
                t.join(","),
                p.join(",")
            ));
        }
        out.push(format!(r#"{{"strokes": [{}]}}"#, strokes_json.join(",")));
    }
    format!(r#"{{"name": "magnitudes", "demos": [{}]}}"#, out.join(","))
}

/// Learns `set` on one thread; a skill must be finite and roll out.
fn learn_soundly(set: &DemoSet) {
    match lfd::learn_with_threads(
        set,
        &LearnConfig::default(),
        &lfd::skill::progress::Silent,
        1,
    ) {
        Ok(skill) => {
            for stroke in &skill.strokes {
                assert!(stroke.gmr.mean.iter().flatten().all(|x| x.is_finite()));
                assert!(stroke.rollout.p.iter().flatten().all(|x| x.is_finite()));
            }
            let trajectory = skill
                .rollout(&RolloutRequest::default())
                .expect("rolls out");
            assert!(trajectory.p.iter().flatten().all(|x| x.is_finite()));
        }
        Err(e) => assert!(e.to_string().len() > 10, "a thin error: {e}"),
    }
}

#[test]
fn the_issue_s_1e200_demo_is_refused_at_intake_naming_the_value() {
    // 永 with one coordinate of one demo at 1e200 m: it used to be accepted and to panic
    // the alignment (a range start of usize::MAX − 1).
    let text = crate::common::data("u6c38_n3.json");
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["demos"][1]["strokes"][2]["xy"][17][0] = serde_json::json!(1e200);
    let error = DemoSet::from_json(&value.to_string()).expect_err("refused");
    assert!(
        matches!(
            error,
            DemoError::OutOfRange {
                what: "position",
                ..
            }
        ),
        "{error}"
    );
    let message = error.to_string();
    assert!(
        message.starts_with("demos[1].strokes[2].p[17][0]: position 1e200 m"),
        "{message}"
    );
    assert!(message.contains("1e3 m"), "{message}");

    // At the bound the demo is a stray, learned around (or refused as a disagreement).
    value["demos"][1]["strokes"][2]["xy"][17][0] = serde_json::json!(1000.0);
    let set = DemoSet::from_json(&value.to_string()).expect("within bounds");
    learn_soundly(&set);
}

#[test]
fn times_steps_and_durations_beyond_a_recording_are_refused() {
    let cases = [
        (set_json(3, 1, 0.05, 0.0, 1e11, 0.0), "time"),
        (set_json(3, 1, 0.05, 0.0, 1.0, 2e10), "time"),
        (set_json(3, 1, 0.05, 0.0, 1e-9, 0.0), "time step"),
        (set_json(3, 1, 0.05, 0.0, 2e4, 0.0), "stroke duration"),
    ];
    for (text, expected) in cases {
        match DemoSet::from_json(&text) {
            Err(DemoError::OutOfRange { what, location, .. }) => {
                assert_eq!(what, expected, "{location}");
                assert!(location.starts_with("demos[0].strokes[0].t"), "{location}");
            }
            other => panic!("expected a {expected} out of range, got {other:?}"),
        }
    }
    // Unix time stamps are times a recording has.
    let set = DemoSet::from_json(&set_json(3, 2, 0.05, 0.0, 1.0, 1.8e9)).expect("Unix times");
    learn_soundly(&set);
}

#[test]
fn a_stroke_too_long_for_the_regression_step_is_a_settings_error() {
    let set = DemoSet::from_json(&set_json(3, 1, 0.05, 0.0, 1500.0, 0.0)).expect("accepted");
    let config = LearnConfig {
        gmr_dt: 1e-4,
        ..LearnConfig::default()
    };
    let error = lfd::learn(&set, &config).expect_err("too fine a grid");
    assert!(
        matches!(
            error,
            LearnError::Config {
                setting: "gmr_dt",
                ..
            }
        ),
        "{error}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Every power of ten from 1e-300 to 1e300 as the positions' scale, their offset and
    /// the time scale: refused at intake with a located error, or learned without a panic.
    #[test]
    fn any_finite_magnitude_is_refused_or_learned(
        scale_exp in -300i32..=300,
        offset_exp in -300i32..=300,
        offset_sign in prop::bool::ANY,
        time_exp in -300i32..=300,
        demos in 1usize..=4,
        strokes in 1usize..=2,
    ) {
        let scale = 10f64.powi(scale_exp);
        let offset = if offset_sign { 1.0 } else { -1.0 } * 10f64.powi(offset_exp);
        let time_scale = 10f64.powi(time_exp);
        let text = set_json(demos, strokes, scale, offset, time_scale, 0.0);
        match DemoSet::from_json(&text) {
            Ok(set) => learn_soundly(&set),
            Err(e) => {
                let message = e.to_string();
                prop_assert!(message.starts_with("demos["), "{}", message);
            }
        }
    }

    /// The magnitudes that intake accepts, learned: positions from 1e-300 m to the bound,
    /// strokes from a millisecond to minutes.
    #[test]
    fn accepted_magnitudes_learn_without_a_panic(
        scale_exp in -300i32..=2,
        offset_exp in -300i32..=2,
        time_exp in -3i32..=2,
        demos in 1usize..=4,
    ) {
        let scale = 10f64.powi(scale_exp);
        let offset = 10f64.powi(offset_exp);
        let time_scale = 10f64.powi(time_exp);
        let text = set_json(demos, 1, scale, offset, time_scale, 0.0);
        let set = DemoSet::from_json(&text);
        prop_assert!(set.is_ok(), "{:?}", set.err());
        learn_soundly(&set.unwrap());
    }
}
