//! The soak: mixed traffic against `quill-server serve` (SQLite, Zenoh through a router, so
//! every rollout is also published) for a fixed time and at most a fixed number of requests,
//! with the server's resident memory sampled throughout.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, ensure};
use quill_testkit::site::Site;

use crate::{JOB_SETTINGS, between, single_demos};

/// Settings of the soak.
#[derive(clap::Args)]
pub struct SoakArgs {
    /// How long the traffic runs, s.
    #[arg(long, default_value_t = 60)]
    seconds: u64,
    /// Concurrent clients.
    #[arg(long, default_value_t = 8)]
    clients: usize,
    /// Stop after this many requests even if time is left.
    #[arg(long, default_value_t = 1_000_000)]
    max_requests: usize,
    /// Largest accepted growth of the server's resident memory from the end of the warm-up
    /// to the end, MiB.
    #[arg(long, default_value_t = 64)]
    rss_growth_mib: u64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// The kinds of request, in the proportions of the mix (out of 100).
const MIX: [(&str, u64); 5] = [
    ("rollout", 60),
    ("model", 15),
    ("skill", 10),
    ("upload", 12),
    ("job", 3),
    // "job" is a submission, or a poll of the client's job while it runs.
];

/// Resident memory of process `pid`, KiB.
fn rss_kib(pid: u32) -> Result<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
    let line = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .context("no VmRSS")?;
    Ok(line
        .split_whitespace()
        .nth(1)
        .context("VmRSS value")?
        .parse()?)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() as f64 - 1.0) * q).round() as usize]
}

