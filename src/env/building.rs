//! The building decision problem of Gao, Li & Wen 2019: every 30-minute slot the controller picks
//! the temperature and humidity set-points of the lab's HVAC, trading electricity for thermal
//! comfort.
//!
//! * State: (T_in, H_in, T_out, H_out) by default; optionally the hour of day, the occupants
//!   present, the working day, the mean radiant temperature and a perfect forecast of the next
//!   slots' outdoor temperature and humidity ([`Features`]).
//! * Action: (T_set, H_set), continuous within bounds (default 18..30 °C, 40..80 %).
//! * Reward: R = −β·P − λ_C·[max(0, M − D) + max(0, −D − M)] − λ_H·V_H, with P the slot's HVAC
//!   electricity (kWh) and M = Φ(T_in, H_in) the thermal sensation a [`ComfortModel`] predicts
//!   for the room at the end of the slot (β = 0.05, D = 0.5 by default). The comfort term counts
//!   in every slot, or only in occupied ones, weighted by λ_C
//!   ([`BuildingProblemConfig::comfort_weight`], 1 unless set). V_H is the room's excess over the humidity limit in
//!   occupied slots ([`HumidityLimit::violation`]), weighted by λ_H
//!   ([`BuildingProblemConfig::humidity_weight`]: 0 in the paper's formulation, which has no
//!   humidity term, [`REALISTIC_HUMIDITY_WEIGHT`] in the realistic one).
//! * Episodes: one day, 48 slots, from midnight: from the simulator's default initial state, or
//!   as a day held at 24 °C / 60 % leaves the zone ([`EpisodeStart`]).
//! * Train/test split of the weather year ([`DayLayout`]): days are interleaved with period five,
//!   days 0 and 2 of each five-day block train, days 1, 3 and 4 test, so every test day is unseen in
//!   training and both sets cycle through all weekdays and seasons. That gives 146 training days
//!   (3,504 h, sampled at random with repetition up to the training budget, 10,000 h by default)
//!   and 219 test days (5,256 h, of which evaluation takes the first 5,000 h in calendar order).

pub use super::humidity::HumidityLimit;
pub use super::observation::Features;
use super::observation::{
    action_command, action_setpoint, is_workday, observation_bounds, observation_vector, PolicyInput,
    HVAC_SWITCH_RANGE,
};
pub use super::problem::{
    BuildingProblemConfig, ComfortSlots, DayLayout, EpisodeStart, ProblemConfigError, BETWEEN_EPISODES,
    DAYS_PER_YEAR, HUMIDITY_CLAMP_MARGIN_PCT, PAPER_COMFORT_WEIGHT, REALISTIC_HUMIDITY_WEIGHT,
};
use super::{Bounds, Environment, Step};
use crate::comfort::{ComfortInputs, ComfortModel};
use crate::sim::env::{SetPoint, SlotReport, SLOTS_PER_DAY, SLOTS_PER_YEAR};
use crate::sim::{Environment as Simulator, Observation};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Which days episodes start on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Random training days.
    Train,
    /// Test days in calendar order, from the first.
    Test,
}

/// What one slot did, beyond the reward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotOutcome {
    /// The simulator's report.
    pub report: SlotReport,
    /// The predicted thermal sensation M at the end of the slot.
    pub sensation: f64,
    /// Whether someone was present during the slot.
    pub occupied: bool,
    /// Whether the comfort term counted in this slot.
    pub comfort_counted: bool,
    /// Humidity ratio of the room air at the end of the slot, kg/kg.
    pub humidity_ratio: f64,
    /// Whether the room ended the slot beyond the humidity limit.
    pub humidity_exceeded: bool,
    /// The reward.
    pub reward: f64,
}

impl SlotOutcome {
    /// The slot's own index (its report's observation is the start of the next slot).
    pub fn slot_idx(&self) -> u64 {
        self.report.next.slot_idx.saturating_sub(1)
    }

    /// The hour of day, 0..24, the slot started at.
    pub fn hour_of_day(&self) -> f64 {
        (self.slot_idx() % SLOTS_PER_DAY) as f64 / 2.0
    }
}

