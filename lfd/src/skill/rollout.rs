//! Rolling a skill out (architecture.md §5): every stroke's DMP under a similarity transform
//! (origin, scale, rotation) and a duration factor, with optional explicit starts and goals,
//! joined by smooth pen-up moves into one timed trajectory.

use crate::error::LearnError;
use crate::skill::model::Skill;

/// The trajectory document and its format tag live in the wire contract.
pub use quill_wire::{TRAJECTORY_FORMAT, Trajectory};

/// The most samples a rollout may produce: what a robot bridge accepts in one trajectory.
pub const MAX_ROLLOUT_SAMPLES: usize = quill_wire::MAX_TRAJECTORY_SAMPLES;

/// The longest rollout (s): what a bridge accepts ([`quill_wire::MAX_TRAJECTORY_DURATION_S`]).
pub const MAX_ROLLOUT_DURATION_S: f64 = quill_wire::MAX_TRAJECTORY_DURATION_S;

/// How to roll a skill out: a payload (`POST /v1/skills/{id}/rollouts`), so the wire contract
/// defines it. Rolling out reads every field but `robot`.
pub use quill_wire::rollout::RolloutRequest;

/// The similarity transform from the skill frame to the output frame.
struct Similarity {
    origin: Vec<f64>,
    scale: f64,
    cos: f64,
    sin: f64,
}

impl Similarity {
    fn apply(&self, p: &[f64]) -> Vec<f64> {
        let mut q: Vec<f64> = p.iter().map(|x| x * self.scale).collect();
        if q.len() == 2 {
            let (x, y) = (q[0], q[1]);
            q = vec![self.cos * x - self.sin * y, self.sin * x + self.cos * y];
        }
        q.iter().zip(&self.origin).map(|(a, b)| a + b).collect()
    }

    fn invert(&self, p: &[f64]) -> Vec<f64> {
        let mut q: Vec<f64> = p.iter().zip(&self.origin).map(|(a, b)| a - b).collect();
        if q.len() == 2 {
            let (x, y) = (q[0], q[1]);
            q = vec![self.cos * x + self.sin * y, -self.sin * x + self.cos * y];
        }
        q.iter().map(|x| x / self.scale).collect()
    }
}

pub(crate) fn rollout_error(reason: String) -> LearnError {
    LearnError::Rollout { reason }
}

fn per_stroke(
    field: &str,
    values: &Option<Vec<Option<Vec<f64>>>>,
    strokes: usize,
    dims: usize,
) -> Result<Vec<Option<Vec<f64>>>, LearnError> {
    let Some(values) = values else {
        return Ok(vec![None; strokes]);
    };
    if values.len() != strokes {
        return Err(rollout_error(format!(
            "`{field}` has {} entries, the skill has {strokes} strokes",
            values.len()
        )));
    }
    for (k, v) in values.iter().enumerate() {
        if let Some(v) = v
            && (v.len() != dims || !v.iter().all(|x| x.is_finite()))
        {
            return Err(rollout_error(format!(
                "`{field}[{k}]` must be {dims} finite numbers"
            )));
        }
    }
    Ok(values.clone())
}

