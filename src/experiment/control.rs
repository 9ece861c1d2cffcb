//! Experiments 2 to 5: the controllers trained on the training days and scored on the test days
//! of the same weather year. Training runs go in parallel, one per core; each is deterministic
//! given its seed, so the results do not depend on how the runs are scheduled.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{slope, Findings, Settings};
use crate::agent::fixed::FixedRule;
use crate::agent::oracle::{Oracle, OracleConfig};
use crate::agent::selection::PolicySelector;
use crate::agent::{mean_std, Agent, DeviceConfig, LoopTimings};
use crate::cli::train::{
    new_learner, train_on_building, write_selection, EpisodeRecord, LearnerKind, ProblemArgs, ProblemRecord,
    PROBLEM_FILE, SELECTION_FILE,
};
use crate::env::building::{BuildingProblem, SlotOutcome};
use crate::env::metrics::{evaluate_building_traced, BuildingMetrics};
use crate::plot::{bar_chart, histogram_points, line_chart, palette, Bar, Series};

/// The methods row of DDPG with the timetable features, final exploration noise σ 0.05 and three
/// updates per slot.
pub const TUNED_DDPG: &str = "ddpg_tuned";
/// The methods row of DDPG with the hour-of-day and occupancy features.
pub const TIMETABLE_DDPG: &str = "ddpg_timetable";
/// The paper's energy weight and comfort threshold, where an experiment does not vary them.
const PAPER_BETA: f64 = 0.05;
const PAPER_THRESHOLD: f64 = 0.5;
/// The thresholds D of the threshold experiment.
pub const THRESHOLDS: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
/// The energy weights β of the weight experiment.
pub const WEIGHTS: [f64; 4] = [0.01, 0.05, 0.1, 0.2];
/// Window of the moving average of the convergence curves, episodes.
pub const MOVING_AVERAGE: usize = 100;
/// Test days drawn in the time-series figures.
const TIME_SERIES_DAYS: usize = 3;

/// One training run.
#[derive(Debug, Clone)]
struct Job {
    agent: LearnerKind,
    seed: u64,
    beta: f64,
    threshold: f64,
    /// The hour-of-day and occupancy features beside the paper's four state variables.
    timetable: bool,
    /// DDPG's tuned settings ([`tune`]) instead of the paper's.
    tuned: bool,
    dir: PathBuf,
}

/// A trained agent and its training curve.
struct Trained {
    job: Job,
    agent: Box<dyn Agent>,
    curve: Vec<EpisodeRecord>,
    seconds: f64,
}

/// One slot of an evaluation, as the distributions and time series need it.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct SlotTrace {
    /// Predicted sensation M.
    pub sensation: f64,
    /// Coil cooling load, kWh thermal.
    pub cooling_load_kwh: f64,
    /// HVAC electricity, kWh.
    pub hvac_kwh: f64,
    /// Someone present.
    pub occupied: bool,
}

impl From<&SlotOutcome> for SlotTrace {
    fn from(o: &SlotOutcome) -> Self {
        Self {
            sensation: o.sensation,
            cooling_load_kwh: o.report.cooling_load_kwh(),
            hvac_kwh: o.report.hvac_kwh,
            occupied: o.occupied,
        }
    }
}

fn problem_args(settings: &Settings, seed: u64, beta: f64, threshold: f64, timetable: bool) -> ProblemArgs {
    let mut args = ProblemArgs::paper(
        settings.weather.clone(),
        seed,
        Some(beta),
        Some(threshold),
        settings.comfort.name(),
    );
    args.hour_feature = timetable;
    args.occupancy_feature = timetable;
    args
}

fn build_problem(
    settings: &Settings,
    seed: u64,
    beta: f64,
    threshold: f64,
    timetable: bool,
) -> anyhow::Result<BuildingProblem> {
    let args = problem_args(settings, seed, beta, threshold, timetable);
    args.build(
        args.problem_config(None),
        std::sync::Arc::clone(&settings.comfort),
    )
}

/// The agent's hyper-parameters at this scale (the paper's, with DDPG's noise schedule fitted to
/// the training length), written where `new_learner` reads them.
fn agent_config(settings: &Settings, job: &Job) -> anyhow::Result<Option<PathBuf>> {
    if job.agent != LearnerKind::Ddpg {
        return Ok(None);
    }
    let mut config = crate::agent::ddpg::DdpgConfig::default();
    config.noise.decay_episodes = settings.scale.noise_decay_episodes;
    if job.tuned {
        tune(&mut config);
    }
    std::fs::create_dir_all(&job.dir)?;
    let path = job.dir.join("ddpg_config.json");
    std::fs::write(&path, serde_json::to_string_pretty(&config)?)?;
    Ok(Some(path))
}

/// The settings of the `ddpg_tuned` row, measured in docs/agents.md ("What moves DDPG's score"):
/// the exploration noise falls to σ 0.05 instead of 0.1, and each slot makes three updates.
pub fn tune(config: &mut crate::agent::ddpg::DdpgConfig) {
    config.noise.sigma_end = 0.05;
    config.updates_per_step = 3;
}

