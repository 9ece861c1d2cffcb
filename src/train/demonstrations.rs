//! Demonstrations: the mpc's days on the training days of a problem, recorded as transitions a
//! learner starts from (DDPG from demonstrations, [`crate::agent::ddpg::DemonstrationConfig`]).
//!
//! The demonstrator is the planner a building could run ([`Foresight::Schedule`]: a perfect
//! model and weather forecast, the occupants present now and only the schedule of those to
//! come), warm-started each day from the set-back rule tuned on the same training days, as the
//! baselines experiment's mpc is. It acts on training days only, so a policy taught by it has
//! seen nothing of the test days. Each transition is what the learner would have observed had it
//! taken the planner's commands: its own observation vector, the planner's command as an action
//! of the learner's action space (the HVAC switch on, or off with the set-points at their upper
//! bounds), the reward and the next observation.

use crate::agent::oracle::{Command, Foresight, Oracle, OracleConfig};
use crate::agent::setback::{self, SetbackConfig, SetbackRule};
use crate::agent::{Agent, AgentError, Transition};
use crate::env::building::BuildingProblem;
use crate::env::Environment;

/// Futures each plan of the demonstrating mpc is scored over, unless told otherwise: fewer than
/// the baselines experiment's mpc row (8), since it plans every training day of every seed.
pub const FUTURES: usize = 2;

/// Slots' worth of updates on the demonstrations alone before the first training slot (a learner
/// with three updates a slot makes three times as many), unless told otherwise.
pub const PRETRAIN_SLOTS: usize = 5_000;

/// One recorded transition, in the problem's physical units.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// The learner's observation before the command.
    pub observation: Vec<f32>,
    /// The command as an action of the learner's action space.
    pub action: Vec<f32>,
    /// The slot's reward.
    pub reward: f32,
    /// The learner's observation after it.
    pub next_observation: Vec<f32>,
    /// Whether the slot ended its day.
    pub episode_end: bool,
}

/// What can stop a recording.
#[derive(Debug, thiserror::Error)]
pub enum DemonstrationError {
    /// The problem's actions cannot express what the planner does.
    #[error(
        "demonstrations need a problem whose actions have the HVAC switch (`--hvac-off-action`, on \
         with `--comfort-slots occupied`): the planner turns the HVAC off"
    )]
    NoOffAction,
    /// The set-back rule the planner starts from could not be tuned.
    #[error("while tuning the set-back rule the demonstrations start from: {0}")]
    Setback(String),
    /// The learner refused them.
    #[error(transparent)]
    Agent(#[from] AgentError),
}

/// The demonstrator's settings: the planner of [`Foresight::Schedule`] with `futures` futures.
pub fn demonstrator(planner: &OracleConfig, futures: usize) -> OracleConfig {
    OracleConfig {
        foresight: Foresight::Schedule {
            futures: futures.max(1),
        },
        ..planner.clone()
    }
}

/// Records the planner `config` on `days` (training days of `problem`), warm-started each day from
/// the set-back rule tuned on the problem's training days; `on_day` is told after each day.
pub fn record(
    problem: &BuildingProblem,
    config: &OracleConfig,
    days: &[u64],
    mut on_day: impl FnMut(),
) -> Result<Vec<Demonstration>, DemonstrationError> {
    if !problem.config().hvac_off_action {
        return Err(DemonstrationError::NoOffAction);
    }
    let rule = setback::search(problem, &SetbackConfig::default())
        .map_err(|e| DemonstrationError::Setback(e.to_string()))?
        .chosen
        .rule;
    let mut planner = Oracle::new(config.clone());
    let mut out = Vec::with_capacity(days.len() * problem.config().episode_slots);
    for &day in days {
        let warm = rule_day(problem, &rule, day);
        let mut p = problem.clone();
        let mut observation = p.reset_to_day(day);
        planner.start_day(&p, std::slice::from_ref(&warm));
        loop {
            let command = planner.act(&p);
            let action = action_of(&p, command);
            let step = p.step_command(command.map(|a| p.setpoint(&a)));
            let episode_end = step.done();
            out.push(Demonstration {
                observation: std::mem::take(&mut observation),
                action,
                reward: step.reward,
                next_observation: step.observation.clone(),
                episode_end,
            });
            observation = step.observation;
            if episode_end {
                break;
            }
        }
        on_day();
    }
    Ok(out)
}

/// Hands `demonstrations` to `agent` and makes the updates of `pretrain_slots` slots on them
/// before it acts; `Err` when the agent does not learn from demonstrations or their shape is not
/// its own.
pub fn teach(
    agent: &mut dyn Agent,
    demonstrations: &[Demonstration],
    pretrain_slots: usize,
) -> Result<(), AgentError> {
    for d in demonstrations {
        agent.observe_demonstration(Transition {
            observation: &d.observation,
            action: &d.action,
            reward: d.reward,
            next_observation: &d.next_observation,
            terminal: false,
            episode_end: d.episode_end,
        })?;
    }
    // `train` makes the learner's updates of one slot.
    for _ in 0..pretrain_slots {
        agent.train();
    }
    Ok(())
}

