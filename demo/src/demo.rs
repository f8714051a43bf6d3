//! `quill-demo`: the whole loop on embedded defaults, no setup. A SQLite store in
//! `./quill-demo/`, the HTTP server on 127.0.0.1, a loopback Zenoh peer, the bridge with the
//! simulated Baxter (or, with `--robot panda`, a simulated Franka Emika Panda): the shipped
//! demonstrations go up through the real HTTP API, a learning job runs (followed with a
//! progress bar), a rollout goes to the robot (`baxter-left` or `panda`), the bridge writes it
//! in simulation, and the recording and figures land in `quill-demo/`.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use quill_bridge::trajectory::JOINTS_FORMAT;
use quill_bridge::{BridgeConfig, JointTrajectory, Simulator};
use quill_client::Client;
use quill_server::config::ServerConfig;
use quill_wire::JobState;
use quill_wire::api::CreateSkill;
use quill_wire::{BridgeState, JointState, PenSample, StatusEvent, Trajectory};
use serde::Deserialize;

/// Arguments of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The shipped character: `u6c38` (永), `u53e3` (口) or `u4eba` (人).
    #[arg(long, default_value = "u6c38", value_parser = ["u6c38", "u53e3", "u4eba"])]
    pub character: String,
    /// Demonstrations per set: 3 or 7.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(3..=7))]
    pub demos: u8,
    /// Where the store, recording and figures go.
    #[arg(long, default_value = "quill-demo")]
    pub dir: PathBuf,
    /// HTTP listen address (port 0 picks a free one). By default a free port, or with
    /// `--keep-serving` the server's own default, 127.0.0.1:8080, so that Quill Studio is at
    /// http://127.0.0.1:8080/.
    #[arg(long)]
    pub listen: Option<std::net::SocketAddr>,
    /// Keep the server (and the simulated robot) running afterwards, until Ctrl-C. The
    /// server then listens where `quill-server serve` does by default (HTTP on
    /// 127.0.0.1:8080, Zenoh on tcp/127.0.0.1:7447), so that the other programs' defaults
    /// reach it.
    #[arg(long)]
    pub keep_serving: bool,
    /// The simulated robot: Baxter's left arm, or a Franka Emika Panda.
    #[arg(long, default_value = "baxter", value_parser = ["baxter", "panda"])]
    pub robot: String,
    /// Write a text instead of one character: the three shipped characters (永, 口, 人) are
    /// learned as the glyphs they write, and the text is composed by the server
    /// (`POST /v1/writings`) and written by the simulated robot as one checked plan. Spaces
    /// advance, `\n` breaks the line.
    #[arg(long)]
    pub text: Option<String>,
    /// With `--text`: a character's box, m.
    #[arg(long, default_value_t = 0.03)]
    pub r#box: f64,
    /// With `--text`: the sample step, s (each skill's own by default). A fine step makes a
    /// long text more than one trajectory holds, so that it is cut into parts.
    #[arg(long)]
    pub dt: Option<f64>,
}

fn shipped(character: &str, demos: u8) -> Result<&'static str> {
    Ok(match (character, demos) {
        ("u6c38", 3) => include_str!("../../data/u6c38_n3.json"),
        ("u6c38", 7) => include_str!("../../data/u6c38_n7.json"),
        ("u53e3", 3) => include_str!("../../data/u53e3_n3.json"),
        ("u53e3", 7) => include_str!("../../data/u53e3_n7.json"),
        ("u4eba", 3) => include_str!("../../data/u4eba_n3.json"),
        ("u4eba", 7) => include_str!("../../data/u4eba_n7.json"),
        _ => bail!("the shipped sets have 3 or 7 demonstrations"),
    })
}

/// What a subscriber callback collects for the main task.
type Shared<T> = Arc<Mutex<Vec<T>>>;

