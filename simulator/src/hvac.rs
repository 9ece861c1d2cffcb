//! Efficiency of the air-conditioning plant: the chiller's COP against the outdoor temperature
//! and the supply fan's part-load power.

use crate::building::Hvac;
use crate::thermal::{AIR_CP_J_KG_K, AIR_DENSITY_KG_M3};

/// Heat released when water vapour condenses on the cooling coil, J/kg (h_fg near 20 °C).
pub const CONDENSATION_HEAT_J_KG: f64 = 2.454e6;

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
