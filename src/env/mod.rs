//! Environments the agents learn in: a seam trait, [`Environment`], with `reset`/`step` over plain
//! observation and action vectors, and its implementations: the Gymnasium Pendulum-v1 port
//! ([`pendulum`]) used to check the learners, and the building decision problem ([`building`])
//! with its humidity limit ([`humidity`]), and the same problem on an EnergyPlus model
//! ([`energyplus`]).

pub mod building;
pub mod energyplus;
pub mod humidity;
pub mod metrics;
pub mod observation;
pub mod pendulum;
pub mod problem;
pub mod trace;

/// Lower and upper bounds of every component of a vector space (observations or actions), in the
/// environment's physical units.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bounds {
    /// Lower bound per component.
    pub low: Vec<f32>,
    /// Upper bound per component.
    pub high: Vec<f32>,
}

impl Bounds {
    /// Bounds from two equally long vectors.
    pub fn new(low: Vec<f32>, high: Vec<f32>) -> Self {
        debug_assert_eq!(low.len(), high.len());
        Self { low, high }
    }

    /// True when every lower bound is finite and strictly below its finite upper bound.
    pub fn is_valid(&self) -> bool {
        self.low.len() == self.high.len()
            && self
                .low
                .iter()
                .zip(&self.high)
                .all(|(l, h)| l.is_finite() && h.is_finite() && l < h)
    }

    /// Number of components.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Maps a physical vector into [−1, 1] per component (affine; values outside the bounds map
    /// outside [−1, 1]).
    pub fn normalize_into(&self, x: &[f32], out: &mut [f32]) {
        for (i, o) in out.iter_mut().enumerate() {
            let half = 0.5 * (self.high[i] - self.low[i]);
            let mid = 0.5 * (self.high[i] + self.low[i]);
            *o = if half > 0.0 { (x[i] - mid) / half } else { 0.0 };
        }
    }

    /// Maps a vector in [−1, 1] back to physical units, clamped to the bounds.
    pub fn denormalize(&self, u: &[f32]) -> Vec<f32> {
        u.iter()
            .enumerate()
            .map(|(i, &v)| {
                let half = 0.5 * (self.high[i] - self.low[i]);
                let mid = 0.5 * (self.high[i] + self.low[i]);
                (mid + v.clamp(-1.0, 1.0) * half).clamp(self.low[i], self.high[i])
            })
            .collect()
    }
}

/// What one environment step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub observation: Vec<f32>,
    /// The reward of the step.
    pub reward: f32,
    /// True when the episode ended by reaching a terminal state (no bootstrapping past it).
    pub terminal: bool,
    /// True when the episode ended for a reason outside the problem (time limit); the agent still
    /// bootstraps from the next observation.
    pub truncated: bool,
}

impl Step {
    /// True when the episode is over, for either reason.
    pub fn done(&self) -> bool {
        self.terminal || self.truncated
    }
}

/// An episodic control problem with continuous observation and action vectors.
pub trait Environment {
    /// Bounds of the observation vector, used by the agents to scale their inputs.
    fn observation_bounds(&self) -> Bounds;

    /// Bounds of the action vector, in physical units.
    fn action_bounds(&self) -> Bounds;

    /// Starts a new episode and returns its first observation.
    fn reset(&mut self) -> Vec<f32>;

    /// Applies an action (physical units, clamped to [`Environment::action_bounds`]).
    fn step(&mut self, action: &[f32]) -> Step;
}
