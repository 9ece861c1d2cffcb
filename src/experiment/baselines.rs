//! Experiment 6: every controller against the baselines a building engineer would use, on the
//! realistic problem, under every judge.
//!
//! The problem is the paper's with comfort counted only in occupied slots (`--comfort-slots
//! occupied`, so pre-cooling before arrival is allowed and free), the humidity limit in the
//! reward and clamping the set-point, the hour of day, the occupancy and the working day beside
//! the four state variables for every learner, and an HVAC switch in the learners' actions
//! ([`super::control::realistic_spec`]). Each controller is one entry of [`CONTROLLERS`]: rules are built, and
//! tuned on training days where they are tuned, from the evaluation problem; learners train on
//! every seed (DDPG twice: on its own, and from the mpc's demonstrations on its training days,
//! `ddpgfd`); the mpc (the oracle's planner knowing the occupants present now but only the
//! schedule of those to come) is warm-started from the rules, which need no more; the oracle
//! comes last, warm-started on each test day from the set-points every other controller (every
//! seed) applied that day, so its slack over each of them is measured, not assumed. Every run is scored on the same test days under the problem's Φ and under every
//! independent judge of `setpoint evaluate` (ISO 7730 PMV with the ASHRAE 55 humidity bound, and
//! the committed network).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::control::{realistic_spec, train_all, Job, PAPER_BETA, PAPER_THRESHOLD};
use super::{Findings, Settings};
use crate::agent::best_fixed::{self, BestFixedConfig};
use crate::agent::fixed::FixedRule;
use crate::agent::mean_std;
use crate::agent::oracle::{Command, Foresight, Oracle, OracleConfig};
use crate::agent::setback::{self, SetbackConfig, SetbackRule};
use crate::agent::Agent;
use crate::comfort::ComfortModel;
use crate::env::building::{BuildingProblem, SlotOutcome};
use crate::env::metrics::{BuildingMetrics, MetricsAccumulator};
use crate::train::LearnerKind;

mod profile;
mod table;
use profile::DayProfile;
use table::{goals, markdown, write_csv};

/// Builds a rule from the evaluation problem (tuning it on its training days where it is tuned):
/// the rule and a note of its parameters.
type RuleBuilder = fn(&BuildingProblem) -> anyhow::Result<(Actor, String)>;

/// How a controller of the table acts on a slot.
enum Actor {
    /// A policy or constant rule of the action space: it always conditions.
    Agent(Box<dyn Agent>),
    /// The occupancy-scheduled rule, which may turn the HVAC off.
    Setback(SetbackRule),
}

impl Actor {
    /// The command for the slot the problem is about to simulate.
    fn command(&mut self, problem: &BuildingProblem, observation: &[f32]) -> Command {
        match self {
            Self::Agent(agent) => {
                let a = agent.act(observation, false);
                problem.command(&a).map(|_| [a[0], a[1]])
            }
            Self::Setback(rule) => rule
                .command_for(problem)
                .map(|sp| [sp.t_set_c as f32, sp.rh_set_pct as f32]),
        }
    }
}

/// How a controller of the table comes to act.
#[derive(Clone, Copy)]
enum Kind {
    /// A rule baseline.
    Rule(RuleBuilder),
    /// A learner, trained on every seed of the scale.
    Learner(LearnerKind),
    /// A learner that starts from the mpc's demonstrations on its training days
    /// ([`crate::train::demonstrations`]), trained on every seed of the scale.
    Taught(LearnerKind),
    /// The planner without foresight of the occupants to come, warm-started from the rules.
    Mpc,
    /// The oracle, warm-started from every other controller.
    Oracle,
}

