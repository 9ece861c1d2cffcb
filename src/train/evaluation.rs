//! The trained policy against the fixed rule on test days of its own problem, recorded at the end
//! of training as `evaluation.json`: what the policy is expected to save, measured in simulation
//! on days it never trained on. `setpoint train` and the service's training jobs write it the same
//! way; the service's savings view (`GET /savings`) shows it beside what the fleet measured.

use serde::{Deserialize, Serialize};

use crate::agent::fixed::FixedRule;
use crate::agent::Agent;
use crate::env::building::BuildingProblem;
use crate::env::metrics::{evaluate_building, BuildingMetrics};

/// Test days of the recorded evaluation: the first four weeks of test days in calendar order
/// (the order `setpoint evaluate` takes them), enough for a figure that varies little from
/// week to week, few enough that a short training job does not wait on it.
pub const EVALUATION_DAYS: usize = 28;

/// One controller's figures over the evaluation's test days.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerFigures {
    /// HVAC electricity over the days, kWh.
    pub hvac_kwh: f64,
    /// HVAC electricity per day, kWh.
    pub kwh_per_day: f64,
    /// Mean |sensation| over the slots the comfort term counts.
    pub mean_abs_comfort: f64,
    /// Share of occupied slots with |sensation| above the threshold D.
    pub occupied_violation_share: f64,
    /// Mean PPD over occupied slots, %.
    pub mean_ppd: f64,
    /// Mean return per day under the problem's reward.
    pub mean_reward: f64,
}

impl ControllerFigures {
    fn from_metrics(m: &BuildingMetrics) -> Self {
        Self {
            hvac_kwh: m.hvac_kwh,
            kwh_per_day: m.hvac_kwh / m.episodes.max(1) as f64,
            mean_abs_comfort: m.mean_abs_comfort,
            occupied_violation_share: m.occupied_violation_share,
            mean_ppd: m.mean_ppd,
            mean_reward: m.mean_reward,
        }
    }
}

/// The policy and the fixed rule on the same test days of the same simulated building.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyEvaluation {
    /// Test days simulated (each controller sees the same days, weather and occupancy).
    pub test_days: usize,
    /// The fixed rule's temperature set-point, °C.
    pub fixed_t_set_c: f64,
    /// The fixed rule's humidity set-point, %.
    pub fixed_rh_set_pct: f64,
    /// The comfort threshold D of the problem.
    pub threshold: f64,
    /// The trained policy (greedy).
    pub policy: ControllerFigures,
    /// The fixed rule.
    pub fixed: ControllerFigures,
    /// Electricity saved against the fixed rule, % of the rule's (negative: the policy uses more).
    pub energy_saving_pct: f64,
}

/// Runs the greedy `agent` and the building's default fixed rule (24 °C, 60 %) on the first
/// `days` test days of `problem` (fewer when it has fewer).
pub fn against_fixed(problem: &mut BuildingProblem, agent: &mut dyn Agent, days: usize) -> PolicyEvaluation {
    let days = days.min(problem.test_episodes()).max(1);
    let learned = evaluate_building(problem, agent.name(), days, |_, obs, _| agent.act(obs, false));
    let mut rule = FixedRule::building_default();
    let (fixed_t_set_c, fixed_rh_set_pct) = {
        let action = rule.act(&[], false);
        (f64::from(action[0]), f64::from(action[1]))
    };
    let fixed = evaluate_building(problem, "fixed", days, |_, obs, _| rule.act(obs, false));
    let (policy, fixed) = (
        ControllerFigures::from_metrics(&learned),
        ControllerFigures::from_metrics(&fixed),
    );
    let energy_saving_pct = if fixed.hvac_kwh > 0.0 {
        100.0 * (fixed.hvac_kwh - policy.hvac_kwh) / fixed.hvac_kwh
    } else {
        0.0
    };
    PolicyEvaluation {
        test_days: days,
        fixed_t_set_c,
        fixed_rh_set_pct,
        threshold: problem.config().threshold,
        policy,
        fixed,
        energy_saving_pct,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fixed_rule_against_itself_saves_nothing() {
        let spec = crate::train::ProblemSpec::paper(1, "pmv");
        let mut problem = spec.build_named().unwrap();
        let mut same = FixedRule::building_default();
        let e = against_fixed(&mut problem, &mut same, 2);
        assert_eq!(e.test_days, 2);
        assert_eq!(e.policy, e.fixed, "the same controller on the same days");
        assert_eq!(e.energy_saving_pct, 0.0);
        assert!(e.fixed.hvac_kwh > 0.0, "{e:?}");
        assert!((e.fixed.kwh_per_day - e.fixed.hvac_kwh / 2.0).abs() < 1e-12);
        assert_eq!((e.fixed_t_set_c, e.fixed_rh_set_pct), (24.0, 60.0));
    }
}
