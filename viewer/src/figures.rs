//! PNG figures with `plotters` (bitmap backend, the embedded DejaVu Sans Mono font, no system
//! libraries): the demonstrations; conventional mixtures with 3, 5 and 10 components beside the
//! generalized one with 2 on the same data (the paper's Figs. 4–5); every mixture's
//! components with their principal axes (Fig. 10); GMR and DMP over the demos (Fig. 11); and
//! the robot's pen trace against the requested path.

use std::path::{Path, PathBuf};
use std::sync::Once;

use lfd::align::align;
use lfd::skill::{ComponentReport, MixtureReport};
use lfd::{DemoSet, LearnConfig, ModelKind, Skill};
use plotters::prelude::*;

use crate::error::ViewerError;
use crate::shapes::{ComponentShape, gaussian_ellipse};

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes = include_bytes!("../assets/DejaVuSansMono.ttf");
        // The font is ours and valid; a failure would only lose the labels.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

fn figure_error(e: impl std::fmt::Display) -> ViewerError {
    ViewerError::Figure(e.to_string())
}

const PALETTE: [RGBColor; 7] = [
    RGBColor(0x4E, 0x79, 0xA7),
    RGBColor(0xF2, 0x8E, 0x2B),
    RGBColor(0x59, 0xA1, 0x4F),
    RGBColor(0xB0, 0x7A, 0xA1),
    RGBColor(0x76, 0xB7, 0xB2),
    RGBColor(0xED, 0xC9, 0x48),
    RGBColor(0xFF, 0x9D, 0xA7),
];
const GAUSSIAN: RGBColor = RGBColor(0x4E, 0x79, 0xA7);
const ACAG: RGBColor = RGBColor(0xE1, 0x57, 0x59);

/// The name as the embedded font can draw it: non-ASCII characters (the hanzi) as `U+XXXX`.
fn printable(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii() {
                c.to_string()
            } else {
                format!("U+{:04X}", c as u32)
            }
        })
        .collect()
}

/// Bounds of a set of points with a margin, never empty.
fn bounds(points: impl Iterator<Item = [f64; 2]>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in points {
        if p[0].is_finite() && p[1].is_finite() {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
    }
    if !(x0 < x1) {
        (x0, x1) = (x0.min(0.0) - 0.5, x1.max(0.0) + 0.5);
    }
    if !(y0 < y1) {
        (y0, y1) = (y0.min(0.0) - 0.5, y1.max(0.0) + 0.5);
    }
    let (mx, my) = (0.05 * (x1 - x0), 0.05 * (y1 - y0));
    ((x0 - mx, x1 + mx), (y0 - my, y1 + my))
}

/// Square bounds (equal scale on both axes) for paper views.
fn square(((x0, x1), (y0, y1)): ((f64, f64), (f64, f64))) -> ((f64, f64), (f64, f64)) {
    let half = 0.5 * (x1 - x0).max(y1 - y0);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    ((cx - half, cx + half), (cy - half, cy + half))
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    x_label: &str,
    y_label: &str,
) -> Result<Chart<'a, 'b>, ViewerError> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(48)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(figure_error)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(figure_error)?;
    Ok(chart)
}

fn line(chart: &mut Chart, points: Vec<[f64; 2]>, style: ShapeStyle) -> Result<(), ViewerError> {
    chart
        .draw_series(LineSeries::new(
            points.into_iter().map(|p| (p[0], p[1])),
            style,
        ))
        .map_err(figure_error)?;
    Ok(())
}

/// Whether the skill learned from demo `d` (every demo of a skill from before selection).
fn used(skill: &Skill, d: usize) -> bool {
    skill.selection.used.is_empty() || skill.selection.used.contains(&d)
}

/// The aligned (t, x_d) points of one stroke, as the mixtures were fitted on them (the
/// demos the skill learned from).
fn aligned_points(demos: &DemoSet, skill: &Skill, stroke: usize, dim: usize) -> Vec<[f64; 2]> {
    let config: &LearnConfig = &skill.config;
    let strokes: Vec<_> = demos
        .demos
        .iter()
        .enumerate()
        .filter(|(d, _)| used(skill, *d))
        .filter_map(|(_, d)| d.strokes.get(stroke))
        .collect();
    if strokes.is_empty() {
        return Vec::new();
    }
    let dims = strokes[0].dims();
    let aligned = align(&strokes, config.align, config.dtw_band);
    aligned
        .demos
        .iter()
        .flat_map(|d| {
            d.t.iter()
                .enumerate()
                .map(move |(i, &t)| [t, d.p[i * dims + dim]])
        })
        .collect()
}

