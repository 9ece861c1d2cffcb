//! Psychrometrics of moist air, from ASHRAE Handbook—Fundamentals (2017), chapter 1.
//!
//! Equation numbers in the comments refer to that chapter so that each formula can be checked
//! against its source. Temperatures are in °C, pressures in Pa, humidity ratios in kg of water
//! per kg of dry air, relative humidity as a fraction 0..1 unless a name says `_pct`.

/// Standard atmospheric pressure at sea level, Pa (eq. 3 at Z = 0).
pub const STANDARD_PRESSURE_PA: f64 = 101_325.0;

/// Ratio of the molar masses of water vapour and dry air, 18.015268 / 28.966 (eq. 20).
const MOLAR_MASS_RATIO: f64 = 0.621_945;

/// Latent heat of vaporization of water at 0 °C used by the enthalpy formula, kJ/kg (eq. 30).
pub const LATENT_HEAT_KJ_KG: f64 = 2_501.0;

/// Specific heat of dry air, kJ/(kg·K) (eq. 30).
pub const CP_DRY_AIR_KJ_KG_K: f64 = 1.006;

/// Specific heat of water vapour, kJ/(kg·K) (eq. 30).
pub const CP_VAPOUR_KJ_KG_K: f64 = 1.86;

/// Saturation pressure of water vapour over liquid water (t ≥ 0 °C) or ice (t < 0 °C), Pa.
///
/// Hyland and Wexler (1983), eqs. 5 (over ice, −100..0 °C) and 6 (over water, 0..200 °C).
pub fn saturation_pressure_pa(t_c: f64) -> f64 {
    let t_k = t_c + 273.15;
    let ln_p = if t_c >= 0.0 {
        // Eq. 6.
        -5.800_220_6e3 / t_k + 1.391_499_3 - 4.864_023_9e-2 * t_k + 4.176_476_8e-5 * t_k * t_k
            - 1.445_209_3e-8 * t_k * t_k * t_k
            + 6.545_967_3 * t_k.ln()
    } else {
        // Eq. 5.
        -5.674_535_9e3 / t_k + 6.392_524_7 - 9.677_843e-3 * t_k
            + 6.221_570_1e-7 * t_k * t_k
            + 2.074_782_5e-9 * t_k.powi(3)
            - 9.484_024e-13 * t_k.powi(4)
            + 4.163_501_9 * t_k.ln()
    };
    ln_p.exp()
}

/// Humidity ratio from the partial pressure of water vapour, kg/kg (eq. 20).
pub fn humidity_ratio_from_vapour_pressure(p_w_pa: f64, pressure_pa: f64) -> f64 {
    MOLAR_MASS_RATIO * p_w_pa / (pressure_pa - p_w_pa)
}

/// Partial pressure of water vapour from the humidity ratio, Pa (eq. 20 solved for p_w).
pub fn vapour_pressure_from_humidity_ratio(w: f64, pressure_pa: f64) -> f64 {
    pressure_pa * w / (MOLAR_MASS_RATIO + w)
}

/// Humidity ratio of air at temperature `t_c` and relative humidity `rh` (fraction), kg/kg.
///
/// Relative humidity is the ratio of the vapour pressure to the saturation pressure (eq. 22).
pub fn humidity_ratio(t_c: f64, rh: f64, pressure_pa: f64) -> f64 {
    humidity_ratio_from_vapour_pressure(rh * saturation_pressure_pa(t_c), pressure_pa)
}

/// Relative humidity (fraction, not clamped) of air at `t_c` with humidity ratio `w` (eq. 22).
pub fn relative_humidity(t_c: f64, w: f64, pressure_pa: f64) -> f64 {
    vapour_pressure_from_humidity_ratio(w, pressure_pa) / saturation_pressure_pa(t_c)
}

/// Humidity ratio of saturated air at `t_c`, kg/kg (eq. 23).
pub fn saturation_humidity_ratio(t_c: f64, pressure_pa: f64) -> f64 {
    humidity_ratio_from_vapour_pressure(saturation_pressure_pa(t_c), pressure_pa)
}

