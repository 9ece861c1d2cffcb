//! The building decision problem with EnergyPlus as the physics: [`EnergyPlusProblem`] steps an
//! [`EnergyPlusEngine`] and is everything else the RC [`BuildingProblem`] is.
//!
//! The problem's definition is an RC [`BuildingProblem`] on the same weather file: its reward
//! and comfort scoring ([`BuildingProblem::score`]), its observation vector (the perfect forecast
//! read from the same weather), its observation and action bounds and its action-to-set-point
//! mapping are used as they are, so a slot is scored in both engines by the same code. Only the
//! zone's state comes from EnergyPlus.
//!
//! EnergyPlus cannot go back in time, and each reset of the engine starts a fresh run (input
//! processing and warm-up) that fast-forwards to the slot asked for at 24 °C / 60 %
//! ([`BETWEEN_EPISODES`]). Episodes are therefore taken in calendar order within one run, and the
//! slots between two episodes are stepped at those same set-points: an episode that follows a
//! day between episodes starts, as after a reset to it, from a zone held at 24 °C / 60 % the day
//! before, with only what its mass still holds of the controlled days before that (the
//! integration test bounds the difference in a day's electricity at 2 %). A day that directly
//! follows an episode day (with the default layout, test day 4 of each five-day block after test
//! day 3) starts from the state the controller left, as a real building would. The RC problem
//! starts its episodes the same way with [`EpisodeStart::HeldDayBefore`](super::problem::EpisodeStart::HeldDayBefore),
//! and from its default initial state otherwise. A split's days are taken in
//! calendar order and, once past the year's last one, a fresh run starts at the first again: the
//! training split is swept in order instead of drawn at random, and neither split's days are
//! stepped by the controller of the other.

use std::sync::Arc;

use super::building::{BuildingProblem, SlotOutcome, Split};
use super::metrics::{BuildingMetrics, MetricsAccumulator};
use super::problem::BETWEEN_EPISODES;
use super::{Bounds, Environment, Step};
use crate::comfort::ComfortModel;
use crate::sim::energyplus::{EnergyPlusEngine, EnergyPlusError};
use crate::sim::env::{SetPoint, SLOTS_PER_DAY};
use crate::sim::Observation;

/// The building decision problem on a zone of an EnergyPlus model.
pub struct EnergyPlusProblem {
    definition: BuildingProblem,
    engine: EnergyPlusEngine,
    train_days: Vec<u64>,
    test_days: Vec<u64>,
    split: Split,
    next_train: usize,
    next_test: usize,
    current: Option<Observation>,
    slots_in_episode: usize,
    last: Option<SlotOutcome>,
    error: Option<EnergyPlusError>,
    runs: usize,
    slots_simulated: u64,
}

impl std::fmt::Debug for EnergyPlusProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnergyPlusProblem")
            .field("engine", &self.engine)
            .field("config", self.definition.config())
            .finish_non_exhaustive()
    }
}

impl EnergyPlusProblem {
    /// The problem `definition` (an RC problem on the weather file EnergyPlus runs with) with the
    /// zone's physics from `engine`. Nothing runs until the first reset.
    pub fn new(definition: BuildingProblem, engine: EnergyPlusEngine) -> Self {
        let layout = &definition.config().layout;
        Self {
            train_days: layout.train_days(),
            test_days: layout.test_days(),
            definition,
            engine,
            split: Split::Train,
            next_train: 0,
            next_test: 0,
            current: None,
            slots_in_episode: 0,
            last: None,
            error: None,
            runs: 0,
            slots_simulated: 0,
        }
    }

    /// The RC problem that defines the scoring, the observation and the action mapping.
    pub fn definition(&self) -> &BuildingProblem {
        &self.definition
    }

    /// The EnergyPlus engine.
    pub fn engine(&self) -> &EnergyPlusEngine {
        &self.engine
    }

    /// Switches between training and test days (restarting at the first test day).
    pub fn set_split(&mut self, split: Split) {
        self.split = split;
        self.next_test = 0;
    }

    /// Test episodes available.
    pub fn test_episodes(&self) -> usize {
        self.test_days.len()
    }

    /// The zone at the start of the slot about to be simulated; `None` before the first reset.
    pub fn current(&self) -> Option<&Observation> {
        self.current.as_ref()
    }

    /// What the last step did.
    pub fn last_outcome(&self) -> Option<&SlotOutcome> {
        self.last.as_ref()
    }

    /// EnergyPlus runs started so far.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// Slots EnergyPlus simulated so far, between and inside episodes (not counting the
    /// fast-forwards of its resets).
    pub fn slots_simulated(&self) -> u64 {
        self.slots_simulated
    }

    /// The error that stopped the problem, if one did. [`Environment`]'s methods cannot fail:
    /// after an error they end every episode at once, and callers take the error from here.
    pub fn take_error(&mut self) -> Option<EnergyPlusError> {
        self.error.take()
    }

    /// Whether an error stopped the problem.
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// The command of an action vector, as the RC problem maps it ([`BuildingProblem::command`]:
    /// the HVAC off where the problem has an off action and the action's switch says so).
    pub fn command(&self, action: &[f32]) -> Option<SetPoint> {
        self.definition.command(action)
    }

