//! The best constant set-point pair: the tuning a commissioning engineer does before handing a
//! building over. Every pair of a grid inside the problem's set-point bounds is run on validation
//! days (training days spread over the year, as policy selection uses), pairs that break the
//! humidity limit in more than a tolerated share of occupied slots are set aside, and the pair
//! with the best mean daily reward wins. The winner is then a [`super::fixed::FixedRule`] like
//! any other; only its set-points were chosen on data.

use rayon::prelude::*;

use crate::env::building::BuildingProblem;
use crate::sim::env::SetPoint;

/// How the grid is laid and what the humidity limit tolerates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BestFixedConfig {
    /// Grid step of the temperature set-point, K.
    pub t_step_c: f64,
    /// Grid step of the humidity set-point, %.
    pub rh_step_pct: f64,
    /// Validation days, spread evenly over the training days.
    pub days: usize,
    /// Largest share of occupied slots a pair may leave beyond the humidity limit.
    pub max_occupied_humidity_violation_share: f64,
}

impl Default for BestFixedConfig {
    /// A 0.5 K × 5 % grid on 36 training days, the humidity limit kept in 99 % of occupied slots.
    fn default() -> Self {
        Self {
            t_step_c: 0.5,
            rh_step_pct: 5.0,
            days: 36,
            max_occupied_humidity_violation_share: 0.01,
        }
    }
}

/// How one pair did on the validation days.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Candidate {
    /// Temperature set-point, °C.
    pub t_set_c: f64,
    /// Humidity set-point, %.
    pub rh_set_pct: f64,
    /// Mean reward per validation day.
    pub mean_reward: f64,
    /// Share of occupied slots beyond the humidity limit.
    pub occupied_humidity_violation_share: f64,
}

/// Why no pair could be chosen.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BestFixedError {
    /// A setting is out of range.
    #[error("invalid best-fixed setting: {0}")]
    Invalid(String),
    /// Every pair of the grid breaks the humidity limit too often.
    #[error(
        "no constant set-point pair keeps the humidity limit in all but {max_share} of occupied slots \
         (the best leaves {best_share:.3} beyond it); lower the humidity set-point bounds or relax the limit"
    )]
    NoneWithinHumidityLimit {
        /// The tolerated share.
        max_share: f64,
        /// The lowest share any pair reached.
        best_share: f64,
    },
}

/// What the search found: the chosen pair and every pair it tried, in grid order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BestFixed {
    /// The chosen pair.
    pub chosen: Candidate,
    /// Every pair of the grid.
    pub candidates: Vec<Candidate>,
    /// The validation days.
    pub days: Vec<u64>,
}

/// The grid values from `lo` to `hi` (both included when the step lands on `hi`).
pub(super) fn grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step + 1e-9).floor() as usize;
    (0..=n).map(|i| lo + step * i as f64).collect()
}

/// Runs a constant action on `days`: mean reward per day and the share of occupied slots beyond
/// the humidity limit.
fn score(problem: &BuildingProblem, action: [f32; 2], days: &[u64]) -> (f64, f64) {
    let setpoint = problem.setpoint(&action);
    score_commands(problem, days, |_| Some(setpoint))
}

/// Runs a rule that commands the HVAC (a set-point, or `None` for off) on `days` of a clone of
/// `problem`: mean reward per day and the share of occupied slots beyond the humidity limit. The
/// one scoring of every rule search.
pub(super) fn score_commands(
    problem: &BuildingProblem,
    days: &[u64],
    mut command: impl FnMut(&BuildingProblem) -> Option<SetPoint>,
) -> (f64, f64) {
    let mut problem = problem.clone();
    let (mut reward, mut occupied, mut humid) = (0.0, 0usize, 0usize);
    for &day in days {
        problem.reset_to_day(day);
        loop {
            let step = problem.step_command(command(&problem));
            let outcome = problem.last_outcome().expect("stepped");
            reward += outcome.reward;
            if outcome.occupied {
                occupied += 1;
                humid += usize::from(outcome.humidity_exceeded);
            }
            if step.done() {
                break;
            }
        }
    }
    let share = if occupied == 0 {
        0.0
    } else {
        humid as f64 / occupied as f64
    };
    (reward / days.len().max(1) as f64, share)
}

impl BestFixedConfig {
    /// Checks the steps, days and tolerated share.
    pub fn validate(&self) -> Result<(), BestFixedError> {
        let positive = |v: f64| v > 0.0 && v.is_finite();
        if !(positive(self.t_step_c) && positive(self.rh_step_pct)) {
            return Err(BestFixedError::Invalid(format!(
                "t_step_c and rh_step_pct must be positive, got {} and {}",
                self.t_step_c, self.rh_step_pct
            )));
        }
        if self.days == 0 || !(0.0..=1.0).contains(&self.max_occupied_humidity_violation_share) {
            return Err(BestFixedError::Invalid(
                "days must be positive and max_occupied_humidity_violation_share in [0, 1]".into(),
            ));
        }
        Ok(())
    }
}

/// Searches the grid on the problem's validation days (the problem itself is not stepped).
pub fn search(problem: &BuildingProblem, config: &BestFixedConfig) -> Result<BestFixed, BestFixedError> {
    config.validate()?;
    let days = problem.config().layout.validation_days(config.days);
    let (t_lo, t_hi) = problem.config().t_set_bounds_c;
    let (rh_lo, rh_hi) = problem.config().rh_set_bounds_pct;
    let pairs: Vec<(f64, f64)> = grid(t_lo, t_hi, config.t_step_c)
        .into_iter()
        .flat_map(|t| {
            grid(rh_lo, rh_hi, config.rh_step_pct)
                .into_iter()
                .map(move |rh| (t, rh))
        })
        .collect();
    let candidates: Vec<Candidate> = pairs
        .par_iter()
        .map(|&(t, rh)| {
            let (mean_reward, share) = score(problem, [t as f32, rh as f32], &days);
            Candidate {
                t_set_c: t,
                rh_set_pct: rh,
                mean_reward,
                occupied_humidity_violation_share: share,
            }
        })
        .collect();
    let chosen = choose(&candidates, config.max_occupied_humidity_violation_share, |c| {
        (c.mean_reward, c.occupied_humidity_violation_share)
    })?;
    Ok(BestFixed {
        chosen,
        candidates,
        days,
    })
}

