//! Demo selection on constructed sets (two motions, an outlier, all different, a
//! multi-stroke demo), `selection: "all"` against the skill learned before selection
//! existed, and rests and untimed input.

use lfd::input::selection::{DemoDistances, ExclusionReason};
use lfd::{
    BasisCount, ComponentCount, Demo, DemoSet, LearnConfig, LearnError, SelectionMode, Stroke,
};

/// A drawing of `shape` (u in [0, 1] → point) by an unsteady hand: offset, size and a
/// wobble of its own, at its own speed.
fn drawing(shape: fn(f64) -> [f64; 2], seed: usize) -> Stroke {
    let s = seed as f64;
    let n = 120 + 13 * (seed % 4);
    let offset = [0.002 * (s * 1.7).sin(), 0.002 * (s * 2.3).cos()];
    let scale = 1.0 + 0.04 * (s * 0.9).sin();
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let p = (0..n)
        .map(|i| {
            let u = i as f64 / (n - 1) as f64;
            let warped = u + 0.05 * (std::f64::consts::PI * u).sin() * (s * 0.7).cos();
            let [x, y] = shape(warped.clamp(0.0, 1.0));
            let wobble = 0.0008 * (u * 9.0 + s).sin();
            vec![
                offset[0] + scale * x + wobble,
                offset[1] + scale * y - wobble,
            ]
        })
        .collect();
    Stroke::new(t, p).expect("valid stroke")
}

/// An arc drawn counter-clockwise (metres).
fn arc(u: f64) -> [f64; 2] {
    let a = std::f64::consts::PI * (0.25 + 1.5 * u);
    [0.05 * a.cos(), 0.05 * a.sin()]
}

/// A zigzag from top left to bottom right.
fn zigzag(u: f64) -> [f64; 2] {
    let leg = (u * 3.0).min(2.999);
    let f = leg.fract();
    let y = if (leg as usize).is_multiple_of(2) {
        f
    } else {
        1.0 - f
    };
    [0.1 * u, 0.03 * y]
}

/// A straight line drawn upwards.
fn line(u: f64) -> [f64; 2] {
    [0.01 * u, 0.1 * u]
}

/// A spiral.
fn spiral(u: f64) -> [f64; 2] {
    let a = 4.0 * std::f64::consts::PI * u;
    [
        0.01 * (1.0 + 4.0 * u) * a.cos(),
        0.01 * (1.0 + 4.0 * u) * a.sin(),
    ]
}

fn set(shapes: &[fn(f64) -> [f64; 2]]) -> DemoSet {
    let demos = shapes
        .iter()
        .enumerate()
        .map(|(i, &shape)| Demo {
            strokes: vec![drawing(shape, i)],
        })
        .collect();
    DemoSet::new("constructed", demos).expect("valid set")
}

fn with(selection: SelectionMode) -> LearnConfig {
    LearnConfig {
        selection,
        ..LearnConfig::default()
    }
}

#[test]
fn two_motions_learn_the_larger_and_name_the_other() {
    let demos = set(&[arc, zigzag, arc, arc, zigzag, arc, zigzag]);
    let skill = lfd::learn(&demos, &LearnConfig::default()).expect("learns the arcs");
    let s = &skill.selection;
    assert_eq!(s.used, vec![0, 2, 3, 5]);
    assert_eq!(s.groups, vec![vec![0, 2, 3, 5], vec![1, 4, 6]]);
    assert_eq!(
        s.excluded.iter().map(|e| e.demo).collect::<Vec<_>>(),
        vec![1, 4, 6]
    );
    assert!(
        s.excluded
            .iter()
            .all(|e| e.reason == ExclusionReason::OtherMotion && e.detail.contains("distance"))
    );
    assert_eq!(skill.stats.demos, 4);
    // The skill is an arc: its end lies where the arcs end, not between arc and zigzag.
    let end = skill.strokes[0].rollout.p.last().unwrap().clone();
    let [x, y] = arc(1.0);
    assert!((end[0] - x).hypot(end[1] - y) < 0.006, "end {end:?}");

    let every = lfd::learn(&demos, &with(SelectionMode::All)).expect("learns all");
    assert_eq!(every.selection.used, (0..7).collect::<Vec<_>>());
    assert!(every.selection.excluded.is_empty());
    assert_eq!(
        every.selection.groups, s.groups,
        "groups are still reported"
    );

    match lfd::learn(&demos, &with(SelectionMode::Refuse)) {
        Err(LearnError::Disagreement { groups, reason }) => {
            assert_eq!(groups, s.groups);
            assert!(
                reason.contains("[0, 2, 3, 5]") && reason.contains("[1, 4, 6]"),
                "{reason}"
            );
        }
        other => panic!("expected a disagreement, got {other:?}"),
    }
    // One motion passes `refuse`.
    let arcs = set(&[arc, arc, arc]);
    let skill = lfd::learn(&arcs, &with(SelectionMode::Refuse)).expect("one motion");
    assert_eq!(skill.selection.used, vec![0, 1, 2]);
}

