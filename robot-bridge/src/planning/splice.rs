//! Replacing the rest of a running plan while the arm follows it (issue 42): the pen targets
//! the plan keeps in the paper's coordinates are placed on a moved sheet and solved again,
//! warm-started from the old plan's postures, then the old commands are blended into the
//! new ones with a minimum-jerk weight, so that position, velocity and acceleration stay
//! continuous. The whole new rest is checked, with the same limits as a whole plan, before
//! anything is switched; a refusal leaves the old plan as it was.
//!
//! Pure: no clock but the one that times the work for the report, no network.

use std::time::Instant;

use crate::error::Rejection;
use crate::geometry::model::Chain;
use crate::geometry::plane::PlaneFrame;
use crate::planning::plan::{JointPlan, PlanSettings, min_jerk, path_solver};
use crate::planning::trajectory::Trajectory;

pub use quill_wire::SpliceReport;

/// The shortest and longest blends, s: short enough that the pen is soon on the moved path,
/// long enough that the joints' acceleration limits hold for moves of a few centimetres.
pub const MIN_BLEND_S: f64 = 0.1;
/// See [`MIN_BLEND_S`].
pub const MAX_BLEND_S: f64 = 1.0;

/// The blends tried, shortest first, s: none first, for a continuation (it starts where the
/// arm is, at its velocity); a moved sheet starts from [`MIN_BLEND_S`] (`BLENDS_S[1..]`).
const BLENDS_S: [f64; 9] = [
    0.0,
    MIN_BLEND_S,
    0.15,
    0.2,
    0.25,
    0.3,
    0.45,
    0.7,
    MAX_BLEND_S,
];

/// The old commands carried into the new ones over `steps` commands with a minimum-jerk
/// weight (0 at the switch, 1 from `steps` on): position, velocity and acceleration are
/// continuous at both ends.
fn blend(old: &[Vec<f64>], new: &[Vec<f64>], steps: usize) -> Vec<Vec<f64>> {
    new.iter()
        .enumerate()
        .map(|(i, b)| match old.get(i) {
            Some(a) if i < steps => {
                let s = min_jerk(i as f64 / steps as f64);
                a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
            }
            _ => b.clone(),
        })
        .collect()
}

/// A checked replacement of a plan's commands from `from` on.
#[derive(Debug, Clone, PartialEq)]
pub struct Splice {
    /// The first command replaced.
    pub from: usize,
    /// The commands from `from` to the plan's new end (the blend first).
    pub positions: Vec<Vec<f64>>,
    /// Pen on the paper at each of them.
    pub pen_down: Vec<bool>,
    /// Their pen targets in the paper's coordinates (what a later splice places again).
    pub paper: Vec<[f64; 3]>,
    /// The trajectory time each reads, s (where a later continuation switches in).
    pub trajectory_t: Vec<f64>,
    /// What the checks found, the pace of the new commands (`pace`) among them.
    pub report: SpliceReport,
}

impl Splice {
    /// The splice of `positions` from command `from` on (period `dt`), with the pen states
    /// and targets of `rest`: `report` completed with what every splice reports (the switch,
    /// the commands, the checks' figures, the time since the request was `received`).
    fn checked(
        from: usize,
        dt: f64,
        positions: Vec<Vec<f64>>,
        rest: Rest,
        figures: &Figures,
        report: SpliceReport,
        received: Instant,
    ) -> Splice {
        Splice {
            from,
            report: SpliceReport {
                from_s: from as f64 * dt,
                commands: positions.len(),
                checked_ms: received.elapsed().as_secs_f64() * 1e3,
                min_limit_distance_rad: figures.min_limit_distance_rad,
                peak_velocity_fraction: figures.peak_velocity_fraction,
                peak_acceleration_fraction: figures.peak_acceleration_fraction,
                ..report
            },
            positions,
            pen_down: rest.pen_down,
            paper: rest.paper,
            trajectory_t: rest.trajectory_t,
        }
    }
}

impl JointPlan {
    /// Switches to `splice` from its first command on: the commands, pen states, pen
    /// targets, trajectory times and pace of the rest replaced, and the plan's slow-down
    /// (`report.slowdown`) multiplied by the splice's `stretch`, so that the next splice
    /// starts from the slow-down the rest really has (and splices one after another cannot
    /// slow the plan beyond `max_slowdown`). Refused (and nothing changed) when they
    /// disagree in length.
    pub fn splice_in(&mut self, splice: Splice) -> Result<(), Rejection> {
        let kept_paper = splice.from.checked_sub(self.path_start);
        if splice.positions.len() != splice.pen_down.len()
            || kept_paper.is_some_and(|_| {
                splice.paper.len() != splice.positions.len()
                    || splice.trajectory_t.len() != splice.positions.len()
            })
        {
            return Err(Rejection::Adjust(
                "the new rest's commands, pen states and targets disagree".into(),
            ));
        }
        self.positions.truncate(splice.from);
        self.positions.extend(splice.positions);
        self.pen_down.truncate(splice.from);
        self.pen_down.extend(splice.pen_down);
        self.pace = splice.report.pace;
        if splice.report.stretch.is_finite() && splice.report.stretch > 0.0 {
            self.report.slowdown *= splice.report.stretch;
        }
        if let Some(kept) = kept_paper {
            self.paper.truncate(kept);
            self.paper.extend(splice.paper);
            self.trajectory_t.truncate(kept);
            self.trajectory_t.extend(splice.trajectory_t);
        }
        Ok(())
    }
}

