//! What an evaluation of a building controller reports: electricity, cooling load, comfort
//! statistics, PPD, the BOPTEST thermal-discomfort integral and the indoor humidity against the
//! problem's limit, accumulated slot by slot.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::building::{BuildingProblem, SlotOutcome, Split};
use super::{Environment, Step};
use crate::comfort::ComfortModel;
use crate::sim::env::SetPoint;

/// ISO 7730 predicted percentage dissatisfied for a sensation on the seven-point scale, %.
pub fn ppd_from_sensation(m: f64) -> f64 {
    100.0 - 95.0 * (-0.03353 * m.powi(4) - 0.2179 * m * m).exp()
}

/// Summary of a controller over test episodes.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuildingMetrics {
    /// Controller name.
    pub agent: String,
    /// Episodes (days) evaluated.
    pub episodes: usize,
    /// Slots evaluated.
    pub slots: usize,
    /// Mean episode return.
    pub mean_reward: f64,
    /// HVAC electricity over the evaluation, kWh.
    pub hvac_kwh: f64,
    /// HVAC electricity per m² of floor, kWh/m².
    pub hvac_kwh_per_m2: f64,
    /// Coil cooling load (sensible + latent), kWh thermal.
    pub cooling_load_kwh: f64,
    /// Mean predicted sensation over the slots whose comfort counts.
    pub mean_comfort: f64,
    /// Mean |sensation| over the slots whose comfort counts.
    pub mean_abs_comfort: f64,
    /// Share of the comfort-counted slots with |M| > D.
    pub violation_share: f64,
    /// Share of the occupied slots with |M| > D.
    pub occupied_violation_share: f64,
    /// Mean PPD over occupied slots, %.
    pub mean_ppd: f64,
    /// BOPTEST-style thermal discomfort: ∫ distance of T_in outside the comfort band over
    /// occupied time, K·h.
    pub tdis_kh: f64,
    /// Mean temperature set-point applied, °C.
    pub mean_t_set_c: f64,
    /// Mean humidity set-point applied, %.
    pub mean_rh_set_pct: f64,
    /// Share of all slots that end beyond the problem's humidity limit.
    #[serde(default)]
    pub humidity_violation_share: f64,
    /// Share of the occupied slots that end beyond the humidity limit.
    #[serde(default)]
    pub occupied_humidity_violation_share: f64,
    /// Mean indoor relative humidity at the end of the slots, %.
    #[serde(default)]
    pub mean_rh_in_pct: f64,
    /// Highest indoor relative humidity at the end of a slot, %.
    #[serde(default)]
    pub max_rh_in_pct: f64,
    /// Mean humidity ratio of the room air at the end of the slots, kg/kg.
    #[serde(default)]
    pub mean_humidity_ratio: f64,
    /// The comfort figures under each independent judge, by model name (`pmv`, `bayesian_net`, …),
    /// whatever Φ the controller was trained with.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub judges: BTreeMap<String, JudgeKpis>,
}

/// The comfort figures of a controller under one comfort model, with the same meaning as the
/// top-level keys of [`BuildingMetrics`]. Under `pmv` a slot is also uncomfortable when its
/// humidity ratio is beyond the problem's limit (the ASHRAE 55 comfort zone is PMV within ±D and
/// a humidity ratio of at most 0.012 kg/kg).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JudgeKpis {
    /// Mean predicted sensation over the slots whose comfort counts.
    pub mean_comfort: f64,
    /// Share of the comfort-counted slots judged uncomfortable.
    pub violation_share: f64,
    /// Share of the occupied slots judged uncomfortable.
    pub occupied_violation_share: f64,
    /// Mean PPD over occupied slots, %.
    pub mean_ppd: f64,
}

/// Sums one judge's verdicts.
struct Judge {
    model: Arc<dyn ComfortModel>,
    humidity_counts: bool,
    counted: usize,
    sum_m: f64,
    violations: usize,
    occupied: usize,
    occupied_violations: usize,
    sum_ppd: f64,
}

impl Judge {
    fn new(model: Arc<dyn ComfortModel>) -> Self {
        Self {
            humidity_counts: model.name() == "pmv",
            model,
            counted: 0,
            sum_m: 0.0,
            violations: 0,
            occupied: 0,
            occupied_violations: 0,
            sum_ppd: 0.0,
        }
    }

    fn add(&mut self, problem: &BuildingProblem, outcome: &SlotOutcome) {
        let inputs = problem.comfort_inputs(&outcome.report.next);
        let m = self.model.sensation(&inputs);
        // A model that cannot answer counts as the scale's extreme, as in the reward.
        let m = if m.is_finite() { m.clamp(-3.0, 3.0) } else { 3.0 };
        let too_humid = self.humidity_counts
            && outcome.humidity_ratio > problem.config().humidity_limit.max_humidity_ratio;
        let violated = m.abs() > problem.config().threshold || too_humid;
        if outcome.comfort_counted {
            self.counted += 1;
            self.sum_m += m;
            self.violations += usize::from(violated);
        }
        if outcome.occupied {
            self.occupied += 1;
            self.occupied_violations += usize::from(violated);
            self.sum_ppd += ppd_from_sensation(m);
        }
    }

