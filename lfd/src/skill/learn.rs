//! The learning pipeline (`learn`): rests at stroke ends cut (`rest`) → demo selection
//! (`selection`) → per stroke, align → per output coordinate a mixture on (t, x_d) with K
//! from the data (`capacity`) → GMR on a uniform grid, blended with the aligned demos' mean
//! (`aligned_mean`) → ends pinned onto the demonstrated start and end (`end_pin`) → DMP fit
//! with its basis count from the data → reproduction; plus the pen-up transitions.

use std::sync::Mutex;
use std::time::Instant;

use crate::align::{AlignedStroke, Alignment, align_with, resample};
use crate::dmp::{BasisCount, Dmp};
use crate::error::LearnError;
use crate::input::demo::{DemoSet, Limits};
use crate::input::rate::to_working_rate;
use crate::input::rest::trim_rests;
use crate::input::selection::{
    DemoDistances, Selection, SelectionMode, StrokePairs, select, take_pair,
};
use crate::mixture::capacity::{components_of, piece_breaks, pointwise, rms_spread};
use crate::mixture::coreset;
use crate::mixture::em::{self, EmSettings, MixtureFit};
use crate::mixture::model::{Component, Mixture};
use crate::mixture::preprocess::Scaling;
use crate::regression::aligned_mean::blend;
use crate::regression::end_pin::pin_ends;
use crate::regression::gmr::regress_with;
use crate::runtime::schedule::{StrokeSteps, parallel_map, stroke_pipeline};
use crate::skill::config::{ComponentCount, LearnConfig};
use crate::skill::model::{
    AcagFrame, AlignmentReport, ComponentReport, GmrCurve, MixtureReport, Path, SKILL_FORMAT,
    Skill, SkillStroke, Stats, Transition,
};
use crate::skill::progress::{Event, Observer, Silent, Stage};

/// Learns a skill from a demonstration set.
pub fn learn(set: &DemoSet, config: &LearnConfig) -> Result<Skill, LearnError> {
    learn_with(set, config, &Silent)
}

/// Learns a skill, reporting progress to `observer` and stopping when it asks; uses every
/// core.
pub fn learn_with(
    set: &DemoSet,
    config: &LearnConfig,
    observer: &dyn Observer,
) -> Result<Skill, LearnError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    learn_with_threads(set, config, observer, cores)
}

