//! The air-conditioning plant: the dual set-point thermostat's sensible output, the chiller's
//! COP against the outdoor temperature and the supply fan's part-load power.

use crate::building::Hvac;
use crate::thermal::{AIR_CP_J_KG_K, AIR_DENSITY_KG_M3};

/// Heat released when water vapour condenses on the cooling coil, J/kg (h_fg near 20 °C).
pub const CONDENSATION_HEAT_J_KG: f64 = 2.454e6;

/// What the thermostat asks of the coil or heater over one control step: the constant sensible
/// power, W (negative cools, positive heats), that brings the air to the nearer set-point at the
/// end of the step, within capacity, and whether capacity limited it.
///
/// `free_end_c` is the air temperature the step would end at without the HVAC and `gain_k_per_w`
/// how much one watt into the air moves it ([`crate::thermal::Discrete::air_response`]). Above
/// the cooling set-point the coil cools down to it; below the heating set-point (`None`: no
/// heating) the heater warms up to it; in between, the dead band, both are idle.
pub fn thermostat_power_w(
    free_end_c: f64,
    gain_k_per_w: f64,
    cooling_setpoint_c: f64,
    heating_setpoint_c: Option<f64>,
    cooling_capacity_w: f64,
    heating_capacity_w: f64,
) -> (f64, bool) {
    let (wanted, power) = if free_end_c > cooling_setpoint_c {
        let wanted = (cooling_setpoint_c - free_end_c) / gain_k_per_w;
        (wanted, wanted.max(-cooling_capacity_w))
    } else {
        match heating_setpoint_c {
            Some(heat_c) if free_end_c < heat_c => {
                let wanted = (heat_c - free_end_c) / gain_k_per_w;
                (wanted, wanted.min(heating_capacity_w))
            }
            _ => (0.0, 0.0),
        }
    };
    (power, (power - wanted).abs() > 1e-6)
}

/// Coefficient of performance of the chilled-water plant at outdoor temperature `t_out_c`.
///
/// Linear in the outdoor temperature around the rating point, clamped to the plant's range
/// (3 to 5.5 for tropical chilled-water plants by default) and never above the Carnot COP between
/// the chilled-water supply and a condenser `condenser_approach_k` above the outdoor air.
pub fn cooling_cop(hvac: &Hvac, t_out_c: f64) -> f64 {
    let linear = hvac.cop_rated - hvac.cop_slope_per_k * (t_out_c - hvac.cop_rated_outdoor_c);
    let cold_k = hvac.chilled_water_supply_c + 273.15;
    let hot_k = t_out_c + hvac.condenser_approach_k + 273.15;
    let carnot = if hot_k > cold_k {
        cold_k / (hot_k - cold_k)
    } else {
        f64::INFINITY
    };
    linear.clamp(hvac.cop_min, hvac.cop_max).min(carnot)
}

/// Design supply air flow, m³/s: the flow that carries the full cooling capacity at the design
/// supply temperature difference.
pub fn design_flow_m3_s(hvac: &Hvac) -> f64 {
    hvac.cooling_capacity_kw.max(hvac.heating_capacity_kw) * 1000.0
        / (AIR_DENSITY_KG_M3 * AIR_CP_J_KG_K * hvac.supply_delta_t_k)
}

