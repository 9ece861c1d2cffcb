//! Policy selection on validation days: during training, the greedy policy is scored at regular
//! episodes on a fixed set of *training* days, and the best-scoring policy is the one deployed at
//! the end (as Stable-Baselines3's evaluation callback keeps its best model). A learner's last
//! iterate after a fixed budget is one draw from a policy that still moves from update to update;
//! selection keeps the best of the draws it has seen, judged without looking at a test day.
//!
//! Every check plays the same days, so the scores compare policies only. The selector decides
//! when to check and keeps the best policy; the caller plays the days. In the RC model
//! ([`replay_return`]) they are replayed on clones of the problem, whose occupancy draws depend
//! only on the seed and the day, side by side, the policy acting on all of them in one batch; in
//! EnergyPlus, which cannot be cloned, the training run's own engine plays them in calendar order.

use super::{Agent, PolicySnapshot};
use crate::env::building::{BuildingProblem, DayLayout};
use crate::env::Environment;

/// Plays the validation days with an agent's greedy policy and returns the mean return per day.
pub type PlayDays<'a> = dyn FnMut(&mut dyn Agent, &[u64]) -> f64 + 'a;

/// When and on what the greedy policy is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SelectionConfig {
    /// Score the policy after every this many episodes; 0 turns selection off (the last iterate
    /// is deployed).
    pub every_episodes: usize,
    /// The first episode after which the policy is scored.
    pub from_episode: usize,
    /// Training days scored at each check, spread evenly over the training days.
    pub days: usize,
}

impl Default for SelectionConfig {
    /// Off; when turned on, every 10 episodes from episode 100 on 36 training days.
    fn default() -> Self {
        Self {
            every_episodes: 0,
            from_episode: 100,
            days: 36,
        }
    }
}

impl SelectionConfig {
    /// Selection every 10 episodes from episode 100 on 36 training days.
    pub fn on() -> Self {
        Self {
            every_episodes: 10,
            ..Self::default()
        }
    }

    /// Whether any check is made.
    pub fn is_on(&self) -> bool {
        self.every_episodes > 0
    }

    /// Checks the values, naming the option to fix.
    pub fn validate(&self) -> Result<(), String> {
        if self.is_on() && self.days == 0 {
            return Err("policy selection needs at least one validation day (--select-days)".into());
        }
        Ok(())
    }
}

/// One check: the episode after which the policy was scored and its mean return per day.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SelectionPoint {
    /// Episodes trained when the policy was scored.
    pub episode: usize,
    /// Mean greedy return per validation day.
    pub mean_return: f64,
}

/// Scores a learner's greedy policy during training and restores the best one at the end.
pub struct PolicySelector {
    config: SelectionConfig,
    days: Vec<u64>,
    best: Option<(SelectionPoint, Option<PolicySnapshot>)>,
    checks: Vec<SelectionPoint>,
}

impl std::fmt::Debug for PolicySelector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolicySelector")
            .field("config", &self.config)
            .field("days", &self.days.len())
            .field("checks", &self.checks.len())
            .finish_non_exhaustive()
    }
}