#[test]
fn one_outlier_among_six_is_set_aside() {
    let demos = set(&[arc, arc, arc, line, arc, arc]);
    let skill = lfd::learn(&demos, &LearnConfig::default()).expect("learns");
    let s = &skill.selection;
    assert_eq!(s.used, vec![0, 1, 2, 4, 5]);
    assert_eq!(s.excluded.len(), 1);
    assert_eq!(s.excluded[0].demo, 3);
    assert_eq!(s.excluded[0].reason, ExclusionReason::Outlier);
    assert!(s.groups.contains(&vec![3]));
}

#[test]
fn demonstrations_that_all_differ_fail_clearly() {
    let demos = set(&[arc, zigzag, line, spiral]);
    match lfd::learn(&demos, &LearnConfig::default()) {
        Err(e @ LearnError::Disagreement { .. }) => {
            let text = e.to_string();
            assert!(text.contains("no two of the 4 demonstrations"), "{text}");
            assert!(text.contains("\"selection\": \"all\""), "{text}");
        }
        other => panic!("expected a disagreement, got {other:?}"),
    }
    // `all` still learns them, as the paper would: finite, if nobody drew it.
    let skill = lfd::learn(&demos, &with(SelectionMode::All)).expect("learns all");
    assert!(
        skill.strokes[0]
            .rollout
            .p
            .iter()
            .flatten()
            .all(|x| x.is_finite())
    );
}

#[test]
fn a_multi_stroke_demo_is_used_or_excluded_whole() {
    let two = |first: fn(f64) -> [f64; 2], second: fn(f64) -> [f64; 2], i: usize| Demo {
        strokes: vec![drawing(first, i), drawing(second, i + 10)],
    };
    let demos = DemoSet::new(
        "two strokes",
        vec![
            two(arc, line, 0),
            two(arc, line, 1),
            two(arc, spiral, 2),
            two(arc, line, 3),
        ],
    )
    .expect("valid");
    let skill = lfd::learn(&demos, &LearnConfig::default()).expect("learns");
    assert_eq!(skill.selection.used, vec![0, 1, 3]);
    assert_eq!(skill.selection.excluded[0].demo, 2);
    assert_eq!(skill.strokes.len(), 2);
}

#[test]
fn selection_all_with_the_old_capacity_reproduces_the_skill_from_before_selection() {
    // The skill `learn` gave for u6c38_n3 before selection and data-driven capacity (commit
    // 08308b0, K = 5, 30 basis functions, plain EM, locally weighted DMP weights,
    // semi-implicit Euler, the DMP fitted to the GMR mean alone): the sum of its rollout
    // coordinates, bit for bit.
    let demos = crate::common::demos("u6c38_n3.json");
    let config = LearnConfig {
        selection: SelectionMode::All,
        aligned_mean_weight: 0.0,
        overrelaxed_em: false,
        components: ComponentCount::Fixed(5),
        dmp: lfd::DmpSettings {
            basis: BasisCount::Fixed(30),
            fit: lfd::WeightFit::LocallyWeighted,
            integration: lfd::Integration::SemiImplicitEuler,
            ..lfd::DmpSettings::default()
        },
        ..LearnConfig::default()
    };
    let skill = lfd::learn(&demos, &config).expect("learns");
    let (mut sum, mut count) = (0.0f64, 0);
    for stroke in &skill.strokes {
        for x in stroke.rollout.p.iter().flatten() {
            sum += x;
            count += 1;
        }
    }
    assert_eq!(count, 1578);
    assert_eq!(sum.to_bits(), 0x4052f50e930cd94b, "sum {sum:.17}");
    assert_eq!(
        skill.strokes[1].rollout.p[37],
        vec![0.042543477267396955, 0.07093930440523957]
    );
}

