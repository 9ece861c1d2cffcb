//! Calibration of the RC building against EnergyPlus: `setpoint-sim calibrate`.
//!
//! EnergyPlus runs an input file once under an excitation, a seeded random sequence of set-point
//! pairs (and HVAC-off spells) held for one to four hours each: closed-loop data at constant
//! set-points hides the dynamics (Lin, Middelkoop & Barooah, 2012). The RC model of a base
//! building TOML is then driven by the same commands and weather, and the knobs of
//! [`PARAMETERS`] (capacitances, conductances, infiltration, solar gain, the air–surface
//! coupling and the coil's dew point) are fitted by Nelder–Mead ([`nelder_mead`]) to
//! EnergyPlus's hourly cooling (and heating) load, zone air and mean radiant temperature and
//! humidity over a fitting period. EnergyPlus also runs the same days held at the building's
//! normal operating set-points ([`Periods::operation`]), and the fit matches that run's cooling
//! energy too: a model right about the dynamics but a few percent off at the rule the building
//! runs every day would misstate every saving against that rule. The fit is judged on a separate
//! validation period that follows it, by ASHRAE Guideline 14's statistics ([`stats`]).

mod excitation;
pub mod nelder_mead;
pub mod stats;

pub use excitation::excitation;

use serde::{Deserialize, Serialize};

use crate::building::BuildingConfig;
use crate::engine::{Engine, EngineError};
use crate::env::{Environment, SetPoint, SLOTS_PER_DAY};
use crate::weather::Weather;
use stats::{PeriodStatistics, Series};

/// How the calibration runs: the periods, counted in days from the start of the weather year, and
/// the set-points of normal operation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Periods {
    /// First day of the excitation (0 is 1 January); EnergyPlus holds 24 °C / 60 % before it.
    pub start_day: u64,
    /// Days at the start of the excitation that are simulated but not compared, so that the RC
    /// model forgets its initial state.
    pub warmup_days: u64,
    /// Days fitted.
    pub fit_days: u64,
    /// Days validated, right after the fitting days.
    pub validation_days: u64,
    /// The set-points of the building's normal operation (the fixed rule, 24 °C / 60 %), held
    /// in a second EnergyPlus run over the same days: the fit matches its cooling energy (NMBE).
    #[serde(default = "normal_operation")]
    pub operation: SetPoint,
}

fn normal_operation() -> SetPoint {
    SetPoint::FIXED_RULE
}

impl Default for Periods {
    fn default() -> Self {
        Self {
            start_day: 7,
            warmup_days: 2,
            fit_days: 21,
            validation_days: 14,
            operation: normal_operation(),
        }
    }
}

impl Periods {
    fn start_slot(&self) -> u64 {
        self.start_day * SLOTS_PER_DAY
    }

    fn slots(&self) -> u64 {
        (self.warmup_days + self.fit_days + self.validation_days) * SLOTS_PER_DAY
    }

    /// Slot offsets (from the start of the excitation) of the fitting and validation periods.
    fn fit_range(&self) -> std::ops::Range<usize> {
        let a = (self.warmup_days * SLOTS_PER_DAY) as usize;
        a..a + (self.fit_days * SLOTS_PER_DAY) as usize
    }

    fn validation_range(&self) -> std::ops::Range<usize> {
        let a = self.fit_range().end;
        a..a + (self.validation_days * SLOTS_PER_DAY) as usize
    }
}