/// Every controller of the table, in row order; a controller is one entry.
///
/// The goal figures compare DDPG with the best of the rules by test reward ([`best_rule`]).
const CONTROLLERS: [(&str, Kind); 10] = [
    ("fixed", Kind::Rule(fixed_rule)),
    ("best-fixed", Kind::Rule(best_fixed_rule)),
    ("setback", Kind::Rule(setback_rule)),
    ("ddpg", Kind::Learner(LearnerKind::Ddpg)),
    ("ddpgfd", Kind::Taught(LearnerKind::Ddpg)),
    ("dqn", Kind::Learner(LearnerKind::Dqn)),
    ("qlearning", Kind::Learner(LearnerKind::Qlearning)),
    ("sarsa", Kind::Learner(LearnerKind::Sarsa)),
    ("mpc", Kind::Mpc),
    ("oracle", Kind::Oracle),
];

/// The paper's rule, 24 °C / 60 % in every slot.
fn fixed_rule(_: &BuildingProblem) -> anyhow::Result<(Actor, String)> {
    Ok((
        Actor::Agent(Box::new(FixedRule::building_default())),
        "24 °C / 60 %".into(),
    ))
}

/// The best constant pair on the training days within the humidity limit ([`best_fixed`]).
fn best_fixed_rule(problem: &BuildingProblem) -> anyhow::Result<(Actor, String)> {
    let c = best_fixed::search(problem, &BestFixedConfig::default())?.chosen;
    Ok((
        Actor::Agent(Box::new(FixedRule::new(vec![
            c.t_set_c as f32,
            c.rh_set_pct as f32,
        ]))),
        format!("{} °C / {} %", c.t_set_c, c.rh_set_pct),
    ))
}

/// The occupancy-scheduled rule with set-back or off and optimal start, tuned on the training
/// days within the humidity limit ([`setback`]).
fn setback_rule(problem: &BuildingProblem) -> anyhow::Result<(Actor, String)> {
    let rule = setback::search(problem, &SetbackConfig::default())?.chosen.rule;
    let unoccupied = match rule.unoccupied {
        setback::Unoccupied::Off => "off".to_owned(),
        setback::Unoccupied::SetBack { t_set_c, rh_set_pct } => format!("{t_set_c} °C / {rh_set_pct} %"),
    };
    let note = format!(
        "{} °C / {} % occupied, {unoccupied} otherwise, start {} slots ahead",
        rule.t_set_c, rule.rh_set_pct, rule.lead_slots
    );
    Ok((Actor::Setback(rule), note))
}

/// The independent judges of `setpoint evaluate`: ISO 7730 PMV and the committed network.
pub fn judges() -> anyhow::Result<Vec<Arc<dyn ComfortModel>>> {
    Ok(vec![
        Arc::new(crate::comfort::Pmv),
        Arc::new(crate::comfort::embedded_model()?),
    ])
}

/// One controller's run over the test days.
struct Run {
    name: &'static str,
    /// The training seed (learners).
    seed: Option<u64>,
    metrics: BuildingMetrics,
    /// Reward of each test day.
    day_rewards: Vec<f64>,
    /// The commands applied on each test day.
    day_actions: Vec<Vec<Command>>,
    /// The mean test day, hour by hour.
    profile: DayProfile,
}

/// What one test day did under a controller.
struct Day {
    reward: f64,
    actions: Vec<Command>,
    outcomes: Vec<SlotOutcome>,
}

/// Runs `day` from midnight with a controller that sees the problem and its observation.
fn run_day(
    problem: &BuildingProblem,
    day: u64,
    mut controller: impl FnMut(&BuildingProblem, &[f32]) -> Command,
) -> Day {
    let mut p = problem.clone();
    let mut observation = p.reset_to_day(day);
    let mut out = Day {
        reward: 0.0,
        actions: Vec::new(),
        outcomes: Vec::new(),
    };
    loop {
        let command = controller(&p, &observation);
        out.actions.push(command);
        let step = p.step_command(command.map(|a| p.setpoint(&a)));
        let outcome = *p.last_outcome().expect("a step leaves an outcome");
        out.reward += outcome.reward;
        out.outcomes.push(outcome);
        let done = step.done();
        observation = step.observation;
        if done {
            break;
        }
    }
    out
}