impl PolicySelector {
    /// A selector for training on the training days of `layout`.
    pub fn new(config: SelectionConfig, layout: &DayLayout) -> Self {
        Self {
            config,
            days: layout.validation_days(config.days),
            best: None,
            checks: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &SelectionConfig {
        &self.config
    }

    /// The validation days (days of the year, all training days).
    pub fn days(&self) -> &[u64] {
        &self.days
    }

    /// Every check so far, in order.
    pub fn checks(&self) -> &[SelectionPoint] {
        &self.checks
    }

    /// The best check so far.
    pub fn best(&self) -> Option<SelectionPoint> {
        self.best.as_ref().map(|(p, _)| *p)
    }

    /// Scores the policy with `play` if this episode is due for a check.
    pub fn after_episode(&mut self, agent: &mut dyn Agent, play: &mut PlayDays<'_>) {
        let c = self.config;
        let episode = agent.episodes_done();
        if c.is_on() && episode >= c.from_episode && (episode - c.from_episode) % c.every_episodes == 0 {
            self.check(agent, false, play);
        }
    }

    /// Scores the final policy too, then makes the best policy seen the agent's greedy policy.
    /// Returns the chosen check, `None` when selection is off or made no check.
    pub fn finish(&mut self, agent: &mut dyn Agent, play: &mut PlayDays<'_>) -> Option<SelectionPoint> {
        if !self.config.is_on() {
            return None;
        }
        if self.checks.last().map(|p| p.episode) != Some(agent.episodes_done()) {
            self.check(agent, true, play);
        }
        let (point, snapshot) = self.best.take()?;
        if let Some(snapshot) = snapshot {
            agent.restore_policy(snapshot);
        }
        tracing::info!(
            episode = point.episode,
            validation_return = point.mean_return,
            "selected the greedy policy"
        );
        self.best = Some((point, None));
        Some(point)
    }

    /// Scores the current greedy policy; `last` marks the final policy, which needs no snapshot
    /// (it is already the agent's).
    fn check(&mut self, agent: &mut dyn Agent, last: bool, play: &mut PlayDays<'_>) {
        let point = SelectionPoint {
            episode: agent.episodes_done(),
            mean_return: play(agent, &self.days),
        };
        self.checks.push(point);
        tracing::debug!(
            episode = point.episode,
            validation_return = point.mean_return,
            "policy check"
        );
        let better = self
            .best
            .as_ref()
            .is_none_or(|(b, _)| point.mean_return > b.mean_return);
        if better {
            let snapshot = if last { None } else { agent.policy_snapshot() };
            // An agent without snapshots cannot go back, so only its last policy can be chosen.
            if last || snapshot.is_some() {
                self.best = Some((point, snapshot));
            }
        }
    }
}

/// Mean greedy return per day of `days` on clones of `problem`. The days run side by side, so the
/// policy chooses the set-points of every day's slot in one batch.
pub fn replay_return(problem: &BuildingProblem, agent: &mut dyn Agent, days: &[u64]) -> f64 {
    let mut problems: Vec<BuildingProblem> = days.iter().map(|_| problem.clone()).collect();
    let mut observations: Vec<Vec<f32>> = problems
        .iter_mut()
        .zip(days)
        .map(|(p, &day)| p.reset_to_day(day))
        .collect();
    let mut running: Vec<usize> = (0..problems.len()).collect();
    let mut total = 0.0;
    while !running.is_empty() {
        let batch: Vec<Vec<f32>> = running
            .iter()
            .map(|&i| std::mem::take(&mut observations[i]))
            .collect();
        let actions = agent.act_greedy_batch(&batch);
        let mut still = Vec::with_capacity(running.len());
        for (&i, action) in running.iter().zip(&actions) {
            let step = problems[i].step(action);
            total += f64::from(step.reward);
            if !step.done() {
                observations[i] = step.observation;
                still.push(i);
            }
        }
        running = still;
    }
    total / days.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::building::{test_problem, BuildingProblemConfig};

    fn problem() -> BuildingProblem {
        test_problem(BuildingProblemConfig::default())
    }

    #[test]
    fn validation_days_are_training_days_spread_over_the_year() {
        let problem = problem();
        let selector = PolicySelector::new(SelectionConfig::on(), &problem.config().layout);
        let layout = &problem.config().layout;
        assert_eq!(selector.days().len(), 36);
        assert!(selector.days().iter().all(|&d| layout.is_train_day(d)));
        assert!(selector.days().windows(2).all(|w| w[0] < w[1]));
        assert!(*selector.days().last().unwrap() > 300);
    }

    #[test]
    fn zero_validation_days_is_an_error_naming_the_option() {
        let config = SelectionConfig {
            days: 0,
            ..SelectionConfig::on()
        };
        assert!(config.validate().unwrap_err().contains("--select-days"));
    }
}
