//! The oracle: a planner that knows the weather and occupancy exactly and simulates on clones of
//! the building's simulator, so it bounds what a controller that sees only the state can reach.
//! It is a yardstick, not a deployable controller.
//!
//! It is built to be a true upper bound on every test day, not only on average. Test days are
//! independent episodes (each starts from the simulator's initial state at midnight), so the
//! oracle keeps an *incumbent*: a complete plan for the rest of the day with its exact reward.
//!
//! * A plan is a sequence of [`Command`]s: a set-point pair, or the HVAC off (no fan, no coil),
//!   so that it can do whatever a rule with an off state does.
//! * At the start of a day the incumbent is the best of the warm starts it is given (the day's
//!   commands of other controllers, [`Oracle::start_day`]), of every constant plan of a coarse
//!   set-point grid and of the HVAC off all day, each scored over the whole day on a clone.
//! * Every slot it improves the incumbent by receding-horizon model-predictive control with the
//!   cross-entropy method (Rubinstein 1999; as an MPC planner e.g. Chua et al. 2018, "Deep
//!   Reinforcement Learning in a Handful of Trials using Probabilistic Dynamics Models"): it
//!   samples `population` set-point sequences for the next `horizon` slots from a Gaussian in the
//!   normalized action space, follows each by the incumbent's own remaining set-points, scores
//!   the whole rest of the day, refits the Gaussian to the `elites` best (the elites of the
//!   previous round take part again, as in Pinneri et al. 2020's iCEM) and repeats `iterations`
//!   times. The incumbent itself, the constant heads of the grid and an all-off head compete
//!   too, and a candidate replaces the incumbent only when it scores strictly better. (An off
//!   slot of an elite counts as the upper bounds when the Gaussian is refitted.)
//! * It applies the incumbent's first set-point and shifts it by one slot.
//!
//! The simulator is deterministic, so the reward of the rest of the day never falls from one slot
//! to the next: the day's reward is at least that of every warm start (the CEM search can only add
//! to it), which is what makes the oracle's slack over the other controllers non-negative by
//! construction. Candidates are drawn from one seeded generator and scored in parallel: the result
//! does not depend on the number of threads.
//!
//! With [`Foresight::Schedule`] the same planner becomes a model-predictive controller that could
//! run in a building with a perfect model and weather forecast: it knows the occupants present
//! now, as a controller's occupancy sensor does, but of those to come only the schedule. It
//! scores every plan as its mean reward over a few futures whose occupants are drawn from the
//! schedule ([`crate::sim::Environment::with_occupancy_stream`]), the same futures for every
//! candidate of a slot, and new ones at the next slot. It is then not a bound: what it gives up
//! against the oracle is what knowing the occupants to come is worth.

use crate::env::building::BuildingProblem;
use crate::env::{Bounds, Environment};
use crate::sim::Environment as Simulator;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Planner settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OracleConfig {
    /// Receding horizon of the CEM search, slots (at least 6); the rest of the day follows the
    /// incumbent.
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
    /// Seed of the sampling (and of the drawn futures under [`Foresight::Schedule`]).
    pub seed: u64,
    /// What the planner knows of the occupants to come.
    #[serde(default)]
    pub foresight: Foresight,
}

/// What a planner knows of the occupants to come.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Foresight {
    /// Every occupant of the day as drawn: the oracle, an upper bound.
    #[default]
    Occupants,
    /// The occupancy schedule only: each plan is scored over `futures` drawn futures.
    Schedule {
        /// Futures a plan is scored over (at least 1).
        futures: usize,
    },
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
            foresight: Foresight::Occupants,
        }
    }
}

/// A set-point pair in physical units (°C, %), as a controller hands it to the problem.
pub type Action = [f32; 2];

/// What a plan does in a slot: apply a set-point pair, or turn the HVAC off (`None`).
pub type Command = Option<Action>;

/// A plan for the rest of the day and its summed reward.
#[derive(Debug, Clone, PartialEq)]
struct Incumbent {
    actions: Vec<Command>,
    reward: f64,
}

/// A scored candidate: the rest-of-day reward and the set-points of its head (`≤ horizon` slots).
type Scored = (f64, Vec<Command>);