/// Trains every job, in parallel, counting slots on one progress bar.
fn train_all(settings: &Settings, jobs: Vec<Job>, what: &str) -> anyhow::Result<Vec<Trained>> {
    let slots = (settings.scale.train_hours * 2.0).round() as u64;
    let bar = indicatif::ProgressBar::new(slots * jobs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} slots, {elapsed} (eta {eta})")
            .expect("static template"),
    );
    bar.set_message(format!("{what}: {} training runs", jobs.len()));
    let trained = jobs
        .into_par_iter()
        .map(|job| {
            let started = Instant::now();
            let mut problem = build_problem(settings, job.seed, job.beta, job.threshold, job.timetable)?;
            let config = agent_config(settings, &job)?;
            let mut agent = new_learner(
                job.agent,
                &problem,
                config.as_deref(),
                job.seed,
                DeviceConfig::Cpu,
                1,
            )?;
            let mut curve = Vec::new();
            let mut last = 0;
            let selection = settings.scale.selection;
            let mut selector = selection
                .is_on()
                .then(|| PolicySelector::new(selection, &problem));
            train_on_building(
                &mut problem,
                agent.as_mut(),
                slots,
                0,
                &mut LoopTimings::default(),
                selector.as_mut(),
                |r| {
                    curve.push(*r);
                    bar.inc(r.slots - last);
                    last = r.slots;
                },
            );
            if let Some(selector) = selector.as_mut() {
                selector.finish(agent.as_mut());
            }
            save(&job, agent.as_ref(), &curve, settings)?;
            if let Some(selector) = &selector {
                write_selection(&job.dir.join(SELECTION_FILE), selector)?;
            }
            Ok(Trained {
                job,
                agent,
                curve,
                seconds: started.elapsed().as_secs_f64(),
            })
        })
        .collect::<anyhow::Result<Vec<_>>>();
    bar.finish_and_clear();
    trained
}

/// Writes the policy as `setpoint train` does, so `setpoint evaluate --policy` and `setpoint
/// serve --policy` take it as it is.
fn save(job: &Job, agent: &dyn Agent, curve: &[EpisodeRecord], settings: &Settings) -> anyhow::Result<()> {
    agent
        .save(&job.dir)
        .with_context(|| format!("while saving the policy into {}", job.dir.display()))?;
    let args = problem_args(settings, job.seed, job.beta, job.threshold, job.timetable);
    let record = ProblemRecord {
        problem: args.problem_config(None),
        weather: settings.weather.clone(),
        seed: job.seed,
        comfort: settings.comfort.name().to_string(),
    };
    std::fs::write(job.dir.join(PROBLEM_FILE), serde_json::to_string_pretty(&record)?)?;
    let mut csv = String::from(
        "episode,slots,episode_return,moving_avg_return,exploration,hvac_kwh,mean_abs_comfort\n",
    );
    for r in curve {
        let _ = writeln!(
            csv,
            "{},{},{:.6},{:.6},{:.4},{:.4},{:.4}",
            r.episode,
            r.slots,
            r.episode_return,
            r.moving_avg_return,
            r.exploration,
            r.hvac_kwh,
            r.mean_abs_comfort
        );
    }
    std::fs::write(job.dir.join("training_curve.csv"), csv)?;
    Ok(())
}

/// A controller to evaluate.
enum Controller<'a> {
    Learned(&'a mut dyn Agent),
    Fixed,
    Oracle,
}

/// Scores a controller on the test days of the evaluation problem (the settings' seed); a learner
/// trained with the timetable features sees them here too.
fn evaluate(
    settings: &Settings,
    beta: f64,
    threshold: f64,
    timetable: bool,
    controller: Controller<'_>,
) -> anyhow::Result<(BuildingMetrics, Vec<SlotTrace>)> {
    let mut problem = build_problem(settings, settings.seed, beta, threshold, timetable)?;
    let episodes = ((settings.scale.test_hours / 24.0).floor() as usize).min(problem.test_episodes());
    let mut trace = Vec::with_capacity(episodes * 48);
    let metrics = match controller {
        Controller::Learned(agent) => {
            let name = agent.name();
            evaluate_building_traced(
                &mut problem,
                name,
                episodes,
                |_, obs, _| agent.act(obs, false),
                |o| trace.push(o.into()),
            )
        }
        Controller::Fixed => {
            let mut rule = FixedRule::building_default();
            evaluate_building_traced(
                &mut problem,
                "fixed",
                episodes,
                |_, obs, _| rule.act(obs, false),
                |o| trace.push(o.into()),
            )
        }
        Controller::Oracle => {
            let (horizon, population, iterations) = settings.scale.oracle;
            let mut oracle = Oracle::new(OracleConfig {
                horizon,
                population,
                iterations,
                seed: settings.seed,
                ..OracleConfig::default()
            });
            evaluate_building_traced(
                &mut problem,
                "oracle",
                episodes,
                |p, _, first| {
                    if first {
                        oracle.reset();
                    }
                    oracle.act(p)
                },
                |o| trace.push(o.into()),
            )
        }
    };
    Ok((metrics, trace))
}

/// Moving average of the last `window` values at each index.
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