/// The building decision problem as an [`Environment`].
#[derive(Clone)]
pub struct BuildingProblem {
    sim: Simulator,
    comfort: Arc<dyn ComfortModel>,
    config: BuildingProblemConfig,
    train_days: Vec<u64>,
    test_days: Vec<u64>,
    split: Split,
    next_test: usize,
    last_test_day: Option<u64>,
    rng: ChaCha8Rng,
    current: Observation,
    slots_in_episode: usize,
    last: Option<SlotOutcome>,
}

impl std::fmt::Debug for BuildingProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BuildingProblem")
            .field("config", &self.config)
            .field("comfort", &self.comfort.name())
            .finish_non_exhaustive()
    }
}

impl BuildingProblem {
    /// The problem on a simulator; episodes start on training days chosen with `seed`.
    pub fn new(
        sim: Simulator,
        comfort: Arc<dyn ComfortModel>,
        config: BuildingProblemConfig,
        seed: u64,
    ) -> Result<Self, ProblemConfigError> {
        config.validate()?;
        let current = sim.observe();
        Ok(Self {
            train_days: config.layout.train_days(),
            test_days: config.layout.test_days(),
            sim,
            comfort,
            config,
            split: Split::Train,
            next_test: 0,
            last_test_day: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
            current,
            slots_in_episode: 0,
            last: None,
        })
    }

    /// The problem's configuration.
    pub fn config(&self) -> &BuildingProblemConfig {
        &self.config
    }

    /// The simulator in its current state (clone it to plan ahead).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The comfort model.
    pub fn comfort_model(&self) -> &Arc<dyn ComfortModel> {
        &self.comfort
    }

    /// Switches between random training days and calendar-ordered test days (restarting at the
    /// first test day).
    pub fn set_split(&mut self, split: Split) {
        self.split = split;
        self.next_test = 0;
        self.last_test_day = None;
    }

    /// Test episodes available.
    pub fn test_episodes(&self) -> usize {
        self.test_days.len()
    }

    /// The current raw observation of the simulator.
    pub fn current(&self) -> &Observation {
        &self.current
    }

    /// What the last step did.
    pub fn last_outcome(&self) -> Option<&SlotOutcome> {
        self.last.as_ref()
    }

    /// Slots left in the current episode.
    pub fn slots_left(&self) -> usize {
        self.config.episode_slots.saturating_sub(self.slots_in_episode)
    }

    /// The comfort model's inputs for a room state.
    pub fn comfort_inputs(&self, obs: &Observation) -> ComfortInputs {
        ComfortInputs {
            ta_c: obs.t_in_c,
            tr_c: obs.t_mrt_c,
            rh_pct: obs.rh_in_pct,
            vel_m_s: self.config.air_speed_m_s,
            met: self.config.met,
            clo: self.config.clo,
            t_out_c: Some(obs.t_out_c),
            rh_out_pct: Some(obs.rh_out_pct),
        }
    }

    /// The reward and sensation of a slot that started with `occupants` present and ended in
    /// `report` (pure: used by the environment and by planners on simulator clones).
    pub fn score(&self, occupants: u32, report: &SlotReport) -> SlotOutcome {
        let sensation = self.comfort.sensation(&self.comfort_inputs(&report.next));
        // A model that cannot answer (NaN) counts as the scale's extreme, so the reward stays
        // finite and such states are avoided.
        let sensation = if sensation.is_finite() {
            sensation.clamp(-3.0, 3.0)
        } else {
            3.0
        };
        let occupied = occupants > 0;
        let comfort_counted = match self.config.comfort_slots {
            ComfortSlots::All => true,
            ComfortSlots::Occupied => occupied,
        };
        let d = self.config.threshold;
        let discomfort = if comfort_counted {
            self.config.comfort_weight * ((sensation - d).max(0.0) + (-d - sensation).max(0.0))
        } else {
            0.0
        };
        let room = &report.next;
        let humidity_ratio =
            crate::sim::psychro::humidity_ratio(room.t_in_c, room.rh_in_pct / 100.0, self.sim.pressure_pa());
        let limit = &self.config.humidity_limit;
        // The humidity term counts only where the limit applies, and only when weighted, so the
        // paper's formulation keeps its reward to the bit.
        let humidity_penalty = if occupied && self.config.humidity_weight > 0.0 {
            self.config.humidity_weight * limit.violation(humidity_ratio, room.rh_in_pct)
        } else {
            0.0
        };
        SlotOutcome {
            report: *report,
            sensation,
            occupied,
            comfort_counted,
            humidity_ratio,
            humidity_exceeded: limit.is_exceeded(humidity_ratio, room.rh_in_pct),
            reward: -self.config.beta * report.hvac_kwh - discomfort - humidity_penalty,
        }
    }

