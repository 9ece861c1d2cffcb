//! The oracle: model-predictive control with the cross-entropy method (Rubinstein 1999; as an MPC
//! planner e.g. Chua et al. 2018, "Deep Reinforcement Learning in a Handful of Trials using
//! Probabilistic Dynamics Models") over a receding horizon, simulated on clones of the building's
//! simulator. It knows the weather and occupancy exactly, so it bounds what a controller that sees
//! only the state can reach; it is a yardstick, not a deployable controller.
//!
//! Each slot it samples `population` set-point sequences of `horizon` slots from a Gaussian in the
//! normalized action space, scores each by its summed reward on a simulator clone, refits the
//! Gaussian to the `elites` best, repeats `iterations` times, applies the first set-point of the
//! best sequence found, and warm-starts the next slot with the plan shifted by one.

use crate::env::building::BuildingProblem;
use crate::env::Environment;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Planner settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OracleConfig {
    /// Receding horizon, slots (at least 6).
    pub horizon: usize,
    /// Sequences sampled per iteration.
    pub population: usize,
    /// Best sequences the Gaussian is refitted to.
    pub elites: usize,
    /// Refits per slot.
    pub iterations: usize,
    /// Initial standard deviation, normalized action units.
    pub initial_std: f64,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            horizon: 8,
            population: 128,
            elites: 8,
            iterations: 5,
            initial_std: 0.5,
            seed: 0,
        }
    }
}

/// The CEM-MPC planner.
#[derive(Debug, Clone)]
pub struct Oracle {
    config: OracleConfig,
    rng: ChaCha8Rng,
    /// Warm-start plan, `horizon × 2`, normalized.
    plan: Vec<f64>,
}

impl Oracle {
    /// A planner; the horizon is raised to 6 slots if shorter.
    pub fn new(mut config: OracleConfig) -> Self {
        config.horizon = config.horizon.max(6);
        config.elites = config.elites.clamp(1, config.population.max(1));
        Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            plan: vec![0.0; 2 * config.horizon],
            config,
        }
    }

    /// Forgets the warm start (start of an episode).
    pub fn reset(&mut self) {
        self.plan.iter_mut().for_each(|x| *x = 0.0);
    }

    /// Summed reward of a normalized plan from the problem's current state.
    fn rollout(problem: &BuildingProblem, bounds: &crate::env::Bounds, plan: &[f64]) -> f64 {
        let mut sim = problem.simulator().clone();
        let mut total = 0.0;
        for step in plan.chunks_exact(2) {
            let u = [step[0] as f32, step[1] as f32];
            let action = bounds.denormalize(&u);
            let occupants = sim.observe().occupants;
            let report = sim.step(problem.setpoint(&action));
            total += problem.score(occupants, &report).reward;
        }
        total
    }

    /// The set-point (physical units) to apply now.
    pub fn act(&mut self, problem: &BuildingProblem) -> Vec<f32> {
        let bounds = problem.action_bounds();
        let n = self.plan.len();
        let mut mean = self.plan.clone();
        let mut std = vec![self.config.initial_std; n];
        let mut best = (Self::rollout(problem, &bounds, &mean), mean.clone());
        let mut scored: Vec<(f64, Vec<f64>)> = Vec::with_capacity(self.config.population);
        for _ in 0..self.config.iterations {
            scored.clear();
            for _ in 0..self.config.population {
                let candidate: Vec<f64> = (0..n)
                    .map(|k| {
                        let z: f64 = StandardNormal.sample(&mut self.rng);
                        (mean[k] + std[k] * z).clamp(-1.0, 1.0)
                    })
                    .collect();
                let value = Self::rollout(problem, &bounds, &candidate);
                scored.push((value, candidate));
            }
            scored.sort_by(|a, b| b.0.total_cmp(&a.0));
            if scored[0].0 > best.0 {
                best = scored[0].clone();
            }
            let elites = &scored[..self.config.elites];
            for k in 0..n {
                let m = elites.iter().map(|e| e.1[k]).sum::<f64>() / elites.len() as f64;
                let v = elites.iter().map(|e| (e.1[k] - m).powi(2)).sum::<f64>() / elites.len() as f64;
                mean[k] = m;
                std[k] = v.sqrt().max(0.02);
            }
        }
        let plan = best.1;
        // Warm start: shift by one slot, repeat the last set-point.
        self.plan[..n - 2].copy_from_slice(&plan[2..]);
        self.plan[n - 2..].copy_from_slice(&plan[n - 2..]);
        bounds.denormalize(&[plan[0] as f32, plan[1] as f32])
    }
}
