//! Continuing a running rollout under a change (architecture.md §4, `continue`): from the
//! switch on, the stroke under way follows its DMP toward the new goal (or under the new
//! origin, scale, rotation) on the running rollout's own clock and phase, joined to where the
//! running rollout is by a transient that starts at the difference in position, velocity and
//! acceleration and fades out by the stroke's end; the strokes after it, and the pen-up moves
//! between them, are the new request's own.
//!
//! Why not a runner that moves its goal mid-run (acag-spec §13.8 applied online, as
//! `DmpRunner::set_goal` allows): a DMP is linear in its state, so the continued run is the
//! new goal's run plus the homogeneous response to the state difference at the switch, and
//! that response decays exponentially *past* the stroke's end. Measured on the learned 永 with
//! the goal moved 3 cm at half its longest stroke: the run with a filtered goal (Ijspeert et
//! al. 2013's `α_g = α_z/2`, so that the acceleration stays continuous) ends 2.2 mm from the
//! new goal, 1.4 mm with `α_g = α_z`; the goal that jumps keeps the acceleration jump. Here
//! the same transient is a quintic that is over by the stroke's end: the path is continuous
//! in position, velocity and acceleration by construction, and the stroke ends where the
//! skill's own stroke to that goal ends.
//!
//! The clock is the running rollout's: a continuation keeps its duration factor and sample
//! step, so every later stroke starts when it would have, and a robot that follows the
//! rollout switches to the continuation at one of its own samples.

use crate::error::LearnError;
use crate::skill::model::Skill;
use crate::skill::rollout::{RolloutRequest, Trajectory, rollout_error};

/// The sample of `rollout` where a change at `at_s` is taken (the first at or after it,
/// within a stroke with at least one sample after it), and that stroke's samples.
fn switch_at(rollout: &Trajectory, at_s: f64) -> Result<(usize, std::ops::Range<usize>), String> {
    if !at_s.is_finite() || at_s <= 0.0 {
        return Err(format!(
            "t = {at_s} s must be a time on the rollout's clock after its first sample (> 0)"
        ));
    }
    let end = rollout.t.last().copied().unwrap_or(0.0);
    let sample = rollout.t.partition_point(|&t| t < at_s - 1e-9);
    let strokes = rollout.pen_down_runs();
    match strokes.iter().position(|s| s.contains(&sample)) {
        Some(k) if sample + 1 < strokes[k].end => Ok((sample, strokes[k].clone())),
        Some(k) => Err(format!(
            "t = {at_s} s falls at the end of stroke {k}: a change is taken within a stroke"
        )),
        None if sample >= rollout.t.len() || at_s > end => Err(format!(
            "t = {at_s} s is after the rollout's last sample ({end:.3} s): nothing is left to \
             change"
        )),
        None => Err(format!(
            "t = {at_s} s falls in a pen-up move between strokes: a change is taken within a \
             stroke"
        )),
    }
}

/// Velocity and acceleration of `p` at sample `i` (it has samples either side): central
/// differences on the sample times `t`, which may be unevenly spaced at a stroke's end.
fn derivatives(t: &[f64], p: &[Vec<f64>], i: usize) -> (Vec<f64>, Vec<f64>) {
    let (h1, h2) = (t[i] - t[i - 1], t[i + 1] - t[i]);
    let dims = p[i].len();
    let velocity = (0..dims)
        .map(|d| (p[i + 1][d] - p[i - 1][d]) / (h1 + h2))
        .collect();
    let acceleration = (0..dims)
        .map(|d| 2.0 * ((p[i + 1][d] - p[i][d]) / h2 - (p[i][d] - p[i - 1][d]) / h1) / (h1 + h2))
        .collect();
    (velocity, acceleration)
}

/// The quintic that starts at `d0` with velocity `v0` and acceleration `a0` and is at rest
/// at zero after `span` seconds, at `tau` seconds after its start.
fn fade(d0: f64, v0: f64, a0: f64, span: f64, tau: f64) -> f64 {
    let (t2, t3) = (span * span, span * span * span);
    let c3 = (-20.0 * d0 - 12.0 * v0 * span - 3.0 * a0 * t2) / (2.0 * t3);
    let c4 = (30.0 * d0 + 16.0 * v0 * span + 3.0 * a0 * t2) / (2.0 * t3 * span);
    let c5 = (-12.0 * d0 - 6.0 * v0 * span - a0 * t2) / (2.0 * t3 * t2);
    let x = tau.clamp(0.0, span);
    d0 + x * (v0 + x * (0.5 * a0 + x * (c3 + x * (c4 + x * c5))))
}

