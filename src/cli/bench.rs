//! `setpoint bench ddpg`: times DDPG training on Pendulum-v1 (20,000 steps, one update per step)
//! and on the paper-scale building problem (20,000 half-hour slots), reports where an update's
//! time goes, and runs the Stable-Baselines3 reference script right after for comparison.

use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::{evaluate_returns, train_steps, Agent, LoopTimings, UpdateTimings};
use crate::env::pendulum::Pendulum;
use crate::env::Environment;
use anyhow::Context;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `setpoint bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// What to benchmark.
    #[command(subcommand)]
    pub target: BenchTarget,
}

/// Benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum BenchTarget {
    /// DDPG training speed on Pendulum-v1 and the building, against Stable-Baselines3.
    Ddpg(DdpgBenchArgs),
    /// `POST /setpoint` under load (wrk), against a bare axum endpoint.
    Http(super::bench_service::HttpBenchArgs),
    /// The bridge loop in lockstep with the simulator through a fresh database, by zone count.
    Bridge(super::bench_service::BridgeBenchArgs),
    /// The service in its own process for a simulated week of many zones: memory, latency,
    /// statements per slot, idle CPU.
    Soak(super::bench_soak::SoakArgs),
}

/// Options of `setpoint bench ddpg`.
#[derive(Debug, clap::Args)]
pub struct DdpgBenchArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Pendulum training steps.
    #[arg(long, default_value_t = 20_000)]
    pub pendulum_steps: usize,
    /// Building training slots (0 skips the building run).
    #[arg(long, default_value_t = 20_000)]
    pub building_slots: usize,
    /// libtorch threads for our runs and for the SB3 script.
    #[arg(long, default_value_t = 1)]
    pub threads: i32,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A Stable-Baselines3 DDPG reference script on Pendulum-v1 (it prints a line with its wall
    /// time), run right after ours with the same thread count; without it the comparison is skipped.
    #[arg(long)]
    pub sb3_script: Option<PathBuf>,
    /// Python interpreter for the SB3 script (default: .venv/bin/python, else python3).
    #[arg(long)]
    pub python: Option<PathBuf>,
}

/// One timed training run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunTiming {
    /// Environment steps.
    pub steps: u64,
    /// Gradient updates.
    pub updates: u64,
    /// Wall time of the whole training, s.
    pub wall_s: f64,
    /// Steps per second.
    pub steps_per_s: f64,
    /// Wall time per environment step (act + env + store + update), ms.
    pub ms_per_step: f64,
    /// Time per gradient update (sample + critic + actor + target), ms.
    pub ms_per_update: f64,
    /// Per-step means, ms: act, env_step, observe; per-update means: replay_sample,
    /// critic_update, actor_update, target_update.
    pub breakdown_ms: Breakdown,
    /// Deterministic evaluation return (Pendulum: mean over 10 episodes).
    pub eval_return: Option<f64>,
}

/// Mean milliseconds per phase.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Breakdown {
    /// Policy forward pass and noise, per step.
    pub act: f64,
    /// Environment step, per step.
    pub env_step: f64,
    /// Storing the transition, per step.
    pub observe: f64,
    /// Mini-batch sampling and tensor building, per update.
    pub replay_sample: f64,
    /// Critic update, per update.
    pub critic_update: f64,
    /// Actor update, per update.
    pub actor_update: f64,
    /// Target soft update, per update.
    pub target_update: f64,
}

/// Timing of a run from its counters.
pub fn run_timing(
    wall_s: f64,
    loop_t: &LoopTimings,
    upd: &UpdateTimings,
    eval_return: Option<f64>,
) -> RunTiming {
    let per_step = |d: std::time::Duration| 1e3 * d.as_secs_f64() / loop_t.steps.max(1) as f64;
    let per_update = |d: std::time::Duration| 1e3 * d.as_secs_f64() / upd.updates.max(1) as f64;
    RunTiming {
        steps: loop_t.steps,
        updates: upd.updates,
        wall_s,
        steps_per_s: loop_t.steps as f64 / wall_s.max(1e-9),
        ms_per_step: 1e3 * wall_s / loop_t.steps.max(1) as f64,
        ms_per_update: per_update(
            upd.replay_sample + upd.critic_update + upd.actor_update + upd.target_update,
        ),
        breakdown_ms: Breakdown {
            act: per_step(loop_t.act),
            env_step: per_step(loop_t.env_step),
            observe: per_step(loop_t.observe),
            replay_sample: per_update(upd.replay_sample),
            critic_update: per_update(upd.critic_update),
            actor_update: per_update(upd.actor_update),
            target_update: per_update(upd.target_update),
        },
        eval_return,
    }
}

/// The Stable-Baselines3 run, as its script reports it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Sb3Timing {
    /// Wall time, s.
    pub wall_s: f64,
    /// Evaluation return.
    pub eval_return: Option<f64>,
    /// The script's output line.
    pub line: String,
}

/// Everything `bench ddpg` measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DdpgBenchReport {
    /// libtorch threads.
    pub threads: i32,
    /// Our DDPG on Pendulum-v1.
    pub pendulum: RunTiming,
    /// Our DDPG on the building (paper settings), when run.
    pub building: Option<RunTiming>,
    /// Stable-Baselines3's DDPG on Pendulum-v1, when run.
    pub sb3_pendulum: Option<Sb3Timing>,
    /// SB3 wall time divided by ours on Pendulum.
    pub speedup_vs_sb3: Option<f64>,
}

/// Times our DDPG on Pendulum-v1 with the benchmark's settings (SB3's script: 2×128 ReLU,
/// batch 128, γ 0.98, τ 0.005, OU σ 0.1, learning starts 1,000).
pub fn bench_pendulum(steps: usize, seed: u64, threads: i32) -> anyhow::Result<RunTiming> {
    let mut env = Pendulum::new(seed);
    let config = DdpgConfig {
        seed,
        num_threads: threads,
        ..DdpgConfig::pendulum()
    };
    let mut agent = Ddpg::new(config, env.observation_bounds(), env.action_bounds())?;
    let mut loop_t = LoopTimings::default();
    let started = Instant::now();
    train_steps(&mut env, &mut agent, steps, &mut loop_t, |_, _, _| {});
    let wall_s = started.elapsed().as_secs_f64();
    let (mean, _) = evaluate_returns(&mut Pendulum::new(seed + 10_000), &mut agent, 10);
    Ok(run_timing(wall_s, &loop_t, &agent.timings(), Some(mean)))
}

fn run_sb3(args: &DdpgBenchArgs) -> anyhow::Result<Option<Sb3Timing>> {
    let Some(script) = args.sb3_script.clone() else {
        tracing::info!("no --sb3-script given; skipping the Stable-Baselines3 comparison");
        return Ok(None);
    };
    if !script.is_file() {
        anyhow::bail!("--sb3-script {}: no such file", script.display());
    }
    let python = args.python.clone().unwrap_or_else(|| {
        let venv = PathBuf::from(".venv/bin/python");
        if venv.exists() {
            venv
        } else {
            PathBuf::from("python3")
        }
    });
    let output = std::process::Command::new(&python)
        .arg(&script)
        .arg(args.threads.to_string())
        .output()
        .with_context(|| format!("while running {} {}", python.display(), script.display()))?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.contains("wall"))
        .unwrap_or_default()
        .to_string();
    if !output.status.success() || line.is_empty() {
        anyhow::bail!(
            "the SB3 script failed: {}",
            String::from_utf8_lossy(&output.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
    }
    // "sb3 DDPG Pendulum-v1 20k steps: 97.3 s wall, 206 steps/s, eval return -150.2 +- 80.1"
    let number_before = |marker: &str| -> Option<f64> {
        let head = &line[..line.find(marker)?];
        head.split_whitespace().last()?.parse().ok()
    };
    let wall_s = number_before(" s wall").context("while reading the SB3 wall time")?;
    let eval_return = line
        .split("eval return ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok());
    Ok(Some(Sb3Timing {
        wall_s,
        eval_return,
        line,
    }))
}

/// Times DDPG with the paper's settings on `slots` building slots, with the comfort model named
/// "pmv"; `None` (with a warning) where this build has no comfort model.
pub fn bench_building(slots: usize, seed: u64, threads: i32) -> anyhow::Result<Option<RunTiming>> {
    match crate::comfort::by_name("pmv") {
        Ok(model) => bench_building_with(slots, seed, threads, model).map(Some),
        Err(e) => {
            tracing::warn!("skipping the building benchmark: {e:#}");
            Ok(None)
        }
    }
}

/// Times DDPG with the paper's settings on `slots` building slots with a given comfort model,
/// through the training loop of `setpoint train` (without policy selection).
pub fn bench_building_with(
    slots: usize,
    seed: u64,
    threads: i32,
    comfort: std::sync::Arc<dyn crate::comfort::ComfortModel>,
) -> anyhow::Result<RunTiming> {
    let problem = crate::train::ProblemSpec::paper(seed, comfort.name()).build(comfort)?;
    let config = DdpgConfig {
        seed,
        num_threads: threads,
        ..DdpgConfig::default()
    };
    let agent = Ddpg::new(config, problem.observation_bounds(), problem.action_bounds())?;
    let mut trainer = crate::train::Trainer::new(
        problem,
        Box::new(agent),
        slots as u64,
        crate::agent::selection::SelectionConfig::default(),
    );
    let started = Instant::now();
    trainer.run(|_| {})?;
    let wall_s = started.elapsed().as_secs_f64();
    Ok(run_timing(
        wall_s,
        trainer.timings(),
        &trainer.agent().timings(),
        None,
    ))
}

impl DdpgBenchArgs {
    /// Runs the benchmark and prints its report.
    pub fn run(self) -> anyhow::Result<()> {
        tracing::info!(steps = self.pendulum_steps, "timing DDPG on Pendulum-v1");
        let pendulum = bench_pendulum(self.pendulum_steps, self.seed, self.threads)?;
        let building = if self.building_slots > 0 {
            tracing::info!(slots = self.building_slots, "timing DDPG on the building");
            bench_building(self.building_slots, self.seed, self.threads)?
        } else {
            None
        };
        tracing::info!("running the Stable-Baselines3 reference");
        let sb3_pendulum = run_sb3(&self)?;
        let speedup_vs_sb3 = sb3_pendulum.as_ref().map(|s| s.wall_s / pendulum.wall_s);
        let report = DdpgBenchReport {
            threads: self.threads,
            pendulum,
            building,
            sb3_pendulum,
            speedup_vs_sb3,
        };
        if self.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print_report(&report);
        }
        Ok(())
    }
}

fn print_run(name: &str, run: &RunTiming) {
    let b = &run.breakdown_ms;
    println!(
        "{name}: {} steps, {} updates in {:.1} s ({:.0} steps/s, {:.3} ms/step, {:.3} ms/update)",
        run.steps, run.updates, run.wall_s, run.steps_per_s, run.ms_per_step, run.ms_per_update
    );
    println!(
        "  per step: act {:.3} ms, env step {:.3} ms, store {:.3} ms; per update: replay sample {:.3} ms, critic {:.3} ms, actor {:.3} ms, target {:.3} ms",
        b.act, b.env_step, b.observe, b.replay_sample, b.critic_update, b.actor_update, b.target_update
    );
    if let Some(r) = run.eval_return {
        println!("  evaluation return {r:.1}");
    }
}

fn print_report(report: &DdpgBenchReport) {
    println!("threads: {}", report.threads);
    print_run("ours, Pendulum-v1", &report.pendulum);
    if let Some(b) = &report.building {
        print_run("ours, building (paper settings)", b);
    }
    if let Some(s) = &report.sb3_pendulum {
        println!("{}", s.line);
    }
    if let Some(x) = report.speedup_vs_sb3 {
        println!("speed-up over SB3 on Pendulum: {x:.2}x");
    }
}