#[test]
fn rests_at_the_ends_and_untimed_input_do_not_change_the_motion() {
    let shape = |n: usize, rest: usize, seed: usize| -> Vec<Vec<f64>> {
        let mut p = vec![drawing(arc, seed).point(0).to_vec(); rest];
        let s = drawing(arc, seed);
        p.extend((0..s.len()).map(|i| s.point(i).to_vec()));
        let last = p[p.len() - 1].clone();
        p.extend(std::iter::repeat_n(last, n));
        p
    };
    let json = |rest: usize| {
        let demos: Vec<String> = (0..3)
            .map(|i| {
                format!(
                    r#"{{"strokes": [{{"p": {}}}]}}"#,
                    serde_json::to_string(&shape(rest, rest, i)).unwrap()
                )
            })
            .collect();
        format!(r#"{{"rate_hz": 100, "demos": [{}]}}"#, demos.join(","))
    };
    let still = lfd::learn(
        &DemoSet::from_json(&json(0)).unwrap(),
        &LearnConfig::default(),
    )
    .expect("learns");
    let resting = lfd::learn(
        &DemoSet::from_json(&json(150)).unwrap(),
        &LearnConfig::default(),
    )
    .expect("learns with rests");
    // Without the trim, 1.5 s of rest at each end would be in the duration.
    assert_eq!(still.strokes[0].duration, resting.strokes[0].duration);
    // The same skill, up to rounding of the shifted clock.
    let gap = still.strokes[0]
        .rollout
        .p
        .iter()
        .zip(&resting.strokes[0].rollout.p)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .fold(0.0, f64::max);
    assert!(gap < 1e-9, "largest difference {gap} m");
}

#[test]
fn beyond_sixteen_demos_the_coarse_comparison_still_finds_the_motions_and_an_outlier() {
    // 24 demos (past the probes, so compared on averaged-down features): 15 arcs, 8
    // zigzags, one spiral.
    let mut shapes: Vec<fn(f64) -> [f64; 2]> = Vec::new();
    for i in 0..24 {
        shapes.push(match i {
            11 => spiral,
            i if i % 3 == 1 => zigzag,
            _ => arc,
        });
    }
    let demos = set(&shapes);
    let skill = lfd::learn(&demos, &LearnConfig::default()).expect("learns the arcs");
    let s = &skill.selection;
    let arcs: Vec<usize> = (0..24).filter(|&i| i != 11 && i % 3 != 1).collect();
    let zigzags: Vec<usize> = (0..24).filter(|&i| i % 3 == 1).collect();
    assert_eq!(s.used, arcs);
    assert_eq!(s.groups, vec![arcs.clone(), zigzags.clone(), vec![11]]);
    for e in &s.excluded {
        let expected = if e.demo == 11 {
            ExclusionReason::Outlier
        } else {
            ExclusionReason::OtherMotion
        };
        assert_eq!(e.reason, expected, "{e:?}");
    }
    let end = skill.strokes[0].rollout.p.last().unwrap().clone();
    let [x, y] = arc(1.0);
    assert!((end[0] - x).hypot(end[1] - y) < 0.006, "end {end:?}");
}

#[test]
fn the_comparison_does_not_depend_on_the_order_its_tasks_run_in() {
    // Two strokes of different lengths per demo, so that the tasks (one per pair and stroke,
    // the longest first) interleave the pairs.
    let demos = (0..4)
        .map(|i| Demo {
            strokes: vec![drawing(arc, i), drawing(zigzag, i + 1)],
        })
        .collect();
    let set = DemoSet::new("two strokes", demos).expect("valid set");
    let forwards = DemoDistances::compute(&set, 0.2, &|tasks, f| tasks.iter().map(f).collect());
    let backwards = DemoDistances::compute(&set, 0.2, &|tasks, f| {
        let mut results: Vec<_> = tasks.iter().rev().map(f).collect();
        results.reverse();
        results
    });
    let strokes = forwards.clone().into_strokes();
    assert_eq!(strokes.len(), 2);
    for i in 0..4 {
        assert_eq!(forwards.get(i, i), Some(0.0));
        for j in (i + 1)..4 {
            assert_eq!(forwards.get(i, j), backwards.get(i, j), "pair ({i}, {j})");
            assert_eq!(forwards.get(i, j), forwards.get(j, i));
            // A pair's distance is the mean of its strokes' DTW distances, and with few
            // demos every stroke keeps its warping path for the alignment.
            let (first, second) = (&strokes[0][&(i, j)], &strokes[1][&(i, j)]);
            assert!(first.0 > 0.0 && second.0 > 0.0, "pair ({i}, {j})");
            assert_eq!(forwards.get(i, j), Some((first.0 + second.0) / 2.0));
            assert!(first.1.is_some() && second.1.is_some(), "pair ({i}, {j})");
        }
    }
    assert_eq!(strokes, backwards.into_strokes());
}