/// Why a calibration could not run.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// A period is empty or runs past the weather year.
    #[error("calibration periods: {0}")]
    Periods(String),
    /// EnergyPlus failed.
    #[error("while running EnergyPlus under the excitation: {0}")]
    Engine(#[from] EngineError),
    /// The base building does not build.
    #[error("the base building: {0}")]
    Building(String),
    /// The statistics cannot be computed (e.g. no cooling in the validation period).
    #[error("the statistics: {0}")]
    Stats(#[from] stats::StatsError),
}

/// Drives `engine` from `start_slot` with `commands` and records what each slot did.
pub fn record(
    engine: &mut dyn Engine,
    start_slot: u64,
    commands: &[Option<SetPoint>],
) -> Result<Series, EngineError> {
    engine.reset(start_slot)?;
    let mut series = Series::default();
    for &command in commands {
        let r = engine.step(command)?;
        series.cooling_kwh.push(r.cooling_load_kwh());
        series.heating_kwh.push(r.heating_kwh);
        series.t_in_c.push(r.next.t_in_c);
        series.rh_in_pct.push(r.next.rh_in_pct);
        series.t_mrt_c.push(r.next.t_mrt_c);
    }
    Ok(series)
}

fn slice(series: &Series, range: std::ops::Range<usize>) -> Series {
    Series {
        cooling_kwh: series.cooling_kwh[range.clone()].to_vec(),
        heating_kwh: series.heating_kwh[range.clone()].to_vec(),
        t_in_c: series.t_in_c[range.clone()].to_vec(),
        rh_in_pct: series.rh_in_pct[range.clone()].to_vec(),
        t_mrt_c: series.t_mrt_c[range].to_vec(),
    }
}

/// A knob of the RC building that the calibration fits. Scales multiply the base value by e^θ;
/// offsets add θ·`unit` to it.
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    /// The building field(s) it sets, dotted.
    pub name: &'static str,
    /// Reads the (first) field.
    get: fn(&BuildingConfig) -> f64,
    /// Writes the field(s) from the base value and θ.
    set: fn(&mut BuildingConfig, &BuildingConfig, f64),
}

const MAX_LOG_SCALE: f64 = 1.609_437_912_434_100_3; // ln 5: at most 5 times the base, or a fifth

/// The fitted knobs, in the order of θ.
pub const PARAMETERS: [Parameter; 10] = [
    Parameter {
        name: "thermal_mass.heat_capacity_j_m2k",
        get: |b| b.thermal_mass.heat_capacity_j_m2k,
        set: |b, base, t| {
            b.thermal_mass.heat_capacity_j_m2k = base.thermal_mass.heat_capacity_j_m2k * t.exp()
        },
    },
    Parameter {
        name: "thermal_mass.effective_mass_area_factor",
        get: |b| b.thermal_mass.effective_mass_area_factor,
        set: |b, base, t| {
            b.thermal_mass.effective_mass_area_factor = base.thermal_mass.effective_mass_area_factor * t.exp()
        },
    },
    Parameter {
        name: "thermal_mass.air_capacity_multiplier",
        get: |b| b.thermal_mass.air_capacity_multiplier,
        set: |b, base, t| {
            b.thermal_mass.air_capacity_multiplier =
                (base.thermal_mass.air_capacity_multiplier * t.exp()).max(1.0)
        },
    },
    Parameter {
        name: "thermal_mass.moisture_capacity_multiplier",
        get: |b| b.thermal_mass.moisture_capacity_multiplier,
        set: |b, base, t| {
            b.thermal_mass.moisture_capacity_multiplier =
                (base.thermal_mass.moisture_capacity_multiplier * t.exp()).max(1.0)
        },
    },
    Parameter {
        name: "infiltration.air_changes_per_h",
        get: |b| b.infiltration.air_changes_per_h,
        set: |b, base, t| b.infiltration.air_changes_per_h = base.infiltration.air_changes_per_h * t.exp(),
    },
    Parameter {
        name: "walls, windows, roof: u_w_m2k (one scale)",
        get: |b| b.walls.first().map_or(f64::NAN, |w| w.u_w_m2k),
        set: |b, base, t| {
            for (w, w0) in b.walls.iter_mut().zip(&base.walls) {
                w.u_w_m2k = w0.u_w_m2k * t.exp();
            }
            for (w, w0) in b.windows.iter_mut().zip(&base.windows) {
                w.u_w_m2k = w0.u_w_m2k * t.exp();
            }
            if let (Some(r), Some(r0)) = (b.roof.as_mut(), base.roof.as_ref()) {
                r.u_w_m2k = r0.u_w_m2k * t.exp();
            }
        },
    },
    Parameter {
        name: "windows: shading_factor (one scale)",
        get: |b| b.windows.first().map_or(f64::NAN, |w| w.shading_factor),
        set: |b, base, t| {
            for (w, w0) in b.windows.iter_mut().zip(&base.windows) {
                w.shading_factor = (w0.shading_factor * t.exp()).min(1.0);
            }
        },
    },
    Parameter {
        name: "thermal_mass.surface_coefficient_w_m2k",
        get: |b| b.thermal_mass.surface_coefficient(),
        set: |b, base, t| {
            b.thermal_mass.surface_coefficient_w_m2k = Some(base.thermal_mass.surface_coefficient() * t.exp())
        },
    },
    Parameter {
        name: "thermal_mass.radiant_mass_share",
        get: |b| {
            b.thermal_mass
                .radiant_mass_share
                .unwrap_or_else(|| crate::thermal::Network::from_building(b).mass_share)
        },
        // After the U-value knob: the bound is what this building's windows leave.
        set: |b, base, t| {
            let share = crate::thermal::Network::from_building(base).mass_share * t.exp();
            b.thermal_mass.radiant_mass_share = Some(share.min(1.0 - b.window_radiant_share()));
        },
    },
    Parameter {
        name: "hvac.coil_apparatus_dew_point_c",
        get: |b| b.hvac.coil_apparatus_dew_point_c,
        // θ = ±ln 5 moves it by ±4.8 K.
        set: |b, base, t| b.hvac.coil_apparatus_dew_point_c = base.hvac.coil_apparatus_dew_point_c + 3.0 * t,
    },
];

