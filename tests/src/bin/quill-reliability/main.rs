//! Quill's reliability runs (docs/reliability.md), each against the real programs on
//! loopback: the server killed with SIGKILL at random moments during uploads and jobs, the
//! Zenoh router killed and restarted under a server and a bridge, a robot whose joint state
//! goes stale while it writes, and a soak of mixed traffic. Each prints its figures and exits
//! non-zero when a check fails. `scripts/faults.sh` and `scripts/soak.sh` run them.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail, ensure};
use clap::{Parser, Subcommand};
use quill_testkit::site::Site;
use quill_testkit::{data, free_port, open, router_config};
use quill_wire::JobState;

mod soak;

#[derive(Parser)]
#[command(about = "Quill's fault and load runs against its real programs on loopback")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// SIGKILL the server at random moments during uploads and jobs, CYCLES times, then
    /// check that every acknowledged upload is stored unchanged and every acknowledged job
    /// ended once, `succeeded` or `failed` with a reason.
    KillServer {
        #[arg(long, default_value_t = 20)]
        cycles: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Kill the Zenoh router under a server and a bridge (simulated Baxter) and restart it,
    /// CYCLES times; after each restart the robot must be seen again and a rollout written.
    RestartRouter {
        #[arg(long, default_value_t = 10)]
        cycles: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// A robot whose joint state stops while it writes, CYCLES times: the bridge must stop
    /// it and then hold still.
    StaleRobot {
        #[arg(long, default_value_t = 10)]
        cycles: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Mixed traffic (uploads, jobs, rollouts, model reads) for SECONDS: throughput,
    /// latency percentiles, errors and the server's memory.
    Soak(soak::SoakArgs),
    /// Run a Zenoh router on 127.0.0.1:PORT until killed (used by restart-router).
    #[command(hide = true)]
    Router {
        #[arg(long)]
        port: u16,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async {
        match cli.command {
            Command::KillServer { cycles, seed } => kill_server(cycles, seed).await,
            Command::RestartRouter { cycles, seed } => restart_router(cycles, seed).await,
            Command::StaleRobot { cycles, seed } => stale_robot(cycles, seed).await,
            Command::Soak(args) => soak::run(args).await,
            Command::Router { port } => {
                let router = zenoh::open(
                    zenoh::Config::from_json5(&router_config(port)).map_err(anyhow::Error::msg)?,
                )
                .await
                .map_err(anyhow::Error::msg)?;
                tokio::signal::ctrl_c().await?;
                router.close().await.map_err(anyhow::Error::msg)?;
                Ok(())
            }
        }
    })
}

/// Uniform in `lo..hi` from the learning core's seeded generator: the same seed, the same
/// run.
pub fn between(random: &mut lfd::random::Rng, lo: u64, hi: u64) -> u64 {
    lo + random.below((hi - lo).max(1) as usize) as u64
}

/// The single demonstrations of a shipped set, each as its own upload body.
pub fn single_demos(file: &str) -> Result<Vec<String>> {
    let set: serde_json::Value = serde_json::from_str(&data(file))?;
    let demos = set["demos"].as_array().context("a demo set")?;
    Ok(demos
        .iter()
        .map(|d| serde_json::json!({ "strokes": d["strokes"] }).to_string())
        .collect())
}

/// Job settings of different cost, from a few milliseconds to about a second.
const JOB_SETTINGS: [&str; 3] = [
    r#"{"model": "gmm", "components": 3, "restarts": 1}"#,
    "{}",
    r#"{"components": "auto", "max_components": 4}"#,
];

/// What one kill-server cycle's clients had acknowledged.
#[derive(Default)]
struct Acknowledged {
    skills: Vec<String>,
    /// (skill, demo id, index into the demo bodies).
    demos: Vec<(String, String, usize)>,
    /// (skill, job id).
    jobs: Vec<(String, String)>,
}

async fn kill_server(cycles: usize, seed: u64) -> Result<()> {
    let site = Site::start("kill-server").await;
    let port = free_port();
    let bodies = Arc::new(single_demos("u4eba_n7.json")?);
    let mut random = lfd::random::Rng::new(seed);
    let mut acked = Acknowledged::default();
    let mut failed_requests = 0usize;
    let started = Instant::now();
    for cycle in 0..cycles {
        let (mut server, api) = site.server_on(port, false);
        api.wait_up(&mut server).await;
        let (status, skill) = api.post("/v1/skills", r#"{"name": "人"}"#).await;
        ensure!(status == 201, "creating a skill: {status} {skill}");
        let skill = skill["id"].as_str().context("skill id")?.to_string();
        acked.skills.push(skill.clone());
        let (status, ids) = api
            .post(&format!("/v1/skills/{skill}/demos"), &bodies[0])
            .await;
        ensure!(status == 201, "first upload: {status} {ids}");
        acked.demos.push((
            skill.clone(),
            ids["demos"][0].as_str().context("demo id")?.into(),
            0,
        ));

        // Three clients upload single demos and start jobs until the server dies under them.
        let api = Arc::new(api);
        let stop = Arc::new(AtomicBool::new(false));
        let mut clients = Vec::new();
        for worker in 0..3u64 {
            let (api, stop, bodies, skill) = (
                Arc::clone(&api),
                Arc::clone(&stop),
                Arc::clone(&bodies),
                skill.clone(),
            );
            let mut random = lfd::random::Rng::new(seed * 1000 + cycle as u64 * 10 + worker);
            clients.push(tokio::spawn(async move {
                let mut mine = Acknowledged::default();
                let mut failures = 0usize;
                let mut jobs = 0;
                while !stop.load(Ordering::SeqCst) {
                    let outcome = if jobs < 2 && between(&mut random, 0, 3) == 0 {
                        let settings = JOB_SETTINGS[between(&mut random, 0, 3) as usize];
                        let path = format!("/v1/skills/{skill}/jobs");
                        let r = api
                            .try_request(reqwest::Method::POST, &path, Some(settings))
                            .await;
                        if let Ok((202, job)) = &r
                            && let Some(id) = job["id"].as_str()
                        {
                            jobs += 1;
                            mine.jobs.push((skill.clone(), id.to_string()));
                        }
                        r.map(|(s, _)| s)
                    } else {
                        let index = between(&mut random, 0, bodies.len() as u64) as usize;
                        let path = format!("/v1/skills/{skill}/demos");
                        let r = api
                            .try_request(reqwest::Method::POST, &path, Some(&bodies[index]))
                            .await;
                        if let Ok((201, ids)) = &r
                            && let Some(id) = ids["demos"][0].as_str()
                        {
                            mine.demos.push((skill.clone(), id.to_string(), index));
                        }
                        r.map(|(s, _)| s)
                    };
                    match outcome {
                        Ok(s) if s < 300 => {}
                        Ok(_) | Err(_) => failures += 1,
                    }
                    tokio::time::sleep(Duration::from_millis(between(&mut random, 10, 60))).await;
                }
                (mine, failures)
            }));
        }
        tokio::time::sleep(Duration::from_millis(between(&mut random, 200, 2500))).await;
        server.signal("KILL");
        server.wait(Duration::from_secs(10));
        stop.store(true, Ordering::SeqCst);
        for client in clients {
            let (mine, failures) = client.await?;
            acked.demos.extend(mine.demos);
            acked.jobs.extend(mine.jobs);
            failed_requests += failures;
        }
    }

    // The last server: everything acknowledged must be there, every job must end once.
    let (mut server, api) = site.server_on(port, false);
    api.wait_up(&mut server).await;
    let mut lost = Vec::new();
    for skill in &acked.skills {
        if api.get(&format!("/v1/skills/{skill}")).await.0 != 200 {
            lost.push(format!("skill {skill}"));
        }
    }
    let mut listed_twice = 0;
    for skill in &acked.skills {
        let (_, listed) = api.get(&format!("/v1/skills/{skill}/demos")).await;
        let ids: Vec<&str> = listed
            .as_array()
            .map(|a| a.iter().filter_map(|d| d["id"].as_str()).collect())
            .unwrap_or_default();
        for (s, demo, _) in acked.demos.iter().filter(|(s, _, _)| s == skill) {
            match ids.iter().filter(|id| **id == demo.as_str()).count() {
                0 => lost.push(format!("demo {demo} of skill {s} (not listed)")),
                1 => {}
                _ => listed_twice += 1,
            }
        }
    }
    for (skill, demo, index) in &acked.demos {
        let (status, body) = api.get(&format!("/v1/skills/{skill}/demos/{demo}")).await;
        let sent = lfd::Demo::from_json(&bodies[*index])?;
        let same = status == 200
            && lfd::Demo::from_json(&body.to_string()).is_ok_and(|stored| stored == sent);
        if !same {
            lost.push(format!("demo {demo} ({status}, or not what was sent)"));
        }
    }
    let mut succeeded = 0;
    let mut failed = 0;
    let mut rerun = 0;
    let mut models = std::collections::BTreeSet::new();
    for (_, job) in &acked.jobs {
        let record = api.wait_job(job, Duration::from_secs(900)).await;
        match record.state {
            JobState::Succeeded => {
                succeeded += 1;
                let model = record
                    .model
                    .as_deref()
                    .context("a succeeded job names its model")?;
                ensure!(
                    models.insert(model.to_string()),
                    "model {model} claimed twice"
                );
            }
            JobState::Failed => {
                failed += 1;
                let reason = record.error.as_deref().unwrap_or_default();
                ensure!(
                    !reason.is_empty(),
                    "job {job} failed without a reason: {record:?}"
                );
            }
            _ => bail!("job {job} ended {record:?}"),
        }
        if record.attempts > 1 {
            rerun += 1;
        }
    }
    server.signal("TERM");
    server.wait(Duration::from_secs(30));
    // One model per job, straight from the database: a job run twice to the end would
    // have left two.
    let url = quill_server::config::ServerConfig {
        data_dir: site.dir().join("server-data"),
        ..Default::default()
    }
    .database_url();
    let store = quill_server::store::Store::open(&url)
        .await
        .with_context(|| format!("opening {url}"))?;
    let duplicated = store.jobs_with_several_models().await?;
    store.close().await;

    println!(
        "kill-server: {cycles} SIGKILL cycles in {:.0} s; acknowledged {} skills, {} uploads, {} jobs \
         ({succeeded} succeeded, {failed} failed with a reason, {rerun} rerun after a kill); \
         {} requests cut off by the kills; lost {}, listed twice {listed_twice}, jobs with \
         several models {}",
        started.elapsed().as_secs_f64(),
        acked.skills.len(),
        acked.demos.len(),
        acked.jobs.len(),
        failed_requests,
        lost.len(),
        duplicated.len(),
    );
    ensure!(lost.is_empty(), "lost: {lost:?}");
    ensure!(listed_twice == 0, "{listed_twice} demos listed twice");
    ensure!(
        duplicated.is_empty(),
        "jobs with several models: {duplicated:?}"
    );
    Ok(())
}

async fn restart_router(cycles: usize, seed: u64) -> Result<()> {
    let program = std::env::current_exe()?;
    let mut site = Site::with_router_process("restart-router", program).await;
    let (mut server, api) = site.server();
    let mut bridge = site.bridge();
    api.wait_up(&mut server).await;
    let skill = api.learned_ren().await;
    api.wait_bridge().await;
    let mut random = lfd::random::Rng::new(seed);
    let mut back_after = Vec::new();
    let mut written_after = Vec::new();
    let mut posted_total = 0;
    for cycle in 0..cycles {
        let (_, before) = api.get("/v1/robots/baxter-left").await;
        let since_before = before["since_ms"].as_i64().unwrap_or(0);
        let down = Duration::from_millis(between(&mut random, 100, 1500));
        site.restart_router(down).await;
        let restarted = Instant::now();
        loop {
            let (_, presence) = api.get("/v1/robots/baxter-left").await;
            if presence["alive"] == true
                && presence["since_ms"].as_i64().unwrap_or(0) > since_before
            {
                break;
            }
            ensure!(
                restarted.elapsed() < Duration::from_secs(60),
                "cycle {cycle}: the robot is not seen again after the router restart: {presence}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        back_after.push(restarted.elapsed());
        server.assert_running();
        bridge.assert_running();
        // A rollout after the restart is written; rollouts are best effort while the
        // clients rejoin, so one is posted every few seconds until the bridge takes one.
        let mut status = site.collect("quill/robots/baxter-left/status").await;
        let body = r#"{"robot": "baxter-left", "scale": 0.5, "duration": 0.6}"#;
        let mut posted = Vec::new();
        let done = loop {
            let (code, rollout) = api
                .post(&format!("/v1/skills/{skill}/rollouts"), body)
                .await;
            ensure!(code == 202, "cycle {cycle}: rollout {code} {rollout}");
            posted.push(rollout["rollout"].clone());
            if let Some(event) = status.next(Duration::from_secs(3)).await
                && posted.contains(&event["trajectory"])
            {
                let seen = status
                    .until_state(&["done", "stopped", "rejected"], Duration::from_secs(60))
                    .await;
                break seen.last().cloned().unwrap_or_default();
            }
            ensure!(
                restarted.elapsed() < Duration::from_secs(90),
                "cycle {cycle}: no rollout reached the bridge after the restart"
            );
        };
        ensure!(
            done["state"] == "done",
            "cycle {cycle}: the rollout ended {done}"
        );
        posted_total += posted.len();
        written_after.push(restarted.elapsed());
    }
    bridge.signal("TERM");
    bridge.wait(Duration::from_secs(20));
    server.signal("TERM");
    server.wait(Duration::from_secs(30));
    site.stop().await;
    let stats = |v: &[Duration]| {
        let mut ms: Vec<f64> = v.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        ms.sort_by(f64::total_cmp);
        (
            ms.first().copied().unwrap_or(0.0),
            ms[ms.len() / 2],
            ms.last().copied().unwrap_or(0.0),
        )
    };
    let (back_min, back_median, back_max) = stats(&back_after);
    let (done_min, done_median, done_max) = stats(&written_after);
    println!(
        "restart-router: {cycles} router SIGKILL/restart cycles; robot seen again after \
         {back_min:.0}/{back_median:.0}/{back_max:.0} ms (min/median/max); a rollout written \
         after {done_min:.0}/{done_median:.0}/{done_max:.0} ms; {posted_total} rollouts posted \
         for {cycles} written; failures 0"
    );
    Ok(())
}

async fn stale_robot(cycles: usize, seed: u64) -> Result<()> {
    use quill_bridge::command::JointState;
    use quill_bridge::sim::BAXTER_NEUTRAL;

    let site = Site::start("stale-robot").await;
    let keys = quill_bridge::BridgeConfig::default().keys();
    let names = quill_bridge::Chain::baxter(quill_bridge::Arm::Left)?
        .joint_names()
        .to_vec();
    // The robot: follows every command at once and reports its posture at 100 Hz while
    // `publishing` is set.
    let robot = open(&quill_testkit::client_config(site.port)).await;
    let posture = Arc::new(std::sync::Mutex::new(BAXTER_NEUTRAL.to_vec()));
    let commands = Arc::new(std::sync::Mutex::new(Vec::<(Instant, Vec<f64>)>::new()));
    let (sink, log) = (Arc::clone(&posture), Arc::clone(&commands));
    let _commands = robot
        .declare_subscriber(keys.joint_command())
        .callback(move |sample| {
            let Ok(command) = serde_json::from_slice::<quill_bridge::command::JointCommand>(
                &sample.payload().to_bytes(),
            ) else {
                return;
            };
            if let Ok(mut q) = sink.lock() {
                q.clone_from(&command.positions);
            }
            if let Ok(mut log) = log.lock() {
                log.push((Instant::now(), command.positions));
            }
        })
        .await
        .map_err(anyhow::Error::msg)?;
    let publishing = Arc::new(AtomicBool::new(true));
    let (report, running, session, state_names, key) = (
        Arc::clone(&posture),
        Arc::clone(&publishing),
        robot.clone(),
        names.clone(),
        keys.joint_states(),
    );
    let last_state = Arc::new(std::sync::Mutex::new(Instant::now()));
    let stamp_sink = Arc::clone(&last_state);
    tokio::spawn(async move {
        loop {
            if running.load(Ordering::SeqCst) {
                let positions = report.lock().map(|q| q.clone()).unwrap_or_default();
                let state = JointState {
                    stamp: std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0.0, |d| d.as_secs_f64()),
                    names: state_names.clone(),
                    velocities: vec![0.0; positions.len()],
                    positions,
                };
                if let Ok(body) = serde_json::to_string(&state) {
                    let _ = session.put(&key, body).await;
                    if let Ok(mut at) = stamp_sink.lock() {
                        *at = Instant::now();
                    }
                }
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    });
    let mut bridge = site.bridge_with(&[]);
    let mut status = site.collect(&keys.status()).await;
    tokio::time::sleep(Duration::from_millis(2000)).await;
    let mut random = lfd::random::Rng::new(seed);
    let mut stop_latency = Vec::new();
    let mut worst_motion_after_stop: f64 = 0.0;
    let mut commands_after_stop = 0;
    for cycle in 0..cycles {
        publishing.store(true, Ordering::SeqCst);
        tokio::time::sleep(Duration::from_millis(700)).await;
        let id = format!("stale-{cycle}");
        let samples = 401;
        let duration = 4.0;
        let t: Vec<f64> = (0..samples)
            .map(|i| duration * i as f64 / (samples - 1) as f64)
            .collect();
        let p: Vec<[f64; 2]> = t
            .iter()
            .map(|&t| {
                let a = std::f64::consts::TAU * t / duration;
                [0.05 + 0.03 * a.cos(), 0.05 + 0.03 * a.sin()]
            })
            .collect();
        let body = serde_json::json!({"format": "quill.trajectory/1", "rollout": id, "frame": "paper", "t": t, "p": p});
        quill_testkit::put_whole(&site.client, &keys.trajectory(), body.to_string())
            .await
            .map_err(anyhow::Error::msg)?;
        let seen = status
            .until_state(&["executing", "rejected"], Duration::from_secs(30))
            .await;
        let last = seen.last().cloned().unwrap_or_default();
        ensure!(
            last["state"] == "executing" && last["trajectory"] == id.as_str(),
            "cycle {cycle}: {seen:?}"
        );
        tokio::time::sleep(Duration::from_millis(between(&mut random, 300, 1500))).await;
        publishing.store(false, Ordering::SeqCst);
        tokio::time::sleep(Duration::from_millis(20)).await;
        let went_stale = *last_state.lock().map_err(|_| anyhow::anyhow!("lock"))?;
        let seen = status
            .until_state(&["stopped", "done"], Duration::from_secs(10))
            .await;
        let stopped_at = Instant::now();
        let last = seen.last().cloned().unwrap_or_default();
        ensure!(
            last["state"] == "stopped",
            "cycle {cycle}: the bridge did not stop: {seen:?}"
        );
        stop_latency.push(stopped_at.duration_since(went_stale));
        // After the stop the arm holds still: any command after it repeats the posture.
        tokio::time::sleep(Duration::from_millis(1000)).await;
        let log = commands.lock().map_err(|_| anyhow::anyhow!("lock"))?;
        let after: Vec<&Vec<f64>> = log
            .iter()
            .filter(|(at, _)| *at > stopped_at + Duration::from_millis(50))
            .map(|(_, q)| q)
            .collect();
        commands_after_stop += after.len();
        for pair in after.windows(2) {
            let motion = pair[0]
                .iter()
                .zip(pair[1])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst_motion_after_stop = worst_motion_after_stop.max(motion);
        }
        drop(log);
        commands
            .lock()
            .map_err(|_| anyhow::anyhow!("lock"))?
            .clear();
        bridge.assert_running();
    }
    bridge.signal("TERM");
    bridge.wait(Duration::from_secs(20));
    robot.close().await.map_err(anyhow::Error::msg)?;
    site.stop().await;
    let mut ms: Vec<f64> = stop_latency.iter().map(|d| d.as_secs_f64() * 1e3).collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "stale-robot: {cycles} cycles; stopped {:.0}/{:.0}/{:.0} ms (min/median/max) after the \
         last joint state (state_timeout_s 0.5); {commands_after_stop} commands in the second \
         after the stops, largest joint motion among them {:.2e} rad",
        ms[0],
        ms[ms.len() / 2],
        ms[ms.len() - 1],
        worst_motion_after_stop
    );
    ensure!(
        ms[ms.len() - 1] < 1500.0,
        "a stop took {:.0} ms after the state went stale",
        ms[ms.len() - 1]
    );
    ensure!(worst_motion_after_stop < 1e-9, "the arm moved after a stop");
    Ok(())
}
