//! Tabular baselines on a discretized state and the paper's action grid: Q-learning (Watkins 1989,
//! "Learning from Delayed Rewards"; Watkins & Dayan 1992) and SARSA (Rummery & Niranjan 1994,
//! "On-line Q-learning using connectionist systems"; Sutton & Barto 2018, §6.4-6.5).
//!
//! Q-learning bootstraps from max_a′ Q(s′, a′); SARSA from the action its ε-greedy policy takes in
//! s′, so its update waits for that next action (made in the next `act`, or at once when the
//! episode ends). ε decays linearly over episodes.

use super::grid::{ActionGrid, StateBins};
use super::{Agent, AgentError, RngState, Transition};
use crate::env::Bounds;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Which tabular update rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TabularRule {
    /// Off-policy: bootstrap from the greedy next action.
    QLearning,
    /// On-policy: bootstrap from the next action actually taken.
    Sarsa,
}

/// Hyper-parameters of the tabular learners.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TabularConfig {
    /// Update rule.
    pub rule: TabularRule,
    /// Step size α.
    pub alpha: f64,
    /// Discount γ.
    pub gamma: f64,
    /// ε at the first episode.
    pub epsilon_start: f64,
    /// ε after `epsilon_decay_episodes`.
    pub epsilon_end: f64,
    /// Episodes over which ε falls linearly.
    pub epsilon_decay_episodes: usize,
    /// Bins per observation component.
    pub bins_per_dim: usize,
    /// Seed of the exploration.
    pub seed: u64,
}

impl TabularConfig {
    /// Defaults for the building problem.
    pub fn building(rule: TabularRule) -> Self {
        Self {
            rule,
            alpha: 0.1,
            gamma: 0.95,
            epsilon_start: 1.0,
            epsilon_end: 0.05,
            epsilon_decay_episodes: 300,
            bins_per_dim: 6,
            seed: 0,
        }
    }

    /// Checks every value, naming the field to fix.
    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |m: &str| Err(AgentError::InvalidConfig(m.into()));
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad("tabular.alpha must lie in (0, 1]");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("tabular.gamma must lie in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.epsilon_start) || !(0.0..=1.0).contains(&self.epsilon_end) {
            return bad("tabular.epsilon_start and epsilon_end must lie in [0, 1]");
        }
        if self.bins_per_dim == 0 {
            return bad("tabular.bins_per_dim must be positive");
        }
        Ok(())
    }

    fn epsilon_at(&self, episode: usize) -> f64 {
        if self.epsilon_decay_episodes == 0 || episode >= self.epsilon_decay_episodes {
            return self.epsilon_end;
        }
        let f = episode as f64 / self.epsilon_decay_episodes as f64;
        self.epsilon_start + (self.epsilon_end - self.epsilon_start) * f
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    agent: String,
    config: TabularConfig,
    bins: StateBins,
    grid: ActionGrid,
    episodes: usize,
    rng: RngState,
    q: Vec<f64>,
}

/// A Q-table learner (Q-learning or SARSA).
#[derive(Debug, Clone)]
pub struct Tabular {
    config: TabularConfig,
    bins: StateBins,
    grid: ActionGrid,
    q: Vec<f64>,
    rng: ChaCha8Rng,
    episodes: usize,
    /// SARSA's transition waiting for its next action: (state, action, reward, next state).
    pending: Option<(usize, usize, f64, usize)>,
    last_action: Option<(usize, usize)>,
}

impl Tabular {
    /// A learner with a zero table over the given observation bounds and action grid.
    pub fn new(
        config: TabularConfig,
        observation_bounds: Bounds,
        grid: ActionGrid,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        let bins = StateBins::uniform(observation_bounds, config.bins_per_dim);
        let q = vec![0.0; bins.len() * grid.len()];
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            config,
            bins,
            grid,
            q,
            episodes: 0,
            pending: None,
            last_action: None,
        })
    }

    /// Builds a learner from a checkpoint directory.
    pub fn from_checkpoint(dir: &Path) -> Result<Self, AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        let mut agent = Self::new(
            header.config.clone(),
            header.bins.bounds.clone(),
            header.grid.clone(),
        )?;
        agent.load(dir)?;
        Ok(agent)
    }

    fn kind(&self) -> &'static str {
        match self.config.rule {
            TabularRule::QLearning => "qlearning",
            TabularRule::Sarsa => "sarsa",
        }
    }

    fn row(&self, state: usize) -> &[f64] {
        let n = self.grid.len();
        &self.q[state * n..(state + 1) * n]
    }

    fn greedy(&self, state: usize) -> usize {
        let row = self.row(state);
        (0..row.len())
            .max_by(|&a, &b| row[a].total_cmp(&row[b]).then(b.cmp(&a)))
            .unwrap_or(0)
    }

    fn choose(&mut self, state: usize, explore: bool) -> usize {
        if explore && self.rng.random::<f64>() < self.config.epsilon_at(self.episodes) {
            self.rng.random_range(0..self.grid.len())
        } else {
            self.greedy(state)
        }
    }

    fn update(&mut self, state: usize, action: usize, target: f64) {
        let cell = &mut self.q[state * self.grid.len() + action];
        *cell += self.config.alpha * (target - *cell);
    }
}

