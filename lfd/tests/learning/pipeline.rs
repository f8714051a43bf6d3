//! The whole learning pipeline on the shipped demonstrations: structure of the skill,
//! determinism, quality against the clean reference, progress and cancellation.

use std::sync::atomic::{AtomicUsize, Ordering};

use lfd::{Alignment, ComponentCount, Event, LearnConfig, LearnError, ModelKind, Observer, Skill};

fn gmm(components: usize) -> LearnConfig {
    LearnConfig {
        model: ModelKind::Gmm,
        components: ComponentCount::Fixed(components),
        ..LearnConfig::default()
    }
}

#[test]
fn learns_a_complete_finite_skill_and_round_trips_its_json() {
    let set = crate::common::demos("u6c38_n3.json");
    let skill = lfd::learn(&set, &LearnConfig::default()).expect("learns");
    assert_eq!(skill.strokes.len(), 5);
    assert_eq!(skill.transitions.len(), 4);
    assert_eq!(skill.dims, 2);
    for stroke in &skill.strokes {
        assert_eq!(stroke.mixtures.len(), 2);
        assert_eq!(stroke.gmr.t.len(), stroke.gmr.mean.len());
        assert!(stroke.gmr.mean.iter().flatten().all(|x| x.is_finite()));
        assert!(
            stroke
                .gmr
                .var
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0)
        );
        assert!(stroke.rollout.p.iter().flatten().all(|x| x.is_finite()));
        assert!((stroke.rollout.t[stroke.rollout.t.len() - 1] - stroke.duration).abs() < 1e-9);
        for m in &stroke.mixtures {
            let total: f64 = m
                .components
                .iter()
                .map(|c| match c {
                    lfd::skill::ComponentReport::Gaussian { weight, .. }
                    | lfd::skill::ComponentReport::Acag { weight, .. } => *weight,
                })
                .sum();
            assert!((total - 1.0).abs() < 1e-9, "weights sum to {total}");
            assert!(
                m.history
                    .windows(2)
                    .all(|w| w[1] >= w[0] - 1e-9 * w[0].abs())
            );
        }
    }
    for t in &skill.transitions {
        assert!(
            t.duration > 0.2 && t.duration < 3.0,
            "pen-up {} s",
            t.duration
        );
    }
    let back = Skill::from_json(&skill.to_json()).expect("reads back");
    assert_eq!(back, skill);
}

#[test]
fn is_deterministic_for_a_seed() {
    let set = crate::common::demos("u4eba_n3.json");
    let mut a = lfd::learn(&set, &LearnConfig::default()).expect("learns");
    let mut b = lfd::learn(&set, &LearnConfig::default()).expect("learns");
    a.stats.learn_ms = 0.0;
    b.stats.learn_ms = 0.0;
    assert_eq!(a, b);
}

#[test]
fn the_skill_does_not_depend_on_the_number_of_threads() {
    // 永 has five strokes of different lengths, so the steps of the stroke pipeline finish in
    // a different order on every thread count.
    let set = crate::common::demos("u6c38_n3.json");
    let config = LearnConfig::default();
    let learn = |threads| {
        let mut skill =
            lfd::learn_with_threads(&set, &config, &lfd::skill::progress::Silent, threads)
                .expect("learns");
        skill.stats.learn_ms = 0.0;
        skill
    };
    let one = learn(1);
    for threads in [2, 3, 7] {
        assert_eq!(learn(threads), one, "{threads} threads");
    }
}

#[test]
fn over_relaxed_em_reaches_as_likely_mixtures_in_fewer_iterations() {
    // Where plain EM crawls, over-relaxed steps get as far in fewer E- and M-steps; its
    // stopping rule is judged on plain steps, so it stops no earlier on a plateau. EM
    // crawls most from k-means starts; from the capacity's pieces (the default) it has less
    // to gain, and must still gain.
    for name in ["u6c38_n3.json", "u4eba_n3.json"] {
        let set = crate::common::demos(name);
        for (piece_start, most) in [(false, 0.7), (true, 0.9)] {
            let totals = |overrelaxed_em: bool| {
                let mut config = LearnConfig {
                    overrelaxed_em,
                    ..LearnConfig::default()
                };
                config.capacity.piece_start = piece_start;
                let skill = lfd::learn(&set, &config).expect("learns");
                let mixtures = skill.strokes.iter().flat_map(|s| &s.mixtures);
                mixtures.fold((0, 0.0), |(i, ll), m| {
                    assert!(
                        m.converged,
                        "{name}: stroke mixture {} did not converge",
                        m.dim
                    );
                    (i + m.iterations, ll + m.log_likelihood)
                })
            };
            let (fast, plain) = (totals(true), totals(false));
            assert!(
                (fast.0 as f64) < most * plain.0 as f64,
                "{name}, piece starts {piece_start}: {} iterations over-relaxed, {} plain",
                fast.0,
                plain.0
            );
            assert!(
                fast.1 >= plain.1 - 1e-9 * plain.1.abs(),
                "{name}, piece starts {piece_start}: log-likelihood {} over-relaxed, {} plain",
                fast.1,
                plain.1
            );
        }
    }
}