/// [`learn_with`] on at most `threads` threads (a server running jobs beside its requests
/// keeps a core for them). The result does not depend on `threads`.
pub fn learn_with_threads(
    set: &DemoSet,
    config: &LearnConfig,
    observer: &dyn Observer,
    threads: usize,
) -> Result<Skill, LearnError> {
    let started = Instant::now();
    config.check()?;
    set.check_consistency(&Limits::unbounded())?;
    check_regression_grid(set, config)?;
    let trimmed = trim_rests(set);
    let working = to_working_rate(trimmed.as_ref(), config.max_rate_hz);
    let all = working.as_ref();
    let dims = all.dims();
    let strokes = all.stroke_count();

    // Which demonstrations are one motion: DTW of every pair (or of every demo with a few
    // probes) on all cores; the warping paths are kept for the alignment. When every demo is
    // used and the alignment does not warp, nothing needs the distances, and they are the
    // dominant cost on long strokes, so they are skipped (the one group is then all demos).
    let needs_distances = all.demos.len() > 1
        && (config.selection != SelectionMode::All || config.align == Alignment::Dtw);
    let (selection, mut pairs) = if needs_distances {
        let distances = DemoDistances::compute(all, config.dtw_band, &|pairs, f| {
            parallel_map(pairs, threads, f)
                .into_iter()
                .map(Option::unwrap_or_default)
                .collect()
        });
        let selection = select(&distances, config.selection);
        (selection, distances.into_strokes())
    } else {
        (
            Selection {
                used: (0..all.demos.len()).collect(),
                excluded: Vec::new(),
                groups: vec![(0..all.demos.len()).collect()],
                threshold: 0.0,
            },
            Vec::new(),
        )
    };
    check_selection(&selection, config.selection)?;
    if observer.cancelled() {
        return Err(LearnError::Cancelled);
    }
    let used = &selection.used;
    // A copy only when the selection set demos aside.
    let learned = if used.len() == all.demos.len() {
        std::borrow::Cow::Borrowed(all)
    } else {
        std::borrow::Cow::Owned(DemoSet {
            name: all.name.clone(),
            units: all.units.clone(),
            demos: used.iter().map(|&i| all.demos[i].clone()).collect(),
        })
    };
    let set = learned.as_ref();
    pairs.resize_with(strokes, Default::default);
    let pairs: Vec<Mutex<StrokePairs>> = pairs.into_iter().map(Mutex::new).collect();

    // Strokes align independently, (stroke, coordinate) mixtures fit independently, and
    // strokes turn into DMPs independently: each step runs as soon as what it needs is done,
    // on all cores.
    let steps = StrokeSteps {
        align: |k: usize| {
            observer.event(&Event::Stage {
                stroke: k,
                stage: Stage::Align,
            });
            let parts: Vec<_> = set.demos.iter().map(|d| &d.strokes[k]).collect();
            let mut known = |a: usize, b: usize| {
                let mut cache = pairs[k].lock().ok()?;
                take_pair(&mut cache, used[a], used[b])
            };
            let mut stroke = align_with(&parts, config.align, config.dtw_band, &mut known);
            stroke.reference = stroke.reference.map(|r| used[r]);
            Ok(stroke)
        },
        fit: |stroke: &AlignedStroke, k: usize, d: usize| {
            fit_coordinate(stroke, k, d, config, observer)
        },
        finish: |stroke: &AlignedStroke, mixtures: &[&FittedMixture], k: usize| {
            observer.event(&Event::Stage {
                stroke: k,
                stage: Stage::Regression,
            });
            let mut gmr = regression_curve(mixtures, stroke.duration, config);
            blend(&gmr.t, &mut gmr.mean, stroke, config.aligned_mean_weight);
            observer.event(&Event::Stage {
                stroke: k,
                stage: Stage::Dmp,
            });
            let (start, end) = stroke.mean_endpoints();
            let target = pin_ends(
                &gmr.t,
                &gmr.mean,
                &start,
                &end,
                stroke.duration,
                config.end_pin,
            );
            let (dmp, (t, p)) = fit_dmp(&gmr.t, &target, stroke, config)?;
            let learned = SkillStroke {
                duration: stroke.duration,
                alignment: AlignmentReport {
                    method: config.align,
                    reference_demo: stroke.reference,
                },
                mixtures: mixtures.iter().map(|m| m.report.clone()).collect(),
                gmr,
                dmp,
                rollout: Path { t, p },
            };
            observer.stroke_learned(k, &learned);
            Ok(learned)
        },
        size: |stroke: &AlignedStroke, _k: usize| {
            stroke.demos.iter().map(|d| d.t.len()).sum::<usize>()
        },
    };
    let skill_strokes = stroke_pipeline(strokes, dims, threads, steps, || observer.cancelled())?;
    if observer.cancelled() {
        return Err(LearnError::Cancelled);
    }

    Ok(Skill {
        format: SKILL_FORMAT.into(),
        name: set.name.clone(),
        dims,
        units: set.units.clone(),
        config: config.clone(),
        strokes: skill_strokes,
        transitions: transitions(set),
        stats: Stats {
            learn_ms: started.elapsed().as_secs_f64() * 1e3,
            demos: set.demos.len(),
            samples: set.total_samples(),
        },
        selection,
    })
}

/// Most points of one stroke's regression grid: a stroke of the longest accepted duration
/// (an hour) at the default `gmr_dt` (0.01 s) has 360,000.
pub const MAX_REGRESSION_POINTS: f64 = 1e6;

/// Fails where a stroke is so long against `gmr_dt` that its regression grid would exceed
/// [`MAX_REGRESSION_POINTS`], before any memory is asked for it. An aligned stroke lasts no
/// longer than the longest of its demos' strokes, so they bound it.
fn check_regression_grid(set: &DemoSet, config: &LearnConfig) -> Result<(), LearnError> {
    let longest = set
        .demos
        .iter()
        .flat_map(|d| d.strokes.iter().map(|s| s.duration()))
        .fold(0.0, f64::max);
    if longest / config.gmr_dt > MAX_REGRESSION_POINTS {
        return Err(LearnError::Config {
            setting: "gmr_dt",
            reason: format!(
                "a stroke lasts {longest} s, so a step of {} s would put {:.0} points on its regression grid, more than {MAX_REGRESSION_POINTS:.0}; raise gmr_dt to at least {:e} s",
                config.gmr_dt,
                longest / config.gmr_dt,
                longest / MAX_REGRESSION_POINTS
            ),
        });
    }
    Ok(())
}