/// The rest of `plan` from command `from` on, with its pen targets placed on `plane`: IK of
/// every target (on both cores, each half warm-started from the old plan's posture), a blend
/// as short as the acceleration limits allow, and the checks of the result. Where the path
/// on the moved sheet needs more acceleration than the limit, the rest is slowed down (its
/// path unchanged) by as little as keeps it within, up to the plan's `max_slowdown`.
/// `received` is when the request arrived, for the report's `checked_ms`.
pub fn splice_plane(
    chain: &Chain,
    plan: &JointPlan,
    from: usize,
    plane: &PlaneFrame,
    settings: &PlanSettings,
    received: Instant,
) -> Result<Splice, Rejection> {
    check_switch(plan, from)?;
    let placed = Replacement {
        cause: "plane",
        blends: &BLENDS_S[1..],
        retarget: &|_: &mut Rest| {},
    };
    replace_rest(chain, plan, from, plane, settings, received, &placed)
}

/// The rest of `plan` replaced by `continuation`, a trajectory that continues the one the
/// plan was made from (its `continues`, a DMP rolled on from its state at a time): from the
/// first command that reads the old trajectory at or after the continuation's first time,
/// and not before command `earliest`, every command reads the continuation at the time it
/// read the old one, on `plane` (where the sheet lies now), at the pen heights it had (a
/// continuation keeps the clock, so the pen lifts and lands when it did). The continuation
/// starts where the old trajectory is, with its velocity, so no blend is needed; one is
/// only taken where the checks ask for it, and the rest slowed down as on a moved sheet.
pub fn splice_continuation(
    chain: &Chain,
    plan: &JointPlan,
    earliest: usize,
    continuation: &Trajectory,
    plane: &PlaneFrame,
    settings: &PlanSettings,
    received: Instant,
) -> Result<Splice, Rejection> {
    let (Some(&t_switch), Some(&t_end)) = (continuation.t.first(), continuation.t.last()) else {
        return Err(Rejection::Adjust("the continuation has no sample".into()));
    };
    let on_path = plan
        .trajectory_t
        .iter()
        .position(|&t| t >= t_switch - 1e-9)
        .map(|i| i + plan.path_start);
    let from = match on_path {
        Some(from) if from >= earliest => from,
        Some(_) => {
            let now =
                plan.trajectory_t[(earliest - plan.path_start).min(plan.trajectory_t.len() - 1)];
            return Err(Rejection::Adjust(format!(
                "the continuation switches at t = {t_switch:.3} s on the rollout's clock, but the \
                 arm can switch no sooner than t = {now:.3} s: continue from a later t"
            )));
        }
        None => {
            return Err(Rejection::Adjust(format!(
                "the continuation switches at t = {t_switch:.3} s, after the running plan's end"
            )));
        }
    };
    check_switch(plan, from)?;
    if t_end + 1e-9 < plan.trajectory_t[plan.trajectory_t.len() - 1] {
        return Err(Rejection::Adjust(format!(
            "the continuation ends at t = {t_end:.3} s, before the rollout it continues \
             ({:.3} s): a continuation keeps the clock",
            plan.trajectory_t[plan.trajectory_t.len() - 1]
        )));
    }
    let place = |rest: &mut Rest| {
        for (target, &t) in rest.paper.iter_mut().zip(&rest.trajectory_t) {
            let xy = continuation.xy_at(t);
            target[0] = xy[0];
            target[1] = xy[1];
        }
    };
    let continued = Replacement {
        cause: "continue",
        blends: &BLENDS_S,
        retarget: &place,
    };
    replace_rest(chain, plan, from, plane, settings, received, &continued)
}

/// What replaces the rest of a plan: what caused it (the report's `cause`), the blends to
/// try (shortest first, s), and how the old rest's pen targets change (before they are
/// placed on the sheet).
struct Replacement<'a> {
    cause: &'a str,
    blends: &'a [f64],
    retarget: &'a dyn Fn(&mut Rest),
}