/// The first episode from which the moving average stays within 5 % of the range of the moving
/// average of its final value (1-based; the last episode when it never settles).
pub fn settling_episode(moving: &[f64]) -> usize {
    let Some(&last) = moving.last() else { return 0 };
    let (lo, hi) = moving
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let band = 0.05 * (hi - lo).max(1e-12);
    let mut settled = moving.len();
    for (i, v) in moving.iter().enumerate().rev() {
        if (v - last).abs() > band {
            break;
        }
        settled = i + 1;
    }
    settled
}

/// What the convergence experiment measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ConvergenceFindings {
    /// Training episodes.
    pub episodes: usize,
    /// Mean return of the first 10 % of episodes.
    pub early_return: f64,
    /// The 100-episode moving average at the end.
    pub final_moving_average: f64,
    /// Episode from which the moving average stays within 5 % of its range of the final value.
    pub settling_episode: usize,
    /// Training wall time, s.
    pub train_seconds: f64,
}

fn curve_findings(curve: &[EpisodeRecord], seconds: f64) -> ConvergenceFindings {
    let returns: Vec<f64> = curve.iter().map(|r| r.episode_return).collect();
    let moving = moving_average(&returns, MOVING_AVERAGE);
    let early = (returns.len() / 10).max(1).min(returns.len());
    ConvergenceFindings {
        episodes: returns.len(),
        early_return: mean_std(&returns[..early]).0,
        final_moving_average: moving.last().copied().unwrap_or(f64::NAN),
        settling_episode: settling_episode(&moving),
        train_seconds: seconds,
    }
}

/// Experiment 2: DDPG's episode reward and its 100-episode moving average over training.
pub fn convergence(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let job = Job {
        agent: LearnerKind::Ddpg,
        seed: settings.seed,
        beta: PAPER_BETA,
        threshold: PAPER_THRESHOLD,
        timetable: false,
        tuned: false,
        dir: dir.join("policy-ddpg"),
    };
    let trained = train_all(settings, vec![job], "convergence")?
        .pop()
        .expect("one run");
    let returns: Vec<f64> = trained.curve.iter().map(|r| r.episode_return).collect();
    let moving = moving_average(&returns, MOVING_AVERAGE);
    let mut csv = String::from("episode,episode_return,moving_average_100\n");
    for (i, (r, m)) in returns.iter().zip(&moving).enumerate() {
        let _ = writeln!(csv, "{},{r:.6},{m:.6}", i + 1);
    }
    std::fs::write(dir.join("convergence.csv"), csv)?;
    line_chart(
        &dir.join("convergence.png"),
        "DDPG: episode reward during training",
        "episode",
        "reward per episode",
        &[
            Series {
                label: "episode reward",
                points: enumerate(&returns),
                color: palette(7),
            },
            Series {
                label: "100-episode moving average",
                points: enumerate(&moving),
                color: palette(1),
            },
        ],
    )?;
    let f = curve_findings(&trained.curve, trained.seconds);
    let markdown = format!(
        "DDPG with the paper's settings (β = {PAPER_BETA}, D = {PAPER_THRESHOLD}), {} training hours \
         ({} episodes of 48 slots), seed {}, trained in {:.0} s.\n\n\
         ![DDPG convergence](convergence/convergence.png)\n\n\
         The first 10 % of episodes average {:.2}; the 100-episode moving average ends at {:.2} and \
         stays within 5 % of its range from episode {} on. Data: \
         [`convergence/convergence.csv`](convergence/convergence.csv).\n",
        settings.scale.train_hours,
        f.episodes,
        settings.seed,
        f.train_seconds,
        f.early_return,
        f.final_moving_average,
        f.settling_episode
    );
    Ok(("Convergence of DDPG".into(), markdown, Findings::Convergence(f)))
}

fn enumerate(values: &[f64]) -> Vec<(f64, f64)> {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| ((i + 1) as f64, *v))
        .collect()
}

/// One point of a sweep (a value of D or β), over its seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The swept value.
    pub value: f64,
    /// Mean sensation over the test slots (mean over seeds).
    pub mean_comfort: f64,
    /// Mean |sensation|.
    pub mean_abs_comfort: f64,
    /// Standard deviation of the sensation over the test slots.
    pub comfort_std: f64,
    /// Mean coil cooling load per slot, kWh thermal.
    pub mean_cooling_load_kwh: f64,
    /// HVAC electricity over the test hours, kWh.
    pub hvac_kwh: f64,
    /// Share of slots with |M| > D.
    pub violation_share: f64,
    /// Mean episode reward.
    pub mean_reward: f64,
}

/// What a sweep measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepFindings {
    /// `threshold` (D) or `weight` (β).
    pub parameter: String,
    /// One point per value, ascending.
    pub points: Vec<SweepPoint>,
    /// Least-squares slope of the HVAC electricity against the value, kWh per unit.
    pub energy_slope: f64,
    /// Slope of the mean |M| against the value.
    pub abs_comfort_slope: f64,
    /// Slope of the sensation's standard deviation against the value.
    pub comfort_std_slope: f64,
}

/// The slots of one evaluation, with the swept value it ran at.
type ValueTrace = (f64, Vec<SlotTrace>);

