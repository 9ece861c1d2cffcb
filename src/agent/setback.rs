//! The occupancy-scheduled rule every building management system runs: comfort set-points while
//! the building's schedule has people in it, a set-back or the HVAC off outside those hours, and
//! an optimal start that brings the plant on a lead time before the schedule's first occupied
//! slot, so the zone is pre-cooled (and dried) when people arrive.
//!
//! Its parameters are tuned on the training days as [`super::best_fixed`] tunes its constant:
//! every combination of an occupied set-point pair (the same grid inside the problem's bounds),
//! an unoccupied mode and a lead time is run on the validation days
//! ([`crate::env::building::DayLayout::validation_days`]), combinations that leave the humidity
//! limit broken in more than the tolerated share of occupied slots are set aside, and the best
//! mean daily reward wins (the first in grid order among equals).

use rayon::prelude::*;

use super::best_fixed::{choose, grid, score_commands, BestFixedConfig, BestFixedError};
use crate::env::building::BuildingProblem;
use crate::sim::env::SetPoint;
use crate::sim::Environment as Simulator;

/// What the HVAC does outside the scheduled hours.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unoccupied {
    /// Off: no fan, no coil, no dehumidification; the zone floats.
    Off,
    /// Held at a set-back set-point pair (a warmer cooling set-point and a higher humidity).
    SetBack {
        /// Cooling set-point, °C.
        t_set_c: f64,
        /// Humidity set-point, %.
        rh_set_pct: f64,
    },
}

/// A scheduled rule: its occupied set-points, what it does outside the schedule and its start
/// lead time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetbackRule {
    /// Cooling set-point while occupied, °C.
    pub t_set_c: f64,
    /// Humidity set-point while occupied, %.
    pub rh_set_pct: f64,
    /// Outside the scheduled hours.
    pub unoccupied: Unoccupied,
    /// Slots before the first scheduled occupied slot at which the occupied set-points start.
    pub lead_slots: u64,
}

impl SetbackRule {
    /// The command for a slot: the occupied set-points when the schedule has people in this slot
    /// or in one of the next `lead_slots`, otherwise the set-back (`None`: the HVAC off).
    pub fn command(&self, sim: &Simulator, slot_idx: u64) -> Option<SetPoint> {
        let on = (slot_idx..=slot_idx + self.lead_slots).any(|s| sim.scheduled_occupancy(s) > 0.0);
        if on {
            return Some(SetPoint {
                t_set_c: self.t_set_c,
                rh_set_pct: self.rh_set_pct,
            });
        }
        match self.unoccupied {
            Unoccupied::Off => None,
            Unoccupied::SetBack { t_set_c, rh_set_pct } => Some(SetPoint { t_set_c, rh_set_pct }),
        }
    }

    /// The command for the slot the problem is about to simulate.
    pub fn command_for(&self, problem: &BuildingProblem) -> Option<SetPoint> {
        self.command(problem.simulator(), problem.current().slot_idx)
    }
}

/// The search: the occupied grid and humidity rule of best-fixed, the unoccupied modes and the
/// lead times.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetbackConfig {
    /// Grid of the occupied set-points, validation days and the humidity rule.
    pub occupied: BestFixedConfig,
    /// Start lead times tried, slots.
    pub lead_slots: Vec<u64>,
    /// Also try a set-back at the upper set-point bounds instead of the HVAC off.
    pub try_setback_at_upper_bounds: bool,
}

impl Default for SetbackConfig {
    /// Best-fixed's grid, lead times of 0 to 3 h in hours, the HVAC off or set back to the
    /// upper bounds.
    fn default() -> Self {
        Self {
            occupied: BestFixedConfig::default(),
            lead_slots: vec![0, 2, 4, 6],
            try_setback_at_upper_bounds: true,
        }
    }
}

/// How one rule did on the validation days.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetbackCandidate {
    /// The rule.
    pub rule: SetbackRule,
    /// Mean reward per validation day.
    pub mean_reward: f64,
    /// Share of occupied slots beyond the humidity limit.
    pub occupied_humidity_violation_share: f64,
}

/// What the search found: the chosen rule and every rule it tried, in grid order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Setback {
    /// The chosen rule.
    pub chosen: SetbackCandidate,
    /// Every rule of the grid.
    pub candidates: Vec<SetbackCandidate>,
    /// The validation days.
    pub days: Vec<u64>,
}

/// Runs a rule on `days`: mean reward per day and the share of occupied slots beyond the
/// humidity limit.
pub fn score(problem: &BuildingProblem, rule: &SetbackRule, days: &[u64]) -> (f64, f64) {
    score_commands(problem, days, |p| rule.command_for(p))
}

/// Every rule of the search, in grid order: temperature, humidity, unoccupied mode, lead time.
pub fn rules(problem: &BuildingProblem, config: &SetbackConfig) -> Vec<SetbackRule> {
    let c = problem.config();
    let (t_lo, t_hi) = c.t_set_bounds_c;
    let (rh_lo, rh_hi) = c.rh_set_bounds_pct;
    let mut modes = vec![Unoccupied::Off];
    if config.try_setback_at_upper_bounds {
        modes.push(Unoccupied::SetBack {
            t_set_c: t_hi,
            rh_set_pct: rh_hi,
        });
    }
    let mut rules = Vec::new();
    for t in grid(t_lo, t_hi, config.occupied.t_step_c) {
        for rh in grid(rh_lo, rh_hi, config.occupied.rh_step_pct) {
            for &unoccupied in &modes {
                for &lead_slots in &config.lead_slots {
                    rules.push(SetbackRule {
                        t_set_c: t,
                        rh_set_pct: rh,
                        unoccupied,
                        lead_slots,
                    });
                }
            }
        }
    }
    rules
}