/// The rest of `plan` from `from` on, its targets changed by `replacement` and placed on
/// `plane`, solved, blended in and checked; slowed down where the acceleration limit asks.
fn replace_rest(
    chain: &Chain,
    plan: &JointPlan,
    from: usize,
    plane: &PlaneFrame,
    settings: &PlanSettings,
    received: Instant,
    replacement: &Replacement,
) -> Result<Splice, Rejection> {
    let dt = plan.period_s;
    let (before, allowed_acceleration) = at_the_switch(plan, from, settings);
    let most_stretch = (settings.max_slowdown / plan.report.slowdown.max(1.0)).max(1.0);
    let mut stretch: f64 = 1.0;
    let mut ik_ms = 0.0;
    loop {
        let mut rest = Rest::of(plan, &stretched_clock(plan, from, stretch));
        (replacement.retarget)(&mut rest);
        let started = Instant::now();
        let solved = solve_rest(chain, plan, &rest, plane, settings)?;
        ik_ms += started.elapsed().as_secs_f64() * 1e3;
        let slowdown = plan.report.slowdown * stretch;
        let blended = shortest_blend(
            chain,
            &before,
            (&plan.positions[from..], &solved.positions),
            (from, dt),
            settings,
            (slowdown, allowed_acceleration),
            replacement.blends,
        );
        match blended {
            Ok((blend_steps, positions, figures)) => {
                let report = SpliceReport {
                    cause: replacement.cause.into(),
                    blend_s: blend_steps as f64 * dt,
                    stretch,
                    pace: plan.pace / stretch,
                    ik_ms,
                    max_ik_error_m: solved.max_ik_error_m,
                    ..SpliceReport::default()
                };
                return Ok(Splice::checked(
                    from, dt, positions, rest, &figures, report, received,
                ));
            }
            // Accelerations scale with the square of the time: slow the rest by the root
            // of the excess (and a little more), within what the plan may still be slowed.
            Err(Rejection::TooFast {
                acceleration_fraction,
                ..
            }) if acceleration_fraction > allowed_acceleration && stretch < most_stretch => {
                let more = (acceleration_fraction / allowed_acceleration).sqrt() * 1.03;
                stretch = (stretch * more).min(most_stretch);
            }
            Err(rejection) => return Err(rejection),
        }
    }
}

/// The slowest and fastest speed factors a running plan takes (the contract's).
pub use quill_wire::adjust::SPEED_RANGE;

/// How long a speed change takes to settle, s: the plan's clock speeds up (or slows down)
/// along a minimum-jerk ramp, so that velocity and acceleration stay continuous.
pub const SPEED_RAMP_S: f64 = 0.3;

/// The rest of `plan` from command `from` on at `speed` times its planned pace (2 = twice as
/// fast as planned, whatever pace it runs at now), reached along a [`SPEED_RAMP_S`] ramp. The commands are the old ones re-timed (read
/// between commands where the new clock falls between them), so the pen's path in space is
/// the plan's own. Where the limits do not allow `speed`, the fastest speed they allow is
/// taken instead (a slow-down is always allowed); the report's `pace` is the speed applied,
/// its `stretch` the factor by which the rest's time changed.
pub fn retime(
    chain: &Chain,
    plan: &JointPlan,
    from: usize,
    speed: f64,
    settings: &PlanSettings,
    received: Instant,
) -> Result<Splice, Rejection> {
    if !(speed.is_finite() && SPEED_RANGE.contains(&speed)) {
        return Err(Rejection::Adjust(format!(
            "speed {speed} is outside {}–{}",
            SPEED_RANGE.start(),
            SPEED_RANGE.end()
        )));
    }
    check_switch(plan, from)?;
    let dt = plan.period_s;
    let (before, allowed_acceleration) = at_the_switch(plan, from, settings);
    // The factor on the pace it runs at now.
    let mut applied = speed / plan.pace;
    for _ in 0..4 {
        let clock = ramped_clock(plan, from, applied);
        let (positions, rest) = (commands_along(plan, &clock), Rest::of(plan, &clock));
        let slowdown = plan.report.slowdown / applied;
        match check_rest(
            chain,
            &before,
            &positions,
            from,
            dt,
            settings,
            (slowdown, allowed_acceleration),
        ) {
            Ok(figures) => {
                let report = SpliceReport {
                    cause: "speed".into(),
                    blend_s: SPEED_RAMP_S,
                    stretch: 1.0 / applied,
                    pace: plan.pace * applied,
                    ..SpliceReport::default()
                };
                return Ok(Splice::checked(
                    from, dt, positions, rest, &figures, report, received,
                ));
            }
            // Velocities scale with the speed and accelerations with its square: the cap is
            // the speed at which the worst of them just fits (a little under).
            Err(Rejection::TooFast {
                velocity_fraction,
                acceleration_fraction,
                ..
            }) if applied > 1.0 => {
                let over = velocity_fraction
                    .max((acceleration_fraction / allowed_acceleration).sqrt())
                    .max(1.0);
                applied = (applied / over * 0.97).max(1.0);
            }
            Err(rejection) => return Err(rejection),
        }
    }
    Err(Rejection::Adjust(format!(
        "no speed up to {speed} keeps the joints within their limits"
    )))
}