/// The summary of `days` under Φ and the judges.
fn summarize(
    problem: &BuildingProblem,
    name: &'static str,
    seed: Option<u64>,
    judges: &[Arc<dyn ComfortModel>],
    days: Vec<Day>,
) -> Run {
    let mut acc = MetricsAccumulator::judged_by(judges);
    for day in &days {
        for outcome in &day.outcomes {
            acc.add(problem, outcome);
        }
        acc.end_episode();
    }
    Run {
        name,
        seed,
        metrics: acc.finish(name, problem.simulator().floor_area_m2()),
        profile: DayProfile::of(&days),
        day_rewards: days.iter().map(|d| d.reward).collect(),
        day_actions: days.into_iter().map(|d| d.actions).collect(),
    }
}

/// A deployed controller (rule or greedy policy) on the test days.
fn run_actor(
    problem: &BuildingProblem,
    days: &[u64],
    name: &'static str,
    seed: Option<u64>,
    judges: &[Arc<dyn ComfortModel>],
    actor: &mut Actor,
) -> Run {
    let played = days
        .iter()
        .map(|&day| run_day(problem, day, |p, obs| actor.command(p, obs)))
        .collect();
    summarize(problem, name, seed, judges, played)
}

/// A planner (the oracle or the mpc, `name`) on the test days, each day warm-started from the
/// set-points of `others` on it. Days are independent episodes, so they run in parallel, each
/// with its own seeded planner.
fn run_planner(
    problem: &BuildingProblem,
    days: &[u64],
    (name, config): (&'static str, &OracleConfig),
    judges: &[Arc<dyn ComfortModel>],
    others: &[&Run],
) -> Run {
    let bar = indicatif::ProgressBar::new(days.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} days, {elapsed} (eta {eta})")
            .expect("static template"),
    );
    bar.set_message(format!("baselines: {name}"));
    let played: Vec<Day> = days
        .par_iter()
        .enumerate()
        .map(|(i, &day)| {
            let warm: Vec<Vec<Command>> = others.iter().map(|r| r.day_actions[i].clone()).collect();
            let mut oracle = Oracle::new(OracleConfig {
                seed: config.seed.wrapping_mul(1_000).wrapping_add(day),
                ..config.clone()
            });
            let played = run_day(problem, day, |p, _| {
                if p.slots_left() == p.config().episode_slots {
                    oracle.start_day(p, &warm);
                }
                oracle.act(p)
            });
            bar.inc(1);
            played
        })
        .collect();
    bar.finish_and_clear();
    summarize(problem, name, None, judges, played)
}

/// Mean and standard deviation over seeds.
pub type Stat = (f64, f64);

/// One controller's comfort figures under one judge, over its seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JudgeRow {
    /// Share of occupied slots judged uncomfortable.
    pub occupied_violation_share: Stat,
    /// Mean PPD over occupied slots, %.
    pub mean_ppd: Stat,
}

/// One controller of the table, over its seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BaselineRow {
    /// Row name (`fixed`, `best-fixed`, `ddpg`, …, `oracle`).
    pub agent: String,
    /// Runs (seeds for a learner, 1 otherwise).
    pub runs: usize,
    /// A rule baseline.
    pub rule: bool,
    /// The rule's parameters, where it has some.
    pub parameters: Option<String>,
    /// Mean reward per test day.
    pub mean_reward: Stat,
    /// HVAC electricity over the test days, kWh.
    pub hvac_kwh: Stat,
    /// HVAC electricity against each rule baseline's, % (negative: less).
    pub hvac_vs_rule_pct: BTreeMap<String, f64>,
    /// Share of occupied slots with |M| > D under the problem's Φ.
    pub occupied_violation_share: Stat,
    /// Share of occupied slots beyond the humidity limit.
    pub occupied_humidity_violation_share: Stat,
    /// Mean indoor relative humidity, %.
    pub mean_rh_in_pct: Stat,
    /// Highest indoor relative humidity, %.
    pub max_rh_in_pct: Stat,
    /// The comfort figures under every judge, by model name.
    pub judges: BTreeMap<String, JudgeRow>,
}