/// Trains DDPG for every value and seed, evaluates each, and averages over seeds.
fn sweep(
    settings: &Settings,
    dir: &Path,
    parameter: &str,
    values: &[f64],
    problem_of: impl Fn(f64) -> (f64, f64),
) -> anyhow::Result<(SweepFindings, Vec<ValueTrace>)> {
    let mut jobs = Vec::new();
    for &v in values {
        for &seed in &settings.scale.sweep_seeds {
            let (beta, threshold) = problem_of(v);
            jobs.push(Job {
                agent: LearnerKind::Ddpg,
                seed,
                beta,
                threshold,
                timetable: false,
                tuned: false,
                dir: dir.join(format!("policy-{parameter}-{v}-seed{seed}")),
            });
        }
    }
    let trained = train_all(settings, jobs, parameter)?;
    let evaluated = trained
        .into_par_iter()
        .map(|mut t| {
            let (metrics, trace) = evaluate(
                settings,
                t.job.beta,
                t.job.threshold,
                false,
                Controller::Learned(t.agent.as_mut()),
            )?;
            Ok((t.job, metrics, trace))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut points = Vec::new();
    let mut traces = Vec::new();
    let mut csv = format!("{parameter},seed,mean_reward,hvac_kwh,cooling_load_kwh,mean_comfort,mean_abs_comfort,comfort_std,violation_share\n");
    for &v in values {
        let runs: Vec<_> = evaluated
            .iter()
            .filter(|(job, _, _)| (problem_value(parameter, job) - v).abs() < 1e-12)
            .collect();
        let mut acc = [0.0f64; 7];
        for (job, m, trace) in &runs {
            let sensations: Vec<f64> = trace.iter().map(|s| s.sensation).collect();
            let std = mean_std(&sensations).1;
            let cooling = trace.iter().map(|s| s.cooling_load_kwh).sum::<f64>() / trace.len().max(1) as f64;
            let _ = writeln!(
                csv,
                "{v},{},{:.6},{:.4},{:.4},{:.6},{:.6},{:.6},{:.6}",
                job.seed,
                m.mean_reward,
                m.hvac_kwh,
                m.cooling_load_kwh,
                m.mean_comfort,
                m.mean_abs_comfort,
                std,
                m.violation_share
            );
            for (a, x) in acc.iter_mut().zip([
                m.mean_comfort,
                m.mean_abs_comfort,
                std,
                cooling,
                m.hvac_kwh,
                m.violation_share,
                m.mean_reward,
            ]) {
                *a += x / runs.len() as f64;
            }
        }
        points.push(SweepPoint {
            value: v,
            mean_comfort: acc[0],
            mean_abs_comfort: acc[1],
            comfort_std: acc[2],
            mean_cooling_load_kwh: acc[3],
            hvac_kwh: acc[4],
            violation_share: acc[5],
            mean_reward: acc[6],
        });
        // The first seed's slots stand for the value in the distributions and time series.
        if let Some((_, _, trace)) = runs.first() {
            traces.push((v, trace.clone()));
        }
    }
    std::fs::write(dir.join(format!("{parameter}.csv")), csv)?;
    let line = |f: fn(&SweepPoint) -> f64| points.iter().map(|p| (p.value, f(p))).collect::<Vec<_>>();
    Ok((
        SweepFindings {
            parameter: parameter.into(),
            energy_slope: slope(&line(|p| p.hvac_kwh)),
            abs_comfort_slope: slope(&line(|p| p.mean_abs_comfort)),
            comfort_std_slope: slope(&line(|p| p.comfort_std)),
            points,
        },
        traces,
    ))
}

fn problem_value(parameter: &str, job: &Job) -> f64 {
    if parameter == "threshold" {
        job.threshold
    } else {
        job.beta
    }
}

fn sweep_table(f: &SweepFindings, symbol: &str) -> String {
    let mut md = format!(
        "| {symbol} | mean M | mean abs M | std of M | violations | mean cooling load (kWh/slot) | HVAC (kWh) | mean reward |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    for p in &f.points {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.3} | {:.3} | {:.1} % | {:.2} | {:.0} | {:.2} |",
            p.value,
            p.mean_comfort,
            p.mean_abs_comfort,
            p.comfort_std,
            100.0 * p.violation_share,
            p.mean_cooling_load_kwh,
            p.hvac_kwh,
            p.mean_reward
        );
    }
    md
}

/// Experiment 3: the comfort threshold D.
pub fn threshold(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let (f, traces) = sweep(settings, dir, "threshold", &THRESHOLDS, |d| (PAPER_BETA, d))?;
    let label = |v: f64| format!("D = {v}");
    let labels: Vec<String> = traces.iter().map(|(v, _)| label(*v)).collect();
    let comfort_series: Vec<Series<'_>> = traces
        .iter()
        .zip(&labels)
        .enumerate()
        .map(|(i, ((_, t), l))| Series {
            label: l,
            points: histogram_points(&t.iter().map(|s| s.sensation).collect::<Vec<_>>(), -2.0, 2.0, 40),
            color: palette(i),
        })
        .collect();
    line_chart(
        &dir.join("comfort_distribution.png"),
        "Distribution of the comfort value per slot, by threshold D",
        "comfort value M",
        "share of slots",
        &comfort_series,
    )?;
    let max_load = traces
        .iter()
        .flat_map(|(_, t)| t.iter().map(|s| s.cooling_load_kwh))
        .fold(1.0, f64::max);
    let load_series: Vec<Series<'_>> = traces
        .iter()
        .zip(&labels)
        .enumerate()
        .map(|(i, ((_, t), l))| Series {
            label: l,
            points: histogram_points(
                &t.iter().map(|s| s.cooling_load_kwh).collect::<Vec<_>>(),
                0.0,
                max_load,
                30,
            ),
            color: palette(i),
        })
        .collect();
    line_chart(
        &dir.join("cooling_load_distribution.png"),
        "Distribution of the cooling load per slot, by threshold D",
        "cooling load (kWh thermal per slot)",
        "share of slots",
        &load_series,
    )?;
    line_chart(
        &dir.join("comfort_vs_threshold.png"),
        "Mean comfort value against the threshold D",
        "threshold D",
        "comfort value",
        &[
            Series {
                label: "mean M",
                points: f.points.iter().map(|p| (p.value, p.mean_comfort)).collect(),
                color: palette(0),
            },
            Series {
                label: "mean |M|",
                points: f.points.iter().map(|p| (p.value, p.mean_abs_comfort)).collect(),
                color: palette(2),
            },
            Series {
                label: "M = D",
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                color: palette(7),
            },
        ],
    )?;
    bar_chart(
        &dir.join("cooling_load_vs_threshold.png"),
        "Mean cooling load per slot against the threshold D",
        "kWh thermal per slot",
        &f.points
            .iter()
            .enumerate()
            .map(|(i, p)| Bar {
                label: label(p.value),
                value: p.mean_cooling_load_kwh,
                error: None,
                color: palette(i),
            })
            .collect::<Vec<_>>(),
    )?;
    let markdown = format!(
        "DDPG trained for each threshold D (β = {PAPER_BETA}, {} training hours, seeds {:?}), scored on \
         {} test hours.\n\n{}\n\
         ![mean comfort against D](threshold/comfort_vs_threshold.png)\n\n\
         ![comfort distribution](threshold/comfort_distribution.png)\n\n\
         ![mean cooling load against D](threshold/cooling_load_vs_threshold.png)\n\n\
         ![cooling load distribution](threshold/cooling_load_distribution.png)\n\n\
         Slope of the HVAC electricity against D: {:.0} kWh per unit of D; of mean |M|: {:.2}. \
         Data: [`threshold/threshold.csv`](threshold/threshold.csv).\n",
        settings.scale.train_hours,
        settings.scale.sweep_seeds,
        settings.scale.test_hours,
        sweep_table(&f, "D"),
        f.energy_slope,
        f.abs_comfort_slope
    );
    Ok(("Comfort threshold D".into(), markdown, Findings::Threshold(f)))
}

/// Experiment 4: the energy weight β, with D = 0.
pub fn weight(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let (f, traces) = sweep(settings, dir, "weight", &WEIGHTS, |b| (b, 0.0))?;
    let slots = TIME_SERIES_DAYS * 48;
    let labels: Vec<String> = traces.iter().map(|(v, _)| format!("β = {v}")).collect();
    let series = |pick: fn(&SlotTrace) -> f64| -> Vec<Series<'_>> {
        traces
            .iter()
            .zip(&labels)
            .enumerate()
            .map(|(i, ((_, t), l))| Series {
                label: l,
                points: t
                    .iter()
                    .take(slots)
                    .enumerate()
                    .map(|(k, s)| (k as f64 * 0.5, pick(s)))
                    .collect(),
                color: palette(i),
            })
            .collect()
    };
    line_chart(
        &dir.join("comfort_over_time.png"),
        &format!("Comfort value over the first {TIME_SERIES_DAYS} test days, by energy weight β (D = 0)"),
        "hours",
        "comfort value M",
        &series(|s| s.sensation),
    )?;
    line_chart(
        &dir.join("cooling_load_over_time.png"),
        &format!("Cooling load over the first {TIME_SERIES_DAYS} test days, by energy weight β (D = 0)"),
        "hours",
        "cooling load (kWh thermal per slot)",
        &series(|s| s.cooling_load_kwh),
    )?;
    let mut csv = String::from("beta,slot,sensation,cooling_load_kwh,hvac_kwh,occupied\n");
    for (v, t) in &traces {
        for (k, s) in t.iter().take(slots).enumerate() {
            let _ = writeln!(
                csv,
                "{v},{k},{:.5},{:.5},{:.5},{}",
                s.sensation, s.cooling_load_kwh, s.hvac_kwh, s.occupied
            );
        }
    }
    std::fs::write(dir.join("weight_time_series.csv"), csv)?;
    let markdown = format!(
        "DDPG trained for each energy weight β with D = 0 ({} training hours, seeds {:?}), scored on {} \
         test hours.\n\n{}\n\
         ![comfort over time](weight/comfort_over_time.png)\n\n\
         ![cooling load over time](weight/cooling_load_over_time.png)\n\n\
         Slope of the HVAC electricity against β: {:.0} kWh per unit of β; of the standard deviation of \
         M: {:.2}. Data: [`weight/weight.csv`](weight/weight.csv), \
         [`weight/weight_time_series.csv`](weight/weight_time_series.csv).\n",
        settings.scale.train_hours,
        settings.scale.sweep_seeds,
        settings.scale.test_hours,
        sweep_table(&f, "β"),
        f.energy_slope,
        f.comfort_std_slope
    );
    Ok(("Energy weight β".into(), markdown, Findings::Weight(f)))
}

