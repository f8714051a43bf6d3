//! What the fuzz targets share: the checks that a parsed or learned value is sound, and a
//! small learned skill to roll out.

use lfd::{DemoSet, LearnConfig, Skill, Trajectory};

/// Panics unless every number of `trajectory` is finite, time strictly increases from 0 and
/// the arrays agree in length: what a robot downstream relies on.
pub fn assert_sound_trajectory(trajectory: &Trajectory, dims: usize) {
    assert_eq!(trajectory.t.len(), trajectory.p.len());
    assert_eq!(trajectory.t.len(), trajectory.pen_down.len());
    assert!(!trajectory.t.is_empty(), "an accepted rollout has samples");
    assert!(
        trajectory.t[0] == 0.0,
        "time starts at 0: {}",
        trajectory.t[0]
    );
    for w in trajectory.t.windows(2) {
        assert!(w[1] > w[0] && w[1].is_finite(), "time must increase: {w:?}");
    }
    for p in &trajectory.p {
        assert_eq!(p.len(), dims);
        assert!(
            p.iter().all(|x| x.is_finite()),
            "position not finite: {p:?}"
        );
    }
}

/// Panics unless an error message says something.
pub fn assert_clear_error(message: &str) {
    assert!(
        message.trim().len() >= 8,
        "error message too thin: {message:?}"
    );
}

/// A small skill learned once from the shipped 人 demonstrations (2 strokes), cheap to
/// roll out thousands of times a second.
pub fn small_skill() -> &'static Skill {
    static SKILL: std::sync::OnceLock<Skill> = std::sync::OnceLock::new();
    SKILL.get_or_init(|| {
        let text = include_str!("../../data/u4eba_n3.json");
        let set = DemoSet::from_json(text).expect("the shipped sample parses");
        let config = LearnConfig {
            model: lfd::ModelKind::Gmm,
            components: lfd::ComponentCount::Fixed(3),
            restarts: 1,
            ..LearnConfig::default()
        };
        lfd::learn_with_threads(&set, &config, &lfd::skill::progress::Silent, 1)
            .expect("the sample learns")
    })
}
