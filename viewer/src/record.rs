//! Logging demos, skills and robot motion into a rerun recording. The entity paths are a
//! contract (README "Viewer"): users build blueprints on them.
//!
//! | path | archetype | timeline |
//! |---|---|---|
//! | `paper/demos/demo_{d}/stroke_{s}` | `LineStrips2D`, one strip | static |
//! | `paper/excluded/demo_{d}/stroke_{s}` | `LineStrips2D` (grey): a demo the skill's selection set aside | static |
//! | `paper/gmr/stroke_{s}` | `LineStrips2D`: the GMR mean path | static |
//! | `paper/rollout/stroke_{s}` | `LineStrips2D`: the DMP reproduction | static |
//! | `paper/pen_trace` | `LineStrips2D`: pen-down strokes the robot wrote | static |
//! | `series/demos/demo_{d}/stroke_{s}/{x,y}` | `Scalars` | `time` (s) |
//! | `series/gmr/stroke_{s}/{x,y}/{mean,upper,lower}` | `Scalars` (mean ± 2σ) | `time` |
//! | `series/rollout/{x,y}` | `Scalars` | `time` |
//! | `mixtures/stroke_{s}/{x,y}/component_{k}` | `LineStrips2D` in (t, x): ellipses or bent axis and outlines | static |
//! | `mixtures/stroke_{s}/{x,y}/log_likelihood` | `Scalars` per EM iteration | `step` |
//! | `robot/joints/{joint}` | `Scalars` (rad) | `time` |
//! | `robot/arm` | `LineStrips3D`: the links from forward kinematics | `time` |
//! | `robot/plane` | `LineStrips3D`: the paper's outline in the base frame | static |
//! | `robot/pen_trace` | `LineStrips3D` in the base frame | static |

use lfd::skill::ComponentReport;
use lfd::{DemoSet, Skill};
use quill_bridge::{Chain, JointTrajectory, PlaneFrame};
use rerun::{LineStrips2D, LineStrips3D, RecordingStream, Scalars, TimeColumn};

use crate::error::ViewerError;
use crate::shapes::{ComponentShape, gaussian_ellipse};

/// What a render wrote, for the CLI summary and tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Demo strokes logged.
    pub demo_strokes: usize,
    /// Mixture components logged.
    pub components: usize,
    /// Strokes of the skill.
    pub skill_strokes: usize,
    /// Joint samples logged.
    pub joint_samples: usize,
}

fn dim_name(d: usize) -> String {
    match d {
        0 => "x".into(),
        1 => "y".into(),
        _ => format!("d{d}"),
    }
}

const DEMO_COLORS: [u32; 7] = [
    0x4E79A7FF, 0xF28E2BFF, 0x59A14FFF, 0xB07AA1FF, 0x76B7B2FF, 0xEDC948FF, 0xFF9DA7FF,
];

fn strip2(points: impl IntoIterator<Item = [f64; 2]>) -> Vec<[f32; 2]> {
    points
        .into_iter()
        .map(|p| [p[0] as f32, p[1] as f32])
        .collect()
}

/// One line on the paper through `points`, in `color` (RGBA), `radius_m` thick.
fn paper_line(
    points: impl IntoIterator<Item = [f64; 2]>,
    color: u32,
    radius_m: f32,
) -> LineStrips2D {
    LineStrips2D::new([strip2(points)])
        .with_colors([color])
        .with_radii([radius_m])
}

