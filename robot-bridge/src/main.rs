//! `quill-bridge`: runs beside a robot. `run` subscribes to trajectories on Zenoh, plans and
//! checks them, and streams joint commands (with `--sim`, to a simulated Baxter in the same
//! process); `ik` plans a trajectory file offline; `teach` records a dragged demonstration
//! and uploads it to the server; `sheet` moves the sheet (its pose on the robot's `plane`
//! key, as a tracker would send it), so that live adaptation can be tried without a camera.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use quill_bridge::teach::{RecordingLimits, TeachSettings, teach};
use quill_bridge::{Arm, Bridge, BridgeConfig, JointTrajectory, Simulator, paper_trajectory, plan};

#[derive(Debug, Subcommand)]
enum Command {
    /// Execute trajectories from Zenoh until SIGINT or SIGTERM.
    Run(RunArgs),
    /// Plan a trajectory file offline: joint trajectory out, or (`--check`) the report only.
    Ik(IkArgs),
    /// Record a dragged demonstration from the robot's joint states and upload it.
    Teach(TeachArgs),
    /// Move the sheet: publish its pose on `{prefix}/robots/{robot}/plane`, shifted and turned
    /// from the configured `[plane]`, at once or sliding there as a tracker reports it.
    Sheet(SheetArgs),
}

/// Options shared by every subcommand.
#[derive(Debug, Args)]
struct Common {
    /// Bridge configuration (TOML); every field optional.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Robot name in the key space (default `baxter-{arm}`, or `panda`).
    #[arg(long)]
    robot: Option<String>,
    /// The shipped arm: `left` or `right` (Baxter), or `panda` (Franka Emika Panda).
    #[arg(long)]
    arm: Option<Arm>,
    /// A URDF file instead of the shipped Baxter model (with --base and --tip).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Base link of the chain.
    #[arg(long)]
    base: Option<String>,
    /// Tip link of the chain.
    #[arg(long)]
    tip: Option<String>,
    /// The paper's origin in the base frame, m: `x,y,z`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    plane_origin: Option<Vec<f64>>,
    /// Zenoh configuration file (JSON5); loopback peer to 127.0.0.1:7447 by default.
    #[arg(long)]
    zenoh: Option<PathBuf>,
    /// Key prefix.
    #[arg(long)]
    prefix: Option<String>,
}

impl Common {
    fn config(&self) -> Result<BridgeConfig> {
        let mut config = match &self.config {
            Some(path) => BridgeConfig::from_file(path).map_err(anyhow::Error::msg)?,
            // The shipped arm's robot name, model and writing plane.
            None => BridgeConfig::for_arm(self.arm.unwrap_or(Arm::Left)),
        };
        if let Some(arm) = self.arm {
            config.model.arm = arm;
        }
        if let Some(robot) = &self.robot {
            config.robot.clone_from(robot);
        }
        if let Some(urdf) = &self.urdf {
            config.model.urdf = Some(urdf.clone());
        }
        if let Some(base) = &self.base {
            config.model.base_link = Some(base.clone());
        }
        if let Some(tip) = &self.tip {
            config.model.tip_link = Some(tip.clone());
        }
        if let Some(origin) = &self.plane_origin {
            let [x, y, z] = origin[..] else {
                bail!(
                    "--plane-origin takes three numbers, x,y,z in m; got {}",
                    origin.len()
                );
            };
            config.plane.origin_m = [x, y, z];
        }
        if let Some(zenoh) = &self.zenoh {
            config.zenoh = Some(zenoh.clone());
        }
        if let Some(prefix) = &self.prefix {
            config.prefix.clone_from(prefix);
        }
        Ok(config)
    }
}

#[derive(Debug, Args)]
struct RunArgs {
    #[command(flatten)]
    common: Common,
    /// Run a simulated Baxter in the same process.
    #[arg(long)]
    sim: bool,
    /// Control rate, Hz.
    #[arg(long)]
    rate: Option<f64>,
    /// Also publish `baxter_core_msgs/JointCommand` ROS1 bytes for zenoh-bridge-ros1.
    #[arg(long)]
    ros1: bool,
    /// Queue trajectories that arrive while busy (default: reject them).
    #[arg(long)]
    queue: bool,
}

#[derive(Debug, Args)]
struct IkArgs {
    /// A trajectory document (architecture.md §5), frame `paper`.
    trajectory: PathBuf,
    #[command(flatten)]
    common: Common,
    /// Where to write the joint trajectory (`quill.joints/1`); standard output if absent.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only check: print the reachability and limit report.
    #[arg(long)]
    check: bool,
    /// The robot's posture to start from, rad (comma-separated); Baxter's neutral by default.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    from: Option<Vec<f64>>,
}