    fn finish(&self) -> JudgeKpis {
        let ratio = |a: f64, b: usize| if b == 0 { 0.0 } else { a / b as f64 };
        JudgeKpis {
            mean_comfort: ratio(self.sum_m, self.counted),
            violation_share: ratio(self.violations as f64, self.counted),
            occupied_violation_share: ratio(self.occupied_violations as f64, self.occupied),
            mean_ppd: ratio(self.sum_ppd, self.occupied),
        }
    }
}

/// Accumulates [`SlotOutcome`]s into [`BuildingMetrics`].
#[derive(Default)]
pub struct MetricsAccumulator {
    judges: Vec<Judge>,
    episodes: usize,
    slots: usize,
    reward: f64,
    hvac_kwh: f64,
    cooling_kwh: f64,
    counted: usize,
    sum_m: f64,
    sum_abs_m: f64,
    violations: usize,
    occupied: usize,
    occupied_violations: usize,
    sum_ppd: f64,
    tdis_kh: f64,
    sum_t_set: f64,
    sum_rh_set: f64,
    applied: usize,
    humidity_violations: usize,
    occupied_humidity_violations: usize,
    sum_rh_in: f64,
    max_rh_in: f64,
    sum_humidity_ratio: f64,
}

impl MetricsAccumulator {
    /// An accumulator that also scores every slot under each of `judges`.
    pub fn judged_by(judges: &[Arc<dyn ComfortModel>]) -> Self {
        Self {
            judges: judges.iter().cloned().map(Judge::new).collect(),
            ..Self::default()
        }
    }

    /// Adds one slot.
    pub fn add(&mut self, problem: &BuildingProblem, outcome: &SlotOutcome) {
        for judge in &mut self.judges {
            judge.add(problem, outcome);
        }
        let c = problem.config();
        let m = outcome.sensation;
        let violated = m.abs() > c.threshold;
        self.slots += 1;
        self.reward += outcome.reward;
        self.hvac_kwh += outcome.report.hvac_kwh;
        self.cooling_kwh += outcome.report.cooling_load_kwh();
        if outcome.comfort_counted {
            self.counted += 1;
            self.sum_m += m;
            self.sum_abs_m += m.abs();
            self.violations += usize::from(violated);
        }
        if outcome.occupied {
            self.occupied += 1;
            self.occupied_violations += usize::from(violated);
            self.sum_ppd += ppd_from_sensation(m);
            let t = outcome.report.next.t_in_c;
            let (lo, hi) = c.tdis_band_c;
            self.tdis_kh += ((t - hi).max(0.0) + (lo - t).max(0.0)) * 0.5;
        }
        let rh_in = outcome.report.next.rh_in_pct;
        self.sum_rh_in += rh_in;
        self.max_rh_in = self.max_rh_in.max(rh_in);
        self.sum_humidity_ratio += outcome.humidity_ratio;
        self.humidity_violations += usize::from(outcome.humidity_exceeded);
        if outcome.occupied {
            self.occupied_humidity_violations += usize::from(outcome.humidity_exceeded);
        }
        if let Some(sp) = outcome.report.applied {
            self.applied += 1;
            self.sum_t_set += sp.t_set_c;
            self.sum_rh_set += sp.rh_set_pct;
        }
    }

    /// Marks the end of an episode.
    pub fn end_episode(&mut self) {
        self.episodes += 1;
    }

    /// The summary.
    pub fn finish(&self, agent: &str, floor_area_m2: f64) -> BuildingMetrics {
        let ratio = |a: f64, b: usize| if b == 0 { 0.0 } else { a / b as f64 };
        BuildingMetrics {
            agent: agent.to_string(),
            episodes: self.episodes,
            slots: self.slots,
            mean_reward: ratio(self.reward, self.episodes),
            hvac_kwh: self.hvac_kwh,
            hvac_kwh_per_m2: self.hvac_kwh / floor_area_m2.max(1e-9),
            cooling_load_kwh: self.cooling_kwh,
            mean_comfort: ratio(self.sum_m, self.counted),
            mean_abs_comfort: ratio(self.sum_abs_m, self.counted),
            violation_share: ratio(self.violations as f64, self.counted),
            occupied_violation_share: ratio(self.occupied_violations as f64, self.occupied),
            mean_ppd: ratio(self.sum_ppd, self.occupied),
            tdis_kh: self.tdis_kh,
            mean_t_set_c: ratio(self.sum_t_set, self.applied),
            mean_rh_set_pct: ratio(self.sum_rh_set, self.applied),
            humidity_violation_share: ratio(self.humidity_violations as f64, self.slots),
            occupied_humidity_violation_share: ratio(self.occupied_humidity_violations as f64, self.occupied),
            mean_rh_in_pct: ratio(self.sum_rh_in, self.slots),
            max_rh_in_pct: self.max_rh_in,
            mean_humidity_ratio: ratio(self.sum_humidity_ratio, self.slots),
            judges: self
                .judges
                .iter()
                .map(|j| (j.model.name().to_owned(), j.finish()))
                .collect(),
        }
    }
}

