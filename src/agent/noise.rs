//! Exploration noise for deterministic policies: the Ornstein-Uhlenbeck process (Uhlenbeck &
//! Ornstein 1930) that Lillicrap et al. 2015 add to DDPG's actions, and the linear decay of its
//! scale over episodes used by Gao, Li & Wen 2019 (0.7 → 0.1 over 300 episodes), a
//! [`LinearSchedule`].

use super::schedule::LinearSchedule;
use rand::Rng;
use rand_distr::StandardNormal;

/// Parameters of the noise process and of its scale schedule, in normalized action units
/// (actions in [−1, 1]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Mean reversion rate θ of dx = θ(μ − x)dt + σ dW (μ = 0, dt = 1).
    pub theta: f64,
    /// Scale σ at the first episode.
    pub sigma_start: f64,
    /// Scale σ reached at `decay_episodes` and kept afterwards.
    pub sigma_end: f64,
    /// Episodes over which σ falls linearly from `sigma_start` to `sigma_end`.
    pub decay_episodes: usize,
}

impl Default for NoiseConfig {
    /// The paper's schedule with Lillicrap et al.'s θ = 0.15.
    fn default() -> Self {
        Self {
            theta: 0.15,
            sigma_start: 0.7,
            sigma_end: 0.1,
            decay_episodes: 300,
        }
    }
}

impl NoiseConfig {
    /// The schedule of σ over (zero-based) episodes: `sigma_start` → `sigma_end` over
    /// `decay_episodes`.
    pub fn sigma_schedule(&self) -> LinearSchedule {
        LinearSchedule::new(self.sigma_start, self.sigma_end, self.decay_episodes)
    }
}

/// An Ornstein-Uhlenbeck process, one independent component per action dimension.
#[derive(Debug, Clone)]
pub struct OrnsteinUhlenbeck {
    theta: f64,
    sigma: f64,
    state: Vec<f64>,
}

impl OrnsteinUhlenbeck {
    /// A process at rest with the given mean reversion and scale.
    pub fn new(dim: usize, theta: f64, sigma: f64) -> Self {
        Self {
            theta,
            sigma,
            state: vec![0.0; dim],
        }
    }

    /// Sets the scale σ (for the per-episode schedule).
    pub fn set_sigma(&mut self, sigma: f64) {
        self.sigma = sigma;
    }

    /// Current scale σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Returns the process to rest (start of an episode).
    pub fn reset(&mut self) {
        self.state.iter_mut().for_each(|x| *x = 0.0);
    }

    /// Advances the process one step and returns its new value.
    pub fn sample<R: Rng + ?Sized>(&mut self, rng: &mut R) -> &[f64] {
        for x in &mut self.state {
            let w: f64 = rng.sample(StandardNormal);
            *x += -self.theta * *x + self.sigma * w;
        }
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn schedule_is_linear_then_flat() {
        let sigma = NoiseConfig::default().sigma_schedule();
        assert!((sigma.at(0) - 0.7).abs() < 1e-12);
        assert!((sigma.at(150) - 0.4).abs() < 1e-12);
        assert!((sigma.at(300) - 0.1).abs() < 1e-12);
        assert!((sigma.at(1000) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn stationary_spread_matches_theory() {
        // Var of x' = (1-θ)x + σw at stationarity is σ²/(1-(1-θ)²).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut process = OrnsteinUhlenbeck::new(1, 0.15, 0.2);
        let n = 200_000;
        let mut sum_sq = 0.0;
        for _ in 0..n {
            sum_sq += process.sample(&mut rng)[0].powi(2);
        }
        let expect = 0.04 / (1.0 - 0.85f64.powi(2));
        assert!(((sum_sq / n as f64) - expect).abs() / expect < 0.05);
    }
}