/// One controller of the methods comparison, over its seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodRow {
    /// `ddpg`, `dqn`, `qlearning`, `sarsa`, `fixed` or `oracle`.
    pub agent: String,
    /// Seeds (trained agents) or 1 (rule, oracle).
    pub runs: usize,
    /// Mean episode reward on the test days: mean and standard deviation over seeds.
    pub mean_reward: (f64, f64),
    /// HVAC electricity over the test hours, kWh.
    pub hvac_kwh: (f64, f64),
    /// Coil cooling load over the test hours, kWh thermal.
    pub cooling_load_kwh: (f64, f64),
    /// Mean sensation.
    pub mean_comfort: (f64, f64),
    /// Mean |sensation|.
    pub mean_abs_comfort: (f64, f64),
    /// Share of slots with |M| > D.
    pub violation_share: (f64, f64),
    /// Training: the final 100-episode moving average of the episode reward (learners only).
    pub final_training_reward: Option<(f64, f64)>,
    /// Training: the settling episode (learners only).
    pub settling_episode: Option<(f64, f64)>,
    /// Training wall time per run, s (learners only).
    pub train_seconds: Option<f64>,
}

/// What the methods comparison measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MethodsFindings {
    /// One row per controller.
    pub rows: Vec<MethodRow>,
    /// Share of the reward gap between the fixed rule and the oracle that DDPG closes.
    pub ddpg_gap_closed: f64,
}