/// The base building with the reference's wet coil: where the base has no coil supply air
/// temperature of its own, it takes the EnergyPlus ideal loads system's
/// ([`crate::energyplus::EnergyPlusEngine::cooling_supply_air_c`]), so that cooling dries the air
/// in both engines. The coil is part of the plant's structure, not a knob of the fit.
pub fn with_coil_of(base: &BuildingConfig, cooling_supply_air_c: Option<f64>) -> BuildingConfig {
    let mut building = base.clone();
    if building.hvac.coil_supply_air_c.is_none() {
        building.hvac.coil_supply_air_c = cooling_supply_air_c;
    }
    building
}

/// The building for θ: the base with each knob of [`PARAMETERS`] applied and deterministic
/// occupancy (EnergyPlus's schedules are).
pub fn building_at(base: &BuildingConfig, theta: &[f64]) -> BuildingConfig {
    let mut b = base.clone();
    b.occupancy.stochastic = false;
    for (p, &t) in PARAMETERS.iter().zip(theta) {
        (p.set)(&mut b, base, t);
    }
    b
}

/// A fitted knob.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    /// The field(s).
    pub name: String,
    /// Its value in the base building.
    pub base: f64,
    /// Its fitted value.
    pub fitted: f64,
}

/// What `calibrate` found, with the statistics of both periods before and after the fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    /// The periods.
    pub periods: Periods,
    /// Seed of the excitation.
    pub seed: u64,
    /// The base building against EnergyPlus on the fitting period.
    pub base_fit: PeriodStatistics,
    /// The base building on the validation period.
    pub base_validation: PeriodStatistics,
    /// The fitted building on the fitting period.
    pub fit: PeriodStatistics,
    /// The fitted building on the validation period: the figures that count.
    pub validation: PeriodStatistics,
    /// Held at the normal operation's set-points: the base building on the validation period
    /// (absent from reports written before the operation run existed).
    #[serde(default)]
    pub operation_base_validation: Option<PeriodStatistics>,
    /// Held at the normal operation's set-points: the fitted building on the fitting period.
    #[serde(default)]
    pub operation_fit: Option<PeriodStatistics>,
    /// Held at the normal operation's set-points: the fitted building on the validation period.
    #[serde(default)]
    pub operation_validation: Option<PeriodStatistics>,
    /// Whether the validation meets the goals (cooling CV(RMSE) ≤ 15 %, |NMBE| ≤ 5 %, zone
    /// temperature RMSE ≤ 0.5 K, and |NMBE| ≤ 5 % held at the normal operation's set-points).
    pub goals_met: bool,
    /// The knobs.
    pub parameters: Vec<FittedParameter>,
    /// Objective of the base and of the fitted building on the fitting period, the normal
    /// operation's term included.
    pub objective_base: f64,
    /// See `objective_base`.
    pub objective_fitted: f64,
    /// RC simulations the fit used.
    pub evaluations: usize,
    /// Seconds EnergyPlus took (start-up, warm-up, the excitation and the normal operation).
    pub energyplus_s: f64,
    /// Seconds the fit took.
    pub fit_s: f64,
}