/// The planner.
#[derive(Debug, Clone)]
pub struct Oracle {
    config: OracleConfig,
    rng: ChaCha8Rng,
    incumbent: Option<Incumbent>,
}

impl Oracle {
    /// A planner; the horizon is raised to 6 slots if shorter.
    pub fn new(mut config: OracleConfig) -> Self {
        config.horizon = config.horizon.max(6);
        config.elites = config.elites.clamp(1, config.population.max(1));
        Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            incumbent: None,
            config,
        }
    }

    /// Forgets the incumbent (start of an episode without warm starts).
    pub fn reset(&mut self) {
        self.incumbent = None;
    }

    /// The reward of the rest of the day the incumbent promises (`None` before the first slot).
    pub fn promised_reward(&self) -> Option<f64> {
        self.incumbent.as_ref().map(|i| i.reward)
    }

    /// The futures the planner scores its plans on from the problem's current state: the
    /// simulator itself with the oracle's foresight, or copies of it drawing other occupants to
    /// come (streams derived from the seed and the slot, so a replay plans alike).
    fn futures(&self, problem: &BuildingProblem) -> Vec<Simulator> {
        let sim = problem.simulator();
        match self.config.foresight {
            Foresight::Occupants => vec![sim.clone()],
            Foresight::Schedule { futures } => {
                let slot = problem.current().slot_idx;
                (0..futures.max(1) as u64)
                    .map(|k| {
                        let stream = self.config.seed.rotate_left(32)
                            ^ slot.wrapping_mul(0xD6E8_FEB8_6659_FD93)
                            ^ (k + 1).wrapping_mul(0xA076_1D64_78BD_642F);
                        sim.with_occupancy_stream(stream)
                    })
                    .collect()
            }
        }
    }

    /// Mean summed reward of `plan` over `futures`: rollouts on clones, through the same
    /// set-point mapping and scoring as [`BuildingProblem::step_command`].
    fn rollout(
        problem: &BuildingProblem,
        futures: &[Simulator],
        plan: impl Iterator<Item = Command> + Clone,
    ) -> f64 {
        let mut total = 0.0;
        for future in futures {
            let mut sim = future.clone();
            for command in plan.clone() {
                let occupants = sim.observe().occupants;
                let report = sim.step_command(command.map(|a| problem.setpoint(&a)));
                total += problem.score(occupants, &report).reward;
            }
        }
        total / futures.len().max(1) as f64
    }

    /// `plan` stretched or cut to `slots` (a short plan repeats its last set-point).
    fn fit(plan: &[Command], slots: usize, fallback: Command) -> Vec<Command> {
        let last = plan.last().copied().unwrap_or(fallback);
        (0..slots).map(|k| plan.get(k).copied().unwrap_or(last)).collect()
    }

    /// The constant set-points of the grid, in physical units.
    fn grid(&self, bounds: &Bounds) -> Vec<Action> {
        let levels = self.config.grid_levels;
        let level = |i: usize| {
            if levels == 1 {
                0.0
            } else {
                -1.0 + 2.0 * i as f32 / (levels - 1) as f32
            }
        };
        let mut points = Vec::with_capacity(levels * levels);
        for i in 0..levels {
            for j in 0..levels {
                let a = bounds.denormalize(&[level(i), level(j)]);
                points.push([a[0], a[1]]);
            }
        }
        points
    }

    /// Starts the day: the incumbent becomes the best of `warm_starts` (whole-day command
    /// sequences, e.g. other controllers' on this day; the first of equal rewards wins), of the
    /// constant plans of the grid and of the HVAC off all day, each scored over the rest of the
    /// day.
    pub fn start_day(&mut self, problem: &BuildingProblem, warm_starts: &[Vec<Command>]) {
        let futures = self.futures(problem);
        let slots = problem.slots_left().max(1);
        let bounds = problem.action_bounds();
        let centre = bounds.denormalize(&[0.0, 0.0]);
        let centre = Some([centre[0], centre[1]]);
        let mut plans: Vec<Vec<Command>> = warm_starts.iter().map(|p| Self::fit(p, slots, centre)).collect();
        plans.extend(self.grid(&bounds).into_iter().map(|a| vec![Some(a); slots]));
        plans.push(vec![centre; slots]);
        plans.push(vec![None; slots]);
        let scored: Vec<f64> = plans
            .par_iter()
            .map(|p| Self::rollout(problem, &futures, p.iter().copied()))
            .collect();
        let (best, reward) =
            scored.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |(bi, br), (i, &r)| if r > br { (i, r) } else { (bi, br) },
            );
        self.incumbent = Some(Incumbent {
            actions: plans.swap_remove(best),
            reward,
        });
    }

    /// Scores the heads `heads` (each followed by `tail`) in parallel, appends them to `scored`
    /// and keeps the `keep` best, best first (ties keep their order, so the result is
    /// deterministic and an earlier candidate, the incumbent first, wins a tie).
    fn score_into(
        problem: &BuildingProblem,
        futures: &[Simulator],
        tail: &[Command],
        heads: Vec<Vec<Command>>,
        scored: &mut Vec<Scored>,
        keep: usize,
    ) {
        scored.par_extend(heads.into_par_iter().map(|head| {
            let reward = Self::rollout(problem, futures, head.iter().chain(tail).copied());
            (reward, head)
        }));
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        scored.truncate(keep);
    }

    /// What to do now: a set-point pair (physical units), or `None` for the HVAC off.
    pub fn act(&mut self, problem: &BuildingProblem) -> Command {
        let slots = problem.slots_left().max(1);
        match &self.incumbent {
            Some(i) if i.actions.len() == slots => {}
            // A plan of another length (the episode was not started with `start_day`): it is
            // still a warm start.
            Some(i) => {
                let warm = [i.actions.clone()];
                self.start_day(problem, &warm);
            }
            None => self.start_day(problem, &[]),
        }
        let mut incumbent = self.incumbent.take().expect("set above");
        let futures = self.futures(problem);
        if self.config.foresight != Foresight::Occupants {
            // The futures are new at every slot: the incumbent's reward is re-scored on them.
            incumbent.reward = Self::rollout(problem, &futures, incumbent.actions.iter().copied());
        }
        let bounds = problem.action_bounds();
        let h = self.config.horizon.min(slots);
        let tail = &incumbent.actions[h..];
        let keep = self.config.elites;
        // The incumbent competes with its known reward, ahead of everything else; the elites of
        // each round compete in the next, so `elites[0]` is always the best plan found so far.
        let mut elites: Vec<Scored> = vec![(incumbent.reward, incumbent.actions[..h].to_vec())];
        let mut constant_heads: Vec<Vec<Command>> =
            self.grid(&bounds).into_iter().map(|a| vec![Some(a); h]).collect();
        constant_heads.push(vec![None; h]);
        Self::score_into(problem, &futures, tail, constant_heads, &mut elites, keep);
        let normalized = |head: &[Command]| -> Vec<f64> {
            let mut out = Vec::with_capacity(2 * head.len());
            let mut u = [0.0f32; 2];
            for command in head {
                match command {
                    Some(a) => {
                        bounds.normalize_into(a, &mut u);
                        out.extend(u.iter().map(|&x| f64::from(x).clamp(-1.0, 1.0)));
                    }
                    None => out.extend([1.0, 1.0]),
                }
            }
            out
        };
        let n = 2 * h;
        let mut mean = normalized(&elites[0].1);
        let mut std = vec![self.config.initial_std; n];
        for _ in 0..self.config.iterations {
            let heads: Vec<Vec<Command>> = (0..self.config.population)
                .map(|_| {
                    let u: Vec<f32> = (0..n)
                        .map(|k| {
                            let z: f64 = StandardNormal.sample(&mut self.rng);
                            (mean[k] + std[k] * z).clamp(-1.0, 1.0) as f32
                        })
                        .collect();
                    u.chunks_exact(2)
                        .map(|s| {
                            let a = bounds.denormalize(s);
                            Some([a[0], a[1]])
                        })
                        .collect()
                })
                .collect();
            Self::score_into(problem, &futures, tail, heads, &mut elites, keep);
            let points: Vec<Vec<f64>> = elites.iter().map(|e| normalized(&e.1)).collect();
            for k in 0..n {
                let m = points.iter().map(|p| p[k]).sum::<f64>() / points.len() as f64;
                let v = points.iter().map(|p| (p[k] - m).powi(2)).sum::<f64>() / points.len() as f64;
                mean[k] = m;
                std[k] = v.sqrt().max(0.02);
            }
        }
        let (reward, head) = elites.swap_remove(0);
        let mut actions = head;
        actions.extend_from_slice(tail);
        let now = actions[0];
        let first = Self::rollout(problem, &futures, std::iter::once(now));
        // Shift by one slot: what remains is the plan, and the reward, of the rest of the day.
        actions.remove(0);
        self.incumbent = (!actions.is_empty()).then_some(Incumbent {
            actions,
            reward: reward - first,
        });
        now
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::building::{test_problem, BuildingProblemConfig, ComfortSlots};

    fn problem() -> BuildingProblem {
        test_problem(BuildingProblemConfig {
            comfort_slots: ComfortSlots::Occupied,
            ..BuildingProblemConfig::default()
        })
    }

    fn small() -> OracleConfig {
        OracleConfig {
            population: 12,
            iterations: 2,
            grid_levels: 3,
            ..OracleConfig::default()
        }
    }

    /// Runs a day with a controller and returns its reward and its set-points.
    fn run_day(
        problem: &BuildingProblem,
        day: u64,
        mut controller: impl FnMut(&BuildingProblem, usize) -> Command,
    ) -> (Vec<f64>, Vec<Command>) {
        let mut p = problem.clone();
        p.reset_to_day(day);
        let (mut rewards, mut actions) = (Vec::new(), Vec::new());
        for slot in 0.. {
            let command = controller(&p, slot);
            actions.push(command);
            let step = p.step_command(command.map(|a| p.setpoint(&a)));
            rewards.push(p.last_outcome().unwrap().reward);
            if step.done() {
                break;
            }
        }
        (rewards, actions)
    }

    #[test]
    fn the_grid_spans_the_bounds() {
        let oracle = Oracle::new(OracleConfig {
            grid_levels: 3,
            ..OracleConfig::default()
        });
        let grid = oracle.grid(&problem().action_bounds());
        assert_eq!(grid.len(), 9);
        assert!(grid.contains(&[18.0, 80.0]) && grid.contains(&[30.0, 40.0]) && grid.contains(&[24.0, 60.0]));
    }

    /// The warm start the oracle is given is the floor of its day: a day plan it was handed is
    /// never beaten, and the reward it promises is the reward it gets.
    #[test]
    fn a_warm_start_is_never_beaten_and_the_promise_is_kept() {
        let problem = problem();
        let day = 200;
        // A wandering controller no grid point matches.
        let (warm_rewards, warm) = run_day(&problem, day, |_, k| {
            Some([22.5 + 2.0 * ((k as f32) * 0.4).sin(), 52.0 + (k % 5) as f32])
        });
        let warm_reward: f64 = warm_rewards.iter().sum();
        let mut oracle = Oracle::new(small());
        let mut promised = None;
        let (rewards, _) = run_day(&problem, day, |p, slot| {
            if slot == 0 {
                oracle.start_day(p, std::slice::from_ref(&warm));
                assert!(oracle.promised_reward().unwrap() >= warm_reward - 1e-9);
            }
            let a = oracle.act(p);
            if slot == 0 {
                promised = oracle.promised_reward();
            }
            a
        });
        let reward: f64 = rewards.iter().sum();
        assert_eq!(rewards.len(), 48);
        assert!(reward >= warm_reward - 1e-9, "{reward} < {warm_reward}");
        // After the first slot the incumbent promised the rest of the day; the day delivered at
        // least that.
        let rest: f64 = rewards[1..].iter().sum();
        let promised = promised.unwrap();
        assert!(rest >= promised - 1e-9, "{rest} < {promised}");
    }

    /// A rule that turns the HVAC off outside occupied hours and pre-cools before arrival: the
    /// oracle can turn it off too, so the rule's day is its floor.
    #[test]
    fn a_warm_start_with_the_hvac_off_is_never_beaten() {
        let problem = problem();
        let day = 150;
        let rule = crate::agent::setback::SetbackRule {
            t_set_c: 25.0,
            rh_set_pct: 60.0,
            unoccupied: crate::agent::setback::Unoccupied::Off,
            lead_slots: 4,
        };
        let (warm_rewards, warm) = run_day(&problem, day, |p, _| {
            rule.command_for(p)
                .map(|sp| [sp.t_set_c as f32, sp.rh_set_pct as f32])
        });
        assert!(
            warm.contains(&None) && warm.iter().any(Option::is_some),
            "a mixed day"
        );
        let warm_reward: f64 = warm_rewards.iter().sum();
        let mut oracle = Oracle::new(small());
        let (rewards, plan) = run_day(&problem, day, |p, slot| {
            if slot == 0 {
                oracle.start_day(p, std::slice::from_ref(&warm));
            }
            oracle.act(p)
        });
        let reward: f64 = rewards.iter().sum();
        assert!(reward >= warm_reward - 1e-9, "{reward} < {warm_reward}");
        assert!(
            plan.contains(&None),
            "the oracle keeps the HVAC off where that pays"
        );
    }

    /// The problem of `test_problem` with the occupants drawn from seed `seed` (or at the
    /// schedule's rounded means when not `stochastic`).
    fn problem_with_occupants(seed: u64, stochastic: bool) -> BuildingProblem {
        let mut building = crate::sim::building::BuildingConfig::paper_lab();
        building.occupancy.stochastic = stochastic;
        let sim = Simulator::new(&building, crate::sim::weather::Weather::synthetic(0), seed).unwrap();
        let config = BuildingProblemConfig {
            comfort_slots: ComfortSlots::Occupied,
            ..BuildingProblemConfig::default()
        };
        BuildingProblem::new(sim, std::sync::Arc::new(crate::comfort::Pmv), config, 0).unwrap()
    }

    fn schedule_only(futures: usize) -> OracleConfig {
        OracleConfig {
            foresight: Foresight::Schedule { futures },
            ..small()
        }
    }

    /// Two days alike in everything but the occupants to come: the oracle plans them apart,
    /// the planner that knows only the schedule cannot.
    #[test]
    fn a_planner_without_foresight_does_not_see_the_occupants_to_come() {
        let day = 200;
        let plan = |seed: u64, config: OracleConfig| {
            let mut problem = problem_with_occupants(seed, true);
            problem.reset_to_day(day);
            assert_eq!(problem.current().occupants, 0, "nobody at midnight");
            let mut planner = Oracle::new(config);
            (planner.act(&problem), planner.incumbent)
        };
        let (a, b) = (plan(1, OracleConfig::default()), plan(2, OracleConfig::default()));
        assert_ne!(
            a.1.unwrap().reward,
            b.1.unwrap().reward,
            "the oracle knows the day's occupants"
        );
        assert_eq!(plan(1, schedule_only(3)), plan(2, schedule_only(3)));
    }

    /// Where the occupants follow the schedule exactly, every drawn future is the day itself and
    /// the planner that knows only the schedule plans as the oracle does.
    #[test]
    fn without_chance_in_the_occupants_the_schedule_is_foresight() {
        let problem = problem_with_occupants(0, false);
        let day = |config: OracleConfig| {
            let mut planner = Oracle::new(config);
            run_day(&problem, 150, |p, _| planner.act(p))
        };
        assert_eq!(day(schedule_only(2)), day(small()));
    }

    #[test]
    fn the_plan_does_not_depend_on_the_thread_count() {
        let mut problem = problem();
        problem.reset_to_day(200);
        let plan_with = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut oracle = Oracle::new(small());
            pool.install(|| (oracle.act(&problem), oracle.incumbent.clone()))
        };
        assert_eq!(plan_with(1), plan_with(2));
    }

    #[test]
    fn a_short_horizon_is_raised_to_six_slots() {
        let oracle = Oracle::new(OracleConfig {
            horizon: 2,
            ..OracleConfig::default()
        });
        assert_eq!(oracle.config.horizon, 6);
    }
}