impl MethodsFindings {
    /// The row of `agent`.
    pub fn row(&self, agent: &str) -> Option<&MethodRow> {
        self.rows.iter().find(|r| r.agent == agent)
    }

    /// Share of the reward gap between the fixed rule and the oracle that `agent` closes.
    pub fn gap_closed(&self, agent: &str) -> Option<f64> {
        gap_closed(&self.rows, agent)
    }
}

/// Share of the reward gap between the fixed rule and the oracle that `agent`'s row closes.
fn gap_closed(rows: &[MethodRow], agent: &str) -> Option<f64> {
    let reward = |n: &str| rows.iter().find(|r| r.agent == n).map(|r| r.mean_reward.0);
    let (a, fixed, oracle) = (reward(agent)?, reward("fixed")?, reward("oracle")?);
    Some((a - fixed) / (oracle - fixed))
}

fn row_of(agent: &str, metrics: &[&BuildingMetrics], curves: &[(&[EpisodeRecord], f64)]) -> MethodRow {
    let stat = |f: fn(&BuildingMetrics) -> f64| mean_std(&metrics.iter().map(|m| f(m)).collect::<Vec<_>>());
    let training: Vec<ConvergenceFindings> = curves.iter().map(|(c, s)| curve_findings(c, *s)).collect();
    let learned = !training.is_empty();
    MethodRow {
        agent: agent.into(),
        runs: metrics.len(),
        mean_reward: stat(|m| m.mean_reward),
        hvac_kwh: stat(|m| m.hvac_kwh),
        cooling_load_kwh: stat(|m| m.cooling_load_kwh),
        mean_comfort: stat(|m| m.mean_comfort),
        mean_abs_comfort: stat(|m| m.mean_abs_comfort),
        violation_share: stat(|m| m.violation_share),
        final_training_reward: learned.then(|| {
            mean_std(
                &training
                    .iter()
                    .map(|t| t.final_moving_average)
                    .collect::<Vec<_>>(),
            )
        }),
        settling_episode: learned.then(|| {
            mean_std(
                &training
                    .iter()
                    .map(|t| t.settling_episode as f64)
                    .collect::<Vec<_>>(),
            )
        }),
        train_seconds: learned
            .then(|| training.iter().map(|t| t.train_seconds).sum::<f64>() / training.len() as f64),
    }
}

