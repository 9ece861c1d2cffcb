//! `setpoint evaluate`: runs a controller (the fixed rule, the best constant rule or the
//! occupancy-scheduled set-back rule tuned on the training days, the CEM-MPC oracle, the same
//! planner without foresight of the occupants to come, or a trained policy) on the test days and prints its
//! electricity and comfort figures, in the RC model or (`--engine energyplus`) in EnergyPlus.

use super::engine::{EnergyPlusSetup, EngineArgs};
use super::train::ProblemArgs;
use crate::agent::best_fixed::{self, BestFixedConfig};
use crate::agent::fixed::FixedRule;
use crate::agent::oracle::{Foresight, Oracle, OracleConfig};
use crate::agent::setback::{self, SetbackConfig};
use crate::agent::Agent;
use crate::comfort::ComfortModel;
use crate::env::building::SlotOutcome;
use crate::env::energyplus::evaluate_energyplus_traced;
use crate::env::metrics::{evaluate_building_traced, evaluate_commands_traced, BuildingMetrics};
use crate::env::trace::TraceFile;
use crate::train::{PolicyDir, ProblemSpec};
use anyhow::{bail, Context};
use std::path::PathBuf;
use std::sync::Arc;

/// Controllers `evaluate` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerKind {
    /// Constant 24 °C / 60 % (or --fixed-setpoint).
    Fixed,
    /// The constant pair with the best reward on training days within the humidity limit.
    BestFixed,
    /// Comfort set-points in the scheduled hours with an optimal start, set-back or off outside
    /// them, tuned on training days within the humidity limit.
    Setback,
    /// CEM model-predictive control on simulator clones with perfect knowledge.
    Oracle,
    /// The same planner knowing the occupants present now but only the schedule of those to
    /// come: model-predictive control with a perfect model and weather forecast.
    Mpc,
    /// A trained DDPG policy.
    Ddpg,
    /// A trained DQN policy.
    Dqn,
    /// A trained Q-learning table.
    Qlearning,
    /// A trained SARSA table.
    Sarsa,
}

/// Options of `setpoint evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// The controller.
    #[arg(long, value_enum)]
    pub agent: ControllerKind,
    /// Directory written by `setpoint train` (required for learned policies).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Test hours (whole days, taken in calendar order from the test days).
    #[arg(long, default_value_t = 5_000.0)]
    pub hours: f64,
    /// The problem (a policy's own problem.json is the default).
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// Set-point of the fixed rule, "T,RH".
    #[arg(long, default_value = "24,60")]
    pub fixed_setpoint: String,
    /// Horizon of the oracle and the mpc, slots (at least 6).
    #[arg(long, default_value_t = 6)]
    pub oracle_horizon: usize,
    /// Population per CEM iteration of the oracle and the mpc.
    #[arg(long, default_value_t = 64)]
    pub oracle_population: usize,
    /// CEM iterations per slot of the oracle and the mpc.
    #[arg(long, default_value_t = 16)]
    pub oracle_iterations: usize,
    /// Futures of drawn occupants each plan of `--agent mpc` is scored over.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub mpc_futures: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write one CSV row per slot to this file: the command, the room at the end of the
    /// slot, its sensation, energy and reward (columns in docs/agents.md).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// The building engine.
    #[command(flatten)]
    pub engine: EngineArgs,
}

impl EvaluateArgs {
    /// Runs `evaluate` with the comfort model named by `--comfort` (or the policy's).
    pub fn run(self) -> anyhow::Result<()> {
        let name = match self.record()? {
            Some(record) => record.comfort,
            None => self.problem.comfort.clone(),
        };
        let comfort = crate::comfort::by_name(&name)?;
        let metrics = self.run_with(comfort)?;
        if self.json {
            println!("{}", serde_json::to_string(&metrics)?);
        } else {
            println!("{}", serde_json::to_string_pretty(&metrics)?);
        }
        Ok(())
    }

    /// The name and the foresight of the planner `--agent` names (the oracle unless `mpc`).
    fn planner(&self) -> (&'static str, Foresight) {
        match self.agent {
            ControllerKind::Mpc => (
                "mpc",
                Foresight::Schedule {
                    futures: self.mpc_futures as usize,
                },
            ),
            _ => ("oracle", Foresight::Occupants),
        }
    }

    fn record(&self) -> anyhow::Result<Option<ProblemSpec>> {
        match &self.policy {
            Some(dir) => PolicyDir::new(dir).read_problem_if_present(),
            None => Ok(None),
        }
    }