    /// Starts an episode at a day of the year: steps the days in between at
    /// [`BETWEEN_EPISODES`], or starts a fresh EnergyPlus run when the day is behind the run.
    pub fn reset_to_day(&mut self, day: u64) -> Result<Vec<f32>, EnergyPlusError> {
        let slot_idx = day * SLOTS_PER_DAY;
        self.slots_in_episode = 0;
        self.last = None;
        let mut obs = match self.engine.observe() {
            Some(obs) if obs.slot_idx <= slot_idx && self.current.is_some() => obs,
            _ => {
                self.current = None;
                self.runs += 1;
                tracing::debug!(day, run = self.runs, "starting an EnergyPlus run");
                self.engine.reset(slot_idx)?
            }
        };
        while obs.slot_idx < slot_idx {
            obs = self.engine.step(Some(BETWEEN_EPISODES))?.next;
            self.slots_simulated += 1;
        }
        self.current = Some(obs);
        Ok(self.definition.features(&obs))
    }

    /// Plays one day from its start with a controller of the observation vector and returns its
    /// return; `None` after an error, which is kept for [`EnergyPlusProblem::take_error`]. The
    /// split's own next day is not moved.
    pub fn play_day(&mut self, day: u64, mut controller: impl FnMut(&[f32]) -> Vec<f32>) -> Option<f64> {
        if self.error.is_some() {
            return None;
        }
        let mut observation = match self.reset_to_day(day) {
            Ok(observation) => observation,
            Err(e) => {
                self.error = Some(e);
                return None;
            }
        };
        let mut total = 0.0;
        loop {
            let step = Environment::step(self, &controller(&observation));
            total += f64::from(step.reward);
            if step.done() {
                break;
            }
            observation = step.observation;
        }
        (!self.failed()).then_some(total)
    }

    /// Simulates one slot with `command` (a set-point, or `None` for the HVAC off) and scores
    /// it as [`BuildingProblem::step_command`] does.
    pub fn step_command(&mut self, command: Option<SetPoint>) -> Step {
        let Some(start) = self.current.filter(|_| self.error.is_none()) else {
            return self.stopped();
        };
        let report = match self.engine.step(command) {
            Ok(report) => report,
            Err(e) => {
                self.error = Some(e);
                return self.stopped();
            }
        };
        self.slots_simulated += 1;
        let outcome = self.definition.score(start.occupants, &report);
        self.current = Some(report.next);
        self.slots_in_episode += 1;
        self.last = Some(outcome);
        Step {
            observation: self.definition.features(&report.next),
            reward: outcome.reward as f32,
            terminal: false,
            truncated: self.slots_in_episode >= self.definition.config().episode_slots,
        }
    }

    /// The step after an error: the episode ends at once.
    fn stopped(&mut self) -> Step {
        self.last = None;
        Step {
            observation: vec![0.0; self.definition.observation_bounds().dim()],
            reward: 0.0,
            terminal: true,
            truncated: false,
        }
    }
}

impl Environment for EnergyPlusProblem {
    fn observation_bounds(&self) -> Bounds {
        self.definition.observation_bounds()
    }

    fn action_bounds(&self) -> Bounds {
        self.definition.action_bounds()
    }

    fn reset(&mut self) -> Vec<f32> {
        if self.error.is_none() {
            let day = match self.split {
                Split::Train => {
                    let day = self.train_days[self.next_train % self.train_days.len()];
                    self.next_train += 1;
                    day
                }
                Split::Test => {
                    let day = self.test_days[self.next_test % self.test_days.len()];
                    self.next_test += 1;
                    day
                }
            };
            match self.reset_to_day(day) {
                Ok(features) => return features,
                Err(e) => self.error = Some(e),
            }
        }
        self.current = None;
        vec![0.0; self.definition.observation_bounds().dim()]
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let command = self.command(action);
        self.step_command(command)
    }
}

/// Runs `episodes` test days in calendar order in one EnergyPlus run with a controller that
/// maps the problem and its observation vector to a command, and summarizes them with the RC
/// evaluation's metrics, under each of `judges` as well.
pub fn evaluate_energyplus(
    problem: &mut EnergyPlusProblem,
    agent_name: &str,
    episodes: usize,
    judges: &[Arc<dyn ComfortModel>],
    controller: impl FnMut(&EnergyPlusProblem, &[f32], bool) -> Option<SetPoint>,
) -> Result<BuildingMetrics, EnergyPlusError> {
    evaluate_energyplus_traced(problem, agent_name, episodes, judges, controller, |_| {})
}

/// [`evaluate_energyplus`], also handing every slot's outcome to `on_slot` in order.
pub fn evaluate_energyplus_traced(
    problem: &mut EnergyPlusProblem,
    agent_name: &str,
    episodes: usize,
    judges: &[Arc<dyn ComfortModel>],
    mut controller: impl FnMut(&EnergyPlusProblem, &[f32], bool) -> Option<SetPoint>,
    mut on_slot: impl FnMut(&SlotOutcome),
) -> Result<BuildingMetrics, EnergyPlusError> {
    let mut acc = MetricsAccumulator::judged_by(judges);
    problem.set_split(Split::Test);
    for _ in 0..episodes {
        let mut observation = problem.reset();
        let mut first = true;
        loop {
            if let Some(e) = problem.take_error() {
                problem.set_split(Split::Train);
                return Err(e);
            }
            let command = controller(&*problem, &observation, first);
            first = false;
            let step = problem.step_command(command);
            if let Some(outcome) = problem.last_outcome() {
                acc.add(&problem.definition, outcome);
                on_slot(outcome);
            }
            let done = step.done();
            observation = step.observation;
            if done {
                break;
            }
        }
        if let Some(e) = problem.take_error() {
            problem.set_split(Split::Train);
            return Err(e);
        }
        acc.end_episode();
    }
    problem.set_split(Split::Train);
    let floor_area_m2 = match problem.engine.floor_area_m2() {
        a if a > 0.0 => a,
        _ => problem.definition.simulator().floor_area_m2(),
    };
    Ok(acc.finish(agent_name, floor_area_m2))
}