/// Records the demonstrator of `planner` with `futures` futures on `problem`'s training days
/// (`on_day` is told after each) and teaches them to `agent` with `pretrain_slots` slots of
/// updates; the number of transitions taught.
pub fn teach_from_mpc(
    problem: &BuildingProblem,
    planner: &OracleConfig,
    futures: usize,
    pretrain_slots: usize,
    agent: &mut dyn Agent,
    on_day: impl FnMut(),
) -> Result<usize, DemonstrationError> {
    let config = demonstrator(planner, futures);
    let days = problem.config().layout.train_days();
    let recorded = record(problem, &config, &days, on_day)?;
    teach(agent, &recorded, pretrain_slots)?;
    Ok(recorded.len())
}

/// What fine-tuning a trained policy does with the demonstrations it was taught from
/// (`setpoint train --init-from … --tune-demonstrations`, the transfer experiment).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum InTuning {
    /// Drops them: the mini-batches hold the new engine's transitions alone and the
    /// behaviour-cloning term ends, so the policy answers to the new engine only.
    #[default]
    Drop,
    /// Keeps them a share of every mini-batch, with the behaviour-cloning term, as in the
    /// training they came from: the policy stays nearer the demonstrator's commands on the old
    /// model (more saving kept in EnergyPlus, more occupied slots beyond D; docs/simulator.md).
    Keep,
}

/// Readies a trained `agent` for fine-tuning: its replay buffer emptied (the critic learns the
/// new engine's transitions, and updates wait until a first mini-batch of them), and its
/// demonstrations dropped or kept as `demonstrations` says.
pub fn ready_for_tuning(agent: &mut dyn Agent, demonstrations: InTuning) {
    agent.forget_transitions();
    if demonstrations == InTuning::Drop {
        agent.forget_demonstrations();
    }
}

/// The commands of the set-back rule on `day`, the planner's warm start.
fn rule_day(problem: &BuildingProblem, rule: &SetbackRule, day: u64) -> Vec<Command> {
    let mut p = problem.clone();
    p.reset_to_day(day);
    let mut commands = Vec::with_capacity(problem.config().episode_slots);
    loop {
        let setpoint = rule.command_for(&p);
        commands.push(setpoint.map(|sp| [sp.t_set_c as f32, sp.rh_set_pct as f32]));
        if p.step_command(setpoint).done() {
            return commands;
        }
    }
}

/// A command as an action of the problem's action space: the set-points with the HVAC switch on,
/// or the switch off with the set-points at their upper bounds (the least conditioning, as the
/// planner counts an off slot).
fn action_of(problem: &BuildingProblem, command: Command) -> Vec<f32> {
    let bounds = problem.action_bounds();
    match command {
        Some([t, rh]) => vec![t, rh, bounds.high[2]],
        None => vec![bounds.high[0], bounds.high[1], bounds.low[2]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::building::{test_problem, BuildingProblemConfig};
    use crate::env::observation::action_command;

    fn problem() -> BuildingProblem {
        test_problem(BuildingProblemConfig::realistic())
    }

    fn small() -> OracleConfig {
        demonstrator(
            &OracleConfig {
                population: 8,
                iterations: 1,
                grid_levels: 3,
                ..OracleConfig::default()
            },
            2,
        )
    }

    /// Replaying the recorded actions through the learner's own action mapping reproduces the
    /// recorded rewards and observations: a demonstration is what the learner would have seen.
    #[test]
    fn a_recorded_day_replays_as_the_learner_would_act_it() {
        let problem = problem();
        let day = problem.config().layout.train_days()[3];
        let mut days = 0;
        let recorded = record(&problem, &small(), &[day], || days += 1).unwrap();
        assert_eq!(days, 1);
        assert_eq!(recorded.len(), problem.config().episode_slots);
        assert!(recorded.last().unwrap().episode_end && !recorded[0].episode_end);
        let offs = recorded.iter().filter(|d| d.action[2] < 0.0).count();
        assert!(
            offs > 0 && offs < recorded.len(),
            "the night off and the day on: {offs}"
        );
        let mut p = problem.clone();
        let mut observation = p.reset_to_day(day);
        for d in &recorded {
            assert_eq!(observation, d.observation);
            let c = p.config();
            let command = action_command(c.t_set_bounds_c, c.rh_set_bounds_pct, true, &d.action);
            assert_eq!(command.is_none(), d.action[2] < 0.0);
            let step = p.step(&d.action);
            assert_eq!(step.reward, d.reward);
            observation = step.observation;
            assert_eq!(observation, d.next_observation);
        }
    }

    #[test]
    fn a_problem_without_the_off_action_is_refused_and_a_rule_cannot_be_taught() {
        let paper = test_problem(BuildingProblemConfig::default());
        let error = record(&paper, &small(), &[10], || {}).unwrap_err();
        assert!(error.to_string().contains("--hvac-off-action"), "{error}");
        let problem = problem();
        let day = problem.config().layout.train_days()[0];
        let recorded = record(&problem, &small(), &[day], || {}).unwrap();
        let mut rule = crate::agent::fixed::FixedRule::building_default();
        let error = teach(&mut rule, &recorded, 0).unwrap_err();
        assert!(
            error.to_string().contains("does not learn from demonstrations"),
            "{error}"
        );
    }
}