/// The oracle's slack over the other controllers, per test day.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Slack {
    /// Test days.
    pub days: usize,
    /// Smallest, mean and largest of (oracle's day reward − best other run's that day).
    pub min: f64,
    /// Mean slack.
    pub mean: f64,
    /// Largest slack.
    pub max: f64,
    /// Days on which some learned policy scored above the oracle.
    pub days_beaten_by_a_learner: usize,
    /// Days on which any controller scored above the oracle.
    pub days_beaten: usize,
    /// Days on which the oracle's search improved on the best warm start by more than 1e-6.
    pub days_improved: usize,
}

/// One goal of the realistic problem, with our figure.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Goal {
    /// The goal.
    pub goal: String,
    /// What we measured.
    pub measured: String,
    /// Whether it holds.
    pub holds: bool,
}

/// What the baselines experiment measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BaselinesFindings {
    /// One row per controller.
    pub rows: Vec<BaselineRow>,
    /// The judges, by model name.
    pub judges: Vec<String>,
    /// The rule with the best test reward.
    pub best_rule: String,
    /// (DDPG − best rule) / (oracle − best rule), on the mean reward per day.
    pub ddpg_gap_closed: f64,
    /// (DDPG − best rule) / (mpc − best rule): the same against the planner that knows only
    /// the occupancy schedule.
    #[serde(default)]
    pub ddpg_gap_closed_to_mpc: Option<f64>,
    /// (mpc − best rule) / (oracle − best rule): the part of the oracle's margin a planner with
    /// a perfect model and forecast reaches without knowing the occupants to come.
    #[serde(default)]
    pub mpc_gap_closed: Option<f64>,
    /// (DDPG from the mpc's demonstrations − best rule) / (oracle − best rule).
    #[serde(default)]
    pub ddpgfd_gap_closed: Option<f64>,
    /// The oracle's slack.
    pub slack: Slack,
    /// The goals.
    pub goals: Vec<Goal>,
}

impl BaselinesFindings {
    /// The row of `agent`.
    pub fn row(&self, agent: &str) -> Option<&BaselineRow> {
        self.rows.iter().find(|r| r.agent == agent)
    }
}