/// The plan's commands read along `clock`, each interpolated between the two old commands
/// its index falls between.
fn commands_along(plan: &JointPlan, clock: &[f64]) -> Vec<Vec<f64>> {
    clock
        .iter()
        .map(|&at| {
            let (a, b, u) = between(plan, at);
            let (qa, qb) = (&plan.positions[a], &plan.positions[b]);
            qa.iter().zip(qb).map(|(x, y)| x + (y - x) * u).collect()
        })
        .collect()
}

/// Whether the rest of `plan` can be replaced from command `from` on: the switch on the pen's
/// path (not in the move to the paper, not past the end), with the plan's pen targets kept.
fn check_switch(plan: &JointPlan, from: usize) -> Result<(), Rejection> {
    let end = plan.positions.len();
    if from < plan.path_start {
        return Err(Rejection::Adjust(
            "the arm is still moving to the paper; a change is taken from the next trajectory on"
                .into(),
        ));
    }
    if from >= end {
        return Err(Rejection::Adjust(
            "the plan ends before the switch could happen".into(),
        ));
    }
    if plan.paper.len() != end - plan.path_start
        || plan.trajectory_t.len() != end - plan.path_start
        || plan.pen_down.len() != end
    {
        return Err(Rejection::Adjust(
            "the running plan keeps no pen targets to place again".into(),
        ));
    }
    Ok(())
}

/// What the checks of a new rest from `from` on start from: the last old commands kept (the
/// velocity into the switch counts), and the acceleration the new rest may reach. Measured on
/// the commands, the plan's own acceleration can read above the limit where the slow-down
/// resampled it (a kink between path steps); the new rest may reach what the accepted plan
/// reaches there, by the same measure, and no more.
fn at_the_switch<'a>(
    plan: &'a JointPlan,
    from: usize,
    settings: &PlanSettings,
) -> (Vec<&'a [f64]>, f64) {
    let before: Vec<&[f64]> = plan.positions[from.saturating_sub(2)..from]
        .iter()
        .map(Vec::as_slice)
        .collect();
    let old_rows: Vec<&[f64]> = before
        .iter()
        .copied()
        .chain(plan.positions[from..].iter().map(Vec::as_slice))
        .collect();
    let allowed = peak_acceleration(
        &old_rows,
        before.len(),
        plan.period_s,
        settings,
        plan.report.slowdown,
    )
    .max(1.0);
    (before, allowed)
}

/// The shortest of `blends` (s) of `old` into `new` whose commands pass every check: the
/// blend's own acceleration falls with the square of its length. `at` is the first command's
/// index and the period; `pace` the slow-down of the new commands and the acceleration
/// allowed.
fn shortest_blend(
    chain: &Chain,
    before: &[&[f64]],
    (old, new): (&[Vec<f64>], &[Vec<f64>]),
    (from, dt): (usize, f64),
    settings: &PlanSettings,
    (slowdown, allowed_acceleration): (f64, f64),
    blends: &[f64],
) -> Result<(usize, Vec<Vec<f64>>, Figures), Rejection> {
    let mut last = None;
    let longest = blends.last().copied().unwrap_or(MAX_BLEND_S);
    for &blend_s in blends {
        let blend_steps = ((blend_s / dt).round() as usize).min(old.len().min(new.len()));
        let positions = blend(old, new, blend_steps);
        let checked = check_rest(
            chain,
            before,
            &positions,
            from,
            dt,
            settings,
            (slowdown, allowed_acceleration),
        );
        match checked {
            Ok(figures) => return Ok((blend_steps, positions, figures)),
            // Only the acceleration depends on the blend; anything else stays refused.
            Err(Rejection::TooFast { .. }) if blend_s < longest => {}
            Err(rejection) => last = Some(rejection),
        }
        if last.is_some() {
            break;
        }
    }
    Err(last.unwrap_or_else(|| {
        Rejection::Adjust("no blend keeps the joints within their limits".into())
    }))
}

/// The pen targets of a plan's rest along a new clock (the old command index, fractional,
/// that each new command reads): the paper point and pen state of each, and the old command
/// whose posture seeds its IK.
struct Rest {
    paper: Vec<[f64; 3]>,
    pen_down: Vec<bool>,
    trajectory_t: Vec<f64>,
    seeds: Vec<usize>,
}

impl Rest {
    fn of(plan: &JointPlan, clock: &[f64]) -> Rest {
        let mut rest = Rest {
            paper: Vec::with_capacity(clock.len()),
            pen_down: Vec::with_capacity(clock.len()),
            trajectory_t: Vec::with_capacity(clock.len()),
            seeds: Vec::with_capacity(clock.len()),
        };
        for &at in clock {
            let (a, b, u) = between(plan, at);
            let (pa, pb) = (
                plan.paper[a - plan.path_start],
                plan.paper[b - plan.path_start],
            );
            rest.paper
                .push(std::array::from_fn(|k| pa[k] + (pb[k] - pa[k]) * u));
            rest.pen_down
                .push(plan.pen_down[a] && (u == 0.0 || plan.pen_down[b]));
            let (ta, tb) = (
                plan.trajectory_t[a - plan.path_start],
                plan.trajectory_t[b - plan.path_start],
            );
            rest.trajectory_t.push(ta + (tb - ta) * u);
            rest.seeds.push(a);
        }
        rest
    }
}

