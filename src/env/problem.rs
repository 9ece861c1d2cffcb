//! What defines the building decision problem, saved with every policy as `problem.json`: the
//! reward's weights and threshold, which slots count comfort, the set-point bounds, the observed
//! features, the humidity limit and its enforcement, the HVAC switch, the train/test day layout
//! ([`BuildingProblemConfig`]), and its validation. `building.rs` is the problem itself.

pub use super::humidity::{HumidityLimit, HUMIDITY_CLAMP_MARGIN_PCT};
pub use super::observation::Features;
use crate::sim::env::{SetPoint, SLOTS_PER_DAY};

/// Days in the weather year.
pub const DAYS_PER_YEAR: u64 = 365;

/// The set-points of the day before an episode that starts from a held zone
/// ([`EpisodeStart::HeldDayBefore`]), of the slots between EnergyPlus episodes and of an
/// EnergyPlus reset's fast-forward: the paper's fixed rule.
pub const BETWEEN_EPISODES: SetPoint = SetPoint::FIXED_RULE;

/// The state of the zone when an episode starts.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeStart {
    /// The RC model's initial state at midnight: air and mass at 26 °C, 60 % RH (the paper's
    /// formulation, and problem files written before the choice existed).
    #[default]
    Initial,
    /// The zone as a day held at [`BETWEEN_EPISODES`] leaves it, as an EnergyPlus episode
    /// starts; a test day that directly follows the last one continues from the state the
    /// controller left, as in EnergyPlus.
    HeldDayBefore,
}

/// Which slots the comfort term of the reward counts.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum ComfortSlots {
    /// Every slot (the paper's formulation).
    #[default]
    All,
    /// Only slots with someone present.
    Occupied,
}

/// The train/test layout of days on the weather year.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DayLayout {
    /// Length of the repeating block of days.
    pub period_days: u64,
    /// Positions within the block that are training days; the others are test days.
    pub train_positions: Vec<u64>,
}

impl Default for DayLayout {
    fn default() -> Self {
        Self {
            period_days: 5,
            train_positions: vec![0, 2],
        }
    }
}

impl DayLayout {
    /// Whether a day of the year (0-based) is a training day.
    pub fn is_train_day(&self, day: u64) -> bool {
        self.train_positions.contains(&(day % self.period_days.max(1)))
    }

    /// Training days of the year, in order.
    pub fn train_days(&self) -> Vec<u64> {
        (0..DAYS_PER_YEAR).filter(|&d| self.is_train_day(d)).collect()
    }

    /// `n` training days spread evenly over the year (at least one, at most every training
    /// day): the validation days of policy selection and of the tuned constant rule.
    pub fn validation_days(&self, n: usize) -> Vec<u64> {
        let train = self.train_days();
        let n = n.min(train.len()).max(1);
        (0..n).map(|i| train[i * train.len() / n]).collect()
    }

    /// Test days of the year, in order.
    pub fn test_days(&self) -> Vec<u64> {
        (0..DAYS_PER_YEAR).filter(|&d| !self.is_train_day(d)).collect()
    }
}