fn free_port() -> Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// Subscribes `session` to `key`, pushing onto `sink` what `read` makes of each payload
/// (payloads it cannot read are passed over).
async fn gather<T: Send + 'static>(
    session: &zenoh::Session,
    key: String,
    sink: &Shared<T>,
    read: impl Fn(&[u8]) -> Option<T> + Send + Sync + 'static,
) -> Result<zenoh::pubsub::Subscriber<()>> {
    let sink = Arc::clone(sink);
    session
        .declare_subscriber(key)
        .callback(move |sample| {
            if let (Some(item), Ok(mut all)) = (read(&sample.payload().to_bytes()), sink.lock()) {
                all.push(item);
            }
        })
        .await
        .map_err(|e| anyhow!("zenoh: {e}"))
}

/// Segments (their two ends) by grid cell.
type Buckets = std::collections::HashMap<(i64, i64), Vec<([f64; 2], [f64; 2])>>;

/// The segments of a set of polylines bucketed on a square grid, so that the distance from
/// each sample of a long trace is looked up among a few neighbours instead of the whole path
/// (a 40-character text is some 180,000 segments).
struct SegmentGrid {
    cell_m: f64,
    cells: Buckets,
    paths: Vec<Vec<[f64; 2]>>,
}

impl SegmentGrid {
    fn new(paths: &[Vec<[f64; 2]>], cell_m: f64) -> SegmentGrid {
        let mut cells = Buckets::new();
        let index = |v: f64| (v / cell_m).floor() as i64;
        for path in paths {
            for w in path.windows(2) {
                let (a, b) = (w[0], w[1]);
                for i in index(a[0].min(b[0]))..=index(a[0].max(b[0])) {
                    for j in index(a[1].min(b[1]))..=index(a[1].max(b[1])) {
                        cells.entry((i, j)).or_default().push((a, b));
                    }
                }
            }
        }
        SegmentGrid {
            cell_m,
            cells,
            paths: paths.to_vec(),
        }
    }

    /// Distance from `point` to the nearest segment, m. A segment nearer than one cell has
    /// its nearest point in the point's cell or a neighbour, where it is bucketed; farther
    /// (a stray), the whole path is searched.
    fn distance(&self, point: [f64; 2]) -> f64 {
        let (i, j) = (
            (point[0] / self.cell_m).floor() as i64,
            (point[1] / self.cell_m).floor() as i64,
        );
        let mut best = f64::INFINITY;
        for di in -1..=1 {
            for dj in -1..=1 {
                for (a, b) in self.cells.get(&(i + di, j + dj)).into_iter().flatten() {
                    best = best.min(lfd::geometry::distance_to_segment(point, *a, *b));
                }
            }
        }
        if best < self.cell_m {
            best
        } else {
            distance_to(point, &self.paths)
        }
    }
}

/// Distance from a point to a set of polylines, m.
fn distance_to(point: [f64; 2], paths: &[Vec<[f64; 2]>]) -> f64 {
    paths
        .iter()
        .map(|path| lfd::geometry::distance_to_polyline(point, path))
        .fold(f64::INFINITY, f64::min)
}

fn mean_distance(points: &[[f64; 2]], paths: &[Vec<[f64; 2]>]) -> f64 {
    points.iter().map(|p| distance_to(*p, paths)).sum::<f64>() / points.len().max(1) as f64
}

/// The clean reference path the shipped hanzi sets carry beside their demonstrations.
#[derive(Debug, Default, Deserialize)]
struct ShippedSet {
    #[serde(default)]
    reference: Option<ReferencePath>,
}

#[derive(Debug, Default, Deserialize)]
struct ReferencePath {
    strokes: Vec<ReferenceStroke>,
}

#[derive(Debug, Default, Deserialize)]
struct ReferenceStroke {
    xy: Vec<[f64; 2]>,
}

/// A progress bar on a terminal; elsewhere (a log, CI, a pipe), where a bar would not be
/// drawn, a line at every tenth of the way, so that a long step never goes silent.
struct Meter {
    bar: ProgressBar,
    label: &'static str,
    plain: bool,
    tenths: Option<u64>,
}