    /// What a policy sees of a simulator observation, as the service sees it of a zone.
    pub fn policy_input(obs: &Observation) -> PolicyInput {
        PolicyInput {
            t_in_c: obs.t_in_c,
            rh_in_pct: obs.rh_in_pct,
            t_out_c: obs.t_out_c,
            rh_out_pct: obs.rh_out_pct,
            hour_of_day: Some(obs.hour_of_day),
            occupants: Some(f64::from(obs.occupants)),
            workday: Some(is_workday(obs.weekday)),
            t_mrt_c: Some(obs.t_mrt_c),
        }
    }

    /// The observation vector of a simulator observation ([`observation_vector`], with the
    /// simulator's weather as the perfect forecast).
    pub fn features(&self, obs: &Observation) -> Vec<f32> {
        let forecast: Vec<(f64, f64)> = (1..=self.config.features.forecast_slots as u64)
            .map(|k| self.sim.outdoor(obs.slot_idx + k))
            .collect();
        observation_vector(&self.config.features, &Self::policy_input(obs), &forecast)
            .expect("a simulator observation has every feature")
    }

    /// Maps an action vector to a set-point within the configured bounds ([`action_setpoint`]),
    /// the humidity set-point clamped to the limit when the problem enforces it.
    pub fn setpoint(&self, action: &[f32]) -> SetPoint {
        let mut sp = action_setpoint(self.config.t_set_bounds_c, self.config.rh_set_bounds_pct, action);
        if self.config.enforce_humidity_limit {
            let limit = &self.config.humidity_limit;
            sp.rh_set_pct = sp
                .rh_set_pct
                .min(limit.clamp_rh_set_pct_at(sp.t_set_c, self.sim.pressure_pa()));
        }
        sp
    }

    /// The command an action vector stands for ([`action_command`]): the HVAC off when the
    /// problem has an off action and the action's switch says so, else [`Self::setpoint`].
    pub fn command(&self, action: &[f32]) -> Option<SetPoint> {
        let (t, rh) = (self.config.t_set_bounds_c, self.config.rh_set_bounds_pct);
        action_command(t, rh, self.config.hvac_off_action, action).map(|_| self.setpoint(action))
    }

    /// Starts an episode at a given day of the year, from the zone the problem's
    /// [`EpisodeStart`] asks for.
    pub fn reset_to_day(&mut self, day: u64) -> Vec<f32> {
        let slot = day * SLOTS_PER_DAY;
        self.current = match self.config.episode_start {
            EpisodeStart::Initial => self.sim.reset(slot),
            EpisodeStart::HeldDayBefore => self.reset_held(slot),
        };
        self.begin_episode()
    }

    /// The simulator at `slot` with the zone as a day held at [`BETWEEN_EPISODES`] from the
    /// initial state leaves it (the year wraps before day 0), and the occupancy of a plain reset.
    fn reset_held(&mut self, slot: u64) -> Observation {
        self.sim.reset(slot);
        let mut state = self.sim.state();
        self.sim
            .reset((slot + SLOTS_PER_YEAR - SLOTS_PER_DAY) % SLOTS_PER_YEAR);
        for _ in 0..SLOTS_PER_DAY {
            self.sim.step(BETWEEN_EPISODES);
        }
        let held = self.sim.state();
        state.theta_air_c = held.theta_air_c;
        state.theta_mass_c = held.theta_mass_c;
        state.humidity_ratio = held.humidity_ratio;
        state.last_setpoint = held.last_setpoint;
        self.sim.restore(state)
    }