/// The fitting objective: each statistic over its goal, squared and summed, so that a model at
/// all goals scores about 3 (cooling CV(RMSE)/15 %, NMBE/5 %, T RMSE/0.5 K, RH RMSE/5 %, mean
/// radiant T RMSE/0.5 K, and the heating terms where the reference heats). The radiant
/// temperature counts because the comfort models take it: a model with the air right and the
/// surfaces a kelvin off would train a controller on comfort the reference does not give.
pub fn objective(s: &PeriodStatistics) -> f64 {
    let sq = |v: Option<f64>, goal: f64| v.map_or(f64::INFINITY, |v| (v / goal).powi(2));
    let mut j = sq(s.cooling_cv_rmse_pct, stats::GOAL_CV_RMSE_PCT)
        + sq(s.cooling_nmbe_pct, stats::GOAL_ABS_NMBE_PCT)
        + (s.t_rmse_k / stats::GOAL_T_RMSE_K).powi(2)
        + (s.rh_rmse_pct / 5.0).powi(2)
        + (s.t_mrt_rmse_k / stats::GOAL_T_RMSE_K).powi(2);
    if s.heating_cv_rmse_pct.is_some() || s.heating_nmbe_pct.is_some() {
        j += sq(s.heating_cv_rmse_pct, stats::GOAL_CV_RMSE_PCT)
            + sq(s.heating_nmbe_pct, stats::GOAL_ABS_NMBE_PCT);
    }
    j
}

/// The normal operation's term of the fitting objective: its cooling (and heating) NMBE over
/// the goal, squared. Only the bias counts: the hourly shape is the excitation's to fit.
pub fn operation_objective(s: &PeriodStatistics) -> f64 {
    let sq = |v: Option<f64>| v.map_or(f64::INFINITY, |v| (v / stats::GOAL_ABS_NMBE_PCT).powi(2));
    let mut j = sq(s.cooling_nmbe_pct);
    if s.heating_nmbe_pct.is_some() {
        j += sq(s.heating_nmbe_pct);
    }
    j
}

/// The outcome of a calibration: the fitted building, the report, and the series behind it.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The fitted building.
    pub building: BuildingConfig,
    /// The statistics and knobs.
    pub report: CalibrationReport,
    /// The excitation, one command per slot from the start of the warm-up days.
    pub commands: Vec<Option<SetPoint>>,
    /// What EnergyPlus did under it.
    pub reference: Series,
    /// What the fitted RC building did under it.
    pub model: Series,
}

impl Calibration {
    /// Writes the per-slot series as CSV: slot, period, commands, then EnergyPlus's and the
    /// fitted RC model's cooling, heating, zone temperature and humidity.
    pub fn write_csv(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        let p = &self.report.periods;
        writeln!(
            out,
            "slot_idx,period,t_set_c,rh_set_pct,eplus_cooling_kwh,rc_cooling_kwh,eplus_heating_kwh,rc_heating_kwh,\
             eplus_t_in_c,rc_t_in_c,eplus_rh_in_pct,rc_rh_in_pct,eplus_t_mrt_c,rc_t_mrt_c"
        )?;
        let (fit, validation) = (p.fit_range(), p.validation_range());
        for (i, command) in self.commands.iter().enumerate() {
            let period = if fit.contains(&i) {
                "fit"
            } else if validation.contains(&i) {
                "validation"
            } else {
                "warmup"
            };
            let (t, rh) = command.map_or((String::new(), String::new()), |c| {
                (c.t_set_c.to_string(), c.rh_set_pct.to_string())
            });
            let (r, m) = (&self.reference, &self.model);
            writeln!(
                out,
                "{},{period},{t},{rh},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{:.2},{:.2},{:.3},{:.3}",
                p.start_slot() + i as u64,
                r.cooling_kwh[i],
                m.cooling_kwh[i],
                r.heating_kwh[i],
                m.heating_kwh[i],
                r.t_in_c[i],
                m.t_in_c[i],
                r.rh_in_pct[i],
                m.rh_in_pct[i],
                r.t_mrt_c[i],
                m.t_mrt_c[i],
            )?;
        }
        Ok(())
    }
}