#[test]
fn beats_the_average_demonstration_and_improves_with_more_demonstrations() {
    for name in ["u6c38", "u53e3", "u4eba"] {
        let three = crate::common::ratio(
            &format!("{name}_n3.json"),
            &lfd::learn(&crate::common::demos(&format!("{name}_n3.json")), &gmm(5))
                .expect("learns"),
        );
        let seven = crate::common::ratio(
            &format!("{name}_n7.json"),
            &lfd::learn(&crate::common::demos(&format!("{name}_n7.json")), &gmm(5))
                .expect("learns"),
        );
        assert!(three < 0.85, "{name}: 3 demos ratio {three}");
        assert!(
            seven < three,
            "{name}: 7 demos {seven} not better than 3 demos {three}"
        );
    }
}

#[test]
fn the_generalized_mixture_is_the_default_and_not_worse_than_the_conventional_one() {
    let defaults = LearnConfig::default();
    assert_eq!(defaults.model, ModelKind::Ggmm);
    let (mut generalized, mut conventional) = (0.0, 0.0);
    for name in ["u6c38", "u53e3", "u4eba"] {
        let three = format!("{name}_n3.json");
        let seven = format!("{name}_n7.json");
        let g3 = crate::common::ratio(
            &three,
            &lfd::learn(&crate::common::demos(&three), &defaults).expect("learns"),
        );
        let g7 = crate::common::ratio(
            &seven,
            &lfd::learn(&crate::common::demos(&seven), &defaults).expect("learns"),
        );
        assert!(g7 < g3, "{name}: 7 demos {g7} not better than 3 demos {g3}");
        generalized += g3;
        conventional += crate::common::ratio(
            &three,
            &lfd::learn(&crate::common::demos(&three), &gmm(5)).expect("learns"),
        );
    }
    assert!(
        generalized <= conventional,
        "ggmm {generalized} vs gmm {conventional}"
    );
    let skill = lfd::learn(&crate::common::demos("u6c38_n3.json"), &defaults).expect("learns");
    let acags = skill.acag_count();
    assert!(
        acags > 0,
        "the curved strokes of 永 should use AcaG components"
    );
}

#[test]
fn time_warping_beats_no_alignment_on_misaligned_demonstrations() {
    let set = crate::common::demos("u6c38_n7.json");
    let with = |align| {
        let config = LearnConfig { align, ..gmm(5) };
        crate::common::ratio("u6c38_n7.json", &lfd::learn(&set, &config).expect("learns"))
    };
    let (dtw, none, normalize) = (
        with(Alignment::Dtw),
        with(Alignment::None),
        with(Alignment::Normalize),
    );
    assert!(
        dtw < normalize && normalize < none,
        "dtw {dtw}, normalize {normalize}, none {none}"
    );
}

#[test]
fn auto_picks_the_component_count_with_the_lowest_bic() {
    let set = crate::common::demos("u4eba_n3.json");
    let config = LearnConfig {
        components: ComponentCount::Auto,
        ..LearnConfig::default()
    };
    let auto = lfd::learn(&set, &config).expect("learns");
    // Same model (the default, generalized) at every fixed K.
    let fixed: Vec<Skill> = (1..=10)
        .map(|k| {
            let config = LearnConfig {
                components: ComponentCount::Fixed(k),
                ..LearnConfig::default()
            };
            lfd::learn(&set, &config).expect("learns")
        })
        .collect();
    for (k, stroke) in auto.strokes.iter().enumerate() {
        for (d, m) in stroke.mixtures.iter().enumerate() {
            let best = fixed
                .iter()
                .map(|s| s.strokes[k].mixtures[d].bic)
                .fold(f64::INFINITY, f64::min);
            assert!(
                (m.bic - best).abs() < 1e-9 * best.abs(),
                "stroke {k} dim {d}: {} vs {best}",
                m.bic
            );
            assert!(
                m.components.len() > 1,
                "a curved stroke needs more than one component"
            );
        }
    }
}