#[derive(Debug, Args)]
struct TeachArgs {
    #[command(flatten)]
    common: Common,
    /// The skill that receives the demonstration.
    #[arg(long)]
    skill: String,
    /// Stop recording after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// Stop when no joint state arrived for this many seconds.
    #[arg(long, default_value_t = 2.0)]
    idle: f64,
    /// The pen counts as on the paper up to this height, m.
    #[arg(long, default_value_t = 1e-3)]
    contact_height: f64,
}

#[derive(Debug, Args)]
struct SheetArgs {
    #[command(flatten)]
    common: Common,
    /// How far the sheet slides along its own x and y, m: `x,y`.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "0,0"
    )]
    shift_m: Vec<f64>,
    /// How far it turns about its normal, degrees (counter-clockwise from the pen's side).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    turn_deg: f64,
    /// Slide there over this many seconds, reporting the pose as it goes (at once if absent).
    #[arg(long)]
    slide_s: Option<f64>,
    /// How often the pose is reported while sliding, Hz (a camera's 30 by default).
    #[arg(long, default_value_t = 30.0)]
    rate_hz: f64,
}

fn main() {
    let cli = quill_process::parse_command_line!(Command, "quill-bridge");
    cli.log.init("info");
    let result = match cli.command {
        Command::Run(args) => run(args),
        Command::Ik(args) => ik(args),
        Command::Teach(args) => teach_command(args),
        Command::Sheet(args) => sheet(args),
    };
    quill_process::exit_on_error("quill-bridge", result);
}

fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("tokio runtime")
}

fn run(args: RunArgs) -> Result<()> {
    let mut config = args.common.config()?;
    if let Some(rate) = args.rate {
        config.plan.control_rate_hz = rate;
    }
    if args.ros1 {
        config.ros1.enabled = true;
    }
    if args.queue {
        config.busy = quill_bridge::BusyPolicy::Queue;
    }
    let zenoh_config = config.zenoh_config().map_err(anyhow::Error::msg)?;
    runtime()?.block_on(async move {
        let session = zenoh::open(zenoh_config)
            .await
            .map_err(anyhow::Error::msg)?;
        let (simulator, bridge) = if args.sim {
            let (simulator, bridge) = Simulator::with_bridge(&config, session.clone()).await?;
            (Some(simulator), bridge)
        } else {
            (None, Bridge::start(config.clone(), session.clone()).await?)
        };
        let keys = config.keys();
        let _server = quill_bridge::server_watch::watch(&session, &config.prefix, "quill-bridge")
            .await
            .map_err(anyhow::Error::msg)?;
        tracing::info!(
            trajectory = %keys.trajectory(),
            commands = %keys.joint_command(),
            status = %keys.status(),
            sim = args.sim,
            "quill-bridge ready"
        );
        let handle = bridge.shutdown_handle();
        let bridge_task = tokio::spawn(bridge.join());
        tokio::select! {
            _ = quill_process::shutdown_signal() => {
                let _ = handle.send(true);
            }
            _ = handle.closed() => {}
        }
        let outcome = bridge_task.await.context("bridge task")?;
        if let Some(simulator) = simulator {
            simulator.shutdown().await?;
        }
        session.close().await.map_err(anyhow::Error::msg)?;
        outcome?;
        Ok(())
    })
}

fn ik(args: IkArgs) -> Result<()> {
    let config = args.common.config()?;
    let chain = config.pen_chain()?;
    let plane = config.plane.frame()?;
    let bytes = std::fs::read(&args.trajectory)
        .with_context(|| format!("reading {}", args.trajectory.display()))?;
    let trajectory =
        paper_trajectory(&bytes).with_context(|| args.trajectory.display().to_string())?;
    let from = match args.from {
        Some(q) => q,
        None if chain.dof() == 7 => config.model.arm.neutral().to_vec(),
        None => chain.mid_range(),
    };
    chain.check_positions(&from).context("--from")?;
    let plan = match plan(&chain, &plane, &trajectory, &from, &config.plan) {
        Ok(plan) => plan,
        Err(rejection) => {
            if args.check {
                println!(
                    "{}",
                    serde_json::json!({ "accepted": false, "reason": rejection.to_string() })
                );
            }
            bail!("rejected: {rejection}");
        }
    };
    if args.check {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "accepted": true, "report": plan.report })
            )?
        );
        return Ok(());
    }
    eprintln!(
        "planned {} commands at {} Hz ({:.2} s, slow-down {:.2}×, max IK error {:.1e} m)",
        plan.positions.len(),
        config.plan.control_rate_hz,
        plan.report.duration_s,
        plan.report.slowdown,
        plan.report.max_ik_error_m
    );
    let joints = JointTrajectory::from_plan(&config.model.name, config.model.arm.name(), plan);
    let text = serde_json::to_string(&joints)?;
    quill_process::write_output(args.out.as_deref(), &text)?;
    Ok(())
}