/// Everything that defines the decision problem; saved with every policy.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildingProblemConfig {
    /// Weight β of the electricity term, per kWh.
    pub beta: f64,
    /// Comfort threshold D on the sensation scale.
    pub threshold: f64,
    /// Which slots the comfort term counts.
    pub comfort_slots: ComfortSlots,
    /// Temperature set-point bounds, °C.
    pub t_set_bounds_c: (f64, f64),
    /// Humidity set-point bounds, %.
    pub rh_set_bounds_pct: (f64, f64),
    /// Extra observation features.
    pub features: Features,
    /// Slots per episode.
    pub episode_slots: usize,
    /// Air speed assumed by the comfort model, m/s.
    pub air_speed_m_s: f64,
    /// Occupants' metabolic rate, met.
    pub met: f64,
    /// Occupants' clothing insulation, clo.
    pub clo: f64,
    /// Comfortable operative band for the thermal-discomfort integral (tdis), °C.
    pub tdis_band_c: (f64, f64),
    /// Train/test day layout.
    pub layout: DayLayout,
    /// Indoor humidity limit of occupied slots, reported by every evaluation.
    #[serde(default)]
    pub humidity_limit: HumidityLimit,
    /// Weight λ_C of the comfort violation (the sensation's excess beyond ±D) in the reward of
    /// comfort-counted slots: [`PAPER_COMFORT_WEIGHT`] by default, in the realistic problem too,
    /// and for problem files written before the weight existed.
    #[serde(default = "paper_comfort_weight")]
    pub comfort_weight: f64,
    /// Weight λ_H of the humidity-limit violation in the reward of occupied slots. 0, the
    /// paper's formulation, for problem files written before the term existed.
    #[serde(default)]
    pub humidity_weight: f64,
    /// Whether the humidity set-point is clamped to the limit at the set-point temperature
    /// ([`HumidityLimit::clamp_rh_set_pct_at`]), as the service's safety layer clamps it, so a policy
    /// trains and is judged under the clamp it will be served with. Off in the paper's
    /// formulation and for problem files written before it existed.
    #[serde(default)]
    pub enforce_humidity_limit: bool,
    /// Whether the learners' actions carry an HVAC switch, a third component in
    /// [`HVAC_SWITCH_RANGE`](super::observation::HVAC_SWITCH_RANGE) that turns the HVAC off (no fan, no coil) below
    /// [`HVAC_OFF_BELOW`](super::observation::HVAC_OFF_BELOW), as the set-back rule and a
    /// building's own schedule do. Off in the paper's formulation and for problem files written
    /// before it existed.
    #[serde(default)]
    pub hvac_off_action: bool,
    /// The state of the zone when an episode starts.
    #[serde(default)]
    pub episode_start: EpisodeStart,
}

/// The humidity weight λ_H of the realistic problem (comfort in occupied slots). A room at
/// 25 °C / 80 % (about 0.016 kg/kg) is 0.56 beyond the limit and costs 5.6 per slot. At weight 1
/// the limit was a price, not a constraint: DDPG trained for 90,000 h let the first occupied slot
/// after the night end at 0.0124 kg/kg (a penalty of 0.037, against 0.32 for an hour's early
/// start) and was beyond the limit in 1.1 % of occupied slots; at 10 it is within it in 99.98 %
/// over three seeds, as the rules are (docs/agents.md, "DDPG on the realistic problem").
pub const REALISTIC_HUMIDITY_WEIGHT: f64 = 10.0;

/// The comfort weight λ_C of the paper's formulation, kept by the realistic problem: the
/// sensation's excess beyond ±D costs as much as it is. A heavier weight is a knob
/// (`--comfort-weight`); at 5 DDPG learns, within the realistic problem's training length, to
/// over-cool (docs/agents.md, "DDPG on the realistic problem").
pub const PAPER_COMFORT_WEIGHT: f64 = 1.0;

fn paper_comfort_weight() -> f64 {
    PAPER_COMFORT_WEIGHT
}

impl Default for BuildingProblemConfig {
    fn default() -> Self {
        Self {
            beta: 0.05,
            threshold: 0.5,
            comfort_slots: ComfortSlots::All,
            t_set_bounds_c: (18.0, 30.0),
            rh_set_bounds_pct: (40.0, 80.0),
            features: Features::default(),
            episode_slots: SLOTS_PER_DAY as usize,
            air_speed_m_s: 0.1,
            met: 1.1,
            clo: 0.5,
            tdis_band_c: (23.0, 26.0),
            layout: DayLayout::default(),
            humidity_limit: HumidityLimit::default(),
            comfort_weight: PAPER_COMFORT_WEIGHT,
            humidity_weight: 0.0,
            enforce_humidity_limit: false,
            hvac_off_action: false,
            episode_start: EpisodeStart::Initial,
        }
    }
}