/// Experiment 6: every controller under every judge on the realistic problem.
pub fn baselines(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    // The evaluation problem as each controller observes it; the rules and the oracle act on the
    // simulation, which the observation does not change.
    let observing = |radiant: bool| {
        let mut spec = realistic_spec(settings, settings.seed);
        spec.problem.features.radiant_temperature = radiant;
        spec.build(Arc::clone(&settings.comfort))
    };
    let problem = observing(false)?;
    let radiant_problem = settings.radiant_feature.then(|| observing(true)).transpose()?;
    let episodes = ((settings.scale.test_hours / 24.0).floor() as usize).min(problem.test_episodes());
    let days: Vec<u64> = problem.config().layout.test_days()[..episodes].to_vec();
    let judges = judges()?;

    // Rules first: they are tuned on the evaluation problem's training days.
    let mut parameters = BTreeMap::new();
    let mut rules = Vec::new();
    for (name, kind) in CONTROLLERS {
        if let Kind::Rule(build) = kind {
            let (agent, note) =
                build(&problem).map_err(|e| anyhow::anyhow!("while building {name}: {e:#}"))?;
            tracing::info!(rule = name, parameters = %note, "baselines: rule ready");
            parameters.insert(name, note);
            rules.push((name, agent));
        }
    }
    let mut jobs = Vec::new();
    for (name, kind) in CONTROLLERS {
        let (agent, taught) = match kind {
            Kind::Learner(agent) => (agent, false),
            Kind::Taught(agent) => (agent, true),
            _ => continue,
        };
        for &seed in &settings.scale.seeds {
            jobs.push((
                name,
                Job {
                    agent,
                    seed,
                    beta: PAPER_BETA,
                    threshold: PAPER_THRESHOLD,
                    timetable: true,
                    realistic: true,
                    tuned: agent == LearnerKind::Ddpg,
                    radiant: observes_radiant(settings, agent),
                    taught,
                    dir: dir.join(format!("policy-{name}-seed{seed}")),
                },
            ));
        }
    }
    let names: Vec<&'static str> = jobs.iter().map(|(n, _)| *n).collect();
    let trained = train_all(settings, jobs.into_iter().map(|(_, j)| j).collect(), "baselines")?;
    tracing::info!("baselines: evaluating the rules and the trained agents");
    let mut tasks: Vec<(&'static str, Option<u64>, Actor, &BuildingProblem)> =
        rules.into_iter().map(|(n, a)| (n, None, a, &problem)).collect();
    tasks.extend(names.into_iter().zip(trained).map(|(n, t)| {
        let observed = radiant_problem
            .as_ref()
            .filter(|_| t.job.radiant)
            .unwrap_or(&problem);
        (n, Some(t.job.seed), Actor::Agent(t.agent), observed)
    }));
    let mut runs: Vec<Run> = tasks
        .into_par_iter()
        .map(|(name, seed, mut actor, observed)| run_actor(observed, &days, name, seed, &judges, &mut actor))
        .collect();
    let (horizon, population, iterations) = settings.scale.oracle;
    let config = OracleConfig {
        horizon,
        population,
        iterations,
        seed: settings.seed,
        ..OracleConfig::default()
    };
    // The rules' commands follow the schedule, not the occupants drawn: warm starts the mpc
    // could have made itself.
    let rule_runs: Vec<&Run> = runs.iter().filter(|r| r.seed.is_none()).collect();
    let mpc_config = OracleConfig {
        foresight: Foresight::Schedule {
            futures: settings.scale.mpc_futures,
        },
        ..config.clone()
    };
    let mpc = run_planner(&problem, &days, ("mpc", &mpc_config), &judges, &rule_runs);
    runs.push(mpc);
    let others: Vec<&Run> = runs.iter().collect();
    let oracle = run_planner(&problem, &days, ("oracle", &config), &judges, &others);
    let slack = slack(&oracle, &runs);
    runs.push(oracle);

    write_csv(dir, &runs)?;
    let threshold = problem.config().threshold;
    let profiles = profile::by_controller(&runs);
    profile::write(dir, &profiles, threshold)?;
    let rules: Vec<&str> = CONTROLLERS
        .iter()
        .filter(|(_, k)| matches!(k, Kind::Rule(_)))
        .map(|(n, _)| *n)
        .collect();
    let rows: Vec<BaselineRow> = CONTROLLERS
        .iter()
        .map(|(name, _)| row_of(name, &runs, &rules, parameters.get(name).cloned()))
        .collect();
    let best_rule = best_rule(&rows).agent.clone();
    let reward = |n: &str| {
        rows.iter()
            .find(|r| r.agent == n)
            .map_or(f64::NAN, |r| r.mean_reward.0)
    };
    // The share of the gap from the best rule to `to` that `of` closes.
    let gap_closed = |of: &str, to: &str| {
        let from = reward(&best_rule);
        (reward(of) - from) / (reward(to) - from)
    };
    let ddpg_gap_closed = gap_closed("ddpg", "oracle");
    let ddpg_gap_closed_to_mpc = Some(gap_closed("ddpg", "mpc"));
    let mpc_gap_closed = Some(gap_closed("mpc", "oracle"));
    let ddpgfd_gap_closed = Some(gap_closed("ddpgfd", "oracle"));
    let judge_names: Vec<String> = judges.iter().map(|j| j.name().to_owned()).collect();
    let mut findings = BaselinesFindings {
        rows,
        judges: judge_names,
        best_rule,
        ddpg_gap_closed,
        ddpg_gap_closed_to_mpc,
        mpc_gap_closed,
        ddpgfd_gap_closed,
        slack,
        goals: Vec::new(),
    };
    findings.goals = goals(&findings);
    let day = profile::gap_by_hour(&profiles, threshold);
    let md = markdown(settings, &config, &findings, day.as_deref());
    Ok((
        "Baselines a building engineer would use, on the realistic problem".into(),
        md,
        Findings::Baselines(findings),
    ))
}

/// Whether `agent` observes the mean radiant temperature when the settings ask for it: the
/// networks do; a tabular learner's table, binned on every dimension, would grow beyond its cap.
pub(crate) fn observes_radiant(settings: &Settings, agent: LearnerKind) -> bool {
    settings.radiant_feature && !agent.is_tabular()
}

/// A day's reward below another's by more than this counts as beaten (the sums of equal rewards
/// taken in another order differ by rounding only).
const BEATEN_TOLERANCE: f64 = 1e-9;

/// The oracle's slack per test day over every other run.
fn slack(oracle: &Run, others: &[Run]) -> Slack {
    let mut s = Slack {
        days: oracle.day_rewards.len(),
        min: f64::INFINITY,
        mean: 0.0,
        max: f64::NEG_INFINITY,
        days_beaten_by_a_learner: 0,
        days_beaten: 0,
        days_improved: 0,
    };
    for (i, &r) in oracle.day_rewards.iter().enumerate() {
        let best = |learned: bool| {
            others
                .iter()
                .filter(|o| !learned || o.seed.is_some())
                .map(|o| o.day_rewards[i])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let gap = r - best(false);
        s.min = s.min.min(gap);
        s.max = s.max.max(gap);
        s.mean += gap / s.days.max(1) as f64;
        // The oracle replays a warm start exactly; only the order of a floating-point sum differs.
        s.days_beaten += usize::from(gap < -BEATEN_TOLERANCE);
        s.days_beaten_by_a_learner += usize::from(r < best(true) - BEATEN_TOLERANCE);
        s.days_improved += usize::from(gap > 1e-6);
    }
    s
}

/// The row of `name` over its runs.
fn row_of(name: &str, runs: &[Run], rules: &[&str], parameters: Option<String>) -> BaselineRow {
    let of: Vec<&BuildingMetrics> = runs
        .iter()
        .filter(|r| r.name == name)
        .map(|r| &r.metrics)
        .collect();
    let stat = |f: &dyn Fn(&BuildingMetrics) -> f64| mean_std(&of.iter().map(|m| f(m)).collect::<Vec<_>>());
    let hvac = stat(&|m| m.hvac_kwh);
    let hvac_vs_rule_pct = rules
        .iter()
        .filter_map(|rule| {
            let kwh = runs.iter().find(|r| r.name == *rule)?.metrics.hvac_kwh;
            Some(((*rule).to_owned(), 100.0 * (hvac.0 - kwh) / kwh))
        })
        .collect();
    let judge_names: Vec<String> = of
        .first()
        .map(|m| m.judges.keys().cloned().collect())
        .unwrap_or_default();
    let judges = judge_names
        .into_iter()
        .map(|j| {
            let kpi = |f: fn(&crate::env::metrics::JudgeKpis) -> f64| {
                let k = j.clone();
                stat(&move |m: &BuildingMetrics| m.judges.get(&k).map_or(f64::NAN, f))
            };
            let row = JudgeRow {
                occupied_violation_share: kpi(|k| k.occupied_violation_share),
                mean_ppd: kpi(|k| k.mean_ppd),
            };
            (j, row)
        })
        .collect();
    BaselineRow {
        agent: name.to_owned(),
        runs: of.len(),
        rule: rules.contains(&name),
        parameters,
        mean_reward: stat(&|m| m.mean_reward),
        hvac_kwh: hvac,
        hvac_vs_rule_pct,
        occupied_violation_share: stat(&|m| m.occupied_violation_share),
        occupied_humidity_violation_share: stat(&|m| m.occupied_humidity_violation_share),
        mean_rh_in_pct: stat(&|m| m.mean_rh_in_pct),
        max_rh_in_pct: stat(&|m| m.max_rh_in_pct),
        judges,
    }
}

/// The rule baseline with the best mean test reward (the first of equals).
fn best_rule(rows: &[BaselineRow]) -> &BaselineRow {
    rows.iter()
        .filter(|r| r.rule)
        .fold(None::<&BaselineRow>, |best, r| match best {
            Some(b) if b.mean_reward.0 >= r.mean_reward.0 => Some(b),
            _ => Some(r),
        })
        .expect("the table has rule baselines")
}