    /// Evaluates with a given comfort model and returns the metrics.
    pub fn run_with(&self, comfort: Arc<dyn ComfortModel>) -> anyhow::Result<BuildingMetrics> {
        if !(self.hours >= 24.0 && self.hours.is_finite()) {
            bail!("--hours must be at least 24 (one test day), got {}", self.hours);
        }
        let learned = !matches!(
            self.agent,
            ControllerKind::Fixed
                | ControllerKind::BestFixed
                | ControllerKind::Setback
                | ControllerKind::Oracle
                | ControllerKind::Mpc
        );
        let mut agent: Option<Box<dyn Agent>> = None;
        if learned {
            let Some(dir) = &self.policy else {
                bail!(
                    "--agent {:?} needs --policy DIR, the output directory of `setpoint train`",
                    self.agent
                )
            };
            let loaded = PolicyDir::new(dir)
                .load_agent()
                .with_context(|| format!("while loading the policy in {}", dir.display()))?;
            let expected = format!("{:?}", self.agent).to_lowercase();
            if loaded.name() != expected {
                bail!(
                    "{} holds a {} policy, not {expected}",
                    dir.display(),
                    loaded.name()
                );
            }
            agent = Some(loaded);
        }
        let record = self.record()?;
        let config = self.problem.problem_config(record.as_ref().map(|r| &r.problem));
        // Independent judges: ISO 7730 PMV and the committed network, whatever Φ the policy
        // trained with.
        let judges: Vec<Arc<dyn ComfortModel>> = vec![
            Arc::new(crate::comfort::Pmv),
            Arc::new(crate::comfort::embedded_model()?),
        ];
        let mut trace = self.trace.as_deref().map(TraceFile::create).transpose()?;
        let mut on_slot = |o: &SlotOutcome| {
            if let Some(t) = trace.as_mut() {
                t.record(o);
            }
        };
        let metrics = if self.engine.is_energyplus() {
            let spec = self.problem.spec(config, record.as_ref())?;
            self.run_energyplus(&spec, comfort, agent, &judges, &mut on_slot)?
        } else {
            self.run_rc(config, record.as_ref(), comfort, agent, &judges, &mut on_slot)?
        };
        if let Some(t) = trace {
            let path = t.finish()?;
            tracing::info!(path = %path.display(), "wrote the per-slot trace");
        }
        Ok(metrics)
    }

    /// The controller on the test days of the RC model.
    fn run_rc(
        &self,
        config: crate::env::building::BuildingProblemConfig,
        record: Option<&ProblemSpec>,
        comfort: Arc<dyn ComfortModel>,
        mut agent: Option<Box<dyn Agent>>,
        judges: &[Arc<dyn ComfortModel>],
        mut on_slot: impl FnMut(&SlotOutcome),
    ) -> anyhow::Result<BuildingMetrics> {
        let mut problem = self.problem.spec(config, record)?.build(comfort)?;
        let episodes = ((self.hours / 24.0).floor() as usize).min(problem.test_episodes());
        if let Some(a) = &agent {
            tracing::debug!(agent = a.name(), episodes, "evaluating");
        }
        let metrics = match self.agent {
            ControllerKind::Fixed => {
                let (t, rh) = self.fixed_setpoint()?;
                let mut rule = FixedRule::new(vec![t, rh]);
                evaluate_building_traced(
                    &mut problem,
                    "fixed",
                    episodes,
                    judges,
                    |_, obs, _| rule.act(obs, false),
                    &mut on_slot,
                )
            }
            ControllerKind::BestFixed => {
                let found = best_fixed::search(&problem, &BestFixedConfig::default())
                    .context("while tuning the best constant set-points on the training days")?;
                let c = found.chosen;
                tracing::info!(
                    t_set_c = c.t_set_c,
                    rh_set_pct = c.rh_set_pct,
                    training_reward = c.mean_reward,
                    candidates = found.candidates.len(),
                    "best constant set-points on the training days"
                );
                let mut rule = FixedRule::new(vec![c.t_set_c as f32, c.rh_set_pct as f32]);
                evaluate_building_traced(
                    &mut problem,
                    "best-fixed",
                    episodes,
                    judges,
                    |_, obs, _| rule.act(obs, false),
                    &mut on_slot,
                )
            }
            ControllerKind::Setback => {
                let found = setback::search(&problem, &SetbackConfig::default())
                    .context("while tuning the set-back rule on the training days")?;
                let c = found.chosen;
                tracing::info!(
                    rule = ?c.rule,
                    training_reward = c.mean_reward,
                    candidates = found.candidates.len(),
                    "set-back rule tuned on the training days"
                );
                evaluate_commands_traced(
                    &mut problem,
                    "setback",
                    episodes,
                    judges,
                    |p, _| c.rule.command_for(p),
                    &mut on_slot,
                )
            }
            ControllerKind::Oracle | ControllerKind::Mpc => {
                let (name, foresight) = self.planner();
                let mut oracle = Oracle::new(OracleConfig {
                    horizon: self.oracle_horizon,
                    population: self.oracle_population,
                    iterations: self.oracle_iterations,
                    seed: self.problem.seed(),
                    foresight,
                    ..OracleConfig::default()
                });
                evaluate_commands_traced(
                    &mut problem,
                    name,
                    episodes,
                    judges,
                    |p, first| {
                        if first {
                            oracle.reset();
                        }
                        oracle.act(p).map(|a| p.setpoint(&a))
                    },
                    &mut on_slot,
                )
            }
            _ => {
                let agent = agent.as_mut().expect("loaded above");
                let name = agent.name();
                evaluate_building_traced(
                    &mut problem,
                    name,
                    episodes,
                    judges,
                    |_, obs, _| agent.act(obs, false),
                    &mut on_slot,
                )
            }
        };
        Ok(metrics)
    }
}