/// The candidate with the best reward among those within the humidity limit (`score` gives a
/// candidate's mean reward and occupied humidity-violation share): the one choice of every rule
/// search. The first of equal rewards in grid order wins, so the choice does not depend on
/// scheduling; with none within the limit, the error names the closest share.
pub(super) fn choose<T: Copy>(
    candidates: &[T],
    max_share: f64,
    score: impl Fn(&T) -> (f64, f64),
) -> Result<T, BestFixedError> {
    candidates
        .iter()
        .filter(|c| score(c).1 <= max_share)
        .fold(None::<&T>, |best, c| match best {
            Some(b) if score(b).0 >= score(c).0 => Some(b),
            _ => Some(c),
        })
        .copied()
        .ok_or_else(|| BestFixedError::NoneWithinHumidityLimit {
            max_share,
            best_share: candidates
                .iter()
                .map(|c| score(c).1)
                .fold(f64::INFINITY, f64::min),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::fixed::FixedRule;
    use crate::agent::Agent;
    use crate::env::building::{test_problem, BuildingProblemConfig};
    use crate::env::Environment;

    /// A 1 K × 10 % grid on three days, the humidity limit not enforced.
    fn small_grid() -> BestFixedConfig {
        BestFixedConfig {
            t_step_c: 1.0,
            rh_step_pct: 10.0,
            days: 3,
            max_occupied_humidity_violation_share: 1.0,
        }
    }

    fn small_problem() -> BuildingProblem {
        test_problem(BuildingProblemConfig {
            t_set_bounds_c: (23.0, 26.0),
            rh_set_bounds_pct: (50.0, 70.0),
            ..BuildingProblemConfig::default()
        })
    }

    #[test]
    fn the_grid_covers_the_bounds_in_steps() {
        assert_eq!(grid(23.0, 26.0, 1.0), [23.0, 24.0, 25.0, 26.0]);
        assert_eq!(grid(50.0, 70.0, 15.0), [50.0, 65.0]);
    }

    /// The search's choice is what a brute-force run of every pair as a fixed rule, through the
    /// generic episode runner, finds.
    #[test]
    fn the_search_finds_what_brute_force_finds() {
        let problem = small_problem();
        let config = small_grid();
        let found = search(&problem, &config).unwrap();
        assert_eq!(found.candidates.len(), 4 * 3);
        let mut best: Option<(f64, f64, f64)> = None;
        for t in [23.0, 24.0, 25.0, 26.0] {
            for rh in [50.0, 60.0, 70.0] {
                let mut rule = FixedRule::new(vec![t as f32, rh as f32]);
                let mut total = 0.0;
                for &day in &found.days {
                    let mut p = problem.clone();
                    p.reset_to_day(day);
                    let mut obs = p.features(p.current());
                    loop {
                        let step = p.step(&rule.act(&obs, false));
                        total += f64::from(step.reward);
                        if step.done() {
                            break;
                        }
                        obs = step.observation;
                    }
                }
                let mean = total / found.days.len() as f64;
                if best.is_none_or(|(_, _, r)| mean > r) {
                    best = Some((t, rh, mean));
                }
            }
        }
        let (t, rh, reward) = best.unwrap();
        assert_eq!((found.chosen.t_set_c, found.chosen.rh_set_pct), (t, rh));
        // Rewards are summed as f32 by the episode loop and as f64 by the search.
        assert!(
            (found.chosen.mean_reward - reward).abs() < 1e-3,
            "{} {reward}",
            found.chosen.mean_reward
        );
    }

    #[test]
    fn pairs_beyond_the_humidity_limit_are_set_aside() {
        let problem = small_problem();
        let loose = small_grid();
        let strict = BestFixedConfig {
            max_occupied_humidity_violation_share: 0.01,
            ..loose
        };
        let loose = search(&problem, &loose).unwrap();
        let strict = search(&problem, &strict).unwrap();
        assert!(strict.chosen.occupied_humidity_violation_share <= 0.01);
        assert!(strict.chosen.mean_reward <= loose.chosen.mean_reward);
        // The humid pairs (70 % RH) do break the limit, so the filter is not empty.
        assert!(loose
            .candidates
            .iter()
            .any(|c| c.rh_set_pct == 70.0 && c.occupied_humidity_violation_share > 0.5));
    }

    #[test]
    fn only_humid_pairs_give_an_error_naming_the_limit() {
        let problem = test_problem(BuildingProblemConfig {
            t_set_bounds_c: (26.0, 27.0),
            rh_set_bounds_pct: (75.0, 80.0),
            ..BuildingProblemConfig::default()
        });
        let config = BestFixedConfig {
            t_step_c: 1.0,
            rh_step_pct: 5.0,
            days: 2,
            max_occupied_humidity_violation_share: 0.01,
        };
        let err = search(&problem, &config).unwrap_err();
        assert!(
            matches!(err, BestFixedError::NoneWithinHumidityLimit { .. }),
            "{err}"
        );
        assert!(err.to_string().contains("humidity limit"));
        let bad = BestFixedConfig {
            t_step_c: 0.0,
            ..config
        };
        assert!(matches!(search(&problem, &bad), Err(BestFixedError::Invalid(_))));
    }
}