/// Searches the rules on the problem's validation days (the problem itself is not stepped).
pub fn search(problem: &BuildingProblem, config: &SetbackConfig) -> Result<Setback, BestFixedError> {
    config.occupied.validate()?;
    if config.lead_slots.is_empty() || config.lead_slots.iter().any(|&l| l > 48) {
        return Err(BestFixedError::Invalid(format!(
            "lead_slots must list 0 to 48 slots, got {:?}",
            config.lead_slots
        )));
    }
    let days = problem.config().layout.validation_days(config.occupied.days);
    let candidates: Vec<SetbackCandidate> = rules(problem, config)
        .par_iter()
        .map(|rule| {
            let (mean_reward, share) = score(problem, rule, &days);
            SetbackCandidate {
                rule: *rule,
                mean_reward,
                occupied_humidity_violation_share: share,
            }
        })
        .collect();
    let chosen = choose(
        &candidates,
        config.occupied.max_occupied_humidity_violation_share,
        |c| (c.mean_reward, c.occupied_humidity_violation_share),
    )?;
    Ok(Setback {
        chosen,
        candidates,
        days,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::building::{test_problem, BuildingProblemConfig, ComfortSlots};

    fn small_problem() -> BuildingProblem {
        test_problem(BuildingProblemConfig {
            comfort_slots: ComfortSlots::Occupied,
            t_set_bounds_c: (23.0, 26.0),
            rh_set_bounds_pct: (50.0, 70.0),
            ..BuildingProblemConfig::default()
        })
    }

    fn small_search() -> SetbackConfig {
        SetbackConfig {
            occupied: BestFixedConfig {
                t_step_c: 1.5,
                rh_step_pct: 10.0,
                days: 3,
                max_occupied_humidity_violation_share: 0.01,
            },
            lead_slots: vec![0, 3],
            try_setback_at_upper_bounds: true,
        }
    }

    #[test]
    fn the_rule_follows_the_schedule_with_its_lead_time() {
        let problem = small_problem();
        let sim = problem.simulator();
        let rule = SetbackRule {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
            unoccupied: Unoccupied::Off,
            lead_slots: 2,
        };
        // Day 1 of the paper's year is a Monday: people from 07:00 (slot 14) to 22:00 (slot 44).
        let monday = 48;
        assert_eq!(rule.command(sim, monday + 11), None);
        assert!(rule.command(sim, monday + 12).is_some(), "one hour early");
        assert!(rule.command(sim, monday + 30).is_some());
        assert_eq!(rule.command(sim, monday + 44), None);
        let set_back = SetbackRule {
            unoccupied: Unoccupied::SetBack {
                t_set_c: 28.0,
                rh_set_pct: 70.0,
            },
            ..rule
        };
        assert_eq!(set_back.command(sim, monday + 2).map(|s| s.t_set_c), Some(28.0));
    }

    /// The search's choice is what running every rule of the grid through the generic
    /// evaluation loop, one by one, finds.
    #[test]
    fn the_search_finds_what_brute_force_finds() {
        let problem = small_problem();
        let config = small_search();
        let found = search(&problem, &config).unwrap();
        // 3 temperatures × 3 humidities × 2 unoccupied modes × 2 lead times.
        assert_eq!(found.candidates.len(), 36);
        let mut best: Option<(SetbackRule, f64)> = None;
        for rule in rules(&problem, &config) {
            let (mut total, mut occupied, mut humid) = (0.0, 0usize, 0usize);
            for &day in &found.days {
                let mut p = problem.clone();
                p.reset_to_day(day);
                loop {
                    let command = rule.command(p.simulator(), p.current().slot_idx);
                    let step = p.step_command(command);
                    let outcome = p.last_outcome().unwrap();
                    total += f64::from(step.reward);
                    occupied += usize::from(outcome.occupied);
                    humid += usize::from(outcome.occupied && outcome.humidity_exceeded);
                    if step.done() {
                        break;
                    }
                }
            }
            let mean = total / found.days.len() as f64;
            let feasible = humid as f64 <= 0.01 * occupied as f64;
            if feasible && best.is_none_or(|(_, r)| mean > r) {
                best = Some((rule, mean));
            }
        }
        let (rule, reward) = best.unwrap();
        assert_eq!(found.chosen.rule, rule);
        // Rewards are summed as f32 by the episode loop and as f64 by the search.
        assert!((found.chosen.mean_reward - reward).abs() < 1e-3);
    }

    #[test]
    fn bad_lead_times_are_named() {
        let problem = small_problem();
        let config = SetbackConfig {
            lead_slots: vec![],
            ..small_search()
        };
        let err = search(&problem, &config).unwrap_err();
        assert!(err.to_string().contains("lead_slots"), "{err}");
    }
}