    fn begin_episode(&mut self) -> Vec<f32> {
        self.slots_in_episode = 0;
        self.last = None;
        self.features(&self.current.clone())
    }
}

impl Environment for BuildingProblem {
    fn observation_bounds(&self) -> Bounds {
        let occupants = self.sim.building().occupancy.occupants.max(1) as f32;
        let (low, high) = observation_bounds(&self.config.features, occupants);
        Bounds::new(low, high)
    }

    fn action_bounds(&self) -> Bounds {
        let (tl, th) = self.config.t_set_bounds_c;
        let (hl, hh) = self.config.rh_set_bounds_pct;
        let mut low = vec![tl as f32, hl as f32];
        let mut high = vec![th as f32, hh as f32];
        if self.config.hvac_off_action {
            low.push(HVAC_SWITCH_RANGE.0);
            high.push(HVAC_SWITCH_RANGE.1);
        }
        Bounds::new(low, high)
    }

    fn reset(&mut self) -> Vec<f32> {
        let day = match self.split {
            Split::Train => self.train_days[self.rng.random_range(0..self.train_days.len())],
            Split::Test => {
                let day = self.test_days[self.next_test % self.test_days.len()];
                self.next_test += 1;
                let follows = self.config.episode_start == EpisodeStart::HeldDayBefore
                    && self.last_test_day.is_some_and(|d| d + 1 == day)
                    && self.slots_left() == 0
                    && self.current.slot_idx == day * SLOTS_PER_DAY;
                self.last_test_day = Some(day);
                if follows {
                    return self.begin_episode();
                }
                day
            }
        };
        self.reset_to_day(day)
    }

    fn step(&mut self, action: &[f32]) -> Step {
        self.step_command(self.command(action))
    }
}

impl BuildingProblem {
    /// Simulates one slot with the HVAC tracking `setpoint` (already within the plant's range),
    /// or switched off with `None` (the zone floats), and scores it as [`Environment::step`]
    /// does. Rule-based controllers with an off state step through here, and so does
    /// [`Environment::step`] with the command of a learner's action.
    pub fn step_command(&mut self, setpoint: Option<SetPoint>) -> Step {
        let occupants = self.current.occupants;
        let report = self.sim.step_command(setpoint);
        let outcome = self.score(occupants, &report);
        self.current = report.next;
        self.slots_in_episode += 1;
        self.last = Some(outcome);
        Step {
            observation: self.features(&report.next),
            reward: outcome.reward as f32,
            terminal: false,
            truncated: self.slots_in_episode >= self.config.episode_slots,
        }
    }
}

