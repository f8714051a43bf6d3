//! Splice benchmarks (issue 42): how long the bridge takes to replace the rest of a running
//! plan when the sheet moves.
//!
//! The plan: Baxter's left arm writing 永 (the shipped reference path of
//! `data/u6c38_n3.json`, 2 cm/s with the pen down, 1 s pen-up moves between strokes) on the
//! default writing plane. At 40 % of its commands, the sheet moves by (2 cm, 1 cm) and 10°:
//! [`quill_bridge::splice::splice_plane`] solves the rest again (IK warm-started from the old
//! postures, on both cores), blends it in and checks it.
//!
//! 1. 40 trials, timed as the bridge times them (`checked_ms`, from the request to the
//!    checked splice; `ik_ms`, the IK in it): p50, p99 and max printed as a table, and
//!    written to `$CARGO_TARGET_DIR/quill-bench/splice.json`.
//! 2. Criterion: the same splice, and a speed change (`retime`, 2×) at the same switch.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use criterion::Criterion;
use quill_bridge::splice::{retime, splice_plane};
use quill_bridge::{Arm, Chain, JointPlan, PenTool, PlanSettings, WritingPlane, plan};

const TRIALS: usize = 40;
const PEN_SPEED_M_S: f64 = 0.02;
const PEN_UP_S: f64 = 1.0;
const RATE_HZ: f64 = 100.0;

/// Minimum-jerk progress, 0 → 1.
fn ease(u: f64) -> f64 {
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

/// The point `s` metres along the polyline `xy`.
fn along(xy: &[[f64; 2]], cumulative: &[f64], s: f64) -> [f64; 2] {
    let k = cumulative
        .partition_point(|&c| c <= s)
        .clamp(1, xy.len() - 1);
    let (a, b) = (xy[k - 1], xy[k]);
    let span = (cumulative[k] - cumulative[k - 1]).max(1e-12);
    let u = ((s - cumulative[k - 1]) / span).clamp(0.0, 1.0);
    [a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u]
}

/// 永's reference strokes as a paper trajectory: each stroke eased along its length at
/// [`PEN_SPEED_M_S`] on average, straight pen-up moves between them.
fn yong() -> quill_wire::Trajectory {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/u6c38_n3.json"
    ))
    .expect("the shipped 永 data");
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (mut t, mut p, mut pen_down) = (Vec::new(), Vec::new(), Vec::new());
    let mut clock = 0.0;
    let mut push = |at: f64, xy: [f64; 2], down: bool, t: &mut Vec<f64>| {
        t.push(at);
        p.push(vec![xy[0], xy[1]]);
        pen_down.push(down);
    };
    let mut last: Option<[f64; 2]> = None;
    for stroke in value["reference"]["strokes"].as_array().unwrap() {
        let xy: Vec<[f64; 2]> = stroke["xy"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| [q[0].as_f64().unwrap(), q[1].as_f64().unwrap()])
            .collect();
        if let Some(from) = last {
            let steps = (PEN_UP_S * RATE_HZ) as usize;
            for i in 1..steps {
                let u = ease(i as f64 / steps as f64);
                let at = [
                    from[0] + (xy[0][0] - from[0]) * u,
                    from[1] + (xy[0][1] - from[1]) * u,
                ];
                clock += 1.0 / RATE_HZ;
                push(clock, at, false, &mut t);
            }
            clock += 1.0 / RATE_HZ;
        }
        let mut cumulative = vec![0.0];
        for w in xy.windows(2) {
            let step = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            cumulative.push(cumulative.last().unwrap() + step);
        }
        let length = *cumulative.last().unwrap();
        let steps = ((length / PEN_SPEED_M_S) * RATE_HZ).ceil().max(2.0) as usize;
        for i in 0..=steps {
            let s = length * ease(i as f64 / steps as f64);
            if i > 0 {
                clock += 1.0 / RATE_HZ;
            }
            push(clock, along(&xy, &cumulative, s), true, &mut t);
        }
        last = xy.last().copied();
    }
    quill_wire::Trajectory {
        format: quill_wire::TRAJECTORY_FORMAT.into(),
        skill: "u6c38 reference".into(),
        rollout: String::new(),
        frame: "paper".into(),
        t,
        p,
        pen_down,
        writing: None,
        continues: None,
    }
}

