//! One per-slot interface for both building engines: the RC [`Environment`] and EnergyPlus
//! ([`EnergyPlusEngine`]). Both reset to a slot, step one 30-minute slot with a set-point (or
//! with the HVAC off) and report the slot with the same fields and units ([`SlotReport`]).

use std::io::Write;

use crate::building::BuildingConfig;
use crate::energyplus::{EnergyPlusEngine, EnergyPlusError};
use crate::env::{Environment, Observation, SetPoint, SlotReport, SLOTS_PER_DAY};
use crate::simulate::RunSummary;

/// Why an engine could not reset or step.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// EnergyPlus failed or its run period ended.
    #[error(transparent)]
    EnergyPlus(#[from] EnergyPlusError),
}

/// A building engine stepped one slot at a time.
pub trait Engine {
    /// A short name for reports: `rc` or `energyplus`.
    fn name(&self) -> &'static str;

    /// Starts an episode at `slot_idx` and returns the zone's sensors then.
    fn reset(&mut self, slot_idx: u64) -> Result<Observation, EngineError>;

    /// Simulates one slot with the HVAC tracking `setpoint`, or switched off when `None`.
    fn step(&mut self, setpoint: Option<SetPoint>) -> Result<SlotReport, EngineError>;

    /// Conditioned floor area, m².
    fn floor_area_m2(&self) -> f64;
}

impl Engine for Environment {
    fn name(&self) -> &'static str {
        "rc"
    }

    fn reset(&mut self, slot_idx: u64) -> Result<Observation, EngineError> {
        Ok(Environment::reset(self, slot_idx))
    }

    fn step(&mut self, setpoint: Option<SetPoint>) -> Result<SlotReport, EngineError> {
        Ok(match setpoint {
            Some(sp) => Environment::step(self, sp),
            None => self.step_hvac_off(),
        })
    }

    fn floor_area_m2(&self) -> f64 {
        Environment::floor_area_m2(self)
    }
}

impl Engine for EnergyPlusEngine {
    fn name(&self) -> &'static str {
        "energyplus"
    }

    fn reset(&mut self, slot_idx: u64) -> Result<Observation, EngineError> {
        Ok(EnergyPlusEngine::reset(self, slot_idx)?)
    }

    fn step(&mut self, setpoint: Option<SetPoint>) -> Result<SlotReport, EngineError> {
        Ok(EnergyPlusEngine::step(self, setpoint)?)
    }

    fn floor_area_m2(&self) -> f64 {
        EnergyPlusEngine::floor_area_m2(self)
    }
}

/// Runs `slots` slots from `start_slot` with a constant set-point (or the HVAC off), calling
/// `on_slot` with each slot's starting observation and report, and returns the totals.
pub fn run_fixed(
    engine: &mut dyn Engine,
    start_slot: u64,
    slots: u64,
    setpoint: Option<SetPoint>,
    on_slot: impl FnMut(&Observation, &SlotReport),
) -> Result<RunSummary, EngineError> {
    run_commands(engine, start_slot, slots, |_| setpoint, on_slot)
}

/// Whether `building`'s occupancy schedule has people in the hour that `slot_idx` starts in (its
/// weekday or weekend profile above 0): the scheduled hours of a set-back rule.
pub fn scheduled(building: &BuildingConfig, slot_idx: u64) -> bool {
    let occupancy = &building.occupancy;
    let weekday = (u64::from(occupancy.first_weekday) + slot_idx / SLOTS_PER_DAY) % 7;
    let hour = ((slot_idx % SLOTS_PER_DAY) / 2) as usize;
    let profile = if weekday < 5 {
        &occupancy.weekday_profile
    } else {
        &occupancy.weekend_profile
    };
    profile.get(hour).is_some_and(|&f| f > 0.0)
}

