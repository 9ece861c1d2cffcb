//! Experiment 5: DDPG against Q-learning, SARSA, DQN, the fixed rule and the oracle, trained and
//! scored on the same problem.

use std::fmt::Write as _;
use std::path::Path;

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::convergence::{curve_findings, ConvergenceFindings};
use super::{
    enumerate, evaluate, moving_average, train_all, Controller, Job, Trained, MOVING_AVERAGE, PAPER_BETA,
    PAPER_THRESHOLD, TIMETABLE_DDPG, TUNED_DDPG,
};
use crate::agent::mean_std;
use crate::env::metrics::BuildingMetrics;
use crate::experiment::{Findings, Settings};
use crate::plot::{bar_chart, line_chart, palette, Bar, Series};
use crate::train::{EpisodeRecord, LearnerKind};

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

/// The learners of the comparison, by row name, with the timetable features and the tuned DDPG
/// settings; the last two rows are DDPG variants beside the paper's.
const LEARNERS: [(LearnerKind, &str, bool, bool); 6] = [
    (LearnerKind::Ddpg, "ddpg", false, false),
    (LearnerKind::Dqn, "dqn", false, false),
    (LearnerKind::Qlearning, "qlearning", false, false),
    (LearnerKind::Sarsa, "sarsa", false, false),
    (LearnerKind::Ddpg, TIMETABLE_DDPG, true, false),
    (LearnerKind::Ddpg, TUNED_DDPG, true, true),
];

/// The rows of the table, in order.
const ROWS: [&str; 8] = [
    "ddpg",
    TIMETABLE_DDPG,
    TUNED_DDPG,
    "dqn",
    "qlearning",
    "sarsa",
    "fixed",
    "oracle",
];

/// One scored controller: its row name, its test metrics and, for a learner, its training curve,
/// training seconds and seed.
type Scored = (String, BuildingMetrics, Option<(Vec<EpisodeRecord>, f64, u64)>);

/// Experiment 5: DDPG against Q-learning, SARSA and DQN, the fixed rule and the oracle.
pub fn methods(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let evaluated = train_and_score(settings, dir)?;
    write_scores_csv(dir, &evaluated)?;
    let rows: Vec<MethodRow> = ROWS.iter().map(|&name| row_of_scored(name, &evaluated)).collect();
    let ddpg_gap_closed = gap_closed(&rows, "ddpg").unwrap_or(f64::NAN);
    convergence_figure(dir, &evaluated)?;
    let slots = evaluated.first().map_or(1.0, |(_, m, _)| m.slots.max(1) as f64);
    bar_charts(dir, &rows, slots)?;
    let md = markdown(settings, &rows, ddpg_gap_closed);
    Ok((
        "DDPG against the other controllers".into(),
        md,
        Findings::Methods(MethodsFindings {
            rows,
            ddpg_gap_closed,
        }),
    ))
}

/// Trains every learner on every seed, then scores them, the fixed rule and the oracle on the
/// test days.
fn train_and_score(settings: &Settings, dir: &Path) -> anyhow::Result<Vec<Scored>> {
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
                realistic: false,
                tuned,
                radiant: false,
                taught: false,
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

    Ok(evaluated)
}

/// `methods.csv`: one line per scored controller and seed.
fn write_scores_csv(dir: &Path, evaluated: &[Scored]) -> anyhow::Result<()> {
    let mut csv = String::from("agent,seed,mean_reward,hvac_kwh,cooling_load_kwh,mean_comfort,mean_abs_comfort,violation_share,occupied_violation_share,mean_ppd,tdis_kh\n");
    for (name, m, curve) in evaluated {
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
    Ok(())
}

/// The row of `name` over its seeds.
fn row_of_scored(name: &str, evaluated: &[Scored]) -> MethodRow {
    let of: Vec<_> = evaluated.iter().filter(|(n, _, _)| n == name).collect();
    let metrics: Vec<&BuildingMetrics> = of.iter().map(|(_, m, _)| m).collect();
    let curves: Vec<(&[EpisodeRecord], f64)> = of
        .iter()
        .filter_map(|(_, _, c)| c.as_ref().map(|(curve, s, _)| (curve.as_slice(), *s)))
        .collect();
    row_of(name, &metrics, &curves)
}

/// Convergence curves: each learner's 100-episode moving average, averaged over seeds, as CSV
/// and figure.
fn convergence_figure(dir: &Path, evaluated: &[Scored]) -> anyhow::Result<()> {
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
    Ok(())
}

/// The bar charts of cooling load, comfort and reward by controller.
fn bar_charts(dir: &Path, rows: &[MethodRow], slots: f64) -> anyhow::Result<()> {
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
    Ok(())
}

/// The report's section: the table and what it says.
fn markdown(settings: &Settings, rows: &[MethodRow], ddpg_gap_closed: f64) -> String {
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
    for r in rows {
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
            100.0 * gap_closed(rows, name).unwrap_or(f64::NAN),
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
    md
}