pub async fn run(args: SoakArgs) -> Result<()> {
    let site = Site::start("soak").await;
    let (mut server, api) = site.server();
    api.wait_up(&mut server).await;
    let skill = api.learned_ren().await;
    let bodies = Arc::new(single_demos("u4eba_n7.json")?);
    let api = Arc::new(api);
    let pid = server.pid();

    let stop = Arc::new(AtomicBool::new(false));
    let issued = Arc::new(AtomicUsize::new(0));
    let started = Instant::now();
    let warm_up = Duration::from_secs((args.seconds / 10).clamp(1, 10));
    let mut clients = Vec::new();
    for worker in 0..args.clients {
        let (api, stop, issued, bodies, skill) = (
            Arc::clone(&api),
            Arc::clone(&stop),
            Arc::clone(&issued),
            Arc::clone(&bodies),
            skill.clone(),
        );
        let max = args.max_requests;
        let mut random = lfd::random::Rng::new(args.seed * 1000 + worker as u64);
        clients.push(tokio::spawn(async move {
            // Each client uploads into scratch skills of its own, a new one every 50 demos,
            // so that the per-skill limit is never the thing measured.
            let mut scratch: Option<(String, usize)> = None;
            let mut pending_job: Option<String> = None;
            let mut jobs_done = 0usize;
            let mut latencies: Vec<(usize, f64)> = Vec::new();
            let mut errors: Vec<String> = Vec::new();
            while !stop.load(Ordering::Relaxed) && issued.fetch_add(1, Ordering::Relaxed) < max {
                let mut pick = between(&mut random, 0, 100);
                let kind = MIX
                    .iter()
                    .position(|(_, share)| {
                        let hit = pick < *share;
                        pick = pick.saturating_sub(*share);
                        hit
                    })
                    .unwrap_or(0);
                let (label, method, path, body): (&str, reqwest::Method, String, Option<String>) =
                    match MIX[kind].0 {
                        "rollout" => {
                            let scale = 0.5 + between(&mut random, 0, 100) as f64 / 100.0;
                            let x = between(&mut random, 0, 100) as f64 / 1000.0;
                            (
                                "rollout",
                                reqwest::Method::POST,
                                format!("/v1/skills/{skill}/rollouts"),
                                Some(format!(r#"{{"scale": {scale}, "origin": [{x}, 0.05]}}"#)),
                            )
                        }
                        "model" => (
                            "model",
                            reqwest::Method::GET,
                            format!("/v1/skills/{skill}/model"),
                            None,
                        ),
                        "skill" => (
                            "skill",
                            reqwest::Method::GET,
                            format!("/v1/skills/{skill}"),
                            None,
                        ),
                        "upload" | "job" => {
                            if scratch.as_ref().is_none_or(|(_, n)| *n >= 50) {
                                match api
                                    .try_request(
                                        reqwest::Method::POST,
                                        "/v1/skills",
                                        Some(r#"{"name": "soak"}"#),
                                    )
                                    .await
                                {
                                    Ok((201, s)) => {
                                        scratch = s["id"].as_str().map(|id| (id.to_string(), 0));
                                    }
                                    other => {
                                        errors.push(format!("create scratch skill: {other:?}"))
                                    }
                                }
                            }
                            let Some((id, count)) = scratch.as_mut() else {
                                continue;
                            };
                            if MIX[kind].0 == "upload" || *count == 0 {
                                *count += 1;
                                let index = between(&mut random, 0, bodies.len() as u64) as usize;
                                (
                                    "upload",
                                    reqwest::Method::POST,
                                    format!("/v1/skills/{id}/demos"),
                                    Some(bodies[index].clone()),
                                )
                            } else if let Some(job) = &pending_job {
                                // A client as a script would be: one job at a time, polled
                                // until it ends, so that the offered load is one the server
                                // can sustain rather than an ever-growing queue.
                                ("job", reqwest::Method::GET, format!("/v1/jobs/{job}"), None)
                            } else {
                                (
                                    "job",
                                    reqwest::Method::POST,
                                    format!("/v1/skills/{id}/jobs"),
                                    Some(JOB_SETTINGS[0].to_string()),
                                )
                            }
                        }
                        _ => unreachable!("MIX has five kinds"),
                    };
                let kind = MIX
                    .iter()
                    .position(|(name, _)| *name == label)
                    .unwrap_or(kind);
                let sent = Instant::now();
                let outcome = api.try_request(method, &path, body.as_deref()).await;
                let ms = sent.elapsed().as_secs_f64() * 1e3;
                match outcome {
                    Ok((status, body)) if status < 300 => {
                        latencies.push((kind, ms));
                        if MIX[kind].0 == "job" {
                            let ended = matches!(
                                body["state"].as_str(),
                                Some("succeeded" | "failed" | "cancelled")
                            );
                            if pending_job.is_none() {
                                pending_job = body["id"].as_str().map(String::from);
                            } else if ended {
                                jobs_done += 1;
                                if body["state"] != "succeeded" {
                                    errors.push(format!("job ended {body}"));
                                }
                                pending_job = None;
                            }
                        }
                    }
                    Ok((status, body)) => errors.push(format!("{path}: {status} {body}")),
                    Err(e) => errors.push(format!("{path}: {e}")),
                }
            }
            (latencies, errors, jobs_done)
        }));
    }

    // Memory: the largest sample, the one at the end of the warm-up, and the last.
    tokio::time::sleep(warm_up).await;
    let rss_start = rss_kib(pid)?;
    let mut rss_max = rss_start;
    let deadline = started + Duration::from_secs(args.seconds);
    while Instant::now() < deadline && issued.load(Ordering::Relaxed) < args.max_requests {
        tokio::time::sleep(Duration::from_millis(500)).await;
        rss_max = rss_max.max(rss_kib(pid)?);
    }
    stop.store(true, Ordering::Relaxed);
    let mut latencies = Vec::new();
    let mut errors = Vec::new();
    let mut jobs_done = 0;
    for client in clients {
        let (l, e, j) = client.await?;
        latencies.extend(l);
        errors.extend(e);
        jobs_done += j;
    }
    let elapsed = started.elapsed().as_secs_f64();
    let rss_end = rss_kib(pid)?;
    server.assert_running();
    server.signal("TERM");
    server.wait(Duration::from_secs(30));
    site.stop().await;

    let total = latencies.len() + errors.len();
    println!(
        "soak: {} s, {} clients, {total} requests ({:.0}/s), {} errors, {jobs_done} learning jobs run to the end",
        args.seconds,
        args.clients,
        total as f64 / elapsed,
        errors.len()
    );
    println!(
        "{:<10} {:>8} {:>10} {:>10} {:>10}",
        "request", "count", "p50 ms", "p99 ms", "max ms"
    );
    for (kind, (name, _)) in MIX.iter().enumerate() {
        let mut ms: Vec<f64> = latencies
            .iter()
            .filter(|(k, _)| *k == kind)
            .map(|(_, ms)| *ms)
            .collect();
        ms.sort_by(f64::total_cmp);
        println!(
            "{name:<10} {:>8} {:>10.2} {:>10.2} {:>10.2}",
            ms.len(),
            percentile(&ms, 0.5),
            percentile(&ms, 0.99),
            ms.last().copied().unwrap_or(0.0)
        );
    }
    println!(
        "server memory (RSS): {:.1} MiB after the {} s warm-up, {:.1} MiB at most, {:.1} MiB at the end (bound: +{} MiB)",
        rss_start as f64 / 1024.0,
        warm_up.as_secs(),
        rss_max as f64 / 1024.0,
        rss_end as f64 / 1024.0,
        args.rss_growth_mib
    );
    for e in errors.iter().take(10) {
        println!("error: {e}");
    }
    ensure!(errors.is_empty(), "{} requests failed", errors.len());
    ensure!(
        rss_end <= rss_start + args.rss_growth_mib * 1024,
        "the server's memory grew by {:.1} MiB",
        (rss_end as f64 - rss_start as f64) / 1024.0
    );
    Ok(())
}