fn series(
    rec: &RecordingStream,
    path: &str,
    times: &[f64],
    values: &[f64],
) -> Result<(), ViewerError> {
    rec.send_columns(
        path,
        [TimeColumn::new_duration_secs("time", times.iter().copied())],
        Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// Grey: the colour of demos that a skill's selection set aside.
const EXCLUDED_COLOR: u32 = 0x9A9A9AFF;

/// Each demo's strokes on the paper and its coordinates over time; the demos `selection`
/// set aside are drawn apart (`paper/excluded/...`, grey, labelled with the reason).
pub fn log_demos(
    rec: &RecordingStream,
    demos: &DemoSet,
    selection: Option<&lfd::Selection>,
) -> Result<usize, ViewerError> {
    let mut strokes = 0;
    for (d, demo) in demos.demos.iter().enumerate() {
        let exclusion = selection.and_then(|s| s.excluded.iter().find(|e| e.demo == d));
        let (path, color, note) = match exclusion {
            Some(e) => (
                "paper/excluded",
                EXCLUDED_COLOR,
                format!(" (set aside: {})", reason_name(e.reason)),
            ),
            None => (
                "paper/demos",
                DEMO_COLORS[d % DEMO_COLORS.len()],
                String::new(),
            ),
        };
        for (s, stroke) in demo.strokes.iter().enumerate() {
            let points = (0..stroke.len()).map(|i| {
                let p = stroke.point(i);
                [p[0], p.get(1).copied().unwrap_or(0.0)]
            });
            rec.log_static(
                format!("{path}/demo_{d}/stroke_{s}"),
                &paper_line(points, color, 0.0004)
                    .with_labels([format!("demo {d} stroke {s}{note}")]),
            )?;
            for dim in 0..stroke.dims() {
                let values: Vec<f64> = stroke.coordinate(dim).collect();
                series(
                    rec,
                    &format!("series/demos/demo_{d}/stroke_{s}/{}", dim_name(dim)),
                    stroke.times(),
                    &values,
                )?;
            }
            strokes += 1;
        }
    }
    Ok(strokes)
}

/// The selection's word for why a demo was set aside.
pub fn reason_name(reason: lfd::input::selection::ExclusionReason) -> &'static str {
    match reason {
        lfd::input::selection::ExclusionReason::OtherMotion => "other_motion",
        lfd::input::selection::ExclusionReason::Outlier => "outlier",
    }
}

/// The skill: every mixture's components and EM history, the GMR mean ± 2σ, the rollout.
pub fn log_skill(rec: &RecordingStream, skill: &Skill) -> Result<usize, ViewerError> {
    let mut components = 0;
    for (s, stroke) in skill.strokes.iter().enumerate() {
        for mixture in &stroke.mixtures {
            let base = format!("mixtures/stroke_{s}/{}", dim_name(mixture.dim));
            for (k, component) in mixture.components.iter().enumerate() {
                let (ComponentReport::Gaussian { weight, .. }
                | ComponentReport::Acag { weight, .. }) = component;
                let (strips, label, color): (Vec<Vec<[f32; 2]>>, String, u32) =
                    match ComponentShape::of(component, &mixture.scaling) {
                        ComponentShape::Gaussian { mean, covariance } => (
                            vec![
                                strip2(gaussian_ellipse(mean, covariance, 1.0, 64)),
                                strip2(gaussian_ellipse(mean, covariance, 2.0, 64)),
                            ],
                            format!("gaussian w={weight:.2}"),
                            0x4E79A7FF,
                        ),
                        ComponentShape::Acag(shape) => (
                            vec![
                                strip2(shape.axis(2.0, 64)),
                                strip2(shape.outline(1.0, 64)),
                                strip2(shape.outline(2.0, 64)),
                            ],
                            format!("acag w={weight:.2}"),
                            0xE15759FF,
                        ),
                    };
                let n = strips.len();
                rec.log_static(
                    format!("{base}/component_{k}"),
                    &LineStrips2D::new(strips)
                        .with_colors(vec![color; n])
                        .with_labels(vec![label; n]),
                )?;
                components += 1;
            }
            let steps: Vec<i64> = (0..mixture.history.len() as i64).collect();
            rec.send_columns(
                format!("{base}/log_likelihood"),
                [TimeColumn::new_sequence("step", steps)],
                Scalars::new(mixture.history.iter().copied()).columns_of_unit_batches()?,
            )?;
        }
        // GMR mean and ±2σ band over time, and the mean path on the paper.
        let gmr = &stroke.gmr;
        for dim in 0..skill.dims {
            let mean: Vec<f64> = gmr.mean.iter().map(|m| m[dim]).collect();
            let sd: Vec<f64> = gmr.var.iter().map(|v| v[dim].max(0.0).sqrt()).collect();
            let base = format!("series/gmr/stroke_{s}/{}", dim_name(dim));
            series(rec, &format!("{base}/mean"), &gmr.t, &mean)?;
            let upper: Vec<f64> = mean.iter().zip(&sd).map(|(m, s)| m + 2.0 * s).collect();
            let lower: Vec<f64> = mean.iter().zip(&sd).map(|(m, s)| m - 2.0 * s).collect();
            series(rec, &format!("{base}/upper"), &gmr.t, &upper)?;
            series(rec, &format!("{base}/lower"), &gmr.t, &lower)?;
        }
        if skill.dims >= 2 {
            let path = gmr.mean.iter().map(|m| [m[0], m[1]]);
            rec.log_static(
                format!("paper/gmr/stroke_{s}"),
                &paper_line(path, 0x59A14FFF, 0.0005),
            )?;
            let rollout = stroke.rollout.p.iter().map(|p| [p[0], p[1]]);
            rec.log_static(
                format!("paper/rollout/stroke_{s}"),
                &paper_line(rollout, 0x000000FF, 0.0006),
            )?;
        }
    }
    // The whole reproduction over time, strokes joined by their pen-up moves.
    if let Ok(trajectory) = skill.rollout(&lfd::RolloutRequest::default()) {
        for dim in 0..skill.dims {
            let values: Vec<f64> = trajectory.p.iter().map(|p| p[dim]).collect();
            series(
                rec,
                &format!("series/rollout/{}", dim_name(dim)),
                &trajectory.t,
                &values,
            )?;
        }
    }
    Ok(components)
}

/// The robot: joint angles over time, the arm's links from forward kinematics, the paper,
/// and the pen-down trace (in the base frame and on the paper).
pub fn log_robot(
    rec: &RecordingStream,
    joints: &JointTrajectory,
    chain: &Chain,
    plane: &PlaneFrame,
) -> Result<usize, ViewerError> {
    let index: Vec<usize> = chain
        .joint_names()
        .iter()
        .map(|name| {
            joints.names.iter().position(|n| n == name).ok_or_else(|| {
                ViewerError::Input(format!("the joint trajectory has no joint {name}"))
            })
        })
        .collect::<Result<_, _>>()?;
    let rows: Vec<Vec<f64>> = joints
        .positions
        .iter()
        .map(|row| index.iter().map(|&i| row[i]).collect())
        .collect();
    for (j, name) in chain.joint_names().iter().enumerate() {
        let values: Vec<f64> = rows.iter().map(|q| q[j]).collect();
        series(rec, &format!("robot/joints/{name}"), &joints.t, &values)?;
    }
    // The skeleton at 20 Hz is plenty to watch and keeps the file small.
    let stride = ((0.05 / (joints.t.get(1).copied().unwrap_or(0.01) - joints.t[0]).max(1e-3))
        .round() as usize)
        .max(1);
    for (k, q) in rows.iter().enumerate().step_by(stride) {
        let links: Vec<[f32; 3]> = chain
            .link_poses(q)
            .iter()
            .map(|l| {
                let t = l.pose.translation.vector;
                [t.x as f32, t.y as f32, t.z as f32]
            })
            .chain(std::iter::once({
                let tip = chain.tool_pose(q).translation.vector;
                [tip.x as f32, tip.y as f32, tip.z as f32]
            }))
            .collect();
        rec.set_duration_secs("time", joints.t[k]);
        rec.log(
            "robot/arm",
            &LineStrips3D::new([links])
                .with_colors([0x6B6B6BFF])
                .with_radii([0.01]),
        )?;
    }
    rec.reset_time();
    let corners = [
        [0.0, 0.0],
        [0.15, 0.0],
        [0.15, 0.15],
        [0.0, 0.15],
        [0.0, 0.0],
    ];
    let outline: Vec<[f32; 3]> = corners
        .iter()
        .map(|c| {
            let p = plane.to_base(*c, 0.0);
            [p.x as f32, p.y as f32, p.z as f32]
        })
        .collect();
    rec.log_static(
        "robot/plane",
        &LineStrips3D::new([outline]).with_colors([0xBBBBBBFF]),
    )?;
    let runs = trace_runs(&rows, &joints.pen_down, chain, plane);
    let strokes3: Vec<Vec<[f32; 3]>> = runs
        .iter()
        .map(|r| {
            r.iter()
                .map(|(_, b)| [b[0] as f32, b[1] as f32, b[2] as f32])
                .collect()
        })
        .collect();
    let strokes2: Vec<Vec<[f32; 2]>> = runs
        .iter()
        .map(|r| strip2(r.iter().map(|(xy, _)| *xy)))
        .collect();
    rec.log_static(
        "robot/pen_trace",
        &LineStrips3D::new(strokes3).with_colors([0x000000FF]),
    )?;
    rec.log_static(
        "paper/pen_trace",
        &LineStrips2D::new(strokes2)
            .with_colors([0xE15759FF])
            .with_radii([0.0004]),
    )?;
    Ok(rows.len())
}

/// Where the pen tip touched the paper (within 0.5 mm, while commanded down), as runs of
/// (paper xy, base-frame point).
fn trace_runs(
    rows: &[Vec<f64>],
    pen_down: &[bool],
    chain: &Chain,
    plane: &PlaneFrame,
) -> Vec<Vec<([f64; 2], [f64; 3])>> {
    let mut runs: Vec<Vec<([f64; 2], [f64; 3])>> = Vec::new();
    let mut previous = false;
    for (q, down) in rows.iter().zip(pen_down) {
        let tip = chain.tool_pose(q).translation.vector;
        let (xy, height) = plane.to_paper(&quill_bridge::nalgebra::Point3::from(tip));
        let touching = *down && height.abs() < 5e-4;
        if touching {
            if !previous {
                runs.push(Vec::new());
            }
            if let Some(run) = runs.last_mut() {
                run.push((xy, [tip.x, tip.y, tip.z]));
            }
        }
        previous = touching;
    }
    runs
}

/// The pen-down runs the robot wrote, on the paper (joints reordered to the chain's).
pub fn pen_runs(joints: &JointTrajectory, chain: &Chain, plane: &PlaneFrame) -> Vec<Vec<[f64; 2]>> {
    let index: Option<Vec<usize>> = chain
        .joint_names()
        .iter()
        .map(|name| joints.names.iter().position(|n| n == name))
        .collect();
    let Some(index) = index else {
        return Vec::new();
    };
    let rows: Vec<Vec<f64>> = joints
        .positions
        .iter()
        .map(|row| index.iter().map(|&i| row[i]).collect())
        .collect();
    trace_runs(&rows, &joints.pen_down, chain, plane)
        .into_iter()
        .map(|r| r.into_iter().map(|(xy, _)| xy).collect())
        .collect()
}

/// The pen-down runs of the skill's default rollout: what was asked to be written.
pub fn requested_runs(skill: &Skill) -> Vec<Vec<[f64; 2]>> {
    let Ok(trajectory) = skill.rollout(&lfd::RolloutRequest::default()) else {
        return Vec::new();
    };
    let mut runs: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut previous = false;
    for (p, down) in trajectory.p.iter().zip(&trajectory.pen_down) {
        if *down {
            if !previous {
                runs.push(Vec::new());
            }
            if let Some(run) = runs.last_mut() {
                run.push([p[0], p.get(1).copied().unwrap_or(0.0)]);
            }
        }
        previous = *down;
    }
    runs
}

/// Logs everything given into `rec`.
pub fn log_all(
    rec: &RecordingStream,
    skill: Option<&Skill>,
    demos: Option<&DemoSet>,
    robot: Option<(&JointTrajectory, &Chain, &PlaneFrame)>,
) -> Result<Summary, ViewerError> {
    let mut summary = Summary::default();
    if let Some(demos) = demos {
        summary.demo_strokes = log_demos(rec, demos, skill.map(|s| &s.selection))?;
    }
    if let Some(skill) = skill {
        summary.components = log_skill(rec, skill)?;
        summary.skill_strokes = skill.strokes.len();
    }
    if let Some((joints, chain, plane)) = robot {
        summary.joint_samples = log_robot(rec, joints, chain, plane)?;
    }
    Ok(summary)
}

/// Renders into an in-memory `.rrd` (what the server serves for a job).
pub fn render_bytes(
    skill: Option<&Skill>,
    demos: Option<&DemoSet>,
    robot: Option<(&JointTrajectory, &Chain, &PlaneFrame)>,
) -> Result<(Vec<u8>, Summary), ViewerError> {
    let (rec, storage) = rerun::RecordingStreamBuilder::new("quill").memory()?;
    let summary = log_all(&rec, skill, demos, robot)?;
    let bytes = storage.drain_as_bytes()?;
    Ok((bytes, summary))
}