/// Fails where the selection leaves nothing to learn from, or where `refuse` was asked and
/// the demonstrations are not one motion.
fn check_selection(selection: &Selection, mode: SelectionMode) -> Result<(), LearnError> {
    let groups = || {
        selection
            .groups
            .iter()
            .map(|g| format!("{g:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if selection.used.is_empty() {
        return Err(LearnError::Disagreement {
            groups: selection.groups.clone(),
            reason: format!(
                "no two of the {} demonstrations are the same motion (groups {}; one motion \
                 below a shape distance of {:.3}); record the motion again, or learn them \
                 anyway with `\"selection\": \"all\"`",
                selection.groups.iter().map(Vec::len).sum::<usize>(),
                groups(),
                selection.threshold
            ),
        });
    }
    if mode == SelectionMode::Refuse && selection.groups.len() > 1 {
        return Err(LearnError::Disagreement {
            groups: selection.groups.clone(),
            reason: format!(
                "they form {} groups of one motion each ({}), and `selection` is \"refuse\"; \
                 remove the demonstrations of the other motions, or use `\"largest\"`",
                selection.groups.len(),
                groups()
            ),
        });
    }
    Ok(())
}

/// The DMP of a stroke and its reproduction: with `dmp.basis: "data"`, the fewest basis
/// functions of a doubling ladder whose reproduction follows `target` within
/// `capacity.dmp_tolerance` of the demonstrations' RMS spread.
fn fit_dmp(
    t: &[f64],
    target: &[Vec<f64>],
    stroke: &AlignedStroke,
    config: &LearnConfig,
) -> Result<(Dmp, Reproduction), LearnError> {
    let basis = match config.dmp.basis {
        BasisCount::Fixed(n) => {
            let dmp = Dmp::fit_with_basis(t, target, &config.dmp, n)?;
            let path = dmp.reproduce(config.rollout_dt);
            return Ok((dmp, path));
        }
        BasisCount::Data => config.capacity.min_basis,
    };
    let tolerance = config.capacity.dmp_tolerance * rms_spread(stroke);
    let mut n = basis;
    let mut previous: Option<(f64, Dmp, Reproduction)> = None;
    loop {
        let dmp = Dmp::fit_with_basis(t, target, &config.dmp, n)?;
        let path = dmp.reproduce(config.rollout_dt);
        let deviation = rms_deviation(&path, t, target);
        // What doubling no longer improves by a fifth is not the basis's doing (the
        // spring's lag at the goal): keep the smaller DMP.
        if let Some((before, dmp, path)) = previous.take()
            && deviation > 0.8 * before
        {
            return Ok((dmp, path));
        }
        if n >= config.capacity.max_basis || deviation <= tolerance {
            return Ok((dmp, path));
        }
        previous = Some((deviation, dmp, path));
        n = (2 * n).min(config.capacity.max_basis);
    }
}

/// A DMP's reproduction: times (s) and positions.
type Reproduction = (Vec<f64>, Vec<Vec<f64>>);

/// RMS distance between a reproduction `(t, p)` and `target` sampled at `target_t`
/// (linear interpolation, clamped at the ends).
pub(crate) fn rms_deviation(path: &Reproduction, target_t: &[f64], target: &[Vec<f64>]) -> f64 {
    let (t, p) = path;
    let Some(dims) = target.first().map(Vec::len) else {
        return 0.0;
    };
    if t.is_empty() {
        return 0.0;
    }
    let flat: Vec<f64> = target.iter().flatten().copied().collect();
    let at_t = resample(target_t, &flat, dims, t);
    let sum: f64 = p
        .iter()
        .zip(at_t.chunks(dims))
        .map(|(pi, qi)| pi.iter().zip(qi).map(|(x, y)| (x - y).powi(2)).sum::<f64>())
        .sum();
    (sum / t.len() as f64).sqrt()
}

/// A fitted mixture's report and regression.
struct FittedMixture {
    /// GMR `(mean, variance)` in data units on the stroke's grid (computed on the worker
    /// thread: GMR of AcaGs may integrate numerically and is not cheap).
    regression: Vec<(f64, f64)>,
    report: MixtureReport,
}

fn fit_coordinate(
    stroke: &AlignedStroke,
    k: usize,
    d: usize,
    config: &LearnConfig,
    observer: &dyn Observer,
) -> Result<FittedMixture, LearnError> {
    let dims = stroke.dims();
    let data: Vec<[f64; 2]> = stroke
        .demos
        .iter()
        .flat_map(|a| {
            a.t.iter()
                .enumerate()
                .map(move |(i, &t)| [t, a.p[i * dims + d]])
        })
        .collect();
    let scaling = Scaling::fit(&data, config.time_stretch);
    let points: Vec<[f64; 2]> = data.iter().map(|&p| scaling.to_z(p)).collect();
    // Many points (many demos, or a long stroke at a high rate): EM on their coreset.
    let reduced = (points.len() > config.coreset.min_points).then(|| {
        let spread_z = pointwise(stroke, d).rms_spread / scaling.x_std;
        let steps = stroke.grid_len();
        let step_z = stroke.duration / (steps - 1) as f64 * scaling.time_stretch / scaling.t_std;
        coreset::reduce(
            &points,
            [
                (config.coreset.cell_steps * step_z).max(f64::MIN_POSITIVE),
                (config.coreset.cell_spread * spread_z).max(1e-9),
            ],
        )
    });
    let (fit_points, fit_weights) = match &reduced {
        Some(c) => (c.points.as_slice(), Some(c.weights.as_slice())),
        None => (points.as_slice(), None),
    };
    let settings = |components, time_breaks| EmSettings {
        components,
        time_breaks,
        max_iterations: config.iterations,
        tolerance_abs: config.tolerance_abs,
        tolerance_rel: config.tolerance_rel,
        restarts: config.restarts,
        seed: config.seed,
        regularization: config.regularization,
        model: config.model,
        acag: config.acag,
        overrelax: config.overrelaxed_em,
    };
    let run = |components: usize, time_breaks: Vec<f64>| -> Result<MixtureFit, LearnError> {
        let mut hook = |restart, iteration, log_likelihood| {
            observer.event(&Event::EmIteration {
                stroke: k,
                dim: d,
                components,
                restart,
                iteration,
                log_likelihood,
            });
            !observer.cancelled()
        };
        em::fit_weighted(
            fit_points,
            fit_weights,
            &settings(components, time_breaks),
            &mut hook,
        )
        .map_err(|e| match e {
            LearnError::Mixture { reason, .. } => LearnError::Mixture {
                stroke: k,
                dim: d,
                reason,
            },
            other => other,
        })
    };
    let fit = match config.components {
        ComponentCount::Fixed(c) => run(c, Vec::new())?,
        ComponentCount::Data => {
            let breaks = piece_breaks(stroke, d, &config.capacity);
            let components = components_of(&breaks, &config.capacity);
            let time_breaks = if config.capacity.piece_start && breaks.len() + 1 == components {
                breaks.iter().map(|&t| scaling.time_to_z(t)).collect()
            } else {
                Vec::new()
            };
            run(components, time_breaks)?
        }
        ComponentCount::Auto => {
            let mut best: Option<(f64, MixtureFit)> = None;
            for c in 1..=config.max_components.min(points.len() / 3).max(1) {
                let fit = run(c, Vec::new())?;
                let bic = fit.mixture.bic(fit.log_likelihood, points.len());
                if best.as_ref().is_none_or(|(b, _)| bic < *b) {
                    best = Some((bic, fit));
                }
            }
            best.map(|(_, f)| f).ok_or_else(|| LearnError::Mixture {
                stroke: k,
                dim: d,
                reason: "no component count could be fitted".into(),
            })?
        }
    };
    observer.event(&Event::MixtureDone { stroke: k, dim: d });
    // Densities in data units differ from z-space ones by the Jacobian of the scaling.
    let [st, sx] = scaling.scale();
    let log_jacobian = -(st * sx).ln();
    let n = points.len() as f64;
    let to_data = |ll: f64| ll + n * log_jacobian;
    let log_likelihood = to_data(fit.log_likelihood);
    let report = MixtureReport {
        dim: d,
        log_likelihood,
        bic: fit.mixture.bic(log_likelihood, points.len()),
        iterations: fit.iterations,
        converged: fit.converged,
        removed_components: fit.removed_components,
        points: points.len(),
        scaling,
        history: fit.history.iter().map(|&ll| to_data(ll)).collect(),
        components: component_reports(&fit.mixture, &scaling),
    };
    Ok(FittedMixture {
        regression: regress_coordinate(&fit.mixture, &scaling, stroke.duration, config),
        report,
    })
}

/// The components of a z-space mixture, in data units.
pub(crate) fn component_reports(mixture: &Mixture, scaling: &Scaling) -> Vec<ComponentReport> {
    let [st, sx] = scaling.scale();
    mixture
        .components
        .iter()
        .zip(&mixture.weights)
        .map(|(c, &weight)| match c {
            Component::Gaussian(g) => {
                let s = g.covariance();
                ComponentReport::Gaussian {
                    weight,
                    mean: scaling.from_z(g.mean()),
                    covariance: [
                        [s.tt * st * st, s.tx * st * sx],
                        [s.tx * st * sx, s.xx * sx * sx],
                    ],
                }
            }
            Component::AcaG(g) => {
                let spread = 2.0 * g.var_arc.sqrt();
                let axis = (0..=20)
                    .map(|i| scaling.from_z(g.tube_point(spread * (i as f64 / 10.0 - 1.0), 0.0)))
                    .collect();
                ComponentReport::Acag {
                    weight,
                    frame: AcagFrame {
                        origin: g.origin,
                        axes: g.axes,
                    },
                    a: g.a,
                    b: g.b,
                    sigma1: g.var_arc,
                    sigma2: g.var_normal,
                    vertex: scaling.from_z(g.vertex()),
                    axis,
                    too_thick: g.too_thick(),
                }
            }
        })
        .collect()
}

/// GMR of every coordinate on a uniform grid over `[0, duration]`.
fn regression_curve(mixtures: &[&FittedMixture], duration: f64, config: &LearnConfig) -> GmrCurve {
    let t = regression_grid(duration, config);
    let mean = (0..t.len())
        .map(|i| mixtures.iter().map(|f| f.regression[i].0).collect())
        .collect();
    let var = (0..t.len())
        .map(|i| mixtures.iter().map(|f| f.regression[i].1).collect())
        .collect();
    GmrCurve { t, mean, var }
}

/// The uniform GMR grid over `[0, duration]`.
fn regression_grid(duration: f64, config: &LearnConfig) -> Vec<f64> {
    let steps = (duration / config.gmr_dt).ceil().max(2.0) as usize;
    (0..=steps)
        .map(|i| duration * i as f64 / steps as f64)
        .collect()
}

/// GMR of one coordinate on the grid, in data units: `(mean, variance)` per time.
fn regress_coordinate(
    mixture: &Mixture,
    scaling: &Scaling,
    duration: f64,
    config: &LearnConfig,
) -> Vec<(f64, f64)> {
    regression_grid(duration, config)
        .iter()
        .map(|&tq| {
            let p = regress_with(
                mixture,
                scaling.time_to_z(tq),
                config.variance,
                config.acag.gmr,
            );
            (
                scaling.x_mean + scaling.x_std * p.mean,
                scaling.x_std * scaling.x_std * p.variance,
            )
        })
        .collect()
}

/// Mean pen-up time and displacement between consecutive strokes, from the demos' own
/// clocks.
fn transitions(set: &DemoSet) -> Vec<Transition> {
    let n = set.demos.len() as f64;
    let dims = set.dims();
    (1..set.stroke_count())
        .map(|k| {
            let mut duration = 0.0;
            let mut offset = vec![0.0; dims];
            for demo in &set.demos {
                let (a, b) = (&demo.strokes[k - 1], &demo.strokes[k]);
                duration += (b.times()[0] - a.times()[a.len() - 1]).max(0.0) / n;
                for (o, (x, y)) in offset
                    .iter_mut()
                    .zip(b.point(0).iter().zip(a.point(a.len() - 1)))
                {
                    *o += (x - y) / n;
                }
            }
            Transition {
                from: k - 1,
                to: k,
                duration,
                offset,
            }
        })
        .collect()
}