/// Electric power of the supply fan, kW, while it delivers `sensible_w` (cooling or heating) to
/// the zone. The flow follows the load down to the minimum flow fraction; power follows the
/// variable-speed fan curve of ASHRAE 90.1-2019 appendix G (table G3.1.3.15, "VSD fan").
pub fn fan_power_kw(hvac: &Hvac, sensible_w: f64) -> f64 {
    let design = design_flow_m3_s(hvac);
    if design <= 0.0 {
        return 0.0;
    }
    let flow = sensible_w.abs() / (AIR_DENSITY_KG_M3 * AIR_CP_J_KG_K * hvac.supply_delta_t_k);
    let fraction = (flow / design).clamp(hvac.fan_min_flow_fraction, 1.0);
    let part_load = 0.0013 + 0.1470 * fraction + 0.9506 * fraction.powi(2) - 0.0998 * fraction.powi(3);
    hvac.fan_specific_power_kw_per_m3_s * design * part_load
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::building::BuildingConfig;

    #[test]
    fn cop_stays_in_the_tropical_range_and_under_carnot() {
        let hvac = BuildingConfig::paper_lab().hvac;
        for t in [-10.0, 20.0, 25.0, 30.0, 35.0, 45.0] {
            let cop = cooling_cop(&hvac, t);
            let carnot = (hvac.chilled_water_supply_c + 273.15)
                / (t + hvac.condenser_approach_k - hvac.chilled_water_supply_c);
            assert!((3.0..=5.5).contains(&cop), "{t}: {cop}");
            if t + hvac.condenser_approach_k > hvac.chilled_water_supply_c {
                assert!(cop <= carnot, "{t}: {cop} > {carnot}");
            }
        }
        assert!(cooling_cop(&hvac, 25.0) > cooling_cop(&hvac, 33.0));
    }

    #[test]
    fn carnot_bound_applies_to_an_optimistic_plant() {
        let mut hvac = BuildingConfig::paper_lab().hvac;
        hvac.cop_min = 1.0;
        hvac.cop_max = 50.0;
        hvac.cop_rated = 40.0;
        let t_out = 35.0;
        let carnot = (hvac.chilled_water_supply_c + 273.15)
            / (t_out + hvac.condenser_approach_k - hvac.chilled_water_supply_c);
        assert!((cooling_cop(&hvac, t_out) - carnot).abs() < 1e-9);
    }

    #[test]
    fn the_thermostat_cools_heats_or_idles_in_the_dead_band() {
        let (cool_cap, heat_cap) = (10_000.0, 5_000.0);
        let gain = 1e-3; // K per W
                         // Above the cooling set-point: cool exactly down to it.
        let (q, limited) = thermostat_power_w(26.0, gain, 24.0, Some(21.0), cool_cap, heat_cap);
        assert!((q + 2_000.0).abs() < 1e-9 && !limited, "{q}");
        // Below the heating set-point: heat up to it, within capacity.
        let (q, limited) = thermostat_power_w(15.0, gain, 24.0, Some(21.0), cool_cap, heat_cap);
        assert_eq!((q, limited), (5_000.0, true));
        // In the dead band, and below the cooling set-point of a building without heating: idle.
        for heating in [Some(21.0), None] {
            assert_eq!(
                thermostat_power_w(22.5, gain, 24.0, heating, cool_cap, heat_cap),
                (0.0, false)
            );
        }
        assert_eq!(
            thermostat_power_w(15.0, gain, 24.0, None, cool_cap, heat_cap),
            (0.0, false)
        );
        // A zero dead band is the single set-point that both heats and cools.
        let (q, _) = thermostat_power_w(23.0, gain, 24.0, Some(24.0), cool_cap, heat_cap);
        assert!((q - 1_000.0).abs() < 1e-9, "{q}");
        // The coil's capacity limits too.
        assert_eq!(
            thermostat_power_w(60.0, gain, 24.0, None, cool_cap, heat_cap),
            (-cool_cap, true)
        );
    }

    #[test]
    fn heating_setpoints_follow_the_building_file() {
        let mut hvac = BuildingConfig::paper_lab().hvac;
        assert_eq!(
            hvac.heating_setpoint_c(24.0),
            None,
            "the tropical lab has no heating"
        );
        hvac.heating_capacity_kw = 10.0;
        assert_eq!(
            hvac.heating_setpoint_c(24.0),
            Some(21.0),
            "the default 3 K dead band"
        );
        hvac.heating_setpoint = crate::building::HeatingSetpoint::FixedC(20.0);
        assert_eq!(hvac.heating_setpoint_c(24.0), Some(20.0));
        assert_eq!(
            hvac.heating_setpoint_c(19.0),
            Some(19.0),
            "never above the cooling set-point"
        );
    }

    #[test]
    fn fan_power_rises_with_load_from_the_minimum_flow() {
        let hvac = BuildingConfig::paper_lab().hvac;
        let idle = fan_power_kw(&hvac, 0.0);
        let half = fan_power_kw(&hvac, 0.5 * hvac.cooling_capacity_kw * 1000.0);
        let full = fan_power_kw(&hvac, hvac.cooling_capacity_kw * 1000.0);
        assert!(idle > 0.0 && idle < half && half < full);
        let design_kw = hvac.fan_specific_power_kw_per_m3_s * design_flow_m3_s(&hvac);
        assert!((full - design_kw).abs() / design_kw < 0.01);
    }
}
