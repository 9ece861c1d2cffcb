//! Fanger's predicted mean vote (PMV) and predicted percentage of dissatisfied (PPD) as ISO
//! 7730:2005 defines them, including the standard's iterative solution for the clothing surface
//! temperature (its Annex D program) and its range of validity for the six inputs.

use super::{ComfortInputs, ComfortModel};

/// One ISO 7730:2005 validity range of an input, inclusive at both ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputRange {
    /// The input's name as the command line and the data files spell it.
    pub input: &'static str,
    /// Lower bound, inclusive.
    pub min: f64,
    /// Upper bound, inclusive.
    pub max: f64,
    /// Unit of the bounds.
    pub unit: &'static str,
}

impl InputRange {
    const fn new(input: &'static str, min: f64, max: f64, unit: &'static str) -> InputRange {
        InputRange {
            input,
            min,
            max,
            unit,
        }
    }
}

/// Air temperature range of ISO 7730:2005, section 4.
pub const TA_RANGE: InputRange = InputRange::new("ta", 10.0, 30.0, "°C");
/// Mean radiant temperature range of ISO 7730:2005, section 4.
pub const TR_RANGE: InputRange = InputRange::new("tr", 10.0, 40.0, "°C");
/// Relative air speed range of ISO 7730:2005, section 4.
pub const VEL_RANGE: InputRange = InputRange::new("vel", 0.0, 1.0, "m/s");
/// Metabolic rate range of ISO 7730:2005, section 4 (46 to 232 W/m²).
pub const MET_RANGE: InputRange = InputRange::new("met", 0.8, 4.0, "met");
/// Clothing insulation range of ISO 7730:2005, section 4 (0 to 0.310 m²·K/W).
pub const CLO_RANGE: InputRange = InputRange::new("clo", 0.0, 2.0, "clo");
/// Relative humidity must be a physical value before the vapour-pressure range is checked.
pub const RH_RANGE: InputRange = InputRange::new("rh", 0.0, 100.0, "%");
/// Partial water-vapour pressure range of ISO 7730:2005, section 4. The standard states humidity
/// as this pressure, so the relative-humidity limit it implies depends on the air temperature.
pub const VAPOUR_PRESSURE_RANGE_PA: InputRange =
    InputRange::new("rh (as water-vapour pressure)", 0.0, 2700.0, "Pa");

/// Why PMV could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PmvError {
    /// An input lies outside the range in which ISO 7730:2005 declares the PMV valid.
    #[error(
        "{input} = {value} is outside the ISO 7730:2005 range {min}..={max} {unit} \
         (pass --allow-out-of-range to compute anyway)"
    )]
    OutOfRange {
        /// The input's name.
        input: &'static str,
        /// The value given.
        value: f64,
        /// Lower bound of the valid range.
        min: f64,
        /// Upper bound of the valid range.
        max: f64,
        /// Unit of value and bounds.
        unit: &'static str,
    },
    /// An input is NaN or infinite, or negative where only non-negative values have a meaning.
    #[error("{input} = {value} is not a usable value")]
    InvalidValue {
        /// The input's name.
        input: &'static str,
        /// The value given.
        value: f64,
    },
    /// The clothing surface temperature iteration did not converge.
    #[error("the clothing surface temperature did not converge within {iterations} iterations")]
    NoConvergence {
        /// Iterations run before giving up.
        iterations: usize,
    },
}

impl PmvError {
    /// Whether the error is the caller's input (as opposed to a numerical failure).
    pub fn is_invalid_input(&self) -> bool {
        matches!(self, PmvError::OutOfRange { .. } | PmvError::InvalidValue { .. })
    }
}

/// Whether inputs outside the standard's ranges are refused or computed anyway.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RangePolicy {
    /// Refuse inputs outside the ISO 7730:2005 ranges with [`PmvError::OutOfRange`].
    #[default]
    Enforce,
    /// Compute the formula for any finite, physical input.
    AllowOutOfRange,
}

/// The two ISO 7730 indices.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PmvPpd {
    /// Predicted mean vote on the seven-point scale.
    pub pmv: f64,
    /// Predicted percentage of dissatisfied, %.
    pub ppd: f64,
}

/// Metabolic rate of 1 met, W/m².
const W_PER_M2_PER_MET: f64 = 58.15;
/// Thermal resistance of 1 clo, m²·K/W.
const M2K_PER_W_PER_CLO: f64 = 0.155;
/// Iteration cap of the standard's program, beyond which it reports no convergence.
const MAX_ITERATIONS: usize = 150;
/// Convergence threshold of the standard's program on the scaled surface temperature.
const EPSILON: f64 = 0.00015;