impl Agent for Tabular {
    fn name(&self) -> &'static str {
        self.kind()
    }

    fn act(&mut self, observation: &[f32], explore: bool) -> Vec<f32> {
        let state = self.bins.index(observation);
        let action = self.choose(state, explore);
        if explore {
            if let Some((s, a, r, s_next)) = self.pending.take() {
                // The SARSA target uses the action chosen now, in s′ (= `state` when the runner
                // follows the trajectory).
                let next = if s_next == state {
                    action
                } else {
                    self.greedy(s_next)
                };
                let target = r + self.config.gamma * self.row(s_next)[next];
                self.update(s, a, target);
            }
            self.last_action = Some((state, action));
        }
        self.grid.action(action)
    }

    fn observe(&mut self, t: Transition<'_>) {
        let state = self.bins.index(t.observation);
        let action = match self.last_action.take() {
            Some((s, a)) if s == state => a,
            _ => self.grid.nearest(t.action),
        };
        let next = self.bins.index(t.next_observation);
        let reward = f64::from(t.reward);
        let bootstrap = match (self.config.rule, t.terminal) {
            (_, true) => Some(0.0),
            (TabularRule::QLearning, false) => Some(self.row(next)[self.greedy(next)]),
            (TabularRule::Sarsa, false) if t.episode_end => Some(self.row(next)[self.greedy(next)]),
            (TabularRule::Sarsa, false) => None,
        };
        match bootstrap {
            Some(v) => self.update(state, action, reward + self.config.gamma * v),
            None => self.pending = Some((state, action, reward, next)),
        }
    }

    fn train(&mut self) {}

    fn end_episode(&mut self) {
        self.episodes += 1;
        self.pending = None;
        self.last_action = None;
    }

    fn episodes_done(&self) -> usize {
        self.episodes
    }

    fn exploration(&self) -> f64 {
        self.config.epsilon_at(self.episodes)
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        super::write_checkpoint_json(
            dir,
            &Header {
                agent: self.kind().into(),
                config: self.config.clone(),
                bins: self.bins.clone(),
                grid: self.grid.clone(),
                episodes: self.episodes,
                rng: RngState::capture(&self.rng),
                q: self.q.clone(),
            },
        )
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, self.kind())?;
        let path = dir.join(super::CHECKPOINT_FILE);
        if header.q.len() != self.bins.len() * self.grid.len()
            || header.bins != self.bins
            || header.grid != self.grid
        {
            return Err(AgentError::CorruptCheckpoint {
                path,
                reason: "Q-table shape differs from this agent's".into(),
            });
        }
        self.rng = header
            .rng
            .restore()
            .ok_or_else(|| AgentError::CorruptCheckpoint {
                path,
                reason: "bad rng state".into(),
            })?;
        self.q = header.q;
        self.episodes = header.episodes;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-state chain: action 1 in state 0 pays 1 and ends; action 0 pays 0 and ends.
    fn learn(rule: TabularRule) -> Tabular {
        let mut config = TabularConfig::building(rule);
        config.bins_per_dim = 2;
        config.epsilon_decay_episodes = 0;
        config.epsilon_end = 0.5;
        let bounds = Bounds::new(vec![0.0], vec![1.0]);
        let grid = ActionGrid::stepped(&[(0.0, 1.0, 1.0)]);
        let mut agent = Tabular::new(config, bounds, grid).unwrap();
        for _ in 0..500 {
            let a = agent.act(&[0.1], true);
            let reward = a[0];
            agent.observe(Transition {
                observation: &[0.1],
                action: &a,
                reward,
                next_observation: &[0.9],
                terminal: true,
                episode_end: true,
            });
            agent.end_episode();
        }
        agent
    }

    #[test]
    fn both_rules_learn_the_better_action() {
        for rule in [TabularRule::QLearning, TabularRule::Sarsa] {
            let mut agent = learn(rule);
            assert_eq!(agent.act(&[0.1], false), vec![1.0], "{rule:?}");
        }
    }

    #[test]
    fn checkpoint_round_trip() {
        let agent = learn(TabularRule::Sarsa);
        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        let mut loaded = Tabular::from_checkpoint(dir.path()).unwrap();
        assert_eq!(loaded.act(&[0.1], false), vec![1.0]);
        assert_eq!(loaded.episodes_done(), 500);
    }
}