/// The two commands of `plan` that the fractional command index `at` falls between, and how
/// far along from the first.
fn between(plan: &JointPlan, at: f64) -> (usize, usize, f64) {
    let last = plan.positions.len() - 1;
    let a = (at.floor() as usize).min(last);
    (a, (a + 1).min(last), at - a as f64)
}

/// The old command each new one reads when the rest from `from` takes `stretch` times its
/// time.
fn stretched_clock(plan: &JointPlan, from: usize, stretch: f64) -> Vec<f64> {
    let last = plan.positions.len() - 1;
    let count = ((last - from) as f64 * stretch).ceil() as usize + 1;
    (0..count)
        .map(|i| (from as f64 + i as f64 / stretch).min(last as f64))
        .collect()
}

/// The old command each new one reads when the rest from `from` goes from the planned pace
/// to `speed` times it along a [`SPEED_RAMP_S`] minimum-jerk ramp.
fn ramped_clock(plan: &JointPlan, from: usize, speed: f64) -> Vec<f64> {
    let last = plan.positions.len() - 1;
    let ramp_steps = (SPEED_RAMP_S / plan.period_s).round().max(1.0);
    let mut clock = vec![from as f64];
    let mut at = from as f64;
    let mut i = 0.0;
    while (at.floor() as usize).min(last) != last {
        let rate = 1.0 + (speed - 1.0) * min_jerk(i / ramp_steps);
        at = (at + rate).min(last as f64);
        clock.push(at);
        i += 1.0;
    }
    clock
}

struct Solved {
    positions: Vec<Vec<f64>>,
    max_ik_error_m: f64,
}

/// IK of the `rest`'s targets placed on `plane`: split in two, each half on its own thread,
/// each point seeded by the one before (the first of each half by the old plan's posture
/// there, a few millimetres from the answer).
fn solve_rest(
    chain: &Chain,
    plan: &JointPlan,
    rest: &Rest,
    plane: &PlaneFrame,
    settings: &PlanSettings,
) -> Result<Solved, Rejection> {
    let count = rest.paper.len();
    let halves = [(0, count / 2), (count / 2, count)];
    let results: Vec<Result<Solved, Rejection>> = std::thread::scope(|scope| {
        let handles: Vec<_> = halves
            .iter()
            .filter(|(a, b)| a < b)
            .map(|&(a, b)| {
                scope.spawn(move || solve_span(chain, plan, rest, a..b, plane, settings))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(Rejection::Adjust("the IK of the new rest failed".into()))
                })
            })
            .collect()
    });
    let mut positions = Vec::with_capacity(count);
    let mut max_ik_error_m: f64 = 0.0;
    for result in results {
        let solved = result?;
        max_ik_error_m = max_ik_error_m.max(solved.max_ik_error_m);
        positions.extend(solved.positions);
    }
    Ok(Solved {
        positions,
        max_ik_error_m,
    })
}

fn solve_span(
    chain: &Chain,
    plan: &JointPlan,
    rest: &Rest,
    span: std::ops::Range<usize>,
    plane: &PlaneFrame,
    settings: &PlanSettings,
) -> Result<Solved, Rejection> {
    let mut solver = path_solver(chain, settings)?;
    let mut seed = plan.positions[rest.seeds[span.start]].clone();
    let mut positions = Vec::with_capacity(span.len());
    let mut max_ik_error_m: f64 = 0.0;
    let mut unreachable = 0;
    let mut first: Option<(usize, [f64; 3], String)> = None;
    let points = span.len();
    for i in span {
        let target = rest.paper[i];
        let pose = plane.pen_pose([target[0], target[1]], target[2]);
        match solver.solve(&pose, &seed) {
            Ok(solution) => {
                max_ik_error_m = max_ik_error_m.max(solution.position_error_m);
                seed.clone_from(&solution.q);
                positions.push(solution.q);
            }
            Err(error) => {
                unreachable += 1;
                first.get_or_insert((rest.seeds[i], target, error.to_string()));
                positions.push(seed.clone());
            }
        }
    }
    if let Some((index, point, detail)) = first {
        return Err(Rejection::Unreachable {
            count: unreachable,
            points,
            first_index: index,
            first_point_m: point,
            detail,
        });
    }
    Ok(Solved {
        positions,
        max_ik_error_m,
    })
}

/// The peak joint acceleration of the commands `rows` from `offset` on, as a fraction of the
/// limit: second differences over as many commands as the plan's slow-down stretched each
/// path step over, as the planner measures it on the path itself.
fn peak_acceleration(
    rows: &[&[f64]],
    offset: usize,
    dt: f64,
    settings: &PlanSettings,
    slowdown: f64,
) -> f64 {
    let span = (slowdown.ceil() as usize).max(1);
    let h = span as f64 * dt;
    let mut peak: f64 = 0.0;
    for i in span.max(offset)..rows.len().saturating_sub(span) {
        for j in 0..rows[i].len() {
            let a = (rows[i + span][j] - 2.0 * rows[i][j] + rows[i - span][j]) / (h * h);
            peak = peak.max(a.abs() / settings.acceleration_limit_rad_s2);
        }
    }
    peak
}