/// Like [`run_fixed`], with the command of each slot given by `command(slot_idx)`.
pub fn run_commands(
    engine: &mut dyn Engine,
    start_slot: u64,
    slots: u64,
    command: impl Fn(u64) -> Option<SetPoint>,
    mut on_slot: impl FnMut(&Observation, &SlotReport),
) -> Result<RunSummary, EngineError> {
    let mut obs = engine.reset(start_slot)?;
    let mut summary = RunSummary::default();
    for _ in 0..slots {
        let report = engine.step(command(obs.slot_idx))?;
        summary.add(&report, obs.t_out_c);
        on_slot(&obs, &report);
        obs = report.next;
    }
    Ok(summary.finish(engine.floor_area_m2()))
}

/// The per-slot time series: the columns of the bridge's `zone_state` table, one row per slot
/// with the sensors at the slot's start and the energy of the slot itself.
pub const CSV_HEADER: &str =
    "slot_idx,t_in_c,rh_in_pct,t_out_c,rh_out_pct,t_mrt_c,occupants,hvac_kwh,cooling_load_kwh,heating_kwh";

/// Writes one row of [`CSV_HEADER`].
pub fn write_csv_row(out: &mut impl Write, start: &Observation, report: &SlotReport) -> std::io::Result<()> {
    writeln!(
        out,
        "{},{:.4},{:.4},{:.4},{:.4},{:.4},{},{:.6},{:.6},{:.6}",
        start.slot_idx,
        start.t_in_c,
        start.rh_in_pct,
        start.t_out_c,
        start.rh_out_pct,
        start.t_mrt_c,
        start.occupants,
        report.hvac_kwh,
        report.cooling_load_kwh(),
        report.heating_kwh,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildingConfig, Weather};

    fn rc() -> Environment {
        Environment::new(&BuildingConfig::paper_lab(), Weather::synthetic(3), 3).unwrap()
    }

    #[test]
    fn the_rc_engine_runs_as_its_environment_does() {
        let sp = SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        };
        let through_trait = run_fixed(&mut rc(), 96, 48, Some(sp), |_, _| {}).unwrap();
        let direct = crate::simulate::run_fixed(&mut rc(), 96, 48, Some(sp));
        assert_eq!(through_trait, direct);
    }

    #[test]
    fn the_scheduled_hours_follow_the_occupancy_profiles() {
        let lab = BuildingConfig::paper_lab();
        // 1 January is a Sunday: 09-18 h at weekends; Monday 2 January 07-22 h.
        let hours = |day: u64| -> Vec<u64> {
            (0..24)
                .filter(|h| scheduled(&lab, day * SLOTS_PER_DAY + 2 * h + 1))
                .collect()
        };
        assert_eq!(hours(0), (9..18).collect::<Vec<_>>());
        assert_eq!(hours(1), (7..22).collect::<Vec<_>>());
        let sp = SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        };
        let mut commands = Vec::new();
        run_commands(
            &mut rc(),
            0,
            96,
            |slot| scheduled(&lab, slot).then_some(sp),
            |_, r| commands.push(r.applied),
        )
        .unwrap();
        assert_eq!(commands.iter().filter(|c| c.is_some()).count(), 2 * (9 + 15));
        assert_eq!(commands[2 * 9], Some(sp));
        assert_eq!(commands[2 * 9 - 1], None);
    }

    #[test]
    fn each_csv_row_holds_its_own_slots_energy() {
        let mut env = rc();
        let mut rows = Vec::new();
        let mut reports = Vec::new();
        let sp = SetPoint {
            t_set_c: 23.0,
            rh_set_pct: 55.0,
        };
        run_fixed(&mut env, 20, 3, Some(sp), |obs, report| {
            write_csv_row(&mut rows, obs, report).unwrap();
            reports.push(*report);
        })
        .unwrap();
        let text = String::from_utf8(rows).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        for (i, (line, report)) in lines.iter().zip(&reports).enumerate() {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), CSV_HEADER.split(',').count());
            assert_eq!(fields[0], (20 + i).to_string());
            let hvac: f64 = fields[7].parse().unwrap();
            assert!((hvac - report.hvac_kwh).abs() < 1e-6, "{line}");
            assert_eq!(report.next.slot_idx, 21 + i as u64);
        }
    }
}