fn teach_command(args: TeachArgs) -> Result<()> {
    let config = args.common.config()?;
    let zenoh_config = config.zenoh_config().map_err(anyhow::Error::msg)?;
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(anyhow::anyhow!("--{name} must be positive, got {v}"))
        }
    };
    let seconds = quill_process::seconds_option;
    let limits = RecordingLimits {
        duration: args.duration.map(|d| seconds("duration", d)).transpose()?,
        idle: seconds("idle", args.idle)?,
    };
    let settings = TeachSettings {
        contact_height_m: positive("contact-height", args.contact_height)?,
        ..TeachSettings::default()
    };
    runtime()?.block_on(async move {
        let (stop, stop_rx) = tokio::sync::watch::channel(false);
        tokio::spawn(async move {
            quill_process::shutdown_signal().await;
            let _ = stop.send(true);
        });
        let outcome = teach(
            &config,
            zenoh_config,
            &args.skill,
            limits,
            &settings,
            stop_rx,
        )
        .await?;
        eprintln!(
            "recorded {} joint states, {} strokes",
            outcome.samples, outcome.strokes
        );
        println!("{}", outcome.reply);
        Ok(())
    })
}

/// The most a `sheet` command slides or turns the sheet: 1 m and 180°, so that a slip of the
/// finger is refused here rather than by the bridge.
const MAX_SHEET_SHIFT_M: f64 = 1.0;

/// The longest slide, s: ten minutes of poses.
const MAX_SLIDE_S: f64 = 600.0;

fn sheet(args: SheetArgs) -> Result<()> {
    let config = args.common.config()?;
    let [dx, dy] = args.shift_m[..] else {
        bail!(
            "--shift-m takes two numbers, x,y in m; got {}",
            args.shift_m.len()
        );
    };
    if !(dx.is_finite() && dy.is_finite() && dx.hypot(dy) <= MAX_SHEET_SHIFT_M) {
        bail!("--shift-m {dx},{dy} must be finite and at most {MAX_SHEET_SHIFT_M} m long");
    }
    if !(args.turn_deg.is_finite() && args.turn_deg.abs() <= 180.0) {
        bail!("--turn-deg {} must lie in [-180, 180]", args.turn_deg);
    }
    let slide_s = args
        .slide_s
        .map(|s| quill_process::seconds_option("slide-s", s))
        .transpose()?;
    if slide_s.is_some_and(|s| s.as_secs_f64() > MAX_SLIDE_S) {
        bail!("--slide-s must be at most {MAX_SLIDE_S} s");
    }
    if !(args.rate_hz.is_finite() && (1.0..=1000.0).contains(&args.rate_hz)) {
        bail!("--rate-hz {} must lie in [1, 1000]", args.rate_hz);
    }
    // Checked before anything is sent: a pose the bridge would refuse is refused here.
    config.plane.frame()?;
    let target = |fraction: f64| {
        config.plane.moved(
            [dx * fraction, dy * fraction],
            (args.turn_deg * fraction).to_radians(),
        )
    };
    target(1.0).frame()?;
    let zenoh_config = config.zenoh_config().map_err(anyhow::Error::msg)?;
    let key = config.keys().plane();
    runtime()?.block_on(async move {
        let session = zenoh::open(zenoh_config)
            .await
            .map_err(anyhow::Error::msg)?;
        let poses = match slide_s {
            Some(duration) => ((duration.as_secs_f64() * args.rate_hz).ceil() as usize).max(1),
            None => 1,
        };
        let mut ticks =
            tokio::time::interval(std::time::Duration::from_secs_f64(1.0 / args.rate_hz));
        let mut last = String::new();
        for k in 1..=poses {
            ticks.tick().await;
            last = serde_json::to_string(&target(k as f64 / poses as f64).pose())?;
            session
                .put(&key, last.clone())
                .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                .await
                .map_err(anyhow::Error::msg)?;
        }
        eprintln!("sent {poses} sheet pose(s) on {key}");
        println!("{last}");
        session.close().await.map_err(anyhow::Error::msg)?;
        Ok(())
    })
}