/// Fits `base` to EnergyPlus (`eplus`, already set up for the input file and weather) and
/// returns the fitted building with the report. `weather` is the weather file's year for the RC
/// model.
pub fn calibrate(
    eplus: &mut dyn Engine,
    base: &BuildingConfig,
    weather: &Weather,
    periods: &Periods,
    seed: u64,
    max_evaluations: usize,
) -> Result<Calibration, CalibrationError> {
    if periods.fit_days == 0 || periods.validation_days == 0 {
        return Err(CalibrationError::Periods(
            "the fitting and validation periods need at least one day each".into(),
        ));
    }
    let end_day = periods.start_day + periods.warmup_days + periods.fit_days + periods.validation_days;
    if end_day > 365 {
        return Err(CalibrationError::Periods(format!(
            "they end on day {end_day}, past the weather year's 365 days"
        )));
    }
    base.validate()
        .map_err(|e| CalibrationError::Building(e.to_string()))?;
    let commands = excitation(seed, periods.slots());
    let started = std::time::Instant::now();
    let reference = record(eplus, periods.start_slot(), &commands)?;
    let held = vec![Some(periods.operation); commands.len()];
    let reference_held = record(eplus, periods.start_slot(), &held)?;
    let energyplus_s = started.elapsed().as_secs_f64();
    tracing::info!(
        slots = 2 * commands.len(),
        seconds = energyplus_s,
        "EnergyPlus ran the excitation and the normal operation"
    );

    let (fit_range, validation_range) = (periods.fit_range(), periods.validation_range());
    let (ref_fit, ref_val) = (
        slice(&reference, fit_range.clone()),
        slice(&reference, validation_range.clone()),
    );
    let (held_fit, held_val) = (
        slice(&reference_held, fit_range.clone()),
        slice(&reference_held, validation_range.clone()),
    );
    let simulate = |theta: &[f64], commands: &[Option<SetPoint>]| -> Option<Series> {
        let building = building_at(base, theta);
        building.validate().ok()?;
        let mut env = Environment::new(&building, weather.clone(), 0).ok()?;
        record(&mut env, periods.start_slot(), commands).ok()
    };
    // The excitation's and the normal operation's statistics on the fitting period.
    let fit_statistics = |theta: &[f64]| -> Option<(PeriodStatistics, PeriodStatistics)> {
        let excited = simulate(theta, &commands)?;
        let operated = simulate(theta, &held)?;
        Some((
            PeriodStatistics::of(&ref_fit, &slice(&excited, fit_range.clone())).ok()?,
            PeriodStatistics::of(&held_fit, &slice(&operated, fit_range.clone())).ok()?,
        ))
    };
    let fit_objective = |theta: &[f64]| -> f64 {
        if theta.iter().any(|t| t.abs() > MAX_LOG_SCALE) {
            return f64::INFINITY;
        }
        fit_statistics(theta).map_or(f64::INFINITY, |(s, h)| objective(&s) + operation_objective(&h))
    };
    let zero = vec![0.0; PARAMETERS.len()];
    let unbuildable =
        || CalibrationError::Building("the RC model of the base building does not build".into());
    let base_model = simulate(&zero, &commands).ok_or_else(unbuildable)?;
    let base_held = simulate(&zero, &held).ok_or_else(unbuildable)?;
    let base_fit = PeriodStatistics::of(&ref_fit, &slice(&base_model, fit_range.clone()))?;
    let base_validation = PeriodStatistics::of(&ref_val, &slice(&base_model, validation_range.clone()))?;
    let base_held_fit = PeriodStatistics::of(&held_fit, &slice(&base_held, fit_range.clone()))?;
    let operation_base_validation =
        PeriodStatistics::of(&held_val, &slice(&base_held, validation_range.clone()))?;

    let started = std::time::Instant::now();
    // Two passes: a restart from the first minimum rebuilds the simplex, which often collapses
    // along a valley in the first.
    let first = nelder_mead::minimize(fit_objective, &zero, 0.4, 1e-6, max_evaluations / 2);
    let second = nelder_mead::minimize(
        fit_objective,
        &first.x,
        0.15,
        1e-7,
        max_evaluations.saturating_sub(first.evaluations),
    );
    let best = if second.value <= first.value {
        &second
    } else {
        &first
    };
    let fit_s = started.elapsed().as_secs_f64();
    let fitted = building_at(base, &best.x);
    let model = simulate(&best.x, &commands).expect("the best point was simulated");
    let model_held = simulate(&best.x, &held).expect("the best point was simulated");
    let fit = PeriodStatistics::of(&ref_fit, &slice(&model, fit_range.clone()))?;
    let validation = PeriodStatistics::of(&ref_val, &slice(&model, validation_range.clone()))?;
    let operation_fit = PeriodStatistics::of(&held_fit, &slice(&model_held, fit_range))?;
    let operation_validation = PeriodStatistics::of(&held_val, &slice(&model_held, validation_range))?;
    let operation_met = operation_validation
        .cooling_nmbe_pct
        .is_some_and(|n| n.abs() <= stats::GOAL_ABS_NMBE_PCT);
    let report = CalibrationReport {
        periods: periods.clone(),
        seed,
        objective_base: objective(&base_fit) + operation_objective(&base_held_fit),
        objective_fitted: objective(&fit) + operation_objective(&operation_fit),
        base_fit,
        base_validation,
        goals_met: validation.meets_goals() && operation_met,
        fit,
        validation,
        operation_base_validation: Some(operation_base_validation),
        operation_fit: Some(operation_fit),
        operation_validation: Some(operation_validation),
        parameters: PARAMETERS
            .iter()
            .map(|p| FittedParameter {
                name: p.name.into(),
                base: (p.get)(base),
                fitted: (p.get)(&fitted),
            })
            .collect(),
        evaluations: first.evaluations + second.evaluations,
        energyplus_s,
        fit_s,
    };
    Ok(Calibration {
        building: fitted,
        report,
        commands,
        reference,
        model,
    })
}

