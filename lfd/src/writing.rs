//! Writing text (an extension of the paper, which writes one character at a time): the
//! learned characters of a text placed in boxes along lines (or columns) on the paper and
//! joined by pen-up moves into one trajectory, cut at line ends into consecutive parts when
//! it would exceed what one trajectory may hold.
//!
//! Each character is its skill's rollout under a similarity (acag-spec §13's DMP rollout,
//! `Skill::rollout`): scaled so that the larger side of its pen-down path fills the box
//! (less a margin), and centred in it. Skills carry no record of their demonstrations' box,
//! so the path itself is the character's frame; characters taught at different sizes thus
//! come out the same size. The moves between characters are of the same kind as those
//! between strokes: quintic, leaving and joining at the strokes' own velocities.

use crate::skill::model::Skill;
use crate::skill::rollout::{
    MAX_ROLLOUT_DURATION_S, MAX_ROLLOUT_SAMPLES, RolloutRequest, Trajectory, empty_on_paper,
    end_velocity, pen_up_move,
};

/// The layout and the placed characters are payloads: the wire contract defines them.
pub use quill_wire::writing::{Direction, Layout, PlacedCharacter};

/// The format tag of a composed text as files and HTTP carry it.
pub const WRITING_FORMAT: &str = "quill.writing/1";

/// The share of a box that a character's larger side fills; the rest is its margin, so that
/// neighbours never touch.
const FILL: f64 = 0.85;

/// The mean speed of a pen-up move between characters, m/s (a calm hand's pace; the move is
/// quintic, so it peaks at 1.875 times this), and the shortest such move, s. The bridge
/// slows the whole plan if an arm cannot follow.
const PEN_UP_SPEED_M_S: f64 = 0.1;
const SHORTEST_MOVE_S: f64 = 0.3;

/// Why a text cannot be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WritingError {
    /// Characters of the text have no skill; every one is listed, in the text's order.
    #[error("no learned skill for {}: teach them first, or name a skill for each", quoted(.0))]
    MissingGlyphs(Vec<char>),
    /// The layout is not one that can be written.
    #[error("layout: {0}")]
    Layout(String),
    /// The text has nothing to write.
    #[error("the text has no character to write (only spaces and line breaks, or nothing)")]
    Empty,
    /// A character's skill cannot be rolled out as asked.
    #[error("character {glyph:?} (position {index} of the text): {reason}")]
    Character {
        /// The character.
        glyph: char,
        /// Its position in the text (characters from 0).
        index: usize,
        /// What went wrong.
        reason: String,
    },
    /// One line alone is more than a trajectory may hold.
    #[error(
        "line {line} alone needs about {samples} samples or {seconds:.0} s, over what one \
         trajectory may hold ({MAX_ROLLOUT_SAMPLES} samples, {MAX_ROLLOUT_DURATION_S} s): \
         break it with a line break, shorten `max_width`, or raise `dt`"
    )]
    LineTooLong {
        /// The line (from 0).
        line: usize,
        /// About how many samples it needs.
        samples: usize,
        /// About how long it takes.
        seconds: f64,
    },
}