fn draw_components(
    chart: &mut Chart,
    mixture: &MixtureReport,
    axes: bool,
) -> Result<(), ViewerError> {
    for component in &mixture.components {
        match ComponentShape::of(component, &mixture.scaling) {
            ComponentShape::Gaussian { mean, covariance } => {
                line(
                    chart,
                    gaussian_ellipse(mean, covariance, 1.0, 72),
                    GAUSSIAN.stroke_width(2),
                )?;
                line(
                    chart,
                    gaussian_ellipse(mean, covariance, 2.0, 72),
                    GAUSSIAN.mix(0.5).stroke_width(1),
                )?;
                if axes {
                    // The principal axis: the major axis of the 2σ ellipse.
                    let ellipse = gaussian_ellipse(mean, covariance, 2.0, 4);
                    line(chart, vec![ellipse[0], ellipse[2]], BLACK.stroke_width(1))?;
                }
            }
            ComponentShape::Acag(shape) => {
                line(chart, shape.outline(1.0, 72), ACAG.stroke_width(2))?;
                line(chart, shape.outline(2.0, 72), ACAG.mix(0.5).stroke_width(1))?;
                line(
                    chart,
                    shape.axis(2.0, 72),
                    BLACK.stroke_width(if axes { 2 } else { 1 }),
                )?;
            }
        }
    }
    Ok(())
}

fn draw_points(chart: &mut Chart, points: &[[f64; 2]]) -> Result<(), ViewerError> {
    chart
        .draw_series(
            points
                .iter()
                .map(|p| Circle::new((p[0], p[1]), 1, RGBColor(120, 120, 120).filled())),
        )
        .map_err(figure_error)?;
    Ok(())
}

/// A white `size` (px) PNG canvas at `path`, with the labels' font registered.
fn canvas(
    path: &Path,
    size: (u32, u32),
) -> Result<DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>, ViewerError> {
    register_font();
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(figure_error)?;
    Ok(root)
}

/// The square around every demo's strokes on the paper.
fn paper_range(demos: &DemoSet) -> ((f64, f64), (f64, f64)) {
    let all = demos
        .demos
        .iter()
        .flat_map(|d| d.strokes.iter())
        .flat_map(|s| (0..s.len()).map(move |i| [s.point(i)[0], s.point(i)[1]]));
    square(bounds(all))
}

