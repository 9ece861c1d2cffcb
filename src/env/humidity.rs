//! The indoor humidity limit of occupied slots: the bounds, whether a room is beyond them, by
//! how much (the reward's humidity term) and the highest humidity set-point within them.

use crate::sim::psychro;

/// How far below the humidity limit, % RH, a clamped humidity set-point sits, so that a room held
/// a little off its set-points (a little warmer than its temperature set-point, or its humidity a
/// little above the humidistat's) stays within the limit.
pub const HUMIDITY_CLAMP_MARGIN_PCT: f64 = 1.0;

/// The indoor humidity a building may reach in occupied slots. ASHRAE 55-2020 (§5.3.1) bounds
/// its comfort zone at a humidity ratio of 0.012 kg/kg; ASHRAE 62.1-2022 (§5.10) asks
/// mechanically dehumidified systems to keep indoor relative humidity at or below 65 % (mould,
/// condensation on cold surfaces). A slot violates the limit when the room ends it beyond either.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumidityLimit {
    /// Largest humidity ratio, kg of water per kg of dry air.
    pub max_humidity_ratio: f64,
    /// Largest relative humidity, %.
    pub max_rh_pct: f64,
}

impl Default for HumidityLimit {
    fn default() -> Self {
        Self {
            max_humidity_ratio: 0.012,
            max_rh_pct: 65.0,
        }
    }
}

impl HumidityLimit {
    /// Whether air at this humidity ratio and relative humidity is beyond the limit. A room held
    /// exactly at the limit (a set-point of 65 %) is within it: the comparison allows 10⁻⁶ kg/kg
    /// and 10⁻³ % of rounding.
    pub fn is_exceeded(&self, humidity_ratio: f64, rh_pct: f64) -> bool {
        humidity_ratio > self.max_humidity_ratio + 1e-6 || rh_pct > self.max_rh_pct + 1e-3
    }

    /// How far air at this humidity ratio and relative humidity is beyond the limit: the
    /// relative excess over each bound, summed, max(0, W/W_max − 1) + max(0, RH/RH_max − 1);
    /// 0 within the limit (with the rounding allowance of [`HumidityLimit::is_exceeded`]).
    pub fn violation(&self, humidity_ratio: f64, rh_pct: f64) -> f64 {
        if !self.is_exceeded(humidity_ratio, rh_pct) {
            return 0.0;
        }
        (humidity_ratio / self.max_humidity_ratio - 1.0).max(0.0) + (rh_pct / self.max_rh_pct - 1.0).max(0.0)
    }

    /// The highest humidity set-point, %, that keeps air at `t_c` within the limit (at sea-level
    /// pressure): the lower of `max_rh_pct` and the relative humidity at which the humidity ratio
    /// reaches `max_humidity_ratio`.
    pub fn max_rh_set_pct(&self, t_c: f64) -> f64 {
        self.max_rh_set_pct_at(t_c, psychro::STANDARD_PRESSURE_PA)
    }

    /// [`Self::max_rh_set_pct`] at the barometric pressure `pressure_pa`, Pa (a building above
    /// sea level holds more water per kg of air at the same relative humidity).
    pub fn max_rh_set_pct_at(&self, t_c: f64, pressure_pa: f64) -> f64 {
        let rh_at_ratio = 100.0 * psychro::relative_humidity(t_c, self.max_humidity_ratio, pressure_pa);
        self.max_rh_pct.min(rh_at_ratio)
    }

    /// The highest humidity set-point a clamp allows at `t_c` (at the barometric pressure
    /// `pressure_pa`, Pa): [`Self::max_rh_set_pct_at`] less [`HUMIDITY_CLAMP_MARGIN_PCT`]. The
    /// problem's enforced limit and the service's safety layer both clamp to it.
    pub fn clamp_rh_set_pct_at(&self, t_c: f64, pressure_pa: f64) -> f64 {
        self.max_rh_set_pct_at(t_c, pressure_pa) - HUMIDITY_CLAMP_MARGIN_PCT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn humidity_beyond_either_bound_is_a_violation() {
        let limit = HumidityLimit::default();
        // 25 °C at 80 % is about 0.016 kg/kg: beyond both bounds.
        let humid = psychro::humidity_ratio(25.0, 0.80, 101_325.0);
        assert!(humid > 0.015 && limit.is_exceeded(humid, 80.0));
        // 24 °C at 55 %: within both.
        let dry = psychro::humidity_ratio(24.0, 0.55, 101_325.0);
        assert!(!limit.is_exceeded(dry, 55.0));
        // Held at the limit, with the rounding of a simulated room: within it.
        assert!(!limit.is_exceeded(0.011, 65.0 + 1e-9));
        assert!(limit.is_exceeded(0.011, 65.1));
        // 27 °C at 60 % is within 65 % RH but above 0.012 kg/kg.
        let warm = psychro::humidity_ratio(27.0, 0.60, 101_325.0);
        assert!(warm > 0.012 && limit.is_exceeded(warm, 60.0));
        // The highest set-point inside the limit: 65 % where that is the tighter bound, the
        // humidity ratio's RH where it is.
        assert_eq!(limit.max_rh_set_pct(22.0), 65.0);
        let rh = limit.max_rh_set_pct(27.0);
        assert!(rh < 60.0 && rh > 50.0, "{rh}");
        let w = psychro::humidity_ratio(27.0, rh / 100.0, 101_325.0);
        assert!((w - 0.012).abs() < 1e-9, "{w}");
    }
}