impl Meter {
    fn new(label: &'static str) -> Meter {
        let plain = !std::io::IsTerminal::is_terminal(&std::io::stderr());
        let bar = if plain {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(100)
        };
        bar.set_style(
            ProgressStyle::with_template(&format!("{label} {{bar:40}} {{percent:>3}}% {{msg}}"))
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Meter {
            bar,
            label,
            plain,
            tenths: None,
        }
    }

    /// Shows `fraction` (0 to 1) done, with what is happening.
    fn set(&mut self, fraction: f64, message: &str) {
        let percent = (100.0 * fraction).clamp(0.0, 100.0) as u64;
        self.bar.set_position(percent);
        self.bar.set_message(message.to_string());
        let tenths = percent / 10;
        if self.plain && self.tenths.is_none_or(|t| tenths > t) {
            self.tenths = Some(tenths);
            eprintln!("{} {:>3}% {message}", self.label.trim_end(), tenths * 10);
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Runs `demo`.
pub fn run(args: DemoArgs) -> Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(demo(args))
}

async fn demo(args: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let data = shipped(&args.character, args.demos)?;
    std::fs::create_dir_all(&args.dir)
        .with_context(|| format!("creating {}", args.dir.display()))?;
    let (listen, port) = if args.keep_serving {
        (
            args.listen
                .unwrap_or(std::net::SocketAddr::from(([127, 0, 0, 1], 8080))),
            7447,
        )
    } else {
        (
            args.listen
                .unwrap_or(std::net::SocketAddr::from(([127, 0, 0, 1], 0))),
            free_port()?,
        )
    };
    // A router with gossip, as `serve`'s default is: peers connected to it (the simulated
    // robot here, a recorder or `teach` started by hand) hear each other.
    let server_zenoh = format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }}, scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: true }} }} }}"#
    );
    let robot_zenoh = format!(
        r#"{{ mode: "peer", connect: {{ endpoints: ["tcp/127.0.0.1:{port}"] }}, listen: {{ endpoints: ["tcp/127.0.0.1:0"] }}, scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: true }} }} }}"#
    );
    let server = quill_server::start(ServerConfig {
        listen,
        data_dir: args.dir.clone(),
        zenoh_json5: Some(server_zenoh),
        ..ServerConfig::default()
    })
    .await
    .context("starting the server")?;
    let base = format!("http://{}", server.addr);
    eprintln!(
        "server on {base} (store in {}), Zenoh on tcp/127.0.0.1:{port}",
        args.dir.display()
    );

    // The robot side: the bridge and the simulated arm on one session.
    let arm = if args.robot == "panda" {
        quill_bridge::Arm::Panda
    } else {
        quill_bridge::Arm::Left
    };
    let bridge_config = BridgeConfig {
        zenoh_json5: Some(robot_zenoh.clone()),
        ..BridgeConfig::for_arm(arm)
    };
    let robot_name = bridge_config.robot.clone();
    let robot_session = zenoh::open(bridge_config.zenoh_config().map_err(|e| anyhow!(e))?)
        .await
        .map_err(|e| anyhow!("zenoh: {e}"))?;
    let (simulator, bridge) = Simulator::with_bridge(&bridge_config, robot_session.clone()).await?;
    let keys = bridge_config.keys();

    // Watch the robot: status events, joint states and the pen.
    let statuses: Shared<StatusEvent> = Arc::default();
    let states: Shared<(f64, Vec<f64>)> = Arc::default();
    let pen: Shared<(f64, bool)> = Arc::default();
    // Peers do not route for each other: the watcher shares the robot's session.
    let watcher = robot_session.clone();
    let status_sub = gather(
        &watcher,
        keys.status(),
        &statuses,
        StatusEvent::from_payload,
    )
    .await?;
    let state_sub = gather(&watcher, keys.joint_states(), &states, |bytes| {
        let state = serde_json::from_slice::<JointState>(bytes).ok()?;
        Some((state.stamp, state.positions))
    })
    .await?;
    let pen_sub = gather(&watcher, keys.pen(), &pen, |bytes| {
        let sample = serde_json::from_slice::<PenSample>(bytes).ok()?;
        Some((sample.stamp, sample.down))
    })
    .await?;

    // Upload and learn through the real HTTP API.
    let quill = Client::new(base.clone());
    if let Some(text) = &args.text {
        let written = write_text(
            &quill,
            text,
            (args.r#box, args.dt),
            &robot_name,
            &statuses,
            &states,
            &pen,
            &bridge_config,
            &args.dir,
        )
        .await;
        drop((status_sub, state_sub, pen_sub));
        let running = (server, bridge, simulator, robot_session);
        if let Err(e) = written {
            // Stopped before the error goes out, so that the error is the last word.
            shut_down(false, &base, port, &robot_name, running).await?;
            return Err(e);
        }
        return shut_down(args.keep_serving, &base, port, &robot_name, running).await;
    }
    let demo_set = lfd::DemoSet::from_json(data)?;
    let name = demo_set.name.clone();
    let (skill_id, learned, learn_s) = learn_shipped(&quill, data, None).await?;

    // Roll out to the robot; the server publishes on quill/robots/{robot}/trajectory.
    tokio::time::sleep(Duration::from_millis(800)).await;
    let rollout: Trajectory = quill
        .rollout(&skill_id, &serde_json::json!({ "robot": robot_name }))
        .await?
        .body;
    let rollout_id = rollout.rollout.clone();
    let mut bar = Meter::new("writing ");
    let execute_started = Instant::now();
    let report = loop {
        let last = statuses
            .lock()
            .ok()
            .and_then(|s| s.iter().rev().find(|e| e.trajectory == rollout_id).cloned());
        if let Some(event) = last {
            bar.set(event.progress, event.state.as_str());
            match event.state {
                BridgeState::Done => {
                    break statuses.lock().ok().and_then(|s| {
                        s.iter()
                            .find(|e| e.state == BridgeState::Accepted)
                            .and_then(|e| e.report.clone())
                    });
                }
                BridgeState::Rejected | BridgeState::Stopped => bail!(
                    "the bridge {}: {}",
                    event.state.as_str(),
                    event.reason.unwrap_or_default()
                ),
                _ => {}
            }
        }
        let heard = statuses.lock().map(|s| !s.is_empty()).unwrap_or(false);
        if !heard && execute_started.elapsed() > Duration::from_secs(10) {
            bail!(
                "the bridge never answered the rollout on {}",
                keys.trajectory()
            );
        }
        if execute_started.elapsed() > Duration::from_secs(180) {
            bail!("the robot did not finish within 3 minutes");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    let execute_s = executed(&bar, execute_started).await;

    let joints = recorded_joints(&states, &pen, &bridge_config)?;
    let chain = bridge_config.pen_chain()?;
    let plane = bridge_config.plane.frame()?;
    let written = quill_viewer::record::pen_runs(&joints, &chain, &plane);
    let requested = quill_viewer::record::requested_runs(&learned);
    let trace: Vec<[f64; 2]> = written.iter().flatten().copied().collect();
    let requested_all: Vec<Vec<[f64; 2]>> =
        vec![(0..rollout.t.len()).map(|i| rollout.xy(i)).collect()];
    let trace_error_max = trace
        .iter()
        .map(|p| distance_to(*p, &requested_all))
        .fold(0.0, f64::max);
    let trace_error_mean = mean_distance(&trace, &requested_all);

    // Quality against the clean reference path of the data set.
    let reference: Vec<Vec<[f64; 2]>> = serde_json::from_str::<ShippedSet>(data)
        .ok()
        .and_then(|set| set.reference)
        .map(|path| path.strokes.into_iter().map(|s| s.xy).collect())
        .unwrap_or_default();
    let learned_points: Vec<[f64; 2]> = requested.iter().flatten().copied().collect();
    let demo_points: Vec<[f64; 2]> = demo_set
        .demos
        .iter()
        .flat_map(|d| d.strokes.iter())
        .flat_map(|s| (0..s.len()).map(move |i| [s.point(i)[0], s.point(i)[1]]))
        .collect();

    // The recording and the figures.
    let rrd = args.dir.join("quill-demo.rrd");
    let rec = rerun::RecordingStreamBuilder::new("quill").save(&rrd)?;
    quill_viewer::log_all(
        &rec,
        Some(&learned),
        Some(&demo_set),
        Some((&joints, &chain, &plane)),
    )?;
    rec.flush_blocking()?;
    drop(rec);
    let figures = quill_viewer::figures::write_figures(
        &args.dir.join("figures"),
        &learned,
        Some(&demo_set),
        Some((&requested, &written)),
    )?;

    println!(
        "\nQuill demo: {name} ({} demonstrations)",
        demo_set.demos.len()
    );
    if !reference.is_empty() {
        println!(
            "  fit quality: the learned path lies {:.2} mm from the clean reference on average (the demonstrations: {:.2} mm)",
            1e3 * mean_distance(&learned_points, &reference),
            1e3 * mean_distance(&demo_points, &reference)
        );
    }
    println!(
        "  learning: {learn_s:.2} s through the job queue ({:.0} ms of learning)",
        learned.stats.learn_ms
    );
    if let Some(report) = report {
        println!(
            "  robot: plan of {:.1} s (slowed {:.2}× for the arm's limits), executed in {execute_s:.1} s on the simulated {robot_name}",
            report.duration_s, report.slowdown
        );
    }
    println!(
        "  pen trace: {} strokes written, {:.3} mm from the requested path on average, {:.3} mm at most",
        written.len(),
        1e3 * trace_error_mean,
        1e3 * trace_error_max
    );
    println!(
        "  recording: {}  (open it with: rerun {}; rerun 0.36.3: pip install rerun-sdk==0.36.3, see docs/viewer.md)",
        rrd.display(),
        rrd.display()
    );
    for file in &figures {
        println!("  figure: {}", file.display());
    }
    println!("  total: {:.1} s", started.elapsed().as_secs_f64());

    drop((status_sub, state_sub, pen_sub));
    shut_down(
        args.keep_serving,
        &base,
        port,
        &robot_name,
        (server, bridge, simulator, robot_session),
    )
    .await
}

/// The server, the bridge, the simulator and the robot's session.
type Running = (
    quill_server::RunningServer,
    quill_bridge::Bridge,
    Simulator,
    zenoh::Session,
);

/// Keeps serving until Ctrl-C when asked to, then stops everything.
async fn shut_down(
    keep_serving: bool,
    base: &str,
    port: u16,
    robot_name: &str,
    (server, bridge, simulator, robot_session): Running,
) -> Result<()> {
    if keep_serving {
        println!(
            "\nQuill Studio: {base}/ (the API on {base}/v1, its reference at {base}/docs; Zenoh tcp/127.0.0.1:{port}, robot {robot_name} simulated); Ctrl-C stops"
        );
        quill_process::shutdown_signal().await;
    }
    // The server goes first: the bridge leaving a running server is worth a warning in its
    // log, and here it is only the demo ending.
    server.shutdown().await;
    bridge.shutdown().await?;
    simulator.shutdown().await?;
    let _ = robot_session.close().await;
    Ok(())
}

/// What the robot did, as a joint trajectory with the pen's contact.
fn recorded_joints(
    states: &Shared<(f64, Vec<f64>)>,
    pen: &Shared<(f64, bool)>,
    bridge_config: &BridgeConfig,
) -> Result<JointTrajectory> {
    let recorded = states.lock().map(|s| s.clone()).unwrap_or_default();
    let contacts = pen.lock().map(|s| s.clone()).unwrap_or_default();
    let t0 = recorded.first().map_or(0.0, |s| s.0);
    let mut joints = JointTrajectory {
        format: JOINTS_FORMAT.into(),
        robot: bridge_config.model.name.clone(),
        arm: bridge_config.model.arm.name().into(),
        names: bridge_config.pen_chain()?.joint_names().to_vec(),
        t: Vec::new(),
        positions: Vec::new(),
        pen_down: Vec::new(),
    };
    let mut last_t = f64::NEG_INFINITY;
    for (stamp, q) in &recorded {
        let t = stamp - t0;
        if t > last_t && q.len() == joints.names.len() {
            let down = contacts
                .iter()
                .min_by(|a, b| (a.0 - stamp).abs().total_cmp(&(b.0 - stamp).abs()))
                .is_some_and(|c| c.1);
            joints.t.push(t);
            joints.positions.push(q.clone());
            joints.pen_down.push(down);
            last_t = t;
        }
    }
    Ok(joints)
}

/// The shipped characters a text is written with, and their sets.
const SHIPPED_GLYPHS: [(&str, &str); 3] = [
    ("永", include_str!("../../data/u6c38_n3.json")),
    ("口", include_str!("../../data/u53e3_n3.json")),
    ("人", include_str!("../../data/u4eba_n3.json")),
];

/// Creates a skill that writes `glyph` (when given), uploads `data` and learns it; returns
/// the skill's id, the learned skill and the seconds that took, the progress shown on a bar.
async fn learn_shipped(
    quill: &Client,
    data: &str,
    glyph: Option<&str>,
) -> Result<(String, lfd::Skill, f64)> {
    let demo_set = lfd::DemoSet::from_json(data)?;
    let name = demo_set.name.clone();
    let skill = quill
        .create_skill(&CreateSkill {
            name: name.clone(),
            glyph: glyph.map(str::to_string),
            config: None,
        })
        .await?;
    let skill_id = skill.id;
    let uploaded = quill.upload_demos(&skill_id, data).await?;
    eprintln!(
        "uploaded {} demonstrations of {name} to skill {skill_id}",
        uploaded.demos.len()
    );
    let mixtures = (demo_set.stroke_count() * demo_set.dims()).max(1) as f64;
    let learn_started = Instant::now();
    let job = quill.start_job(&skill_id).await?;
    let job_id = job.id;
    let mut bar = Meter::new("learning");
    let job = quill
        .wait_for_job_with(&job_id, Duration::from_secs(600), |job| {
            let fraction = job
                .progress
                .mixtures_done
                .map_or(0.0, |done| done as f64 / mixtures);
            bar.set(fraction, job.progress.stage.as_deref().unwrap_or_default());
        })
        .await?;
    if job.state != JobState::Succeeded {
        bail!(
            "the learning job {}: {}",
            job.state,
            job.error.unwrap_or_default()
        );
    }
    bar.finish();
    let learn_s = learn_started.elapsed().as_secs_f64();
    let model = quill.model(&skill_id).await?;
    let learned = lfd::Skill::from_json(&model)?;
    eprintln!(
        "learned {name} in {learn_s:.2} s (job {job_id}, {} strokes)",
        learned.strokes.len()
    );
    Ok((skill_id, learned, learn_s))
}

/// `--text`: learns the shipped characters as glyphs, has the server compose `text` and the
/// simulated robot write it; prints what was written and how close to the composed path.
#[allow(clippy::too_many_arguments)]
async fn write_text(
    quill: &Client,
    text: &str,
    (box_m, dt): (f64, Option<f64>),
    robot_name: &str,
    statuses: &Shared<StatusEvent>,
    states: &Shared<(f64, Vec<f64>)>,
    pen: &Shared<(f64, bool)>,
    bridge_config: &BridgeConfig,
    dir: &std::path::Path,
) -> Result<()> {
    let started = Instant::now();
    for (glyph, data) in SHIPPED_GLYPHS {
        learn_shipped(quill, data, Some(glyph)).await?;
    }
    tokio::time::sleep(Duration::from_millis(800)).await;
    let request = serde_json::json!({
        "text": text,
        "robot": robot_name,
        "dt": dt,
        "layout": {"origin": [0.0, 0.1], "box": box_m, "spacing": box_m / 6.0,
                   "line_height": box_m * 4.0 / 3.0},
    });
    let composed = quill.write(&request).await?.body;
    let ids: Vec<String> = composed.parts.iter().map(|p| p.rollout.clone()).collect();
    eprintln!(
        "writing {}: {} characters in {} part(s), {:.1} s of writing",
        composed.writing,
        composed.characters.len(),
        ids.len(),
        composed
            .parts
            .iter()
            .map(Trajectory::duration_s)
            .sum::<f64>()
    );
    let mut bar = Meter::new("writing ");
    let execute_started = Instant::now();
    let reports: Vec<quill_wire::PlanReport> = loop {
        let events = statuses.lock().map(|s| s.clone()).unwrap_or_default();
        if let Some(bad) = events.iter().find(|e| {
            ids.contains(&e.trajectory)
                && matches!(e.state, BridgeState::Rejected | BridgeState::Stopped)
        }) {
            bail!(
                "the bridge {} the writing: {}",
                bad.state.as_str(),
                bad.reason.clone().unwrap_or_default()
            );
        }
        let done = ids
            .iter()
            .filter(|id| {
                events
                    .iter()
                    .any(|e| &e.trajectory == *id && e.state == BridgeState::Done)
            })
            .count();
        let running = events
            .iter()
            .rev()
            .find(|e| ids.contains(&e.trajectory))
            .map_or(0.0, |e| {
                if e.state == BridgeState::Done {
                    0.0
                } else {
                    e.progress
                }
            });
        bar.set(
            (done as f64 + running) / ids.len() as f64,
            &format!("part {} of {}", (done + 1).min(ids.len()), ids.len()),
        );
        if done == ids.len() {
            break events
                .iter()
                .filter(|e| ids.contains(&e.trajectory) && e.state == BridgeState::Accepted)
                .filter_map(|e| e.report.clone())
                .collect();
        }
        if events.is_empty() && execute_started.elapsed() > Duration::from_secs(10) {
            bail!("the bridge never answered the writing");
        }
        if execute_started.elapsed() > Duration::from_secs(1800) {
            bail!("the robot did not finish within 30 minutes");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    let execute_s = executed(&bar, execute_started).await;
    let joints = recorded_joints(states, pen, bridge_config)?;
    let chain = bridge_config.pen_chain()?;
    let plane = bridge_config.plane.frame()?;
    let written = quill_viewer::record::pen_runs(&joints, &chain, &plane);
    let trace: Vec<[f64; 2]> = written.iter().flatten().copied().collect();
    let composed_paths: Vec<Vec<[f64; 2]>> = composed
        .parts
        .iter()
        .map(|p| (0..p.t.len()).map(|i| p.xy(i)).collect())
        .collect();
    let rrd = dir.join("quill-demo-text.rrd");
    let rec = rerun::RecordingStreamBuilder::new("quill").save(&rrd)?;
    quill_viewer::log_all(&rec, None, None, Some((&joints, &chain, &plane)))?;
    rec.flush_blocking()?;
    drop(rec);
    println!(
        "\nQuill demo: {text:?} ({} characters)",
        composed.characters.len()
    );
    let plan_s: f64 = reports.iter().map(|r| r.duration_s).sum();
    println!(
        "  robot: {} part(s), planned to {plan_s:.1} s for the arm's limits, executed in {execute_s:.1} s on the simulated {robot_name}",
        ids.len()
    );
    let grid = SegmentGrid::new(&composed_paths, 0.005);
    let distances: Vec<f64> = trace.iter().map(|p| grid.distance(*p)).collect();
    println!(
        "  pen trace: {} strokes written, {:.3} mm from the composed path on average, {:.3} mm at most",
        written.len(),
        1e3 * distances.iter().sum::<f64>() / distances.len().max(1) as f64,
        1e3 * distances.iter().copied().fold(0.0, f64::max)
    );
    println!("  recording: {}", rrd.display());
    println!("  total: {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}

/// Ends an execution's progress bar; returns how long it ran (s), once the last joint states
/// and pen samples (published just after the end) have had 200 ms to arrive.
async fn executed(bar: &Meter, started: Instant) -> f64 {
    bar.finish();
    let execute_s = started.elapsed().as_secs_f64();
    tokio::time::sleep(Duration::from_millis(200)).await;
    execute_s
}
