//! The training loop of the building problem: episodes of act, step, observe, train, with the
//! timings of each part, a moving average of the returns, policy selection on validation days,
//! and (when given a [`PolicyDir`]) the problem, the training curve, the selection record and the
//! checkpoint written as it goes. Resumable: a loaded agent continues from its episode count.
//! The problem is the RC [`BuildingProblem`] or the same problem in EnergyPlus
//! ([`EnergyPlusProblem`], fine-tuning a policy there), behind [`TrainingProblem`].

use std::collections::VecDeque;

use super::curve::CurveWriter;
use super::curve::{EpisodeRecord, MOVING_AVERAGE_EPISODES};
use super::evaluation::{against_fixed, EVALUATION_DAYS};
use super::policy_dir::PolicyDir;
use super::problem::ProblemSpec;
use crate::agent::selection::{replay_return, PolicySelector, SelectionConfig, SelectionPoint};
use crate::agent::{timed_step, Agent, LoopTimings};
use crate::env::building::{BuildingProblem, DayLayout, SlotOutcome};
use crate::env::energyplus::EnergyPlusProblem;
use crate::env::Environment;

/// A building problem the trainer steps: an [`Environment`] that says what its last slot did.
pub trait TrainingProblem: Environment {
    /// What the last step did (`None` before the first step of an episode, and after a step
    /// that failed).
    fn last_outcome(&self) -> Option<&SlotOutcome>;

    /// Slots per episode.
    fn episode_slots(&self) -> usize;

    /// The split of the weather year into training and test days.
    fn layout(&self) -> &DayLayout;

    /// The problem as an RC problem that can be cloned and replayed (for `evaluation.json`);
    /// `None` in EnergyPlus, whose run cannot be cloned.
    fn rc_problem(&self) -> Option<&BuildingProblem>;

    /// Plays `days` (training days) with `agent`'s greedy policy, for policy selection, and
    /// returns the mean return per day; after a failure, −∞ (the failure kept for
    /// [`TrainingProblem::take_failure`]).
    fn play_days(&mut self, agent: &mut dyn Agent, days: &[u64]) -> f64;

    /// Why the problem stopped, taken once; the RC model never fails.
    fn take_failure(&mut self) -> Option<anyhow::Error> {
        None
    }
}

impl TrainingProblem for BuildingProblem {
    fn last_outcome(&self) -> Option<&SlotOutcome> {
        BuildingProblem::last_outcome(self)
    }

    fn episode_slots(&self) -> usize {
        self.config().episode_slots
    }

    fn layout(&self) -> &DayLayout {
        &self.config().layout
    }

    fn rc_problem(&self) -> Option<&BuildingProblem> {
        Some(self)
    }

    fn play_days(&mut self, agent: &mut dyn Agent, days: &[u64]) -> f64 {
        replay_return(self, agent, days)
    }
}

impl TrainingProblem for EnergyPlusProblem {
    fn last_outcome(&self) -> Option<&SlotOutcome> {
        EnergyPlusProblem::last_outcome(self)
    }

    fn episode_slots(&self) -> usize {
        self.definition().config().episode_slots
    }

    fn layout(&self) -> &DayLayout {
        &self.definition().config().layout
    }

    fn rc_problem(&self) -> Option<&BuildingProblem> {
        None
    }

    /// The days in calendar order, in the training run's own engine (a reset behind the run
    /// starts a fresh one); the next training episode then resumes from its own day.
    fn play_days(&mut self, agent: &mut dyn Agent, days: &[u64]) -> f64 {
        let mut sorted = days.to_vec();
        sorted.sort_unstable();
        let mut total = 0.0;
        for day in sorted {
            match self.play_day(day, |observation| agent.act(observation, false)) {
                Some(day_return) => total += day_return,
                None => return f64::NEG_INFINITY,
            }
        }
        total / days.len() as f64
    }

    fn take_failure(&mut self) -> Option<anyhow::Error> {
        self.take_error().map(anyhow::Error::from)
    }
}

/// Where the trainer writes, when it writes.
struct Output {
    dir: PolicyDir,
    curve: CurveWriter,
}

/// A training run of one agent on one problem, for a budget of slots.
pub struct Trainer<P: TrainingProblem = BuildingProblem> {
    problem: P,
    agent: Box<dyn Agent>,
    selector: Option<PolicySelector>,
    total_slots: u64,
    start_slots: u64,
    slots_done: u64,
    recent: VecDeque<f64>,
    timings: LoopTimings,
    output: Option<Output>,
}

/// What a finished run leaves: the agent (its greedy policy the selected one) and the selector.
pub struct Trained {
    /// The trained agent.
    pub agent: Box<dyn Agent>,
    /// The policy selector, when selection was on.
    pub selector: Option<PolicySelector>,
    /// The selected check, when one was taken.
    pub chosen: Option<SelectionPoint>,
}