fn save(root: &DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<(), ViewerError> {
    root.present().map_err(figure_error)
}

/// `demos.png`: every demo's strokes on the paper, one colour per demo.
pub fn demos_figure(demos: &DemoSet, path: &Path) -> Result<(), ViewerError> {
    let root = canvas(path, (800, 800))?;
    let mut chart = chart(
        &root,
        &format!(
            "{}: {} demonstrations",
            printable(&demos.name),
            demos.demos.len()
        ),
        paper_range(demos),
        "x (m)",
        "y (m)",
    )?;
    for (d, demo) in demos.demos.iter().enumerate() {
        for stroke in &demo.strokes {
            let points = (0..stroke.len())
                .map(|i| [stroke.point(i)[0], stroke.point(i)[1]])
                .collect();
            line(
                &mut chart,
                points,
                PALETTE[d % PALETTE.len()].stroke_width(2),
            )?;
        }
    }
    drop(chart);
    save(&root)
}

/// The stroke and coordinate whose generalized mixture holds the most bent AcaG (the data the
/// paper's Figs. 4–5 are about); stroke 0, x when none is bent.
fn most_curved(skill: &Skill) -> (usize, usize) {
    let mut best = (0, 0, 0.0);
    for (s, stroke) in skill.strokes.iter().enumerate() {
        for mixture in &stroke.mixtures {
            for component in &mixture.components {
                if let ComponentReport::Acag { a, sigma1, .. } = component {
                    let bend = a.abs() * sigma1;
                    if bend > best.2 {
                        best = (s, mixture.dim, bend);
                    }
                }
            }
        }
    }
    (best.0, best.1)
}

/// `mixtures.png`: GMM with 3, 5 and 10 components and the generalized mixture with 2 on
/// the same aligned data of one stroke and coordinate.
pub fn mixtures_figure(
    demos: &DemoSet,
    skill: &Skill,
    path: &Path,
) -> Result<(usize, usize), ViewerError> {
    let (stroke, dim) = most_curved(skill);
    let points = aligned_points(demos, skill, stroke, dim);
    let variants = [
        (ModelKind::Gmm, 3),
        (ModelKind::Gmm, 5),
        (ModelKind::Gmm, 10),
        (ModelKind::Ggmm, 2),
    ];
    let root = canvas(path, (1600, 440))?;
    let panels = root.split_evenly((1, 4));
    let range = bounds(points.iter().copied());
    for ((model, k), area) in variants.iter().zip(panels.iter()) {
        let mut config = skill.config.clone();
        config.model = *model;
        config.components = lfd::ComponentCount::Fixed(*k);
        let fitted = lfd::learn(demos, &config).map_err(|e| ViewerError::Input(e.to_string()))?;
        let mixture = fitted.strokes[stroke]
            .mixtures
            .iter()
            .find(|m| m.dim == dim)
            .ok_or_else(|| ViewerError::Input("no mixture for that coordinate".into()))?;
        let name = match model {
            ModelKind::Gmm => format!("GMM, K = {k}"),
            ModelKind::Ggmm => format!("generalized, K = {k}"),
        };
        let title = format!("{name}: log L = {:.0}", mixture.log_likelihood);
        let mut chart = chart(
            area,
            &title,
            range,
            "t (s)",
            &format!("{} (m)", ["x", "y"].get(dim).unwrap_or(&"p")),
        )?;
        draw_points(&mut chart, &points)?;
        draw_components(&mut chart, mixture, false)?;
    }
    save(&root)?;
    Ok((stroke, dim))
}

/// `components.png`: every mixture of the skill with its components' principal axes.
pub fn components_figure(demos: &DemoSet, skill: &Skill, path: &Path) -> Result<(), ViewerError> {
    let rows = skill.strokes.len().max(1);
    let cols = skill.dims.max(1);
    let root = canvas(path, (500 * cols as u32, 300 * rows as u32))?;
    let panels = root.split_evenly((rows, cols));
    for (s, stroke) in skill.strokes.iter().enumerate() {
        for mixture in &stroke.mixtures {
            let Some(area) = panels.get(s * cols + mixture.dim) else {
                continue;
            };
            let points = aligned_points(demos, skill, s, mixture.dim);
            let name = ["x", "y"].get(mixture.dim).unwrap_or(&"p");
            let mut chart = chart(
                area,
                &format!(
                    "stroke {s}, {name}(t): {} components",
                    mixture.components.len()
                ),
                bounds(points.iter().copied()),
                "t (s)",
                &format!("{name} (m)"),
            )?;
            draw_points(&mut chart, &points)?;
            draw_components(&mut chart, mixture, true)?;
        }
    }
    save(&root)
}

/// `gmr_dmp.png`: the demos (light grey; those the selection set aside in light red), the
/// GMR mean of every stroke, and the DMP rollout.
pub fn gmr_dmp_figure(demos: &DemoSet, skill: &Skill, path: &Path) -> Result<(), ViewerError> {
    let root = canvas(path, (800, 800))?;
    let mut chart = chart(
        &root,
        &format!(
            "{}: demos, GMR mean (green), DMP rollout (black){}",
            printable(&skill.name),
            if skill.selection.excluded.is_empty() {
                ""
            } else {
                ", set aside (red)"
            }
        ),
        paper_range(demos),
        "x (m)",
        "y (m)",
    )?;
    for (d, demo) in demos.demos.iter().enumerate() {
        let color = if used(skill, d) {
            RGBColor(170, 170, 170)
        } else {
            RGBColor(235, 150, 150)
        };
        for stroke in &demo.strokes {
            line(
                &mut chart,
                (0..stroke.len())
                    .map(|i| [stroke.point(i)[0], stroke.point(i)[1]])
                    .collect(),
                color.stroke_width(1),
            )?;
        }
    }
    for stroke in &skill.strokes {
        line(
            &mut chart,
            stroke.gmr.mean.iter().map(|m| [m[0], m[1]]).collect(),
            RGBColor(0x59, 0xA1, 0x4F).stroke_width(4),
        )?;
        line(
            &mut chart,
            stroke.rollout.p.iter().map(|p| [p[0], p[1]]).collect(),
            BLACK.stroke_width(2),
        )?;
    }
    drop(chart);
    save(&root)
}

/// `pen_trace.png`: the requested pen-down path against what the robot's pen wrote.
pub fn pen_trace_figure(
    requested: &[Vec<[f64; 2]>],
    written: &[Vec<[f64; 2]>],
    path: &Path,
) -> Result<(), ViewerError> {
    let root = canvas(path, (800, 800))?;
    let all = requested.iter().chain(written).flatten().copied();
    let mut chart = chart(
        &root,
        "requested path (grey) and the robot's pen trace (red)",
        square(bounds(all)),
        "x (m)",
        "y (m)",
    )?;
    for stroke in requested {
        line(
            &mut chart,
            stroke.clone(),
            RGBColor(150, 150, 150).stroke_width(6),
        )?;
    }
    for stroke in written {
        line(&mut chart, stroke.clone(), ACAG.stroke_width(2))?;
    }
    drop(chart);
    save(&root)
}

/// A pen-down run on the paper, m.
pub type Run = Vec<[f64; 2]>;

/// Writes every figure the inputs allow into `dir`; returns the files written.
pub fn write_figures(
    dir: &Path,
    skill: &Skill,
    demos: Option<&DemoSet>,
    trace: Option<(&[Run], &[Run])>,
) -> Result<Vec<PathBuf>, ViewerError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| ViewerError::Figure(format!("{}: {e}", dir.display())))?;
    let mut written = Vec::new();
    if let Some(demos) = demos {
        let file = dir.join("demos.png");
        demos_figure(demos, &file)?;
        written.push(file);
        let file = dir.join("mixtures.png");
        mixtures_figure(demos, skill, &file)?;
        written.push(file);
        let file = dir.join("components.png");
        components_figure(demos, skill, &file)?;
        written.push(file);
        let file = dir.join("gmr_dmp.png");
        gmr_dmp_figure(demos, skill, &file)?;
        written.push(file);
    }
    if let Some((requested, pen)) = trace {
        let file = dir.join("pen_trace.png");
        pen_trace_figure(requested, pen, &file)?;
        written.push(file);
    }
    Ok(written)
}