/// Specific enthalpy of moist air, kJ per kg of dry air (eq. 30).
pub fn enthalpy_kj_kg(t_c: f64, w: f64) -> f64 {
    CP_DRY_AIR_KJ_KG_K * t_c + w * (LATENT_HEAT_KJ_KG + CP_VAPOUR_KJ_KG_K * t_c)
}

/// Specific volume of moist air, m³ per kg of dry air (eq. 28).
pub fn specific_volume_m3_kg(t_c: f64, w: f64, pressure_pa: f64) -> f64 {
    0.287_042 * (t_c + 273.15) * (1.0 + 1.607_858 * w) / (pressure_pa / 1000.0)
}

/// Dew-point temperature from the vapour pressure, °C (eqs. 37 and 38, Peppers 1988).
pub fn dew_point_c(p_w_pa: f64) -> f64 {
    let p_kpa = p_w_pa / 1000.0;
    let alpha = p_kpa.ln();
    let t_d = 6.54
        + 14.526 * alpha
        + 0.7389 * alpha * alpha
        + 0.094_86 * alpha.powi(3)
        + 0.4569 * p_kpa.powf(0.1984);
    if t_d >= 0.0 {
        t_d
    } else {
        // Eq. 38, for dew points below freezing.
        6.09 + 12.608 * alpha + 0.4959 * alpha * alpha
    }
}

/// Atmospheric pressure at an altitude, Pa (eq. 3).
pub fn pressure_at_altitude_pa(elevation_m: f64) -> f64 {
    STANDARD_PRESSURE_PA * (1.0 - 2.255_77e-5 * elevation_m).powf(5.2559)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn saturation_pressure_matches_the_handbook_table() {
        // Table 3 of the chapter: p_ws at 0, 20, 25 and 40 °C (kPa).
        assert_relative_eq!(saturation_pressure_pa(0.0) / 1000.0, 0.6112, max_relative = 1e-3);
        assert_relative_eq!(saturation_pressure_pa(20.0) / 1000.0, 2.3392, max_relative = 1e-3);
        assert_relative_eq!(saturation_pressure_pa(25.0) / 1000.0, 3.1698, max_relative = 1e-3);
        assert_relative_eq!(saturation_pressure_pa(40.0) / 1000.0, 7.3849, max_relative = 1e-3);
        assert_relative_eq!(
            saturation_pressure_pa(-10.0) / 1000.0,
            0.25987,
            max_relative = 1e-3
        );
    }

    #[test]
    fn saturated_humidity_ratio_matches_the_handbook_table() {
        // Table 2 of the chapter: W_s at 20 °C and 30 °C, standard pressure. The table includes
        // the enhancement factor (about 1.004) that the ideal-gas eq. 23 leaves out.
        assert_relative_eq!(
            saturation_humidity_ratio(20.0, STANDARD_PRESSURE_PA),
            0.014_758,
            max_relative = 6e-3
        );
        assert_relative_eq!(
            saturation_humidity_ratio(30.0, STANDARD_PRESSURE_PA),
            0.027_329,
            max_relative = 6e-3
        );
    }

    #[test]
    fn humidity_ratio_and_relative_humidity_are_inverse() {
        for &(t, rh) in &[(18.0, 0.4), (24.0, 0.6), (30.0, 0.95)] {
            let w = humidity_ratio(t, rh, STANDARD_PRESSURE_PA);
            assert_relative_eq!(relative_humidity(t, w, STANDARD_PRESSURE_PA), rh, epsilon = 1e-12);
        }
    }

    #[test]
    fn dew_point_recovers_the_saturation_temperature() {
        for &t in &[5.0, 15.0, 24.0, 30.0] {
            assert!(
                (dew_point_c(saturation_pressure_pa(t)) - t).abs() < 0.1,
                "t = {t}"
            );
        }
    }

    #[test]
    fn enthalpy_of_the_handbook_example() {
        // Example 2 of the chapter uses t = 30 °C, W = 0.0141 → h ≈ 66.2 kJ/kg.
        assert_relative_eq!(enthalpy_kj_kg(30.0, 0.0141), 66.2, max_relative = 2e-3);
    }
}