impl Skill {
    /// The rest of the rollout of `first`, changed at each of `changes` (a time, s on the
    /// rollout's clock, and the request in force from then on), from the last change on.
    ///
    /// Each change is taken at the first sample at or after its time, which must fall
    /// within a stroke (not in a pen-up move, not at a stroke's last sample, not after the
    /// end), later than the change before it. A change keeps the duration factor and sample
    /// step: they set the clock a robot follows. An explicit `start` for the stroke under
    /// way is moot (it has begun); the later strokes take every field. The trajectory's
    /// first sample is the one at the last switch, where the running rollout is; its
    /// `continues` says when that is (its rollout id is the caller's to set).
    pub fn continue_rollout(
        &self,
        first: &RolloutRequest,
        changes: &[(f64, RolloutRequest)],
    ) -> Result<Trajectory, LearnError> {
        let clock = |request: &RolloutRequest| {
            (
                request.duration.unwrap_or(1.0),
                request.dt.unwrap_or(self.config.rollout_dt),
            )
        };
        let mut path = self.rollout(first)?;
        let mut last_switch = None;
        for (c, (at_s, request)) in changes.iter().enumerate() {
            if clock(request) != clock(first) {
                let (factor, dt) = clock(first);
                return Err(rollout_error(format!(
                    "change {c}: `duration` and `dt` cannot change in a continuation (they set \
                     the clock the robot follows: `duration` {factor}, `dt` {dt} s)"
                )));
            }
            let (switch, stroke) = switch_at(&path, *at_s)
                .map_err(|reason| rollout_error(format!("change {c}: {reason}")))?;
            if let Some(before) = last_switch
                && switch <= before
            {
                return Err(rollout_error(format!(
                    "change {c} at t = {at_s} s does not follow the change before it (at {} s)",
                    path.t[before]
                )));
            }
            let fresh = self.rollout(request)?;
            if fresh.t != path.t || fresh.pen_down != path.pen_down {
                return Err(rollout_error(format!(
                    "change {c}: the new request's rollout does not keep the running one's clock"
                )));
            }
            join(&mut path, fresh, switch, stroke.end);
            last_switch = Some(switch);
        }
        let Some(switch) = last_switch else {
            return Err(rollout_error(
                "a continuation needs a change: the time and the new request".into(),
            ));
        };
        path.t.drain(..switch);
        path.p.drain(..switch);
        path.pen_down.drain(..switch);
        path.continues = Some(quill_wire::rollout::Continuation {
            rollout: String::new(),
            t: path.t[0],
        });
        Ok(path)
    }
}

/// `path` from sample `switch` on replaced by `fresh`, the stroke under way (up to `end`)
/// joined to `path` at the switch by a transient that fades out by the stroke's last sample.
fn join(path: &mut Trajectory, fresh: Trajectory, switch: usize, end: usize) {
    let (v_old, a_old) = derivatives(&path.t, &path.p, switch);
    let (v_new, a_new) = derivatives(&fresh.t, &fresh.p, switch);
    let (t_switch, span) = (path.t[switch], path.t[end - 1] - path.t[switch]);
    let offsets: Vec<[f64; 3]> = (0..path.p[switch].len())
        .map(|d| {
            [
                path.p[switch][d] - fresh.p[switch][d],
                v_old[d] - v_new[d],
                a_old[d] - a_new[d],
            ]
        })
        .collect();
    for (i, point) in fresh.p.into_iter().enumerate().skip(switch) {
        path.p[i] = if i < end {
            let tau = path.t[i] - t_switch;
            point
                .iter()
                .zip(&offsets)
                .map(|(x, [d0, v0, a0])| x + fade(*d0, *v0, *a0, span, tau))
                .collect()
        } else {
            point
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fade_starts_at_the_difference_and_ends_at_rest() {
        let (d0, v0, a0, span) = (0.03, -0.1, 2.0, 0.4);
        let at = |tau: f64| fade(d0, v0, a0, span, tau);
        let h = 1e-4;
        assert!((at(0.0) - d0).abs() < 1e-15);
        assert!(((at(h) - at(0.0)) / h - v0).abs() < 1e-3);
        assert!(((at(2.0 * h) - 2.0 * at(h) + at(0.0)) / (h * h) - a0).abs() < 1e-2);
        for end in [span, span + 1.0] {
            assert!(at(end).abs() < 1e-15, "{}", at(end));
        }
        assert!(((at(span) - at(span - h)) / h).abs() < 1e-6);
    }
}
