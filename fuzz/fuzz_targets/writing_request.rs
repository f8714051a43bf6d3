//! Writing requests (`POST /v1/writings`, `lfd::writing`): whatever text, layout, duration
//! and step arrive, the answer is sound trajectories with every character in its own box,
//! or a clear error. Every glyph but `x` is written with a small learned skill, so that
//! missing glyphs are exercised too.
#![no_main]

use lfd::writing::{Layout, Timing, compose};
use libfuzzer_sys::fuzz_target;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    text: String,
    #[serde(default)]
    layout: Layout,
    duration: Option<f64>,
    dt: Option<f64>,
}

fuzz_target!(|data: &[u8]| {
    let Ok(request) = serde_json::from_slice::<Request>(data) else {
        return;
    };
    // The server takes at most 2000 characters; a fuzzer's time is better spent on variety.
    if request.text.chars().count() > 64 {
        return;
    }
    let skill = quill_fuzz::small_skill();
    let timing = Timing {
        duration: request.duration,
        dt: request.dt,
    };
    let skill_for = |glyph: char| (glyph != 'x').then_some(skill);
    match compose(&request.text, &request.layout, skill_for, timing) {
        Ok(composition) => {
            for part in &composition.parts {
                quill_fuzz::assert_sound_trajectory(part, 2);
                assert!(part.t.len() <= lfd::skill::rollout::MAX_ROLLOUT_SAMPLES);
            }
            for c in &composition.characters {
                assert!(c.glyph != 'x' && !c.glyph.is_whitespace(), "{c:?}");
                assert!(c.box_min[0] < c.box_max[0] && c.box_min[1] < c.box_max[1]);
                assert!(c.part < composition.parts.len());
                assert!(c.t_start <= c.t_end, "{c:?}");
            }
        }
        Err(e) => quill_fuzz::assert_clear_error(&e.to_string()),
    }
});
