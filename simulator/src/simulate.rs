//! In-process runs with a fixed set-point rule, and the totals they produce.

use serde::{Deserialize, Serialize};

use crate::env::{Environment, SetPoint, SlotReport};

/// Totals of a run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RunSummary {
    /// Slots simulated.
    pub slots: u64,
    /// Conditioned floor area, m².
    pub floor_area_m2: f64,
    /// HVAC electricity, kWh.
    pub hvac_kwh: f64,
    /// HVAC electricity per floor area, kWh/m².
    pub hvac_kwh_per_m2: f64,
    /// HVAC electricity per floor area scaled to a year, kWh/(m²·a).
    pub hvac_kwh_per_m2_year: f64,
    /// Chiller plant electricity, kWh.
    pub chiller_kwh: f64,
    /// Supply fan electricity, kWh.
    pub fan_kwh: f64,
    /// Cooling coil load, sensible plus latent, kWh thermal.
    pub cooling_load_kwh: f64,
    /// Latent part of the cooling load, kWh thermal.
    pub cooling_latent_kwh: f64,
    /// Heating, kWh thermal.
    pub heating_kwh: f64,
    /// Mean indoor air temperature, °C.
    pub mean_t_in: f64,
    /// Mean indoor relative humidity, %.
    pub mean_rh_in: f64,
    /// Mean outdoor temperature, °C.
    pub mean_t_out: f64,
    /// Share of slots in which the plant could not reach a set-point.
    pub capacity_limited_share: f64,
    /// Largest energy-balance residual of any node in any slot, kJ.
    pub max_balance_residual_kj: f64,
}

impl RunSummary {
    /// Adds one slot's report; `t_in` and `rh_in` are the conditions reached at its end.
    pub fn add(&mut self, report: &SlotReport, t_out_c: f64) {
        self.slots += 1;
        self.hvac_kwh += report.hvac_kwh;
        self.chiller_kwh += report.chiller_kwh;
        self.fan_kwh += report.fan_kwh;
        self.cooling_load_kwh += report.cooling_load_kwh();
        self.cooling_latent_kwh += report.cooling_latent_kwh;
        self.heating_kwh += report.heating_kwh;
        self.mean_t_in += report.next.t_in_c;
        self.mean_rh_in += report.next.rh_in_pct;
        self.mean_t_out += t_out_c;
        self.capacity_limited_share += f64::from(u8::from(report.capacity_limited));
        self.max_balance_residual_kj = self.max_balance_residual_kj.max(report.balance.max_residual_kj());
    }

    /// Turns the sums into means and intensities.
    pub fn finish(mut self, floor_area_m2: f64) -> Self {
        let n = self.slots.max(1) as f64;
        self.floor_area_m2 = floor_area_m2;
        self.mean_t_in /= n;
        self.mean_rh_in /= n;
        self.mean_t_out /= n;
        self.capacity_limited_share /= n;
        self.hvac_kwh_per_m2 = self.hvac_kwh / floor_area_m2;
        self.hvac_kwh_per_m2_year = self.hvac_kwh_per_m2 * crate::env::SLOTS_PER_YEAR as f64 / n;
        self
    }
}

/// Runs `slots` slots from `start_slot` with a constant set-point, or with the HVAC off.
pub fn run_fixed(
    env: &mut Environment,
    start_slot: u64,
    slots: u64,
    setpoint: Option<SetPoint>,
) -> RunSummary {
    let mut obs = env.reset(start_slot);
    let mut summary = RunSummary::default();
    for _ in 0..slots {
        let report = env.step_command(setpoint);
        summary.add(&report, obs.t_out_c);
        obs = report.next;
    }
    summary.finish(env.floor_area_m2())
}