/// Saturated water-vapour pressure over water at `ta_c`, Pa, with the correlation ISO 7730 uses.
pub fn saturation_vapour_pressure_pa(ta_c: f64) -> f64 {
    1000.0 * (16.6536 - 4030.183 / (ta_c + 235.0)).exp()
}

/// Partial water-vapour pressure, Pa, from air temperature and relative humidity.
pub fn vapour_pressure_pa(ta_c: f64, rh_pct: f64) -> f64 {
    rh_pct / 100.0 * saturation_vapour_pressure_pa(ta_c)
}

fn check_range(range: InputRange, value: f64) -> Result<(), PmvError> {
    if value < range.min || value > range.max {
        return Err(PmvError::OutOfRange {
            input: range.input,
            value,
            min: range.min,
            max: range.max,
            unit: range.unit,
        });
    }
    Ok(())
}

/// Checks the inputs against the ISO 7730:2005 validity ranges.
pub fn check_iso7730_ranges(inputs: &ComfortInputs) -> Result<(), PmvError> {
    check_physical(inputs)?;
    check_range(TA_RANGE, inputs.ta_c)?;
    check_range(TR_RANGE, inputs.tr_c)?;
    check_range(RH_RANGE, inputs.rh_pct)?;
    check_range(
        VAPOUR_PRESSURE_RANGE_PA,
        vapour_pressure_pa(inputs.ta_c, inputs.rh_pct),
    )?;
    check_range(VEL_RANGE, inputs.vel_m_s)?;
    check_range(MET_RANGE, inputs.met)?;
    check_range(CLO_RANGE, inputs.clo)?;
    Ok(())
}

/// Rejects values the formula cannot take at all, whatever the range policy.
fn check_physical(inputs: &ComfortInputs) -> Result<(), PmvError> {
    let all = inputs.named();
    for (input, value) in all {
        if !value.is_finite() {
            return Err(PmvError::InvalidValue { input, value });
        }
    }
    // Temperatures may be any finite value; the others are magnitudes and cannot be negative.
    for (input, value) in &all[2..] {
        if *value < 0.0 {
            return Err(PmvError::InvalidValue { input, value: *value });
        }
    }
    if inputs.met <= 0.0 {
        return Err(PmvError::InvalidValue {
            input: "met",
            value: inputs.met,
        });
    }
    Ok(())
}

/// PPD, %, from PMV (ISO 7730:2005, equation 5).
pub fn ppd_from_pmv(pmv: f64) -> f64 {
    100.0 - 95.0 * (-0.03353 * pmv.powi(4) - 0.2179 * pmv.powi(2)).exp()
}

/// PMV and PPD for the given conditions, with no external work.
///
/// The clothing surface temperature is found with the fixed-point iteration of the standard's
/// Annex D program, which averages successive estimates to damp the oscillation that the
/// convective coefficient's dependence on the surface temperature causes.
pub fn pmv_ppd(inputs: &ComfortInputs, policy: RangePolicy) -> Result<PmvPpd, PmvError> {
    match policy {
        RangePolicy::Enforce => check_iso7730_ranges(inputs)?,
        RangePolicy::AllowOutOfRange => check_physical(inputs)?,
    }
    let ta = inputs.ta_c;
    let tr = inputs.tr_c;
    let pa = vapour_pressure_pa(ta, inputs.rh_pct);
    let icl = M2K_PER_W_PER_CLO * inputs.clo;
    let m = inputs.met * W_PER_M2_PER_MET;
    // External work is taken as zero, as for all office activities in the database.
    let mw = m;
    let fcl = if icl <= 0.078 {
        1.0 + 1.29 * icl
    } else {
        1.05 + 0.645 * icl
    };
    let hcf = 12.1 * inputs.vel_m_s.sqrt();
    let taa = ta + 273.0;
    let tra = tr + 273.0;
    let tcla = taa + (35.5 - ta) / (3.5 * icl + 0.1);

    let p1 = icl * fcl;
    let p2 = p1 * 3.96;
    let p3 = p1 * 100.0;
    let p4 = p1 * taa;
    let p5 = 308.7 - 0.028 * mw + p2 * (tra / 100.0).powi(4);
    let mut xn = tcla / 100.0;
    let mut xf = tcla / 50.0;
    let mut hc = hcf;
    let mut iterations = 0;
    while (xn - xf).abs() > EPSILON {
        xf = (xf + xn) / 2.0;
        let hcn = 2.38 * (100.0 * xf - taa).abs().powf(0.25);
        hc = hcf.max(hcn);
        xn = (p5 + p4 * hc - p2 * xf.powi(4)) / (100.0 + p3 * hc);
        iterations += 1;
        if iterations > MAX_ITERATIONS || !xn.is_finite() {
            return Err(PmvError::NoConvergence { iterations });
        }
    }
    let tcl = 100.0 * xn - 273.0;

    // The heat losses of equation 1: skin diffusion, sweating, latent and dry respiration,
    // radiation and convection.
    let hl1 = 3.05e-3 * (5733.0 - 6.99 * mw - pa);
    let hl2 = if mw > W_PER_M2_PER_MET {
        0.42 * (mw - W_PER_M2_PER_MET)
    } else {
        0.0
    };
    let hl3 = 1.7e-5 * m * (5867.0 - pa);
    let hl4 = 0.0014 * m * (34.0 - ta);
    let hl5 = 3.96 * fcl * (xn.powi(4) - (tra / 100.0).powi(4));
    let hl6 = fcl * hc * (tcl - ta);
    let ts = 0.303 * (-0.036 * m).exp() + 0.028;
    let pmv = ts * (mw - hl1 - hl2 - hl3 - hl4 - hl5 - hl6);
    Ok(PmvPpd {
        pmv,
        ppd: ppd_from_pmv(pmv),
    })
}