fn percentile(sorted: &[f64], fraction: f64) -> f64 {
    let rank = (fraction * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn main() {
    let chain = Chain::baxter(Arm::Left)
        .unwrap()
        .with_tool(PenTool::default().tool_frame());
    let sheet = WritingPlane::default();
    let settings = PlanSettings::default();
    let posture = [-0.6, -0.5, -0.2, 1.3, 0.2, 0.9, 0.0];
    let planned: JointPlan = plan(
        &chain,
        &sheet.frame().unwrap(),
        &yong(),
        &posture,
        &settings,
    )
    .expect("永 plans on the default sheet");
    let from = planned.path_start + (planned.positions.len() - planned.path_start) * 2 / 5;
    let moved = sheet
        .moved([0.02, 0.01], 10f64.to_radians())
        .frame()
        .unwrap();
    let rest = planned.positions.len() - from;

    let (mut checked, mut ik) = (Vec::new(), Vec::new());
    let mut blend_s = 0.0;
    for _ in 0..TRIALS {
        let splice = splice_plane(&chain, &planned, from, &moved, &settings, Instant::now())
            .expect("the moved sheet is within reach");
        checked.push(splice.report.checked_ms);
        ik.push(splice.report.ik_ms);
        blend_s = splice.report.blend_s;
    }
    checked.sort_by(f64::total_cmp);
    ik.sort_by(f64::total_cmp);
    let checks: Vec<f64> = {
        let mut c: Vec<f64> = checked.iter().zip(&ik).map(|(c, i)| c - i).collect();
        c.sort_by(f64::total_cmp);
        c
    };
    println!(
        "\nSplice on a moved sheet (2 cm, 1 cm, 10°) at 40 % of 永: {} commands in the plan, \
         {rest} in the rest, blend {blend_s:.2} s, {TRIALS} trials",
        planned.positions.len()
    );
    println!("| figure | p50 | p99 | max |");
    println!("|---|---|---|---|");
    for (name, values) in [
        ("request → checked splice (checked_ms)", &checked),
        ("IK of the rest (ik_ms)", &ik),
        ("blend and checks (the difference)", &checks),
    ] {
        println!(
            "| {name} | {:.1} ms | {:.1} ms | {:.1} ms |",
            percentile(values, 0.5),
            percentile(values, 0.99),
            values[values.len() - 1]
        );
    }
    let target_dir = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let out = std::path::Path::new(&target_dir).join("quill-bench");
    if std::fs::create_dir_all(&out).is_ok() {
        let json = serde_json::json!({
            "plan_commands": planned.positions.len(), "rest_commands": rest,
            "trials": TRIALS, "blend_s": blend_s,
            "checked_ms": {"p50": percentile(&checked, 0.5), "p99": percentile(&checked, 0.99),
                "max": checked[checked.len() - 1]},
            "ik_ms": {"p50": percentile(&ik, 0.5), "p99": percentile(&ik, 0.99),
                "max": ik[ik.len() - 1]},
        });
        let _ = std::fs::write(
            out.join("splice.json"),
            serde_json::to_string_pretty(&json).unwrap(),
        );
    }

    let mut criterion = Criterion::default()
        .configure_from_args()
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));
    let mut group = criterion.benchmark_group("splice/yong_at_40_percent");
    group.throughput(criterion::Throughput::Elements(rest as u64));
    group.bench_function("moved_sheet", |b| {
        b.iter(|| splice_plane(&chain, &planned, from, &moved, &settings, Instant::now()).ok())
    });
    group.bench_function("speed_2x", |b| {
        b.iter(|| retime(&chain, &planned, from, 2.0, &settings, Instant::now()).ok())
    });
    group.finish();
    criterion.final_summary();
}