/// Experiment 5: DDPG against Q-learning, SARSA and DQN, the fixed rule and the oracle.
pub fn methods(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    // The learners, by row name, with the timetable features and the tuned DDPG settings; the
    // last two rows are DDPG variants beside the paper's.
    const LEARNERS: [(LearnerKind, &str, bool, bool); 6] = [
        (LearnerKind::Ddpg, "ddpg", false, false),
        (LearnerKind::Dqn, "dqn", false, false),
        (LearnerKind::Qlearning, "qlearning", false, false),
        (LearnerKind::Sarsa, "sarsa", false, false),
        (LearnerKind::Ddpg, TIMETABLE_DDPG, true, false),
        (LearnerKind::Ddpg, TUNED_DDPG, true, true),
    ];
    let (mut jobs, mut job_names) = (Vec::new(), Vec::new());
    for (kind, name, timetable, tuned) in LEARNERS {
        for &seed in &settings.scale.seeds {
            job_names.push(name);
            jobs.push(Job {
                agent: kind,
                seed,
                beta: PAPER_BETA,
                threshold: PAPER_THRESHOLD,
                timetable,
                tuned,
                dir: dir.join(format!("policy-{name}-seed{seed}")),
            });
        }
    }
    let trained = train_all(settings, jobs, "methods")?;
    tracing::info!("methods: evaluating the trained agents, the fixed rule and the oracle");
    // `train_all` returns the runs in the order of their jobs.
    let mut tasks: Vec<(String, Option<Trained>)> = job_names
        .into_iter()
        .zip(trained)
        .map(|(name, t)| (name.to_owned(), Some(t)))
        .collect();
    tasks.push(("fixed".into(), None));
    tasks.push(("oracle".into(), None));
    let started = Instant::now();
    let evaluated = tasks
        .into_par_iter()
        .map(|(name, trained)| {
            let (metrics, curve) = match trained {
                Some(mut t) => {
                    let (m, _) = evaluate(
                        settings,
                        PAPER_BETA,
                        PAPER_THRESHOLD,
                        t.job.timetable,
                        Controller::Learned(t.agent.as_mut()),
                    )?;
                    (m, Some((t.curve, t.seconds, t.job.seed)))
                }
                None if name == "fixed" => (
                    evaluate(settings, PAPER_BETA, PAPER_THRESHOLD, false, Controller::Fixed)?.0,
                    None,
                ),
                None => (
                    evaluate(settings, PAPER_BETA, PAPER_THRESHOLD, false, Controller::Oracle)?.0,
                    None,
                ),
            };
            Ok((name, metrics, curve))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    tracing::info!(seconds = started.elapsed().as_secs_f64(), "methods: evaluated");

    let names = [
        "ddpg",
        TIMETABLE_DDPG,
        TUNED_DDPG,
        "dqn",
        "qlearning",
        "sarsa",
        "fixed",
        "oracle",
    ];
    let mut csv = String::from("agent,seed,mean_reward,hvac_kwh,cooling_load_kwh,mean_comfort,mean_abs_comfort,violation_share,occupied_violation_share,mean_ppd,tdis_kh\n");
    for (name, m, curve) in &evaluated {
        let _ = writeln!(
            csv,
            "{name},{},{:.6},{:.4},{:.4},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4}",
            curve.as_ref().map_or_else(String::new, |c| c.2.to_string()),
            m.mean_reward,
            m.hvac_kwh,
            m.cooling_load_kwh,
            m.mean_comfort,
            m.mean_abs_comfort,
            m.violation_share,
            m.occupied_violation_share,
            m.mean_ppd,
            m.tdis_kh
        );
    }
    std::fs::write(dir.join("methods.csv"), csv)?;
    let rows: Vec<MethodRow> = names
        .iter()
        .map(|&name| {
            let of: Vec<_> = evaluated.iter().filter(|(n, _, _)| n == name).collect();
            let metrics: Vec<&BuildingMetrics> = of.iter().map(|(_, m, _)| m).collect();
            let curves: Vec<(&[EpisodeRecord], f64)> = of
                .iter()
                .filter_map(|(_, _, c)| c.as_ref().map(|(curve, s, _)| (curve.as_slice(), *s)))
                .collect();
            row_of(name, &metrics, &curves)
        })
        .collect();
    let ddpg_gap_closed = gap_closed(&rows, "ddpg").unwrap_or(f64::NAN);

    // Convergence curves: each learner's 100-episode moving average, averaged over seeds.
    let mut curve_csv = String::from("agent,episode,moving_average_100\n");
    let mut curves = Vec::new();
    for (_, name, _, _) in LEARNERS {
        let per_seed: Vec<Vec<f64>> = evaluated
            .iter()
            .filter(|(n, _, _)| n == name)
            .filter_map(|(_, _, c)| c.as_ref())
            .map(|(curve, _, _)| {
                moving_average(
                    &curve.iter().map(|r| r.episode_return).collect::<Vec<_>>(),
                    MOVING_AVERAGE,
                )
            })
            .collect();
        let len = per_seed.iter().map(Vec::len).min().unwrap_or(0);
        let mean: Vec<f64> = (0..len)
            .map(|i| per_seed.iter().map(|c| c[i]).sum::<f64>() / per_seed.len() as f64)
            .collect();
        for (i, v) in mean.iter().enumerate() {
            let _ = writeln!(curve_csv, "{name},{},{v:.6}", i + 1);
        }
        curves.push((name, mean));
    }
    std::fs::write(dir.join("methods_curves.csv"), curve_csv)?;
    line_chart(
        &dir.join("convergence_by_method.png"),
        "Training: 100-episode moving average of the episode reward (mean over seeds)",
        "episode",
        "reward per episode",
        &curves
            .iter()
            .enumerate()
            .map(|(i, (name, mean))| Series {
                label: name,
                points: enumerate(mean),
                color: palette(i),
            })
            .collect::<Vec<_>>(),
    )?;
    let bars = |f: fn(&MethodRow) -> (f64, f64), scale: f64| -> Vec<Bar> {
        rows.iter()
            .enumerate()
            .map(|(i, r)| {
                let (m, s) = f(r);
                Bar {
                    label: r.agent.clone(),
                    value: m * scale,
                    error: (r.runs > 1).then_some(s * scale),
                    color: palette(i),
                }
            })
            .collect()
    };
    let slots = evaluated.first().map_or(1.0, |(_, m, _)| m.slots.max(1) as f64);
    bar_chart(
        &dir.join("cooling_load_by_method.png"),
        "Mean cooling load per slot on the test days",
        "kWh thermal per slot",
        &bars(|r| r.cooling_load_kwh, 1.0 / slots),
    )?;
    bar_chart(
        &dir.join("comfort_by_method.png"),
        "Mean comfort value on the test days",
        "mean M",
        &bars(|r| r.mean_comfort, 1.0),
    )?;
    bar_chart(
        &dir.join("reward_by_method.png"),
        "Mean reward per test day",
        "reward per episode",
        &bars(|r| r.mean_reward, 1.0),
    )?;
    let mut md = format!(
        "Each learner trained on {} hours with seeds {:?} (β = {PAPER_BETA}, D = {PAPER_THRESHOLD}); every \
         controller scored on the same {} test hours. The oracle is CEM model-predictive control on clones \
         of the simulator with perfect weather and occupancy knowledge (horizon {}, population {}, {} \
         iterations). Mean ± standard deviation over seeds.\n\n\
         | controller | reward per day | HVAC (kWh) | cooling load (kWh) | mean M | mean abs M | violations | final training reward | settling episode |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        settings.scale.train_hours,
        settings.scale.seeds,
        settings.scale.test_hours,
        settings.scale.oracle.0,
        settings.scale.oracle.1,
        settings.scale.oracle.2
    );
    let pm = |(m, s): (f64, f64), digits: usize| format!("{m:.digits$} ± {s:.digits$}");
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {:.1} % | {} | {} |",
            r.agent,
            pm(r.mean_reward, 2),
            pm(r.hvac_kwh, 0),
            pm(r.cooling_load_kwh, 0),
            pm(r.mean_comfort, 3),
            pm(r.mean_abs_comfort, 3),
            100.0 * r.violation_share.0,
            r.final_training_reward.map_or_else(|| "—".into(), |v| pm(v, 2)),
            r.settling_episode.map_or_else(|| "—".into(), |v| pm(v, 0)),
        );
    }
    let variant = |name: &str| {
        (
            100.0 * gap_closed(&rows, name).unwrap_or(f64::NAN),
            100.0
                * rows
                    .iter()
                    .find(|r| r.agent == name)
                    .map_or(f64::NAN, |r| r.violation_share.0),
        )
    };
    let (timetable_gap, timetable_violations) = variant(TIMETABLE_DDPG);
    let (tuned_gap, tuned_violations) = variant(TUNED_DDPG);
    let selection = &settings.scale.selection;
    let selection_text = if selection.is_on() {
        format!(
            "Every learner deploys the greedy policy that scored best on {} training days, checked every {} \
             episodes from episode {} and at the end. ",
            selection.days, selection.every_episodes, selection.from_episode
        )
    } else {
        "Every learner deploys its last policy. ".to_owned()
    };
    let _ = write!(
        md,
        "\n{selection_text}DDPG closes {:.0} % of the reward gap between the fixed rule and the oracle; \
         `{TIMETABLE_DDPG}`, the same DDPG with the hour of day and the occupancy beside the paper's four \
         state variables, closes {timetable_gap:.0} % with {timetable_violations:.1} % of slots beyond D; \
         `{TUNED_DDPG}`, with these features, the final exploration noise σ 0.05 and three updates per slot, \
         closes {tuned_gap:.0} % with {tuned_violations:.1} % of slots beyond D.\n\n\
         ![convergence by method](methods/convergence_by_method.png)\n\n\
         ![reward by method](methods/reward_by_method.png)\n\n\
         ![cooling load by method](methods/cooling_load_by_method.png)\n\n\
         ![comfort by method](methods/comfort_by_method.png)\n\n\
         Data: [`methods/methods.csv`](methods/methods.csv), \
         [`methods/methods_curves.csv`](methods/methods_curves.csv).\n",
        100.0 * ddpg_gap_closed,
    );
    Ok((
        "DDPG against the other controllers".into(),
        md,
        Findings::Methods(MethodsFindings {
            rows,
            ddpg_gap_closed,
        }),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_averages_use_the_available_prefix() {
        let ma = moving_average(&[1.0, 3.0, 5.0, 7.0], 2);
        assert_eq!(ma, vec![1.0, 2.0, 4.0, 6.0]);
    }

    #[test]
    fn settling_is_where_the_curve_enters_the_final_band() {
        let mut curve: Vec<f64> = (0..50).map(|i| -100.0 + 2.0 * i as f64).collect();
        curve.extend(std::iter::repeat_n(0.0, 50));
        assert_eq!(settling_episode(&curve), 49);
        assert_eq!(settling_episode(&[]), 0);
        assert_eq!(settling_episode(&[3.0]), 1);
    }
}
