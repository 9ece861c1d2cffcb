//! Experiments 2 to 5: the controllers trained on the training days and scored on the test days
//! of the same weather year. Training runs go in parallel, one per core; each is deterministic
//! given its seed, so the results do not depend on how the runs are scheduled.

mod convergence;
mod methods;
mod sweep;

use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::Settings;
use crate::agent::fixed::FixedRule;
use crate::agent::oracle::{Oracle, OracleConfig};
use crate::agent::{Agent, DeviceConfig};
use crate::env::building::{BuildingProblem, SlotOutcome};
use crate::env::metrics::{evaluate_building_traced, evaluate_commands_traced, BuildingMetrics};
use crate::sim::env::slots_in_hours;
use crate::train::{
    demonstrations, AgentConfig, EpisodeRecord, LearnerKind, PolicyDir, ProblemSpec, Trainer,
};

pub use convergence::{convergence, ConvergenceFindings};
pub use methods::{methods, MethodRow, MethodsFindings};
pub use sweep::{threshold, weight, SweepFindings, SweepPoint};

/// The methods row of DDPG with the timetable features, final exploration noise σ 0.05 and three
/// updates per slot.
pub const TUNED_DDPG: &str = "ddpg_tuned";
/// The methods row of DDPG with the hour-of-day and occupancy features.
pub const TIMETABLE_DDPG: &str = "ddpg_timetable";
/// The paper's energy weight and comfort threshold, where an experiment does not vary them.
pub(super) const PAPER_BETA: f64 = 0.05;
pub(super) const PAPER_THRESHOLD: f64 = 0.5;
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
pub(super) struct Job {
    pub(super) agent: LearnerKind,
    pub(super) seed: u64,
    pub(super) beta: f64,
    pub(super) threshold: f64,
    /// The hour-of-day and occupancy features beside the paper's four state variables.
    pub(super) timetable: bool,
    /// The realistic problem ([`realistic_spec`]: comfort in occupied slots, the humidity limit
    /// in the reward and clamping the set-point, the working day and the HVAC switch) instead of
    /// the paper's.
    pub(super) realistic: bool,
    /// DDPG's tuned settings ([`tune`]) instead of the paper's.
    pub(super) tuned: bool,
    /// The mean radiant temperature in the realistic problem's observation
    /// ([`Features::radiant_temperature`](crate::env::building::Features::radiant_temperature)).
    pub(super) radiant: bool,
    /// Starts from the mpc's demonstrations on its training days
    /// ([`crate::train::demonstrations`]; DDPG only).
    pub(super) taught: bool,
    pub(super) dir: PathBuf,
}

impl Job {
    /// The slots the job trains for: the scale's hours of its problem.
    pub(super) fn train_slots(&self, settings: &Settings) -> u64 {
        let hours = if self.realistic {
            settings.scale.realistic_train_hours
        } else {
            settings.scale.train_hours
        };
        slots_in_hours(hours)
    }

    /// The problem the job trains on.
    pub(super) fn spec(&self, settings: &Settings) -> ProblemSpec {
        if self.realistic {
            let mut spec = realistic_spec(settings, self.seed);
            spec.problem.beta = self.beta;
            spec.problem.threshold = self.threshold;
            spec.problem.features.radiant_temperature = self.radiant;
            return spec;
        }
        problem_spec(settings, self.seed, self.beta, self.threshold, self.timetable)
    }
}

/// The realistic problem of a seed: the paper's β and D, the settings' comfort and humidity weights, comfort in occupied slots, the hour and
/// occupancy features, the humidity limit in the reward and clamping the humidity set-point, and
/// the working day and an HVAC switch for the learners, so that they can do what the set-back
/// rule does (which knows its schedule).
pub(crate) fn realistic_spec(settings: &Settings, seed: u64) -> ProblemSpec {
    let mut spec = ProblemSpec::paper(seed, settings.comfort.name());
    spec.weather = settings.weather.clone();
    spec.problem = crate::env::building::BuildingProblemConfig {
        comfort_weight: settings.comfort_weight,
        humidity_weight: settings.humidity_weight,
        ..crate::env::building::BuildingProblemConfig::realistic()
    };
    spec.problem.features.radiant_temperature = settings.radiant_feature;
    spec
}