impl BuildingProblemConfig {
    /// The realistic problem: comfort counts in occupied slots only (pre-cooling allowed), the
    /// hour of day, the occupants present and the working day are observed, the humidity limit counts in the
    /// reward with [`REALISTIC_HUMIDITY_WEIGHT`] and clamps the humidity set-point, and the
    /// learners can switch the HVAC off.
    pub fn realistic() -> Self {
        Self {
            comfort_slots: ComfortSlots::Occupied,
            features: Features {
                hour_of_day: true,
                occupancy: true,
                workday: true,
                radiant_temperature: false,
                forecast_slots: 0,
            },
            humidity_weight: REALISTIC_HUMIDITY_WEIGHT,
            enforce_humidity_limit: true,
            hvac_off_action: true,
            ..Self::default()
        }
    }
}

/// A building problem that cannot be set up; the message says what to fix.
#[derive(Debug, thiserror::Error)]
#[error("invalid building problem: {0}")]
pub struct ProblemConfigError(pub String);

impl BuildingProblemConfig {
    /// Checks every value, naming the option to fix.
    pub fn validate(&self) -> Result<(), ProblemConfigError> {
        let bad = |m: String| Err(ProblemConfigError(m));
        if !(self.beta >= 0.0 && self.beta.is_finite()) {
            return bad(format!(
                "beta (--beta) must be a non-negative number, got {}",
                self.beta
            ));
        }
        if !(self.threshold >= 0.0 && self.threshold.is_finite()) {
            return bad(format!(
                "threshold D (--threshold) must be non-negative, got {}",
                self.threshold
            ));
        }
        let (tl, th) = self.t_set_bounds_c;
        let within = |lo: f64, hi: f64, (min, max): (f64, f64)| min <= lo && lo < hi && hi <= max;
        if !within(tl, th, SetPoint::T_RANGE_C) {
            return bad(format!(
                "temperature set-point bounds must satisfy {} ≤ low < high ≤ {} °C, got {tl}..{th}",
                SetPoint::T_RANGE_C.0,
                SetPoint::T_RANGE_C.1
            ));
        }
        let (hl, hh) = self.rh_set_bounds_pct;
        if !within(hl, hh, SetPoint::RH_RANGE_PCT) {
            return bad(format!(
                "humidity set-point bounds must satisfy {} ≤ low < high ≤ {} %, got {hl}..{hh}",
                SetPoint::RH_RANGE_PCT.0,
                SetPoint::RH_RANGE_PCT.1
            ));
        }
        if self.episode_slots == 0 {
            return bad("episode_slots must be positive".into());
        }
        if self.layout.period_days == 0
            || self.layout.train_days().is_empty()
            || self.layout.test_days().is_empty()
        {
            return bad("the day layout must leave both training and test days".into());
        }
        let limit = &self.humidity_limit;
        if !(limit.max_humidity_ratio > 0.0 && limit.max_humidity_ratio < 0.05) {
            return bad(format!(
                "humidity_limit.max_humidity_ratio must lie in (0, 0.05) kg/kg, got {}",
                limit.max_humidity_ratio
            ));
        }
        if !(limit.max_rh_pct > 0.0 && limit.max_rh_pct <= 100.0) {
            return bad(format!(
                "humidity_limit.max_rh_pct must lie in (0, 100] %, got {}",
                limit.max_rh_pct
            ));
        }
        if !(self.comfort_weight >= 0.0 && self.comfort_weight.is_finite()) {
            return bad(format!(
                "comfort_weight (--comfort-weight) must be a non-negative number, got {}",
                self.comfort_weight
            ));
        }
        if !(self.humidity_weight >= 0.0 && self.humidity_weight.is_finite()) {
            return bad(format!(
                "humidity_weight (--humidity-weight) must be a non-negative number, got {}",
                self.humidity_weight
            ));
        }
        Ok(())
    }
}