impl EvaluateArgs {
    /// The set-points of `--fixed-setpoint`.
    fn fixed_setpoint(&self) -> anyhow::Result<(f32, f32)> {
        self.fixed_setpoint
            .split_once(',')
            .and_then(|(a, b)| Some((a.trim().parse::<f32>().ok()?, b.trim().parse::<f32>().ok()?)))
            .context("--fixed-setpoint must look like 24,60")
    }

    /// `--engine energyplus`: the controller on the test days in one EnergyPlus run
    /// ([`crate::env::energyplus`]), scored as in the RC model. The tuned rules are tuned on the
    /// training days of the RC model on the same weather, as a rule designed on the fast model
    /// and deployed on the building would be.
    fn run_energyplus(
        &self,
        spec: &ProblemSpec,
        comfort: Arc<dyn ComfortModel>,
        mut agent: Option<Box<dyn Agent>>,
        judges: &[Arc<dyn ComfortModel>],
        mut on_slot: impl FnMut(&SlotOutcome),
    ) -> anyhow::Result<BuildingMetrics> {
        let EnergyPlusSetup {
            mut problem, scratch, ..
        } = self.engine.energyplus_problem(spec, comfort)?;
        let episodes = ((self.hours / 24.0).floor() as usize).min(problem.test_episodes());
        let started = std::time::Instant::now();
        let metrics = match self.agent {
            ControllerKind::Fixed => {
                let (t, rh) = self.fixed_setpoint()?;
                let mut rule = FixedRule::new(vec![t, rh]);
                evaluate_energyplus_traced(
                    &mut problem,
                    "fixed",
                    episodes,
                    judges,
                    |p, obs, _| p.command(&rule.act(obs, false)),
                    &mut on_slot,
                )
            }
            ControllerKind::BestFixed => {
                let found = best_fixed::search(problem.definition(), &BestFixedConfig::default())
                    .context("while tuning the best constant set-points on the RC model's training days")?;
                let c = found.chosen;
                tracing::info!(
                    t_set_c = c.t_set_c,
                    rh_set_pct = c.rh_set_pct,
                    "best constant set-points on the RC model's training days"
                );
                let mut rule = FixedRule::new(vec![c.t_set_c as f32, c.rh_set_pct as f32]);
                evaluate_energyplus_traced(
                    &mut problem,
                    "best-fixed",
                    episodes,
                    judges,
                    |p, obs, _| p.command(&rule.act(obs, false)),
                    &mut on_slot,
                )
            }
            ControllerKind::Setback => {
                let found = setback::search(problem.definition(), &SetbackConfig::default())
                    .context("while tuning the set-back rule on the RC model's training days")?;
                let rule = found.chosen.rule;
                tracing::info!(?rule, "set-back rule tuned on the RC model's training days");
                evaluate_energyplus_traced(
                    &mut problem,
                    "setback",
                    episodes,
                    judges,
                    |p, _, _| {
                        let slot_idx = p.current().map_or(0, |o| o.slot_idx);
                        rule.command(p.definition().simulator(), slot_idx)
                    },
                    &mut on_slot,
                )
            }
            ControllerKind::Oracle | ControllerKind::Mpc => bail!(
                "--agent {} plans on clones of the RC model, and an EnergyPlus run cannot be cloned: \
                 evaluate it with --engine rc",
                self.planner().0
            ),
            _ => {
                let agent = agent.as_mut().expect("loaded for a learned controller");
                let name = agent.name();
                evaluate_energyplus_traced(
                    &mut problem,
                    name,
                    episodes,
                    judges,
                    |p, obs, _| p.command(&agent.act(obs, false)),
                    &mut on_slot,
                )
            }
        }
        .with_context(|| {
            format!(
                "while evaluating in EnergyPlus ({})",
                problem.engine().err_file().display()
            )
        })?;
        tracing::info!(
            episodes,
            runs = problem.runs(),
            slots_simulated = problem.slots_simulated(),
            seconds = started.elapsed().as_secs_f64(),
            "evaluated in EnergyPlus"
        );
        drop(problem);
        drop(scratch);
        Ok(metrics)
    }
}