impl<P: TrainingProblem> Trainer<P> {
    /// Trains `agent` on `problem` up to `total_slots` slots. A resumed agent (one that has
    /// completed episodes) continues from the slots those episodes took. With `selection` on, the
    /// greedy policy is scored on validation days after episodes ([`TrainingProblem::play_days`])
    /// and the best one is deployed.
    pub fn new(problem: P, agent: Box<dyn Agent>, total_slots: u64, selection: SelectionConfig) -> Self {
        let start_slots = (agent.episodes_done() * problem.episode_slots()) as u64;
        let selector = selection
            .is_on()
            .then(|| PolicySelector::new(selection, problem.layout()));
        Self {
            problem,
            agent,
            selector,
            total_slots,
            start_slots,
            slots_done: start_slots,
            recent: VecDeque::with_capacity(MOVING_AVERAGE_EPISODES + 1),
            timings: LoopTimings::default(),
            output: None,
        }
    }

    /// Writes the run into a policy directory: `spec` as its problem now, the training curve
    /// episode by episode (appended to when resuming), the selection and the checkpoint at the end.
    pub fn writing_to(mut self, dir: PolicyDir, spec: &ProblemSpec) -> anyhow::Result<Self> {
        dir.create()?;
        dir.write_problem(spec)?;
        let curve = dir.curve_writer(self.start_slots > 0)?;
        self.output = Some(Output { dir, curve });
        Ok(self)
    }

    /// Whether the budget is spent.
    pub fn is_done(&self) -> bool {
        self.slots_done >= self.total_slots
    }

    /// Slots trained, counting the resumed run's.
    pub fn slots_done(&self) -> u64 {
        self.slots_done
    }

    /// Slots the run started from (non-zero when resuming).
    pub fn start_slots(&self) -> u64 {
        self.start_slots
    }

    /// The slot budget.
    pub fn total_slots(&self) -> u64 {
        self.total_slots
    }

    /// Where the loop's time went so far.
    pub fn timings(&self) -> &LoopTimings {
        &self.timings
    }

    /// The agent being trained.
    pub fn agent(&self) -> &dyn Agent {
        self.agent.as_ref()
    }

    /// Trains one episode (cut short where the budget ends); `None` once the budget is spent.
    pub fn train_episode(&mut self) -> anyhow::Result<Option<EpisodeRecord>> {
        if self.is_done() {
            return Ok(None);
        }
        let exploration = self.agent.exploration();
        let mut observation = self.problem.reset();
        if let Some(failure) = self.problem.take_failure() {
            return Err(failure.context("while starting a training episode"));
        }
        let (mut ret, mut kwh, mut abs_m, mut n) = (0.0, 0.0, 0.0, 0usize);
        loop {
            let budget_ends = self.slots_done + 1 >= self.total_slots;
            let (step, episode_end) = timed_step(
                &mut self.problem,
                self.agent.as_mut(),
                &observation,
                true,
                budget_ends,
                &mut self.timings,
            );
            let Some(outcome) = self.problem.last_outcome().copied() else {
                let failure = self.problem.take_failure();
                return Err(failure.unwrap_or_else(|| anyhow::anyhow!("a training step left no outcome")));
            };
            self.slots_done += 1;
            ret += f64::from(step.reward);
            kwh += outcome.report.hvac_kwh;
            abs_m += outcome.sensation.abs();
            n += 1;
            observation = step.observation;
            if episode_end {
                break;
            }
        }
        self.agent.end_episode();
        if let Some(selector) = self.selector.as_mut() {
            let problem = &mut self.problem;
            selector.after_episode(self.agent.as_mut(), &mut |agent, days| {
                problem.play_days(agent, days)
            });
            if let Some(failure) = self.problem.take_failure() {
                return Err(failure.context("while scoring the policy on validation days"));
            }
        }
        self.recent.push_back(ret);
        if self.recent.len() > MOVING_AVERAGE_EPISODES {
            self.recent.pop_front();
        }
        let record = EpisodeRecord {
            episode: self.agent.episodes_done(),
            slots: self.slots_done,
            episode_return: ret,
            moving_avg_return: self.recent.iter().sum::<f64>() / self.recent.len() as f64,
            exploration,
            hvac_kwh: kwh,
            mean_abs_comfort: abs_m / n.max(1) as f64,
        };
        if let Some(output) = self.output.as_mut() {
            output.curve.append(&record)?;
        }
        Ok(Some(record))
    }

    /// Trains until the budget is spent, reporting every episode.
    pub fn run(&mut self, mut on_episode: impl FnMut(&EpisodeRecord)) -> anyhow::Result<()> {
        while let Some(record) = self.train_episode()? {
            on_episode(&record);
        }
        Ok(())
    }