struct Counter {
    iterations: AtomicUsize,
    stop_after: usize,
}

impl Observer for Counter {
    fn event(&self, event: &Event) {
        if matches!(event, Event::EmIteration { .. }) {
            self.iterations.fetch_add(1, Ordering::Relaxed);
        }
    }
    fn cancelled(&self) -> bool {
        self.iterations.load(Ordering::Relaxed) >= self.stop_after
    }
}

#[test]
fn reports_progress_and_stops_when_cancelled() {
    let set = crate::common::demos("u6c38_n3.json");
    let counter = Counter {
        iterations: AtomicUsize::new(0),
        stop_after: usize::MAX,
    };
    lfd::learn_with(&set, &LearnConfig::default(), &counter).expect("learns");
    assert!(counter.iterations.load(Ordering::Relaxed) > 50);
    let cancel = Counter {
        iterations: AtomicUsize::new(0),
        stop_after: 20,
    };
    let result = lfd::learn_with(&set, &LearnConfig::default(), &cancel);
    assert_eq!(result, Err(LearnError::Cancelled));
}

#[test]
fn the_papers_fixed_ten_iterations_are_available() {
    let set = crate::common::demos("u4eba_n3.json");
    let config = LearnConfig {
        iterations: 10,
        tolerance_abs: 0.0,
        tolerance_rel: 0.0,
        ..LearnConfig::default()
    };
    let skill = lfd::learn(&set, &config).expect("learns");
    assert!(
        skill
            .strokes
            .iter()
            .flat_map(|s| &s.mixtures)
            .all(|m| m.iterations == 10)
    );
}

#[test]
fn ijspeert_form_is_refused_when_a_coordinate_starts_where_it_ends() {
    // A horizontal line: the y coordinate never moves, so its goal equals its start.
    let n = 60;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.02).collect();
    let demo = |speed: f64| {
        let p = (0..n)
            .map(|i| vec![0.05 * (i as f64 / (n - 1) as f64).powf(speed), 0.03])
            .collect();
        lfd::Demo {
            strokes: vec![lfd::Stroke::new(t.clone(), p).expect("stroke")],
        }
    };
    let set = lfd::DemoSet::new("line", vec![demo(1.0), demo(1.2)]).expect("set");
    let mut config = gmm(3);
    config.dmp.form = lfd::DmpForm::Ijspeert;
    let err = lfd::learn(&set, &config).err();
    assert!(matches!(err, Some(LearnError::Dmp { .. })), "{err:?}");
    config.dmp.form = lfd::DmpForm::Pastor;
    assert!(lfd::learn(&set, &config).is_ok());
}

/// Keeps each stroke's JSON as it is learned.
struct StrokeJson {
    strokes: Vec<std::sync::Mutex<Option<String>>>,
}

impl Observer for StrokeJson {
    fn stroke_learned(&self, stroke: usize, learned: &lfd::skill::SkillStroke) {
        let json = serde_json::to_string(learned).expect("a stroke serializes");
        let mut slot = self.strokes[stroke].lock().expect("unpoisoned");
        assert!(slot.is_none(), "stroke {stroke} reported twice");
        *slot = Some(json);
    }
}

#[test]
fn a_skill_written_from_its_strokes_json_is_its_json_to_the_byte() {
    for (file, config) in [
        ("u6c38_n3.json", LearnConfig::default()),
        ("u6c38_n3.json", gmm(3)),
    ] {
        let set = crate::common::demos(file);
        let observer = StrokeJson {
            strokes: (0..set.stroke_count())
                .map(|_| std::sync::Mutex::new(None))
                .collect(),
        };
        let skill = lfd::learn_with(&set, &config, &observer).expect("learns");
        let strokes: Vec<String> = observer
            .strokes
            .into_iter()
            .map(|s| {
                s.into_inner()
                    .expect("unpoisoned")
                    .expect("every stroke reported")
            })
            .collect();
        assert_eq!(strokes.len(), skill.strokes.len());
        let whole = skill.to_json();
        assert!(whole.len() > 1000);
        assert_eq!(skill.to_json_with_strokes(&strokes), whole);
        // A count that does not match is serialized afresh, not spliced.
        assert_eq!(skill.to_json_with_strokes(&strokes[1..]), whole);
        assert_eq!(Skill::from_json(&whole).expect("reads back"), skill);
    }
}