/// The calibrated building as a TOML file, with a header that says where it came from and how
/// well it fits.
pub fn to_toml(
    building: &BuildingConfig,
    report: &CalibrationReport,
    idf_name: &str,
) -> Result<String, toml::ser::Error> {
    let v = &report.validation;
    let pct = |x: Option<f64>| x.map_or("n/a".to_owned(), |x| format!("{x:.1} %"));
    let header = format!(
        "# Calibrated by `setpoint-sim calibrate` against EnergyPlus running {idf_name}: {} fitting days from \
         day {} (after {} warm-up days),\n# validated on the {} days after them (ASHRAE Guideline 14, hourly): \
         cooling CV(RMSE) {}, NMBE {}, zone T RMSE {:.2} K, RH RMSE {:.1} %, mean radiant T RMSE {:.2} K;\n\
         # held at {} °C / {} % (normal operation): cooling NMBE {}.\n",
        report.periods.fit_days,
        report.periods.start_day + report.periods.warmup_days,
        report.periods.warmup_days,
        report.periods.validation_days,
        pct(v.cooling_cv_rmse_pct),
        pct(v.cooling_nmbe_pct),
        v.t_rmse_k,
        v.rh_rmse_pct,
        v.t_mrt_rmse_k,
        report.periods.operation.t_set_c,
        report.periods.operation.rh_set_pct,
        pct(report.operation_validation.as_ref().and_then(|o| o.cooling_nmbe_pct)),
    );
    Ok(format!("{header}\n{}", toml::to_string(building)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_takes_the_reference_coil_unless_the_base_has_one() {
        let lab = BuildingConfig::paper_lab();
        assert_eq!(with_coil_of(&lab, Some(13.0)).hvac.coil_supply_air_c, Some(13.0));
        assert_eq!(with_coil_of(&lab, None), lab);
        let mut own = lab.clone();
        own.hvac.coil_supply_air_c = Some(12.0);
        assert_eq!(with_coil_of(&own, Some(13.0)).hvac.coil_supply_air_c, Some(12.0));
        // It survives the TOML the calibration writes.
        let fitted = with_coil_of(&lab, Some(13.0));
        let text = toml::to_string(&fitted).unwrap();
        assert!(text.contains("coil_supply_air_c = 13.0"), "{text}");
        assert_eq!(
            BuildingConfig::from_toml_str(&text, "fitted.toml").unwrap(),
            fitted
        );
    }

    #[test]
    fn theta_zero_is_the_base_and_the_knobs_move_their_fields() {
        let base = BuildingConfig::paper_lab();
        let same = building_at(&base, &[0.0; PARAMETERS.len()]);
        for p in &PARAMETERS {
            assert_eq!((p.get)(&same), (p.get)(&base), "{}", p.name);
        }
        assert!(!same.occupancy.stochastic);
        let mut theta = [0.0; PARAMETERS.len()];
        theta[5] = 2f64.ln();
        let doubled = building_at(&base, &theta);
        assert!((doubled.windows[0].u_w_m2k - 2.0 * base.windows[0].u_w_m2k).abs() < 1e-12);
        assert!((doubled.roof.unwrap().u_w_m2k - 2.0 * base.roof.as_ref().unwrap().u_w_m2k).abs() < 1e-12);
        theta[6] = 1.0;
        assert_eq!(
            building_at(&base, &theta).windows[0].shading_factor,
            1.0,
            "at most 1"
        );
    }

    #[test]
    fn the_rc_model_fits_itself_back_from_a_perturbed_start() {
        // The reference is the RC model with known knobs: the fit must find a better match than
        // the unperturbed base, on the validation days too.
        let weather = Weather::synthetic(1);
        let base = BuildingConfig::paper_lab();
        let mut truth = [0.0; PARAMETERS.len()];
        truth[0] = 0.4;
        truth[4] = -0.5;
        truth[5] = 0.3;
        let mut reference = Environment::new(&building_at(&base, &truth), weather.clone(), 0).unwrap();
        let periods = Periods {
            start_day: 3,
            warmup_days: 1,
            fit_days: 3,
            validation_days: 2,
            ..Periods::default()
        };
        let calibration = calibrate(&mut reference, &base, &weather, &periods, 5, 300).unwrap();
        let (fitted, report) = (&calibration.building, &calibration.report);
        assert!(
            report.objective_fitted < 0.5 * report.objective_base,
            "{report:#?}"
        );
        assert!(
            report.validation.t_rmse_k <= report.base_validation.t_rmse_k,
            "{report:#?}"
        );
        assert!(
            report.validation.cooling_cv_rmse_pct.unwrap() < 15.0,
            "{report:#?}"
        );
        // The normal operation's run is fitted too.
        let held = report
            .operation_validation
            .as_ref()
            .unwrap()
            .cooling_nmbe_pct
            .unwrap();
        let base_held = report
            .operation_base_validation
            .as_ref()
            .unwrap()
            .cooling_nmbe_pct
            .unwrap();
        assert!(held.abs() < 5.0 && held.abs() < base_held.abs(), "{report:#?}");
        let text = to_toml(fitted, report, "model.idf").unwrap();
        let back = BuildingConfig::from_toml_str(&text, "calibrated.toml").unwrap();
        assert_eq!(&back, fitted);
        let mut csv = Vec::new();
        calibration.write_csv(&mut csv).unwrap();
        let csv = String::from_utf8(csv).unwrap();
        assert_eq!(csv.lines().count(), 1 + 6 * 48, "a header and a row per slot");
        assert_eq!(csv.lines().filter(|l| l.contains(",validation,")).count(), 2 * 48);
        assert!(text.starts_with("# Calibrated by"));
        assert!(
            text.contains("held at 24 °C / 60 % (normal operation): cooling NMBE"),
            "{text}"
        );
    }
}