    /// Ends the run: deploys the selected policy, and writes the selection record and the
    /// checkpoint where the run writes.
    pub fn finish(mut self) -> anyhow::Result<Trained> {
        let problem = &mut self.problem;
        let chosen = self.selector.as_mut().and_then(|s| {
            s.finish(self.agent.as_mut(), &mut |agent, days| {
                problem.play_days(agent, days)
            })
        });
        if let Some(failure) = self.problem.take_failure() {
            return Err(failure.context("while scoring the final policy on validation days"));
        }
        if let Some(output) = &self.output {
            if let Some(selector) = &self.selector {
                output.dir.write_selection(selector)?;
            }
            output.dir.save_agent(self.agent.as_ref())?;
        }
        Ok(Trained {
            agent: self.agent,
            selector: self.selector,
            chosen,
        })
    }

    /// [`Trainer::finish`], then the deployed policy against the fixed rule on the first
    /// [`EVALUATION_DAYS`] test days, written as `evaluation.json` where the run writes: the end
    /// of `setpoint train` and of the service's training jobs. Only where the problem can be
    /// replayed (the RC model); a policy fine-tuned in EnergyPlus gets no `evaluation.json`.
    pub fn finish_evaluated(self) -> anyhow::Result<Trained> {
        let problem = self.problem.rc_problem().cloned();
        let dir = self.output.as_ref().map(|o| o.dir.clone());
        let mut trained = self.finish()?;
        if let (Some(dir), Some(mut problem)) = (dir, problem) {
            let evaluation = against_fixed(&mut problem, trained.agent.as_mut(), EVALUATION_DAYS);
            dir.write_evaluation(&evaluation)?;
        }
        Ok(trained)
    }

    /// Stops the run early: the agent keeps its last policy (no selection, so that training can
    /// resume from where it stopped) and its checkpoint is written where the run writes.
    pub fn stop(self) -> anyhow::Result<Box<dyn Agent>> {
        if let Some(output) = &self.output {
            output.dir.save_agent(self.agent.as_ref())?;
        }
        Ok(self.agent)
    }
}

impl<P: TrainingProblem> std::fmt::Debug for Trainer<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("agent", &self.agent.name())
            .field("slots_done", &self.slots_done)
            .field("total_slots", &self.total_slots)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::grid::ActionGrid;
    use crate::agent::tabular::{Tabular, TabularConfig, TabularRule};
    use crate::env::building::{test_problem, BuildingProblemConfig};

    fn problem() -> BuildingProblem {
        test_problem(BuildingProblemConfig::default())
    }

    fn tabular(problem: &BuildingProblem, config: TabularConfig) -> Box<dyn Agent> {
        Box::new(Tabular::new(config, problem.observation_bounds(), ActionGrid::paper()).unwrap())
    }

    #[test]
    fn the_deployed_policy_is_the_best_checked_one() {
        let problem = problem();
        let selection = SelectionConfig {
            every_episodes: 1,
            from_episode: 1,
            days: 3,
        };
        let config = TabularConfig {
            epsilon_decay_episodes: 6,
            ..TabularConfig::building(TabularRule::QLearning)
        };
        let agent = tabular(&problem, config);
        let slots = (8 * problem.config().episode_slots) as u64;
        let replay = problem.clone();
        let mut trainer = Trainer::new(problem, agent, slots, selection);
        let mut episodes = 0;
        trainer.run(|_| episodes += 1).unwrap();
        assert_eq!(episodes, 8);
        let Trained {
            mut agent,
            selector,
            chosen,
        } = trainer.finish().unwrap();
        let selector = selector.unwrap();
        let chosen = chosen.unwrap();
        let checks = selector.checks();
        assert_eq!(checks.len(), 8);
        let best = checks
            .iter()
            .map(|p| p.mean_return)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(chosen.mean_return, best);
        // The checks differ, so going back to the best is not a no-op here.
        assert!(checks.iter().any(|p| p.mean_return < best));
        // Scored again on the same days, the agent's greedy policy now earns the chosen score.
        assert_eq!(
            replay_return(&replay, agent.as_mut(), selector.days()),
            chosen.mean_return
        );
    }

    #[test]
    fn selection_off_checks_nothing_and_the_budget_ends_mid_episode() {
        let problem = problem();
        let agent = tabular(&problem, TabularConfig::building(TabularRule::Sarsa));
        let slots = problem.config().episode_slots as u64 + 10;
        let mut trainer = Trainer::new(problem, agent, slots, SelectionConfig::default());
        let mut records = Vec::new();
        trainer.run(|r| records.push(*r)).unwrap();
        assert_eq!(records.iter().map(|r| r.slots).collect::<Vec<_>>(), [48, 58]);
        assert_eq!(trainer.timings().steps, 58);
        let moving = (records[0].episode_return + records[1].episode_return) / 2.0;
        assert_eq!(records[1].moving_avg_return, moving);
        let trained = trainer.finish().unwrap();
        assert!(trained.selector.is_none() && trained.chosen.is_none());
    }
}