fn quoted(glyphs: &[char]) -> String {
    glyphs
        .iter()
        .map(|g| format!("{g:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A text composed for writing: one trajectory per part, and where each character went.
#[derive(Debug, Clone, PartialEq)]
pub struct Composition {
    /// The parts, to be written one after the other; one unless the text had to be cut.
    pub parts: Vec<Trajectory>,
    /// Every written character, in the text's order.
    pub characters: Vec<PlacedCharacter>,
}

/// How fast and how finely to write: the rollouts' duration factor and sample step (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Duration factor (2 writes twice as slowly); 1 by default.
    pub duration: Option<f64>,
    /// Sample step (s); each skill's own by default.
    pub dt: Option<f64>,
}

/// A character's rollout placed in its box, before it is joined to the others.
struct Piece {
    placed: PlacedCharacter,
    t: Vec<f64>,
    p: Vec<Vec<f64>>,
    pen_down: Vec<bool>,
}

/// Where each character of `text` goes: (character, index in the text, line, box lower-left).
fn cells(text: &str, layout: &Layout) -> Vec<(char, usize, usize, [f64; 2])> {
    let step = layout.box_m + layout.spacing;
    let fits = |slot: usize| {
        layout
            .max_width
            .is_none_or(|width| slot as f64 * step + layout.box_m <= width + 1e-12)
    };
    let mut out = Vec::new();
    let (mut line, mut slot) = (0usize, 0usize);
    for (index, glyph) in text.chars().enumerate() {
        if glyph == '\n' {
            line += 1;
            slot = 0;
            continue;
        }
        if slot > 0 && !fits(slot) {
            line += 1;
            slot = 0;
        }
        if glyph.is_whitespace() {
            slot += 1;
            continue;
        }
        let along = slot as f64 * step;
        let across = line as f64 * layout.line_height;
        let [x0, y0] = layout.origin;
        let corner = match layout.direction {
            // Top-left origin: boxes go right, lines go down.
            Direction::Horizontal => [x0 + along, y0 - across - layout.box_m],
            // Top-right origin: boxes go down, columns go left.
            Direction::Vertical => [x0 - across - layout.box_m, y0 - along - layout.box_m],
        };
        out.push((glyph, index, line, corner));
        slot += 1;
    }
    out
}

fn check_layout(layout: &Layout) -> Result<(), WritingError> {
    let bad = |what: String| Err(WritingError::Layout(what));
    if !layout
        .origin
        .iter()
        .all(|x| x.is_finite() && x.abs() <= 1e3)
    {
        return bad("`origin` must be two finite numbers within 1,000 m".into());
    }
    if !(layout.box_m >= 1e-3 && layout.box_m <= 10.0) {
        return bad(format!("`box` {} m must lie in [0.001, 10]", layout.box_m));
    }
    if !(layout.spacing >= 0.0 && layout.spacing <= 10.0) {
        return bad(format!(
            "`spacing` {} m must lie in [0, 10]",
            layout.spacing
        ));
    }
    if !(layout.line_height >= layout.box_m && layout.line_height <= 20.0) {
        return bad(format!(
            "`line_height` {} m must be at least `box` ({} m), so that lines do not overlap, and at most 20",
            layout.line_height, layout.box_m
        ));
    }
    if let Some(width) = layout.max_width
        && !(width >= layout.box_m && width <= 1e3)
    {
        return bad(format!(
            "`max_width` {width} m must be at least `box` ({} m), so that a character fits",
            layout.box_m
        ));
    }
    Ok(())
}

/// The pen-down extent of a trajectory: lower-left and upper-right corners.
fn pen_down_extent(trajectory: &Trajectory) -> Option<([f64; 2], [f64; 2])> {
    let mut low = [f64::INFINITY; 2];
    let mut high = [f64::NEG_INFINITY; 2];
    for (p, down) in trajectory.p.iter().zip(&trajectory.pen_down) {
        if *down && p.len() == 2 {
            for d in 0..2 {
                low[d] = low[d].min(p[d]);
                high[d] = high[d].max(p[d]);
            }
        }
    }
    low[0].is_finite().then_some((low, high))
}

/// `glyph`'s rollout fitted into the box at `corner`.
fn piece(
    skill: &Skill,
    (glyph, index, line, corner): (char, usize, usize, [f64; 2]),
    layout: &Layout,
    timing: Timing,
) -> Result<Piece, WritingError> {
    let fail = |reason: String| WritingError::Character {
        glyph,
        index,
        reason,
    };
    if skill.dims != 2 {
        return Err(fail(format!(
            "its skill `{}` is {}-D; only 2-D skills write on paper",
            skill.name, skill.dims
        )));
    }
    let request = RolloutRequest {
        duration: timing.duration,
        dt: timing.dt,
        ..RolloutRequest::default()
    };
    let own = skill.rollout(&request).map_err(|e| fail(e.to_string()))?;
    let (low, high) = pen_down_extent(&own)
        .ok_or_else(|| fail(format!("its skill `{}` draws nothing", skill.name)))?;
    let side = (high[0] - low[0]).max(high[1] - low[1]);
    // A dot (all of a character in one place) is drawn at its box's centre as it is.
    let scale = if side > 1e-9 {
        layout.box_m * FILL / side
    } else {
        1.0
    };
    let centre = [0.5 * (low[0] + high[0]), 0.5 * (low[1] + high[1])];
    let half = 0.5 * layout.box_m;
    let placed_centre = [corner[0] + half, corner[1] + half];
    let origin = [
        placed_centre[0] - scale * centre[0],
        placed_centre[1] - scale * centre[1],
    ];
    // The rollout placed by its similarity, point by point: what `Skill::rollout` would give
    // with this origin and scale (it applies the same similarity to every sample, and the
    // pen-up moves between strokes are affine-invariant quintics), without rolling the DMPs
    // out a second time.
    if !(1e-3..=1e3).contains(&scale) {
        return Err(fail(format!(
            "fitting it into its box needs a scale of {scale}, outside [0.001, 1000]"
        )));
    }
    let placed_p: Vec<Vec<f64>> = own
        .p
        .iter()
        .map(|p| vec![p[0] * scale + origin[0], p[1] * scale + origin[1]])
        .collect();
    Ok(Piece {
        placed: PlacedCharacter {
            glyph,
            index,
            line,
            part: 0,
            box_min: corner,
            box_max: [corner[0] + layout.box_m, corner[1] + layout.box_m],
            t_start: 0.0,
            t_end: 0.0,
        },
        t: own.t,
        p: placed_p,
        pen_down: own.pen_down,
    })
}

/// The pen-up move's duration from `from` to `to`: at [`PEN_UP_SPEED_M_S`], never shorter
/// than [`SHORTEST_MOVE_S`], stretched with the duration factor.
fn move_duration(from: &[f64], to: &[f64], factor: f64) -> f64 {
    let distance = from
        .iter()
        .zip(to)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    (distance / PEN_UP_SPEED_M_S).max(SHORTEST_MOVE_S) * factor
}

/// Joins `pieces` into one trajectory (their `part` set to `part`), with pen-up moves.
fn join(pieces: &mut [Piece], part: usize, factor: f64, dt: f64) -> Trajectory {
    let mut out = empty_on_paper(String::new());
    let mut clock = 0.0;
    for piece in pieces.iter_mut() {
        if let (Some(first), false) = (piece.p.first(), out.p.is_empty()) {
            let (from, leaving) = end_velocity(&out);
            let arriving: Vec<f64> = match (piece.p.get(1), piece.t.get(1)) {
                (Some(second), Some(&h)) if h > 0.0 => {
                    first.iter().zip(second).map(|(a, b)| (b - a) / h).collect()
                }
                _ => vec![0.0; first.len()],
            };
            let pause = move_duration(&from, first, factor).max(dt);
            pen_up_move(
                &mut out, &from, &leaving, first, &arriving, clock, pause, dt,
            );
            clock += pause;
        }
        piece.placed.part = part;
        piece.placed.t_start = clock;
        let mut last = 0.0;
        for ((t, p), down) in piece.t.iter().zip(&piece.p).zip(&piece.pen_down) {
            out.t.push(clock + t);
            out.p.push(p.clone());
            out.pen_down.push(*down);
            last = *t;
        }
        clock += last;
        piece.placed.t_end = clock;
    }
    out
}

/// About how many samples and seconds `pieces` take once joined.
fn cost(pieces: &[&Piece], factor: f64, dt: f64) -> (usize, f64) {
    let mut samples = 0;
    let mut seconds = 0.0;
    for (k, piece) in pieces.iter().enumerate() {
        samples += piece.t.len();
        seconds += piece.t.last().copied().unwrap_or(0.0);
        if k > 0
            && let (Some(from), Some(to)) = (pieces[k - 1].p.last(), piece.p.first())
        {
            let pause = move_duration(from, to, factor).max(dt);
            samples += (pause / dt).round() as usize;
            seconds += pause;
        }
    }
    (samples, seconds)
}

/// Composes `text` in `layout` from the skills `skill_for` gives per character, written at
/// `timing`. Spaces advance one box, `\n` starts a new line (or column). The result has one
/// part unless the text is more than one trajectory may hold; it is then cut at line ends.
pub fn compose<'a>(
    text: &str,
    layout: &Layout,
    skill_for: impl Fn(char) -> Option<&'a Skill>,
    timing: Timing,
) -> Result<Composition, WritingError> {
    check_layout(layout)?;
    let factor = timing.duration.unwrap_or(1.0);
    if !(0.05..=100.0).contains(&factor) {
        return Err(WritingError::Layout(format!(
            "`duration` factor {factor} must lie in [0.05, 100]"
        )));
    }
    let placed = cells(text, layout);
    if placed.is_empty() {
        return Err(WritingError::Empty);
    }
    let mut missing: Vec<char> = Vec::new();
    for (glyph, ..) in &placed {
        if skill_for(*glyph).is_none() && !missing.contains(glyph) {
            missing.push(*glyph);
        }
    }
    if !missing.is_empty() {
        return Err(WritingError::MissingGlyphs(missing));
    }
    let mut pieces = Vec::with_capacity(placed.len());
    let mut dt_used = f64::INFINITY;
    for cell in placed {
        let skill = skill_for(cell.0).ok_or(WritingError::MissingGlyphs(vec![cell.0]))?;
        dt_used = dt_used.min(timing.dt.unwrap_or(skill.config.rollout_dt));
        pieces.push(piece(skill, cell, layout, timing)?);
    }
    // Lines, then parts: as many whole lines as one trajectory holds.
    let mut lines: Vec<Vec<Piece>> = Vec::new();
    for piece in pieces {
        match lines.last_mut() {
            Some(line) if line[0].placed.line == piece.placed.line => line.push(piece),
            _ => lines.push(vec![piece]),
        }
    }
    let fits = |samples: usize, seconds: f64| {
        samples + 2 <= MAX_ROLLOUT_SAMPLES && seconds <= MAX_ROLLOUT_DURATION_S
    };
    let mut groups: Vec<Vec<Piece>> = Vec::new();
    for line in lines {
        let (samples, seconds) = cost(&line.iter().collect::<Vec<_>>(), factor, dt_used);
        if !fits(samples, seconds) {
            return Err(WritingError::LineTooLong {
                line: line[0].placed.line,
                samples,
                seconds,
            });
        }
        let joined_fits = groups.last().is_some_and(|group| {
            let mut both: Vec<&Piece> = group.iter().collect();
            both.extend(line.iter());
            let (s, secs) = cost(&both, factor, dt_used);
            fits(s, secs)
        });
        if joined_fits && let Some(group) = groups.last_mut() {
            group.extend(line);
        } else {
            groups.push(line);
        }
    }
    let mut parts = Vec::with_capacity(groups.len());
    let mut characters = Vec::new();
    for (part, mut group) in groups.into_iter().enumerate() {
        parts.push(join(&mut group, part, factor, dt_used));
        characters.extend(group.into_iter().map(|p| p.placed));
    }
    Ok(Composition { parts, characters })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn learned(file: &str) -> Skill {
        let path = format!("{}/../data/{file}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(path).expect("a shipped set");
        let set = crate::DemoSet::from_json(&text).expect("a valid set");
        crate::learn(&set, &Default::default()).expect("it learns")
    }

    fn three() -> Vec<(char, Skill)> {
        vec![
            ('永', learned("u6c38_n3.json")),
            ('口', learned("u53e3_n3.json")),
            ('人', learned("u4eba_n3.json")),
        ]
    }

    fn lookup<'a>(skills: &'a [(char, Skill)]) -> impl Fn(char) -> Option<&'a Skill> {
        move |glyph| skills.iter().find(|(g, _)| *g == glyph).map(|(_, s)| s)
    }

    /// `text` composed from `skills` on the default layout and timing.
    fn compose_default(text: &str, skills: &[(char, Skill)]) -> Result<Composition, WritingError> {
        compose(text, &Layout::default(), lookup(skills), Timing::default())
    }

    fn boxes_overlap(a: &PlacedCharacter, b: &PlacedCharacter) -> bool {
        a.box_min[0] < b.box_max[0]
            && b.box_min[0] < a.box_max[0]
            && a.box_min[1] < b.box_max[1]
            && b.box_min[1] < a.box_max[1]
    }

    /// Every pen-down sample of each character inside its own box, the boxes apart, the pen
    /// up between characters, time increasing, and no jump between samples.
    fn check(composition: &Composition, dt: f64) {
        for (i, a) in composition.characters.iter().enumerate() {
            for b in &composition.characters[i + 1..] {
                assert!(!boxes_overlap(a, b), "{a:?} and {b:?} overlap");
            }
        }
        for (part, trajectory) in composition.parts.iter().enumerate() {
            assert!(trajectory.t.len() <= MAX_ROLLOUT_SAMPLES);
            assert!(
                trajectory.t.windows(2).all(|w| w[1] > w[0]),
                "time goes back"
            );
            let mut steps = trajectory.p.windows(2);
            assert!(
                steps.all(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) < 0.5 * dt),
                "a jump of more than 0.5 m/s x dt"
            );
            let here: Vec<&PlacedCharacter> = composition
                .characters
                .iter()
                .filter(|c| c.part == part)
                .collect();
            for ((t, p), down) in trajectory
                .t
                .iter()
                .zip(&trajectory.p)
                .zip(&trajectory.pen_down)
            {
                let writing = here
                    .iter()
                    .find(|c| *t >= c.t_start - 1e-9 && *t <= c.t_end + 1e-9);
                match (writing, down) {
                    (Some(c), true) => assert!(
                        p[0] >= c.box_min[0]
                            && p[0] <= c.box_max[0]
                            && p[1] >= c.box_min[1]
                            && p[1] <= c.box_max[1],
                        "{:?}'s pen at {p:?} is outside its box {:?}..{:?}",
                        c.glyph,
                        c.box_min,
                        c.box_max
                    ),
                    (None, true) => panic!("the pen is down at {t} s between characters"),
                    _ => {}
                }
            }
        }
    }

    #[test]
    fn three_characters_in_a_line_each_in_its_own_box() {
        let skills = three();
        let layout = Layout {
            origin: [0.02, 0.2],
            ..Layout::default()
        };
        let written = compose("永口人", &layout, lookup(&skills), Timing::default()).unwrap();
        assert_eq!(written.parts.len(), 1);
        assert_eq!(written.characters.len(), 3);
        let xs: Vec<f64> = written.characters.iter().map(|c| c.box_min[0]).collect();
        assert!((xs[1] - xs[0] - 0.035).abs() < 1e-12 && (xs[2] - xs[1] - 0.035).abs() < 1e-12);
        assert!(
            written
                .characters
                .iter()
                .all(|c| (c.box_max[1] - 0.2).abs() < 1e-12)
        );
        check(&written, 0.01);
        // Same size whatever the size taught: each character's larger side fills the box less
        // its margin.
        let trajectory = &written.parts[0];
        for c in &written.characters {
            let inside: Vec<&Vec<f64>> = trajectory
                .t
                .iter()
                .zip(&trajectory.p)
                .zip(&trajectory.pen_down)
                .filter(|((t, _), down)| **down && **t >= c.t_start && **t <= c.t_end)
                .map(|((_, p), _)| p)
                .collect();
            let side = |d: usize| {
                let low = inside.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min);
                let high = inside
                    .iter()
                    .map(|p| p[d])
                    .fold(f64::NEG_INFINITY, f64::max);
                high - low
            };
            let larger = side(0).max(side(1));
            assert!(
                (larger - FILL * 0.03).abs() < 1e-9,
                "{:?}: {larger}",
                c.glyph
            );
        }
    }

    #[test]
    fn placing_a_rollout_point_by_point_is_rolling_it_out_placed() {
        let skills = three();
        for (_, skill) in &skills {
            let own = skill.rollout(&RolloutRequest::default()).unwrap();
            let placed = skill
                .rollout(&RolloutRequest {
                    origin: Some(vec![0.1, -0.2]),
                    scale: Some(0.37),
                    ..RolloutRequest::default()
                })
                .unwrap();
            assert_eq!(placed.t, own.t);
            assert_eq!(placed.pen_down, own.pen_down);
            for (a, b) in own.p.iter().zip(&placed.p) {
                let by_hand = [a[0] * 0.37 + 0.1, a[1] * 0.37 - 0.2];
                assert!((by_hand[0] - b[0]).abs() < 1e-12 && (by_hand[1] - b[1]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn velocity_is_continuous_across_every_join_between_characters() {
        let skills = three();
        let written = compose_default("永口人", &skills).unwrap();
        let part = &written.parts[0];
        let velocity = |i: usize| -> [f64; 2] {
            let h = part.t[i + 1] - part.t[i];
            [
                (part.p[i + 1][0] - part.p[i][0]) / h,
                (part.p[i + 1][1] - part.p[i][1]) / h,
            ]
        };
        // The change of velocity from sample i to i + 1, m/s.
        let jump = |i: usize| {
            let (a, b) = (velocity(i), velocity(i + 1));
            (b[0] - a[0]).hypot(b[1] - a[1])
        };
        // A join: sample i + 1 is a character's first or last, where a pen-up move meets it.
        let near_join = |i: usize| {
            written.characters.iter().any(|c| {
                [c.t_start, c.t_end]
                    .iter()
                    .any(|t| (part.t[i + 1] - t).abs() <= 1e-9)
            })
        };
        let within = |i: usize| {
            written
                .characters
                .iter()
                .any(|c| part.t[i] > c.t_start && part.t[i + 2] < c.t_end)
        };
        let (mut at_joins, mut inside) = (0.0f64, 0.0f64);
        for i in 0..part.t.len() - 2 {
            if near_join(i) {
                at_joins = at_joins.max(jump(i));
            } else if within(i) {
                inside = inside.max(jump(i));
            }
        }
        assert!(at_joins > 0.0 && inside > 0.0);
        assert!(
            at_joins <= inside,
            "velocity jumps {at_joins} m/s at a join, at most {inside} m/s inside the strokes"
        );
    }

    #[test]
    fn vertical_text_runs_down_columns_from_right_to_left() {
        let skills = three();
        let layout = Layout {
            origin: [0.3, 0.2],
            direction: Direction::Vertical,
            max_width: Some(0.07),
            ..Layout::default()
        };
        let written = compose("永口人", &layout, lookup(&skills), Timing::default()).unwrap();
        let c = &written.characters;
        // Two fit in a column of 7 cm; the third starts the next column, to the left.
        assert_eq!((c[0].line, c[1].line, c[2].line), (0, 0, 1));
        assert!((c[0].box_max[0] - 0.3).abs() < 1e-12 && (c[1].box_max[0] - 0.3).abs() < 1e-12);
        assert!(
            c[1].box_max[1] < c[0].box_min[1],
            "the second is below the first"
        );
        assert!((c[2].box_max[0] - (0.3 - 0.04)).abs() < 1e-12);
        assert!((c[2].box_max[1] - 0.2).abs() < 1e-12);
        check(&written, 0.01);
    }

    #[test]
    fn a_line_wraps_at_max_width_and_spaces_and_breaks_move_the_pen_on() {
        let skills = three();
        let layout = Layout {
            max_width: Some(0.1),
            ..Layout::default()
        };
        let written = compose("永 口人\n人", &layout, lookup(&skills), Timing::default()).unwrap();
        let lines: Vec<(char, usize)> = written
            .characters
            .iter()
            .map(|c| (c.glyph, c.line))
            .collect();
        // 永, a space, 口 fill the 10 cm line; 人 wraps; the break starts a third line.
        assert_eq!(lines, vec![('永', 0), ('口', 0), ('人', 1), ('人', 2)]);
        assert!((written.characters[1].box_min[0] - 0.07).abs() < 1e-12);
        check(&written, 0.01);
    }

    #[test]
    fn every_missing_glyph_is_named_and_nothing_is_composed() {
        let skills = three();
        let error = compose_default("永x口y人x", &skills).unwrap_err();
        assert_eq!(error, WritingError::MissingGlyphs(vec!['x', 'y']));
        assert!(error.to_string().contains("'x', 'y'"), "{error}");
        assert_eq!(
            compose(
                " \n ",
                &Layout::default(),
                lookup(&skills),
                Timing::default()
            ),
            Err(WritingError::Empty)
        );
        let overlapping = Layout {
            line_height: 0.01,
            ..Layout::default()
        };
        let error = compose("永", &overlapping, lookup(&skills), Timing::default()).unwrap_err();
        assert!(error.to_string().contains("line_height"), "{error}");
    }

    #[test]
    fn a_long_text_is_cut_at_line_ends_into_parts_that_each_fit() {
        let skills = three();
        let fine = Timing {
            duration: None,
            dt: Some(0.001),
        };
        // As many lines of 永口 as take more than one trajectory, and one more.
        let one = compose("永口", &Layout::default(), lookup(&skills), fine).unwrap();
        let per_line = one.parts[0].t.len();
        let lines = MAX_ROLLOUT_SAMPLES / per_line + 2;
        let text = vec!["永口"; lines].join("\n");
        let written = compose(&text, &Layout::default(), lookup(&skills), fine).unwrap();
        assert!(written.parts.len() >= 2, "{} parts", written.parts.len());
        for line in 0..lines {
            let parts: Vec<usize> = written
                .characters
                .iter()
                .filter(|c| c.line == line)
                .map(|c| c.part)
                .collect();
            assert_eq!(parts.len(), 2, "line {line}");
            assert!(parts[0] == parts[1], "line {line} is split: {parts:?}");
        }
        // Parts follow the text: a later line is never in an earlier part.
        let order: Vec<usize> = written.characters.iter().map(|c| c.part).collect();
        assert!(order.windows(2).all(|w| w[0] <= w[1]), "{order:?}");
        check(&written, 0.001);
        // The same characters on one line are more than any trajectory holds: refused.
        let long_line = "永口".repeat(lines);
        let one_line = compose(&long_line, &Layout::default(), lookup(&skills), fine);
        assert!(
            matches!(one_line, Err(WritingError::LineTooLong { line: 0, .. })),
            "{one_line:?}"
        );
    }
}
