//! Tabular baselines on a discretized state and the paper's action grid: Q-learning (Watkins 1989,
//! "Learning from Delayed Rewards"; Watkins & Dayan 1992) and SARSA (Rummery & Niranjan 1994,
//! "On-line Q-learning using connectionist systems"; Sutton & Barto 2018, §6.4-6.5).
//!
//! Q-learning bootstraps from max_a′ Q(s′, a′); SARSA from the action its ε-greedy policy takes in
//! s′, so its update waits for that next action (made in the next `act`, or at once when the
//! episode ends). ε decays linearly over episodes.

use super::grid::{ActionGrid, StateBins};
use super::schedule::LinearSchedule;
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
            gamma: 0.7,
            epsilon_start: 1.0,
            epsilon_end: 0.05,
            epsilon_decay_episodes: 300,
            bins_per_dim: 6,
            seed: 0,
        }
    }

    /// The cells of the Q-table over `bounds` and `actions` actions, after checking every value:
    /// an error names the field to fix, or says that the table would exceed
    /// [`MAX_TABLE_CELLS`](super::MAX_TABLE_CELLS). Allocates nothing, so a run can check its
    /// learners before it trains any.
    pub fn check(&self, bounds: &Bounds, actions: usize) -> Result<usize, AgentError> {
        self.table_cells(&StateBins::uniform(bounds.clone(), self.bins_per_dim), actions)
    }

    fn table_cells(&self, bins: &StateBins, actions: usize) -> Result<usize, AgentError> {
        self.validate()?;
        bins.bins
            .iter()
            .try_fold(actions, |n, &b| n.checked_mul(b))
            .filter(|&n| n <= super::MAX_TABLE_CELLS)
            .ok_or_else(|| {
                AgentError::InvalidConfig(format!(
                    "tabular: {} bins on each of {} observation dimensions times {actions} actions \
                     exceed {} Q-table cells",
                    self.bins_per_dim,
                    bins.bins.len(),
                    super::MAX_TABLE_CELLS
                ))
            })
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

    /// The schedule of ε over (zero-based) episodes: `epsilon_start` → `epsilon_end` over
    /// `epsilon_decay_episodes`.
    pub fn epsilon_schedule(&self) -> LinearSchedule {
        LinearSchedule::new(self.epsilon_start, self.epsilon_end, self.epsilon_decay_episodes)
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
    /// Visited cells only, as (cell index, Q, visits): most of a large table is never visited.
    cells: Vec<(usize, f64, u32)>,
}

/// A Q-table learner (Q-learning or SARSA).
#[derive(Debug, Clone)]
pub struct Tabular {
    config: TabularConfig,
    bins: StateBins,
    grid: ActionGrid,
    q: Vec<f64>,
    /// Updates of each cell; unvisited cells are never chosen greedily.
    visits: Vec<u32>,
    /// Greedy action of states never visited: the best on average over visited cells.
    fallback_action: usize,
    /// Bootstrap value of states never visited: the mean of the visited cells.
    fallback_value: f64,
    rng: ChaCha8Rng,
    episodes: usize,
    /// SARSA's transition waiting for its next action: (state, action, reward, next state).
    pending: Option<(usize, usize, f64, usize)>,
    last_action: Option<(usize, usize)>,
}

/// What the greedy policy of a table depends on ([`Agent::policy_snapshot`]).
struct TableSnapshot {
    q: Vec<f64>,
    visits: Vec<u32>,
    fallback_action: usize,
    fallback_value: f64,
}

impl Tabular {
    /// A learner with a zero table over the given observation bounds and action grid.
    pub fn new(
        config: TabularConfig,
        observation_bounds: Bounds,
        grid: ActionGrid,
    ) -> Result<Self, AgentError> {
        let bins = StateBins::uniform(observation_bounds, config.bins_per_dim);
        let q = vec![0.0; config.table_cells(&bins, grid.len())?];
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            config,
            bins,
            grid,
            visits: vec![0; q.len()],
            q,
            fallback_action: 0,
            fallback_value: 0.0,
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

    /// The best visited action of a state; states never visited take the fallback action.
    /// (A zero-initialized table is optimistic under negative rewards, so unvisited cells
    /// would otherwise win every greedy choice.)
    fn greedy(&self, state: usize) -> usize {
        let n = self.grid.len();
        let row = self.row(state);
        let visits = &self.visits[state * n..(state + 1) * n];
        (0..n)
            .filter(|&a| visits[a] > 0)
            .max_by(|&a, &b| row[a].total_cmp(&row[b]).then(b.cmp(&a)))
            .unwrap_or(self.fallback_action)
    }

    /// max_a Q(s, a) over visited actions, or the fallback value.
    fn state_value(&self, state: usize) -> f64 {
        let a = self.greedy(state);
        if self.visits[state * self.grid.len() + a] > 0 {
            self.row(state)[a]
        } else {
            self.fallback_value
        }
    }

    fn refresh_fallbacks(&mut self) {
        let n = self.grid.len();
        let mut sums = vec![0.0; n];
        let mut counts = vec![0usize; n];
        for (k, (&q, &v)) in self.q.iter().zip(&self.visits).enumerate() {
            if v > 0 {
                sums[k % n] += q;
                counts[k % n] += 1;
            }
        }
        let total: usize = counts.iter().sum();
        if total == 0 {
            return;
        }
        self.fallback_value = sums.iter().sum::<f64>() / total as f64;
        self.fallback_action = (0..n)
            .filter(|&a| counts[a] > 0)
            .max_by(|&a, &b| (sums[a] / counts[a] as f64).total_cmp(&(sums[b] / counts[b] as f64)))
            .unwrap_or(0);
    }

    fn choose(&mut self, state: usize, explore: bool) -> usize {
        if explore && self.rng.random::<f64>() < self.config.epsilon_schedule().at(self.episodes) {
            self.rng.random_range(0..self.grid.len())
        } else {
            self.greedy(state)
        }
    }

    /// Q ← Q + α_n (target − Q) with α_n = max(α, 1/n): a sample average over a cell's first
    /// visits, then the constant step size.
    fn update(&mut self, state: usize, action: usize, target: f64) {
        let k = state * self.grid.len() + action;
        self.visits[k] = self.visits[k].saturating_add(1);
        let step = self.config.alpha.max(1.0 / f64::from(self.visits[k]));
        self.q[k] += step * (target - self.q[k]);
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
                let k = s_next * self.grid.len() + next;
                let value = if self.visits[k] > 0 {
                    self.q[k]
                } else {
                    self.fallback_value
                };
                let target = r + self.config.gamma * value;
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
            (TabularRule::QLearning, false) => Some(self.state_value(next)),
            (TabularRule::Sarsa, false) if t.episode_end => Some(self.state_value(next)),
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
        self.refresh_fallbacks();
        self.pending = None;
        self.last_action = None;
    }

    fn episodes_done(&self) -> usize {
        self.episodes
    }

    fn exploration(&self) -> f64 {
        self.config.epsilon_schedule().at(self.episodes)
    }

    fn policy_snapshot(&self) -> Option<super::PolicySnapshot> {
        Some(super::PolicySnapshot::new(TableSnapshot {
            q: self.q.clone(),
            visits: self.visits.clone(),
            fallback_action: self.fallback_action,
            fallback_value: self.fallback_value,
        }))
    }

    fn restore_policy(&mut self, snapshot: super::PolicySnapshot) {
        if let Some(t) = snapshot.into_inner::<TableSnapshot>() {
            self.q = t.q;
            self.visits = t.visits;
            self.fallback_action = t.fallback_action;
            self.fallback_value = t.fallback_value;
        }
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
                cells: self
                    .visits
                    .iter()
                    .enumerate()
                    .filter(|(_, &v)| v > 0)
                    .map(|(k, &v)| (k, self.q[k], v))
                    .collect(),
            },
        )
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, self.kind())?;
        let path = dir.join(super::CHECKPOINT_FILE);
        if header.bins != self.bins || header.grid != self.grid {
            return Err(AgentError::CorruptCheckpoint {
                path,
                reason: "Q-table shape differs from this agent's".into(),
            });
        }
        let size = self.bins.len() * self.grid.len();
        if header.cells.iter().any(|&(k, q, _)| k >= size || !q.is_finite()) {
            return Err(AgentError::CorruptCheckpoint {
                path,
                reason: "Q-table cell out of range or not finite".into(),
            });
        }
        self.rng = header
            .rng
            .restore()
            .ok_or_else(|| AgentError::CorruptCheckpoint {
                path,
                reason: "bad rng state".into(),
            })?;
        self.q = vec![0.0; size];
        self.visits = vec![0; size];
        for (k, q, v) in header.cells {
            self.q[k] = q;
            self.visits[k] = v.max(1);
        }
        self.refresh_fallbacks();
        self.episodes = header.episodes;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The size check allocates nothing and names what is too large; binary dimensions take two
    /// bins.
    #[test]
    fn the_table_size_is_checked_before_anything_is_allocated() {
        let config = TabularConfig::building(TabularRule::QLearning);
        let bounds = |dims: usize| {
            let mut high = vec![10.0; dims];
            high[dims - 1] = 1.0;
            Bounds::new(vec![0.0; dims], high)
        };
        assert_eq!(config.check(&bounds(7), 234).unwrap(), 6usize.pow(6) * 2 * 234);
        let error = config.check(&bounds(8), 234).unwrap_err().to_string();
        assert!(
            error.contains("8 observation dimensions times 234 actions"),
            "{error}"
        );
        assert!(Tabular::new(config, bounds(8), ActionGrid::paper_for(true)).is_err());
    }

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