/// The paper's lab on the synthetic year of seed 0 with ISO 7730 PMV as Φ: the problem the
/// crate's unit tests train and score on.
#[cfg(test)]
pub(crate) fn test_problem(config: BuildingProblemConfig) -> BuildingProblem {
    let building = crate::sim::building::BuildingConfig::paper_lab();
    let sim = Simulator::new(&building, crate::sim::weather::Weather::synthetic(0), 0).unwrap();
    BuildingProblem::new(sim, Arc::new(crate::comfort::Pmv), config, 0).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_enforced_limit_clamps_the_humidity_set_point() {
        let free = test_problem(BuildingProblemConfig::default());
        let clamped = test_problem(BuildingProblemConfig {
            enforce_humidity_limit: true,
            ..BuildingProblemConfig::default()
        });
        // 26 °C / 80 %: beyond 65 % and beyond 0.012 kg/kg.
        let action = [26.0, 80.0];
        assert_eq!(free.setpoint(&action).rh_set_pct, 80.0);
        let sp = clamped.setpoint(&action);
        let limit = HumidityLimit::default();
        let pressure = clamped.simulator().pressure_pa();
        let highest = limit.max_rh_set_pct_at(26.0, pressure);
        assert!(
            (sp.rh_set_pct - (highest - HUMIDITY_CLAMP_MARGIN_PCT)).abs() < 1e-9,
            "{sp:?}"
        );
        // A room at the set-points is within the limit, at the building's own pressure.
        let w = crate::sim::psychro::humidity_ratio(26.0, sp.rh_set_pct / 100.0, pressure);
        assert!(!limit.is_exceeded(w, sp.rh_set_pct), "{sp:?} {w}");
        // Within the limit nothing changes.
        assert_eq!(clamped.setpoint(&[24.0, 50.0]), free.setpoint(&[24.0, 50.0]));
        assert!(BuildingProblemConfig::realistic().enforce_humidity_limit);
    }

    /// A held start is the zone a day at 24 °C / 60 % leaves, with the occupancy of a plain
    /// reset; day 0 takes the year's last day before it.
    #[test]
    fn a_held_start_begins_where_a_day_at_24_60_leaves_the_zone() {
        let config = |episode_start| BuildingProblemConfig {
            episode_start,
            ..BuildingProblemConfig::default()
        };
        let mut held = test_problem(config(EpisodeStart::HeldDayBefore));
        let mut initial = test_problem(config(EpisodeStart::Initial));
        for day in [0, 10] {
            held.reset_to_day(day);
            initial.reset_to_day(day);
            let mut by_hand = initial.simulator().clone();
            by_hand.reset((day + DAYS_PER_YEAR - 1) % DAYS_PER_YEAR * SLOTS_PER_DAY);
            for _ in 0..SLOTS_PER_DAY {
                by_hand.step(BETWEEN_EPISODES);
            }
            let (h, b) = (held.simulator().state(), by_hand.state());
            assert_eq!(
                (h.theta_air_c, h.theta_mass_c, h.humidity_ratio),
                (b.theta_air_c, b.theta_mass_c, b.humidity_ratio)
            );
            assert_eq!(h.slot_idx, day * SLOTS_PER_DAY);
            assert_eq!(held.current().occupants, initial.current().occupants);
            assert!((held.current().t_in_c - 24.0).abs() < 0.1, "{:?}", held.current());
            assert_eq!(initial.current().t_in_c, 26.0);
        }
    }

    /// With a held start, a test day that directly follows the last one continues from the state
    /// the controller left, as EnergyPlus does; the others start afresh, and so does every day
    /// of a new evaluation and of the initial start.
    #[test]
    fn held_test_days_that_follow_each_other_continue() {
        for start in [EpisodeStart::HeldDayBefore, EpisodeStart::Initial] {
            let mut p = test_problem(BuildingProblemConfig {
                episode_start: start,
                ..BuildingProblemConfig::default()
            });
            p.set_split(Split::Test);
            let run_off = |p: &mut BuildingProblem| {
                p.reset();
                let day = p.current().slot_idx / SLOTS_PER_DAY;
                while p.slots_left() > 0 {
                    p.step_command(None);
                }
                (day, p.current().t_in_c)
            };
            let (first, _) = run_off(&mut p);
            let (second, left) = run_off(&mut p);
            assert_eq!((first, second), (1, 3));
            p.reset();
            assert_eq!(p.current().slot_idx, 4 * SLOTS_PER_DAY);
            let continued = p.current().t_in_c == left;
            assert_eq!(continued, start == EpisodeStart::HeldDayBefore, "{start:?}");
            p.set_split(Split::Test);
            p.reset();
            assert!(p.current().t_in_c != left);
        }
    }

    /// With an off action, a learner's switch below zero steps the HVAC off exactly as a rule's
    /// `None` does, and at or above zero it tracks the set-points; without one, actions have two
    /// components and always mean set-points.
    #[test]
    fn the_off_action_switches_the_hvac_off_as_a_rule_does() {
        let config = BuildingProblemConfig {
            hvac_off_action: true,
            ..BuildingProblemConfig::default()
        };
        let mut learner = test_problem(config.clone());
        let mut rule = test_problem(config);
        assert_eq!(learner.action_bounds().dim(), 3);
        assert_eq!(
            test_problem(BuildingProblemConfig::default())
                .action_bounds()
                .dim(),
            2
        );
        learner.reset_to_day(10);
        rule.reset_to_day(10);
        for slot in 0..8 {
            let (action, command) = if slot % 2 == 0 {
                ([26.0, 60.0, -0.5], None)
            } else {
                (
                    [26.0, 60.0, 0.5],
                    Some(SetPoint {
                        t_set_c: 26.0,
                        rh_set_pct: 60.0,
                    }),
                )
            };
            assert_eq!(learner.command(&action), command);
            let a = Environment::step(&mut learner, &action);
            let b = rule.step_command(command);
            assert_eq!(a.reward, b.reward, "slot {slot}");
            let hvac = learner.last_outcome().unwrap().report.hvac_kwh;
            if command.is_none() {
                assert_eq!(hvac, 0.0, "slot {slot}: the HVAC is off");
            } else {
                assert!(hvac > 0.0, "slot {slot}: the fan runs");
            }
        }
        assert!(BuildingProblemConfig::realistic().hvac_off_action);
    }

    #[test]
    fn bad_humidity_limits_are_named() {
        let limit = HumidityLimit::default();
        let config = BuildingProblemConfig {
            humidity_limit: HumidityLimit {
                max_rh_pct: 120.0,
                ..limit
            },
            ..BuildingProblemConfig::default()
        };
        assert!(config.validate().unwrap_err().to_string().contains("max_rh_pct"));
    }

    #[test]
    fn a_problem_file_without_a_humidity_limit_or_weight_takes_the_papers_reward() {
        let mut value = serde_json::to_value(BuildingProblemConfig::default()).unwrap();
        value.as_object_mut().unwrap().remove("humidity_limit");
        value.as_object_mut().unwrap().remove("humidity_weight");
        value.as_object_mut().unwrap().remove("enforce_humidity_limit");
        value.as_object_mut().unwrap().remove("hvac_off_action");
        value.as_object_mut().unwrap().remove("comfort_weight");
        let config: BuildingProblemConfig = serde_json::from_value(value).unwrap();
        assert_eq!(config.humidity_limit, HumidityLimit::default());
        assert_eq!(config, BuildingProblemConfig::default());
        assert_eq!(config.humidity_weight, 0.0);
        assert_eq!(config.comfort_weight, PAPER_COMFORT_WEIGHT);
    }

    /// The comfort weight scales the comfort term and nothing else: the default weight is 1, a
    /// heavier one makes an excess beyond D cost more than it is, and a weight that is not a
    /// non-negative number is refused by name.
    #[test]
    fn the_comfort_weight_scales_the_sensations_excess_beyond_the_threshold() {
        let hot = SetPoint {
            t_set_c: 29.0,
            rh_set_pct: 60.0,
        };
        let paper = test_problem(BuildingProblemConfig::default());
        assert_eq!(paper.config().comfort_weight, PAPER_COMFORT_WEIGHT);
        let heavy = 5.0;
        let weighted = test_problem(BuildingProblemConfig {
            comfort_weight: heavy,
            ..BuildingProblemConfig::default()
        });
        let (mut a, mut b) = (paper.clone(), weighted.clone());
        a.reset_to_day(1);
        b.reset_to_day(1);
        let mut uncomfortable = 0;
        for _ in 0..48 {
            a.step_command(Some(hot));
            b.step_command(Some(hot));
            let (oa, ob) = (*a.last_outcome().unwrap(), *b.last_outcome().unwrap());
            assert_eq!(oa.report, ob.report, "the same physics");
            let energy = 0.05 * oa.report.hvac_kwh;
            let excess = (oa.sensation - 0.5).max(0.0) + (-0.5 - oa.sensation).max(0.0);
            uncomfortable += usize::from(excess > 0.0);
            assert!((oa.reward - (-energy - excess)).abs() < 1e-12, "{oa:?}");
            assert!((ob.reward - (-energy - heavy * excess)).abs() < 1e-12, "{ob:?}");
        }
        assert!(uncomfortable > 0, "29 °C must be beyond D somewhere");
        assert_eq!(
            BuildingProblemConfig::realistic().comfort_weight,
            PAPER_COMFORT_WEIGHT
        );
        let bad = BuildingProblemConfig {
            comfort_weight: f64::NAN,
            ..BuildingProblemConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--comfort-weight"));
    }

    /// The humidity term: absent from the paper's reward, weighted in occupied slots of the
    /// realistic one, and as large as the room's excess over the limit.
    #[test]
    fn the_humidity_limit_counts_in_the_reward_of_occupied_slots_when_weighted() {
        let limit = HumidityLimit::default();
        assert_eq!(limit.violation(0.010, 60.0), 0.0);
        assert_eq!(limit.violation(0.011, 65.0 + 1e-9), 0.0);
        assert!((limit.violation(0.0132, 65.0) - 0.1).abs() < 1e-9);
        assert!((limit.violation(0.0132, 78.0) - 0.3).abs() < 1e-9);
        let humid = SetPoint {
            t_set_c: 25.0,
            rh_set_pct: 80.0,
        };
        let paper = test_problem(BuildingProblemConfig::default());
        let realistic = test_problem(BuildingProblemConfig::realistic());
        assert_eq!(realistic.config().humidity_weight, REALISTIC_HUMIDITY_WEIGHT);
        let (mut a, mut b) = (paper.clone(), realistic.clone());
        // Monday 10:00 of the synthetic year, a held humid room, people present.
        for p in [&mut a, &mut b] {
            p.reset_to_day(1);
        }
        for _ in 0..26 {
            let (ra, rb) = (a.step_command(Some(humid)), b.step_command(Some(humid)));
            let (oa, ob) = (*a.last_outcome().unwrap(), *b.last_outcome().unwrap());
            assert_eq!(oa.report, ob.report, "the same physics");
            let comfort = |o: &SlotOutcome, counted: bool| {
                let d = 0.5;
                if counted {
                    (o.sensation - d).max(0.0) + (-d - o.sensation).max(0.0)
                } else {
                    0.0
                }
            };
            let energy = 0.05 * oa.report.hvac_kwh;
            assert!((oa.reward - (-energy - comfort(&oa, true))).abs() < 1e-12);
            let room = &ob.report.next;
            let excess = REALISTIC_HUMIDITY_WEIGHT * limit.violation(ob.humidity_ratio, room.rh_in_pct);
            let expected = -energy - comfort(&ob, ob.occupied) - if ob.occupied { excess } else { 0.0 };
            assert!((ob.reward - expected).abs() < 1e-12, "{ob:?}");
            assert!((rb.reward - expected as f32).abs() < 1e-5 && ra.reward.is_finite());
        }
        let last = b.last_outcome().unwrap();
        assert!(last.occupied && last.humidity_exceeded, "{last:?}");
        let bad = BuildingProblemConfig {
            humidity_weight: -1.0,
            ..BuildingProblemConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--humidity-weight"));
    }

    #[test]
    fn layout_is_disjoint_and_sized() {
        let layout = DayLayout::default();
        let (train, test) = (layout.train_days(), layout.test_days());
        assert_eq!(train.len(), 146);
        assert_eq!(test.len(), 219);
        assert!(train.iter().all(|d| !test.contains(d)));
        assert!(test.len() * 24 >= 5_000);
    }

    #[test]
    fn bad_values_name_the_option() {
        let config = BuildingProblemConfig {
            beta: -1.0,
            ..Default::default()
        };
        assert!(config.validate().unwrap_err().to_string().contains("--beta"));
        let config = BuildingProblemConfig {
            t_set_bounds_c: (30.0, 18.0),
            ..Default::default()
        };
        assert!(config.validate().unwrap_err().to_string().contains("temperature"));
    }
}
