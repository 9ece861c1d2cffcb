//! The oracle: model-predictive control with the cross-entropy method (Rubinstein 1999; as an MPC
//! planner e.g. Chua et al. 2018, "Deep Reinforcement Learning in a Handful of Trials using
//! Probabilistic Dynamics Models") over a receding horizon, simulated on clones of the building's
//! simulator. It knows the weather and occupancy exactly, so it bounds what a controller that sees
//! only the state can reach; it is a yardstick, not a deployable controller.
//!
//! Each slot it first scores the plan of the previous slot shifted by one and every constant plan
//! of a coarse set-point grid, and starts from the best of them. It then samples `population`
//! set-point sequences of `horizon` slots from a Gaussian in the normalized action space, scores
//! each by its summed reward on a simulator clone, refits the Gaussian to the `elites` best (the
//! elites of the previous round take part again, as in Pinneri et al. 2020's iCEM), repeats
//! `iterations` times, and applies the first set-point of the best sequence found. So the plan it
//! applies is never worse, over its horizon, than holding any grid set-point or keeping its last
//! plan. Candidates are drawn from one seeded generator and scored in parallel: the result does
//! not depend on the number of threads.

use crate::env::building::BuildingProblem;
use crate::env::{Bounds, Environment};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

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
    /// Levels per action dimension of the constant plans scored before sampling (0: none).
    pub grid_levels: usize,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            horizon: 6,
            population: 64,
            elites: 8,
            iterations: 16,
            initial_std: 0.5,
            grid_levels: 7,
            seed: 0,
        }
    }
}

/// A scored plan: summed reward and the normalized set-points, `horizon × 2`.
type Scored = (f64, Vec<f64>);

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
    fn rollout(problem: &BuildingProblem, bounds: &Bounds, plan: &[f64]) -> f64 {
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

    /// Scores `plans` in parallel and appends them to `scored`, then keeps the `keep` best, best
    /// first (ties keep their order, so the result is deterministic).
    fn score_into(
        problem: &BuildingProblem,
        bounds: &Bounds,
        plans: Vec<Vec<f64>>,
        scored: &mut Vec<Scored>,
        keep: usize,
    ) {
        scored.par_extend(
            plans
                .into_par_iter()
                .map(|plan| (Self::rollout(problem, bounds, &plan), plan)),
        );
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        scored.truncate(keep);
    }

    /// The shifted warm start and the constant plans of the grid.
    fn seed_plans(&self) -> Vec<Vec<f64>> {
        let n = self.plan.len();
        let mut plans = vec![self.plan.clone()];
        let levels = self.config.grid_levels;
        let level = |i: usize| {
            if levels == 1 {
                0.0
            } else {
                -1.0 + 2.0 * i as f64 / (levels - 1) as f64
            }
        };
        for i in 0..levels {
            for j in 0..levels {
                let step = [level(i), level(j)];
                plans.push((0..n).map(|k| step[k % 2]).collect());
            }
        }
        plans
    }

    /// The set-point (physical units) to apply now.
    pub fn act(&mut self, problem: &BuildingProblem) -> Vec<f32> {
        let bounds = problem.action_bounds();
        let n = self.plan.len();
        // The elites of each round compete in the next, ahead of the new samples, so `elites[0]`
        // is always the best plan found so far.
        let mut elites = Vec::new();
        Self::score_into(
            problem,
            &bounds,
            self.seed_plans(),
            &mut elites,
            self.config.elites,
        );
        let mut mean = elites[0].1.clone();
        let mut std = vec![self.config.initial_std; n];
        for _ in 0..self.config.iterations {
            let samples: Vec<Vec<f64>> = (0..self.config.population)
                .map(|_| {
                    (0..n)
                        .map(|k| {
                            let z: f64 = StandardNormal.sample(&mut self.rng);
                            (mean[k] + std[k] * z).clamp(-1.0, 1.0)
                        })
                        .collect()
                })
                .collect();
            Self::score_into(problem, &bounds, samples, &mut elites, self.config.elites);
            for k in 0..n {
                let m = elites.iter().map(|e| e.1[k]).sum::<f64>() / elites.len() as f64;
                let v = elites.iter().map(|e| (e.1[k] - m).powi(2)).sum::<f64>() / elites.len() as f64;
                mean[k] = m;
                std[k] = v.sqrt().max(0.02);
            }
        }
        let plan = elites.swap_remove(0).1;
        // Warm start: shift by one slot, repeat the last set-point.
        self.plan[..n - 2].copy_from_slice(&plan[2..]);
        self.plan[n - 2..].copy_from_slice(&plan[n - 2..]);
        bounds.denormalize(&[plan[0] as f32, plan[1] as f32])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_plans_hold_the_warm_start_and_every_grid_point() {
        let oracle = Oracle::new(OracleConfig {
            grid_levels: 3,
            ..OracleConfig::default()
        });
        let plans = oracle.seed_plans();
        assert_eq!(plans.len(), 1 + 9);
        assert!(plans[0].iter().all(|&x| x == 0.0));
        for plan in &plans {
            assert_eq!(plan.len(), 2 * oracle.config.horizon);
            assert!(plan.iter().all(|x| [-1.0, 0.0, 1.0].contains(x)));
            // Constant: every slot repeats the first set-point.
            assert!(plan.chunks_exact(2).all(|s| s == &plan[..2]));
        }
        let corners: Vec<&[f64]> = plans.iter().map(|p| &p[..2]).collect();
        assert!(corners.contains(&&[-1.0, 1.0][..]));
        assert!(corners.contains(&&[1.0, -1.0][..]));
    }

    #[test]
    fn the_plan_does_not_depend_on_the_thread_count() {
        use crate::comfort::pmv::Pmv;
        use crate::env::building::BuildingProblemConfig;
        use crate::sim::building::BuildingConfig;
        use crate::sim::weather::Weather;
        let sim =
            crate::sim::Environment::new(&BuildingConfig::paper_lab(), Weather::synthetic(0), 0).unwrap();
        let mut problem =
            BuildingProblem::new(sim, std::sync::Arc::new(Pmv), BuildingProblemConfig::default(), 0).unwrap();
        problem.reset_to_day(200);
        let config = OracleConfig {
            population: 16,
            iterations: 3,
            grid_levels: 3,
            ..OracleConfig::default()
        };
        let plan_with = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut oracle = Oracle::new(config.clone());
            pool.install(|| (oracle.act(&problem), oracle.plan.clone()))
        };
        assert_eq!(plan_with(1), plan_with(2));
    }

    #[test]
    fn a_short_horizon_is_raised_to_six_slots() {
        let oracle = Oracle::new(OracleConfig {
            horizon: 2,
            ..OracleConfig::default()
        });
        assert_eq!(oracle.plan.len(), 12);
    }
}