/// A trained agent and its training curve.
pub(super) struct Trained {
    pub(super) job: Job,
    pub(super) agent: Box<dyn Agent>,
    pub(super) curve: Vec<EpisodeRecord>,
    pub(super) seconds: f64,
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

/// The problem of a run: the paper's, on the settings' weather and comfort model, with the
/// timetable features when asked.
pub(super) fn problem_spec(
    settings: &Settings,
    seed: u64,
    beta: f64,
    threshold: f64,
    timetable: bool,
) -> ProblemSpec {
    let mut spec = ProblemSpec::paper(seed, settings.comfort.name());
    spec.weather = settings.weather.clone();
    spec.problem.beta = beta;
    spec.problem.threshold = threshold;
    spec.problem.features.hour_of_day = timetable;
    spec.problem.features.occupancy = timetable;
    spec
}

fn build_problem(
    settings: &Settings,
    seed: u64,
    beta: f64,
    threshold: f64,
    timetable: bool,
) -> anyhow::Result<BuildingProblem> {
    problem_spec(settings, seed, beta, threshold, timetable).build(std::sync::Arc::clone(&settings.comfort))
}

/// The agent's hyper-parameters at this scale: the paper's, with DDPG's noise schedule fitted to
/// the training length.
fn agent_config(settings: &Settings, job: &Job) -> AgentConfig {
    at_scale(settings, job.agent, job.seed, |ddpg| {
        match (job.tuned, job.realistic) {
            (true, true) => tune_realistic(ddpg),
            (true, false) => tune(ddpg),
            (false, _) => {}
        }
    })
}

/// DDPG on the realistic problem at this scale ([`tune_realistic`], the noise schedule fitted to
/// the training length), seeded: the headline's learner, and the transfer's.
pub fn realistic_ddpg_config(settings: &Settings, seed: u64) -> AgentConfig {
    at_scale(settings, LearnerKind::Ddpg, seed, tune_realistic)
}

/// `agent`'s defaults with DDPG's noise schedule fitted to the scale and `tuning` applied to DDPG.
fn at_scale(
    settings: &Settings,
    agent: LearnerKind,
    seed: u64,
    tuning: impl FnOnce(&mut crate::agent::ddpg::DdpgConfig),
) -> AgentConfig {
    let mut config = AgentConfig::defaults(agent);
    if let AgentConfig::Ddpg(ddpg) = &mut config {
        ddpg.noise.decay_episodes = settings.scale.noise_decay_episodes;
        tuning(ddpg);
    }
    config.for_run(seed, DeviceConfig::Cpu, 1)
}

/// The settings of the `ddpg_tuned` row, measured in docs/agents.md ("What moves DDPG's score"):
/// the exploration noise falls to σ 0.05 instead of 0.1, and each slot makes three updates.
pub fn tune(config: &mut crate::agent::ddpg::DdpgConfig) {
    config.noise.sigma_end = 0.05;
    config.updates_per_step = 3;
}

/// The discount of DDPG on the realistic problem, measured in docs/agents.md ("DDPG on the
/// realistic problem"): the night switch-off and the optimal start couple slots hours apart.
pub const REALISTIC_DDPG_GAMMA: f64 = 0.9;

/// DDPG's settings on the realistic problem: the tuned ones ([`tune`]) with
/// [`REALISTIC_DDPG_GAMMA`].
pub fn tune_realistic(config: &mut crate::agent::ddpg::DdpgConfig) {
    tune(config);
    config.gamma = REALISTIC_DDPG_GAMMA;
}

/// A progress bar of `slots` training slots, with `message` before it.
pub(super) fn training_bar(slots: u64, message: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(slots);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} slots, {elapsed} (eta {eta})")
            .expect("static template"),
    );
    bar.set_message(message.to_string());
    bar
}