struct Figures {
    min_limit_distance_rad: f64,
    peak_velocity_fraction: f64,
    peak_acceleration_fraction: f64,
}

/// The checks of a new rest `positions` (command `from` on), after the old commands
/// `before` it: every command inside the URDF limits, no jump, every step within the
/// velocity limit, and the acceleration within its limit. The acceleration is measured over
/// as many commands as the plan's slow-down stretched each path step over, as the planner
/// measures it on the path itself.
fn check_rest(
    chain: &Chain,
    before: &[&[f64]],
    positions: &[Vec<f64>],
    from: usize,
    dt: f64,
    settings: &PlanSettings,
    (slowdown, allowed_acceleration): (f64, f64),
) -> Result<Figures, Rejection> {
    let limits = chain.limits();
    let names = chain.joint_names();
    let rows: Vec<&[f64]> = before
        .iter()
        .copied()
        .chain(positions.iter().map(Vec::as_slice))
        .collect();
    let offset = before.len();
    let mut figures = Figures {
        min_limit_distance_rad: f64::INFINITY,
        peak_velocity_fraction: 0.0,
        peak_acceleration_fraction: 0.0,
    };
    for (i, row) in rows.iter().enumerate().skip(offset) {
        let index = from + i - offset;
        for (j, (&q, l)) in row.iter().zip(limits).enumerate() {
            if !(l.lower..=l.upper).contains(&q) {
                return Err(Rejection::JointLimit {
                    joint: names[j].clone(),
                    index,
                    value_rad: q,
                    lower_rad: l.lower,
                    upper_rad: l.upper,
                });
            }
            figures.min_limit_distance_rad = figures
                .min_limit_distance_rad
                .min((q - l.lower).min(l.upper - q));
            if i == 0 {
                continue;
            }
            let step = (q - rows[i - 1][j]).abs();
            if step > settings.max_jump_rad {
                return Err(Rejection::Jump {
                    joint: names[j].clone(),
                    from_index: index - 1,
                    step_rad: step,
                    limit_rad: settings.max_jump_rad,
                });
            }
            let velocity = step / dt / l.velocity;
            figures.peak_velocity_fraction = figures.peak_velocity_fraction.max(velocity);
        }
    }
    if figures.peak_velocity_fraction > 1.0 {
        return Err(Rejection::TooFast {
            required_slowdown: figures.peak_velocity_fraction,
            max_slowdown: 1.0,
            velocity_fraction: figures.peak_velocity_fraction,
            acceleration_fraction: 0.0,
        });
    }
    figures.peak_acceleration_fraction = peak_acceleration(&rows, offset, dt, settings, slowdown);
    if figures.peak_acceleration_fraction > allowed_acceleration {
        return Err(Rejection::TooFast {
            required_slowdown: figures.peak_acceleration_fraction.sqrt(),
            max_slowdown: 1.0,
            velocity_fraction: figures.peak_velocity_fraction,
            acceleration_fraction: figures.peak_acceleration_fraction,
        });
    }
    Ok(figures)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::model::Arm;
    use crate::geometry::plane::{PenTool, WritingPlane};
    use crate::planning::plan::plan;
    use quill_testkit::circle;

    fn planned() -> (Chain, WritingPlane, JointPlan, PlanSettings) {
        let chain = Chain::baxter(Arm::Left)
            .unwrap()
            .with_tool(PenTool::default().tool_frame());
        let sheet = WritingPlane::default();
        let current = vec![-0.6, -0.5, -0.2, 1.3, 0.2, 0.9, 0.0];
        let settings = PlanSettings::default();
        let planned = plan(
            &chain,
            &sheet.frame().unwrap(),
            &circle(201, 0.03, 4.0),
            &current,
            &settings,
        )
        .unwrap();
        (chain, sheet, planned, settings)
    }

    fn at_40_percent(plan: &JointPlan) -> usize {
        plan.path_start + (plan.positions.len() - plan.path_start) * 2 / 5
    }

    #[test]
    fn a_moved_sheet_is_written_on_after_a_short_blend_that_starts_where_the_arm_is() {
        let (chain, sheet, plan, settings) = planned();
        let from = at_40_percent(&plan);
        let moved = sheet
            .moved([0.02, 0.01], 10f64.to_radians())
            .frame()
            .unwrap();
        let splice = splice_plane(&chain, &plan, from, &moved, &settings, Instant::now()).unwrap();
        let report = &splice.report;
        assert_eq!(splice.from, from);
        assert_eq!(splice.positions.len(), plan.positions.len() - from);
        // Carrying the pen about 3 cm over (2 cm, 1 cm and 10° at the circle) within 4 rad/s²
        // (the planner's acceleration limit) takes 0.45 s; 0.3 s would need about 4.3.
        assert!((MIN_BLEND_S..=0.45).contains(&report.blend_s), "{report:?}");
        assert!(report.peak_velocity_fraction <= 1.0 && report.peak_acceleration_fraction <= 1.0);
        assert!(report.min_limit_distance_rad > 0.0 && report.max_ik_error_m < 1e-4);
        // The switch itself changes nothing: the blend's weight is 0 there.
        assert_eq!(splice.positions[0], plan.positions[from]);
        // After the blend the pen is on the moved sheet, on the plan's own targets.
        let blend = (report.blend_s / plan.period_s).round() as usize;
        for (i, q) in splice.positions.iter().enumerate().skip(blend) {
            let tip = chain.tool_pose(q);
            let (xy, height) = moved.to_paper(&nalgebra::Point3::from(tip.translation.vector));
            let target = plan.paper[from + i - plan.path_start];
            let off = (xy[0] - target[0]).hypot(xy[1] - target[1]);
            assert!(
                off < 1e-4 && (height - target[2]).abs() < 1e-4,
                "command {i}: {off} m"
            );
        }
        // And before the blend ended it was not (the sheet did move).
        let tip = chain.tool_pose(&splice.positions[1]);
        let (xy, _) = moved.to_paper(&nalgebra::Point3::from(tip.translation.vector));
        let target = plan.paper[from + 1 - plan.path_start];
        assert!((xy[0] - target[0]).hypot(xy[1] - target[1]) > 0.01);
    }

    #[test]
    fn a_sheet_moved_out_of_reach_or_a_switch_off_the_path_is_refused() {
        let (chain, sheet, plan, settings) = planned();
        let from = at_40_percent(&plan);
        let far = sheet.moved([1.5, 0.0], 0.0).frame().unwrap();
        assert!(matches!(
            splice_plane(&chain, &plan, from, &far, &settings, Instant::now()),
            Err(Rejection::Unreachable { .. })
        ));
        let same = sheet.frame().unwrap();
        for from in [0, plan.positions.len()] {
            assert!(matches!(
                splice_plane(&chain, &plan, from, &same, &settings, Instant::now()),
                Err(Rejection::Adjust(_))
            ));
        }
        // A sheet turned half round needs more than any blend allows when the plan may not
        // be slowed down any further.
        let turned = sheet.moved([0.0, 0.0], 3.0).frame().unwrap();
        let tight = PlanSettings {
            max_slowdown: plan.report.slowdown.max(1.0),
            ..settings.clone()
        };
        assert!(matches!(
            splice_plane(&chain, &plan, from, &turned, &tight, Instant::now()),
            Err(Rejection::TooFast { .. })
        ));
        // With room to slow down, the rest is slowed, its path unchanged, within the limits.
        let slowed = splice_plane(&chain, &plan, from, &turned, &settings, Instant::now()).unwrap();
        assert!(slowed.report.stretch > 1.0, "{:?}", slowed.report);
        assert!(slowed.positions.len() > plan.positions.len() - from);
        assert!(slowed.report.peak_acceleration_fraction <= 1.0);

        // Spliced in, the stretch counts against the plan's slow-down: turning the sheet back
        // cannot slow the rest beyond `max_slowdown` in all.
        let (planned_slowdown, stretch) = (plan.report.slowdown, slowed.report.stretch);
        let mut spliced = plan.clone();
        spliced.splice_in(slowed).unwrap();
        assert!((spliced.report.slowdown - planned_slowdown * stretch).abs() < 1e-12);
        let capped = PlanSettings {
            max_slowdown: spliced.report.slowdown,
            ..settings.clone()
        };
        let back = sheet.frame().unwrap();
        let from = from + 200;
        match splice_plane(&chain, &spliced, from, &back, &capped, Instant::now()) {
            Ok(splice) => assert_eq!(splice.report.stretch, 1.0, "{:?}", splice.report),
            Err(rejection) => assert!(
                matches!(rejection, Rejection::TooFast { .. }),
                "{rejection:?}"
            ),
        }
    }

    /// The pen tip of each command, in the paper's coordinates of `sheet`.
    fn traced(chain: &Chain, sheet: &PlaneFrame, positions: &[Vec<f64>]) -> Vec<[f64; 2]> {
        positions
            .iter()
            .map(|q| {
                let tip = chain.tool_pose(q);
                sheet
                    .to_paper(&nalgebra::Point3::from(tip.translation.vector))
                    .0
            })
            .collect()
    }

    #[test]
    fn a_new_speed_keeps_the_path_in_space_and_is_capped_by_the_limits() {
        let (chain, sheet, plan, settings) = planned();
        let frame = sheet.frame().unwrap();
        let from = at_40_percent(&plan);
        let old_path = traced(&chain, &frame, &plan.positions[from..]);
        let everywhere = vec![true; old_path.len()];
        let rest = plan.positions.len() - from;
        for speed in [0.5, 2.0] {
            let splice = retime(&chain, &plan, from, speed, &settings, Instant::now()).unwrap();
            assert_eq!(splice.positions[0], plan.positions[from]);
            assert_eq!(splice.positions.last(), plan.positions.last());
            let applied = 1.0 / splice.report.stretch;
            assert!(
                applied <= speed + 1e-12 && applied > 0.4,
                "{:?}",
                splice.report
            );
            // Slower is longer, faster shorter (the ramp and the approach aside).
            assert_eq!(splice.positions.len() > rest, speed < 1.0, "{speed}");
            let worst = traced(&chain, &frame, &splice.positions)
                .iter()
                .map(|p| quill_testkit::distance_to_polyline(*p, &old_path, &everywhere))
                .fold(0.0, f64::max);
            assert!(worst < 2e-4, "{speed}: the trace moved {worst} m");
            assert!(splice.report.peak_velocity_fraction <= 1.0);
        }
        // Ten times faster is more than the joints allow: capped, and said.
        let capped = retime(&chain, &plan, from, 10.0, &settings, Instant::now()).unwrap();
        let applied = 1.0 / capped.report.stretch;
        assert!((1.0..10.0).contains(&applied), "{:?}", capped.report);
        assert!(capped.report.peak_acceleration_fraction <= 1.0 + 1e-9);
        for bad in [0.0, -1.0, f64::NAN, 11.0] {
            assert!(matches!(
                retime(&chain, &plan, from, bad, &settings, Instant::now()),
                Err(Rejection::Adjust(_))
            ));
        }
    }

    /// The circle of [`planned`] from `t_s` on, its centre drifting `drift_m` along x over
    /// the next second with a minimum-jerk weight: a continuation that starts where the old
    /// one is, at its velocity.
    fn drifting(t_s: f64, drift_m: f64) -> quill_wire::Trajectory {
        let mut old = circle(201, 0.03, 4.0);
        let first = old.t.partition_point(|&t| t < t_s);
        old.t.drain(..first);
        old.p.drain(..first);
        old.pen_down.drain(..first);
        for (t, p) in old.t.iter().zip(old.p.iter_mut()) {
            p[0] += drift_m * min_jerk(((t - old.t[0]) / 1.0).clamp(0.0, 1.0));
        }
        old.continues = Some(quill_wire::rollout::Continuation {
            rollout: old.rollout.clone(),
            t: old.t[0],
        });
        old
    }

    #[test]
    fn a_continuation_is_spliced_in_at_its_first_time_without_a_blend() {
        let (chain, sheet, plan, settings) = planned();
        let frame = sheet.frame().unwrap();
        let earliest = at_40_percent(&plan);
        let t_s = plan.trajectory_t[earliest - plan.path_start] + 0.5;
        let continuation = drifting(t_s, 0.01);
        let splice = splice_continuation(
            &chain,
            &plan,
            earliest,
            &continuation,
            &frame,
            &settings,
            Instant::now(),
        )
        .unwrap();
        assert_eq!(splice.report.cause, "continue");
        assert_eq!(splice.report.blend_s, 0.0, "{:?}", splice.report);
        let switch = splice.from - plan.path_start;
        assert!(plan.trajectory_t[switch] >= continuation.t[0] - 1e-9);
        assert!(plan.trajectory_t[switch - 1] < continuation.t[0]);
        // Every command writes the continuation at the time it reads.
        let trace = traced(&chain, &frame, &splice.positions);
        let worst = trace
            .iter()
            .zip(&splice.trajectory_t)
            .zip(&splice.pen_down)
            .filter(|(_, down)| **down)
            .map(|((p, &t), _)| {
                let want = continuation.xy_at(t);
                (p[0] - want[0]).hypot(p[1] - want[1])
            })
            .fold(0.0, f64::max);
        assert!(worst < 1e-4, "{worst} m from the continuation");
        // The last command written is 1 cm over from the old plan's.
        let old_end = traced(&chain, &frame, &plan.positions[plan.positions.len() - 1..]);
        assert!((trace[trace.len() - 1][0] - old_end[0][0] - 0.01).abs() < 1e-4);

        // Too soon: the arm is past the switch before the splice could be made.
        let early = drifting(plan.trajectory_t[earliest - plan.path_start] - 0.2, 0.01);
        let refused = splice_continuation(
            &chain,
            &plan,
            earliest,
            &early,
            &frame,
            &settings,
            Instant::now(),
        );
        assert!(
            matches!(&refused, Err(Rejection::Adjust(reason)) if reason.contains("no sooner")),
            "{refused:?}"
        );
        // Out of reach: refused, with the point.
        let far = drifting(t_s, 1.5);
        assert!(matches!(
            splice_continuation(
                &chain,
                &plan,
                earliest,
                &far,
                &frame,
                &settings,
                Instant::now()
            ),
            Err(Rejection::Unreachable { .. })
        ));
    }
}