/// PMV as a [`ComfortModel`].
///
/// A comfort model must answer for every input, so this one computes outside the standard's
/// ranges and answers NaN only where the formula itself fails.
#[derive(Debug, Clone, Copy, Default)]
pub struct Pmv;

impl ComfortModel for Pmv {
    fn name(&self) -> &str {
        "pmv"
    }

    fn sensation(&self, inputs: &ComfortInputs) -> f64 {
        pmv_ppd(inputs, RangePolicy::AllowOutOfRange).map_or(f64::NAN, |result| result.pmv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(ta_c: f64, tr_c: f64, rh_pct: f64, vel_m_s: f64, met: f64, clo: f64) -> ComfortInputs {
        ComfortInputs::indoors(ta_c, tr_c, rh_pct, vel_m_s, met, clo)
    }

    #[test]
    fn first_annex_d_row_matches() {
        let result = pmv_ppd(&inputs(22.0, 22.0, 60.0, 0.1, 1.2, 0.5), RangePolicy::Enforce).unwrap();
        assert!((result.pmv - -0.75).abs() < 0.05, "pmv {}", result.pmv);
        assert!((result.ppd - 16.9).abs() < 1.0, "ppd {}", result.ppd);
    }

    #[test]
    fn ppd_is_five_percent_at_neutral() {
        assert!((ppd_from_pmv(0.0) - 5.0).abs() < 1e-12);
        assert!((ppd_from_pmv(1.0) - ppd_from_pmv(-1.0)).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_air_temperature_is_named() {
        let error = pmv_ppd(&inputs(35.0, 22.0, 50.0, 0.1, 1.2, 0.5), RangePolicy::Enforce).unwrap_err();
        match error {
            PmvError::OutOfRange { input, min, max, .. } => {
                assert_eq!(input, "ta");
                assert_eq!((min, max), (10.0, 30.0));
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(error.is_invalid_input());
        assert!(error.to_string().contains("ta = 35"));
    }

    #[test]
    fn humid_air_exceeds_the_vapour_pressure_range() {
        // 30 °C at 80 % gives about 3400 Pa, above the standard's 2700 Pa.
        let error = pmv_ppd(&inputs(30.0, 30.0, 80.0, 0.1, 1.2, 0.5), RangePolicy::Enforce).unwrap_err();
        assert!(matches!(error, PmvError::OutOfRange { max, .. } if max == 2700.0));
    }

    #[test]
    fn allow_out_of_range_computes_but_still_rejects_nan() {
        let hot = pmv_ppd(
            &inputs(35.0, 35.0, 50.0, 0.1, 1.2, 0.5),
            RangePolicy::AllowOutOfRange,
        )
        .unwrap();
        assert!(hot.pmv > 2.0);
        let error = pmv_ppd(
            &inputs(f64::NAN, 22.0, 50.0, 0.1, 1.2, 0.5),
            RangePolicy::AllowOutOfRange,
        )
        .unwrap_err();
        assert!(matches!(error, PmvError::InvalidValue { input: "ta", .. }));
    }

    #[test]
    fn pmv_rises_with_temperature() {
        let cool = Pmv.sensation(&inputs(20.0, 20.0, 50.0, 0.1, 1.1, 0.5));
        let warm = Pmv.sensation(&inputs(26.0, 26.0, 50.0, 0.1, 1.1, 0.5));
        assert!(warm > cool + 1.0);
    }
}