impl Skill {
    /// Rolls the skill out as one trajectory: strokes with `pen_down: true`, minimum-jerk
    /// pen-up moves between them with `pen_down: false`.
    pub fn rollout(&self, request: &RolloutRequest) -> Result<Trajectory, LearnError> {
        let dims = self.dims;
        let origin = request.origin.clone().unwrap_or_else(|| vec![0.0; dims]);
        if origin.len() != dims || !origin.iter().all(|x| x.is_finite()) {
            return Err(rollout_error(format!(
                "`origin` must be {dims} finite numbers"
            )));
        }
        let scale = request.scale.unwrap_or(1.0);
        if !(1e-3..=1e3).contains(&scale) {
            return Err(rollout_error(format!(
                "`scale` {scale} must lie in [0.001, 1000]"
            )));
        }
        let rotation = request.rotation.unwrap_or(0.0);
        if !rotation.is_finite() || (rotation != 0.0 && dims != 2) {
            return Err(rollout_error(
                "`rotation` must be finite and needs a 2-D skill".into(),
            ));
        }
        let factor = request.duration.unwrap_or(1.0);
        if !(0.05..=100.0).contains(&factor) {
            return Err(rollout_error(format!(
                "`duration` factor {factor} must lie in [0.05, 100]"
            )));
        }
        let dt = request.dt.unwrap_or(self.config.rollout_dt);
        if !(1e-4..=1.0).contains(&dt) {
            return Err(rollout_error(format!(
                "`dt` {dt} s must lie in [0.0001, 1]"
            )));
        }
        let n = self.strokes.len();
        let starts = per_stroke("start", &request.start, n, dims)?;
        let goals = per_stroke("goal", &request.goal, n, dims)?;
        let total: f64 = self.strokes.iter().map(|s| s.dmp.tau).sum::<f64>()
            + self.transitions.iter().map(|t| t.duration).sum::<f64>();
        let samples = total * factor / dt + 2.0 * n as f64;
        if samples > MAX_ROLLOUT_SAMPLES as f64 {
            return Err(rollout_error(format!(
                "about {samples:.0} samples exceed the limit of {MAX_ROLLOUT_SAMPLES}; raise `dt` or lower `duration`"
            )));
        }
        // Each pause between strokes lasts at least one step.
        let longest = total * factor + n as f64 * dt;
        if !(longest <= MAX_ROLLOUT_DURATION_S) {
            return Err(rollout_error(format!(
                "the rollout would last about {longest:.0} s, over the limit of {MAX_ROLLOUT_DURATION_S} s; lower `duration`"
            )));
        }
        let similarity = Similarity {
            origin,
            scale,
            cos: rotation.cos(),
            sin: rotation.sin(),
        };
        let mut out = empty_on_paper(self.name.clone());
        let mut clock = 0.0;
        for (k, stroke) in self.strokes.iter().enumerate() {
            let dmp = &stroke.dmp;
            let start = starts[k]
                .as_ref()
                .map_or_else(|| dmp.start.clone(), |s| similarity.invert(s));
            let goal = goals[k]
                .as_ref()
                .map_or_else(|| dmp.goal.clone(), |g| similarity.invert(g));
            let duration = dmp.tau * factor;
            let (t, p) = dmp.rollout(&start, &goal, duration, dt);
            if k > 0 {
                let to = similarity.apply(&p[0]);
                let pause = (self.transitions[k - 1].duration * factor).max(dt);
                // The move leaves the last stroke and joins the next one at their own
                // velocities, so the pen never changes speed abruptly (a robot would have to
                // slow the whole trajectory down for such a jump).
                let (from, leaving) = end_velocity(&out);
                let arriving = match (p.first(), p.get(1), t.get(1)) {
                    (Some(a), Some(b), Some(&h)) if h > 0.0 => similarity
                        .apply(a)
                        .iter()
                        .zip(similarity.apply(b))
                        .map(|(a, b)| (b - a) / h)
                        .collect(),
                    _ => vec![0.0; to.len()],
                };
                pen_up_move(&mut out, &from, &leaving, &to, &arriving, clock, pause, dt);
                clock += pause;
            }
            for (ti, pi) in t.iter().zip(&p) {
                out.t.push(clock + ti);
                out.p.push(similarity.apply(pi));
                out.pen_down.push(true);
            }
            clock += duration;
        }
        Ok(out)
    }
}

/// A trajectory on the paper with no sample yet, of the skill `skill`.
pub(crate) fn empty_on_paper(skill: String) -> Trajectory {
    Trajectory {
        format: TRAJECTORY_FORMAT.into(),
        skill,
        rollout: String::new(),
        frame: "paper".into(),
        t: Vec::new(),
        p: Vec::new(),
        pen_down: Vec::new(),
        writing: None,
        continues: None,
    }
}

/// The last position of `out` and the velocity into it (zero when there is only one sample).
pub(crate) fn end_velocity(out: &Trajectory) -> (Vec<f64>, Vec<f64>) {
    let n = out.p.len();
    let last = out.p.last().cloned().unwrap_or_default();
    if n >= 2 && out.t[n - 1] > out.t[n - 2] {
        let h = out.t[n - 1] - out.t[n - 2];
        let velocity = last
            .iter()
            .zip(&out.p[n - 2])
            .map(|(a, b)| (a - b) / h)
            .collect();
        (last, velocity)
    } else {
        let zeros = vec![0.0; last.len()];
        (last, zeros)
    }
}

/// Quintic Hermite move from `from` (leaving at velocity `v0`) to `to` (arriving at `v1`),
/// zero acceleration at both ends, over `duration` seconds from `t0`, sampled every `dt`
/// strictly between the end points. With zero velocities it is the minimum-jerk move.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pen_up_move(
    out: &mut Trajectory,
    from: &[f64],
    v0: &[f64],
    to: &[f64],
    v1: &[f64],
    t0: f64,
    duration: f64,
    dt: f64,
) {
    let steps = (duration / dt).round().max(1.0) as usize;
    for i in 1..steps {
        let u = i as f64 / steps as f64;
        let (u2, u3) = (u * u, u * u * u);
        let h0 = 1.0 - 10.0 * u3 + 15.0 * u3 * u - 6.0 * u3 * u2;
        let h1 = u - 6.0 * u3 + 8.0 * u3 * u - 3.0 * u3 * u2;
        let h4 = -4.0 * u3 + 7.0 * u3 * u - 3.0 * u3 * u2;
        let h5 = 10.0 * u3 - 15.0 * u3 * u + 6.0 * u3 * u2;
        out.t.push(t0 + duration * u);
        out.p.push(
            (0..from.len())
                .map(|d| h0 * from[d] + h1 * v0[d] * duration + h4 * v1[d] * duration + h5 * to[d])
                .collect(),
        );
        out.pen_down.push(false);
    }
}