/// Runs `episodes` test days in calendar order with a controller that maps the problem (its
/// observation vector and, for planners, its simulator) to an action, and summarizes them.
pub fn evaluate_building(
    problem: &mut BuildingProblem,
    agent_name: &str,
    episodes: usize,
    controller: impl FnMut(&BuildingProblem, &[f32], bool) -> Vec<f32>,
) -> BuildingMetrics {
    evaluate_building_traced(problem, agent_name, episodes, &[], controller, |_| {})
}

/// [`evaluate_building`], with the comfort figures under each of `judges` as well
/// ([`BuildingMetrics::judges`]).
pub fn evaluate_building_judged(
    problem: &mut BuildingProblem,
    agent_name: &str,
    episodes: usize,
    judges: &[Arc<dyn ComfortModel>],
    controller: impl FnMut(&BuildingProblem, &[f32], bool) -> Vec<f32>,
) -> BuildingMetrics {
    evaluate_building_traced(problem, agent_name, episodes, judges, controller, |_| {})
}

/// [`evaluate_building_judged`], also handing every slot's outcome to `on_slot` in order.
pub fn evaluate_building_traced(
    problem: &mut BuildingProblem,
    agent_name: &str,
    episodes: usize,
    judges: &[Arc<dyn ComfortModel>],
    controller: impl FnMut(&BuildingProblem, &[f32], bool) -> Vec<f32>,
    on_slot: impl FnMut(&SlotOutcome),
) -> BuildingMetrics {
    let acc = MetricsAccumulator::judged_by(judges);
    run_test_days(problem, agent_name, episodes, acc, actions(controller), on_slot)
}

/// [`evaluate_building_judged`] for a controller that commands the HVAC directly: a set-point,
/// or `None` for the HVAC off ([`BuildingProblem::step_command`]).
pub fn evaluate_commands_judged(
    problem: &mut BuildingProblem,
    agent_name: &str,
    episodes: usize,
    judges: &[Arc<dyn ComfortModel>],
    controller: impl FnMut(&BuildingProblem, bool) -> Option<SetPoint>,
) -> BuildingMetrics {
    evaluate_commands_traced(problem, agent_name, episodes, judges, controller, |_| {})
}

/// [`evaluate_building_traced`] for a controller that commands the HVAC directly.
pub fn evaluate_commands_traced(
    problem: &mut BuildingProblem,
    agent_name: &str,
    episodes: usize,
    judges: &[Arc<dyn ComfortModel>],
    controller: impl FnMut(&BuildingProblem, bool) -> Option<SetPoint>,
    on_slot: impl FnMut(&SlotOutcome),
) -> BuildingMetrics {
    let acc = MetricsAccumulator::judged_by(judges);
    run_test_days(problem, agent_name, episodes, acc, commands(controller), on_slot)
}

/// Steps a problem with a command controller.
fn commands(
    mut controller: impl FnMut(&BuildingProblem, bool) -> Option<SetPoint>,
) -> impl FnMut(&mut BuildingProblem, &[f32], bool) -> Step {
    move |p, _, first| {
        let command = controller(p, first);
        p.step_command(command)
    }
}

/// Steps a problem with an action controller.
fn actions(
    mut controller: impl FnMut(&BuildingProblem, &[f32], bool) -> Vec<f32>,
) -> impl FnMut(&mut BuildingProblem, &[f32], bool) -> Step {
    move |p, observation, first| {
        let action = controller(p, observation, first);
        p.step(&action)
    }
}

fn run_test_days(
    problem: &mut BuildingProblem,
    agent_name: &str,
    episodes: usize,
    mut acc: MetricsAccumulator,
    mut step_with: impl FnMut(&mut BuildingProblem, &[f32], bool) -> Step,
    mut on_slot: impl FnMut(&SlotOutcome),
) -> BuildingMetrics {
    problem.set_split(Split::Test);
    for _ in 0..episodes {
        let mut observation = problem.reset();
        let mut first = true;
        loop {
            let step = step_with(&mut *problem, &observation, first);
            first = false;
            let outcome = *problem.last_outcome().expect("a step leaves an outcome");
            acc.add(problem, &outcome);
            on_slot(&outcome);
            let done = step.done();
            observation = step.observation;
            if done {
                break;
            }
        }
        acc.end_episode();
    }
    problem.set_split(Split::Train);
    acc.finish(agent_name, problem.simulator().floor_area_m2())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ppd_is_five_percent_at_neutral() {
        assert!((ppd_from_sensation(0.0) - 5.0).abs() < 1e-9);
        assert!((ppd_from_sensation(0.5) - 10.2).abs() < 0.1);
    }
}