/// Trains every job, in parallel, counting slots on one progress bar.
pub(super) fn train_all(settings: &Settings, jobs: Vec<Job>, what: &str) -> anyhow::Result<Vec<Trained>> {
    let bar = training_bar(
        jobs.iter().map(|job| job.train_slots(settings)).sum(),
        &format!("{what}: {} training runs", jobs.len()),
    );
    // Every run is checked before any trains, so a learner that cannot be built for its problem
    // stops the experiment at once, not when its turn comes after hours of the others' training.
    let checked = jobs
        .into_iter()
        .map(|job| {
            let spec = job.spec(settings);
            let problem = spec.build(std::sync::Arc::clone(&settings.comfort))?;
            let config = agent_config(settings, &job);
            config
                .check(&problem)
                .map_err(|e| anyhow::anyhow!("{} (seed {}): {e}", job.agent.name(), job.seed))?;
            Ok((job, spec, problem, config))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let trained = checked
        .into_par_iter()
        .map(|(job, spec, problem, config)| {
            let started = Instant::now();
            let mut agent = config.build(&problem)?;
            if job.taught {
                teach_from_mpc(settings, job.seed, &problem, agent.as_mut())
                    .map_err(|e| anyhow::anyhow!("{} (seed {}): {e}", job.agent.name(), job.seed))?;
            }
            // Written as `setpoint train` writes it, so `setpoint evaluate --policy` and
            // `setpoint serve --policy` take it as it is.
            let mut trainer = Trainer::new(
                problem,
                agent,
                job.train_slots(settings),
                settings.scale.selection,
            )
            .writing_to(PolicyDir::new(&job.dir), &spec)?;
            let mut curve = Vec::new();
            let mut last = 0;
            trainer.run(|r| {
                curve.push(*r);
                bar.inc(r.slots - last);
                last = r.slots;
            })?;
            let agent = trainer.finish()?.agent;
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

/// Records the mpc (the scale's planner, [`demonstrations::FUTURES`] futures, seeded with `seed`)
/// on the training days of `problem` and teaches its days to `agent`: the `ddpgfd` learners of the
/// baselines and transfer experiments.
pub(super) fn teach_from_mpc(
    settings: &Settings,
    seed: u64,
    problem: &BuildingProblem,
    agent: &mut dyn Agent,
) -> Result<(), demonstrations::DemonstrationError> {
    let (horizon, population, iterations) = settings.scale.oracle;
    let planner = OracleConfig {
        horizon,
        population,
        iterations,
        seed,
        ..OracleConfig::default()
    };
    let transitions = demonstrations::teach_from_mpc(
        problem,
        &planner,
        demonstrations::FUTURES,
        demonstrations::PRETRAIN_SLOTS,
        agent,
        || {},
    )?;
    tracing::info!(seed, transitions, "demonstrations taught");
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
                &[],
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
                &[],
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
            evaluate_commands_traced(
                &mut problem,
                "oracle",
                episodes,
                &[],
                |p, first| {
                    if first {
                        oracle.reset();
                    }
                    oracle.act(p).map(|a| p.setpoint(&a))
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

/// Points (1-based index, value) of a series.
fn enumerate(values: &[f64]) -> Vec<(f64, f64)> {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| ((i + 1) as f64, *v))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A learner that cannot be built for its problem stops the runs before any trains: a tabular
    /// learner's table cannot take the radiant temperature beside the realistic features.
    #[test]
    fn a_learner_that_cannot_be_built_stops_every_run_before_any_trains() {
        let dir = tempfile::tempdir().unwrap();
        let settings = Settings {
            out: dir.path().to_path_buf(),
            scale: super::super::Scale::quick(),
            weather: None,
            comfort_data: None,
            comfort: std::sync::Arc::new(crate::comfort::Pmv),
            seed: 0,
            comfort_weight: crate::env::building::PAPER_COMFORT_WEIGHT,
            humidity_weight: crate::env::building::REALISTIC_HUMIDITY_WEIGHT,
            radiant_feature: true,
        };
        let job = |agent: LearnerKind| Job {
            agent,
            seed: 0,
            beta: PAPER_BETA,
            threshold: PAPER_THRESHOLD,
            timetable: true,
            realistic: true,
            tuned: false,
            radiant: true,
            taught: false,
            dir: dir.path().join(agent.name()),
        };
        let Err(error) = train_all(
            &settings,
            vec![job(LearnerKind::Ddpg), job(LearnerKind::Qlearning)],
            "test",
        ) else {
            panic!("a Q-table over eight dimensions was built");
        };
        let text = format!("{error:#}");
        assert!(
            text.contains("qlearning (seed 0)") && text.contains("Q-table cells"),
            "{text}"
        );
        assert!(!dir.path().join("ddpg").exists() && !dir.path().join("qlearning").exists());
        // Without the radiant temperature the table fits.
        let plain = Job {
            radiant: false,
            taught: false,
            ..job(LearnerKind::Qlearning)
        };
        let problem = plain
            .spec(&settings)
            .build(std::sync::Arc::clone(&settings.comfort))
            .unwrap();
        agent_config(&settings, &plain).check(&problem).unwrap();
    }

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
