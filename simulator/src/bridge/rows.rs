//! The rows of the table contract, as Rust types. Field names are the column names.

use crate::env::SetPoint;
use serde::{Deserialize, Serialize};

/// A thermal zone (`zone` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneRow {
    /// Identifier, unique across the database.
    pub zone_id: String,
    /// Name for people.
    pub name: String,
    /// Conditioned floor area, m².
    pub floor_area_m2: f64,
    /// Who writes the zone's state (`setpoint-sim` or a building system's name).
    pub source: String,
}

/// The sensors of a zone at the start of a slot (`zone_state` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneStateRow {
    /// The zone.
    pub zone_id: String,
    /// Slot index: 30-minute slots since the run's origin.
    pub slot_idx: i64,
    /// Start of the slot, seconds since the Unix epoch (UTC).
    pub slot_start_unix_s: i64,
    /// Indoor air temperature, °C.
    pub t_in_c: f64,
    /// Indoor relative humidity, %.
    pub rh_in_pct: f64,
    /// Outdoor temperature, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// Mean radiant temperature, °C.
    pub t_mrt_c: f64,
    /// People present.
    pub occupants: i64,
    /// HVAC electricity of the previous slot, kWh.
    pub hvac_kwh: f64,
    /// Cooling-coil load of the previous slot, kWh thermal.
    pub cooling_load_kwh: f64,
    /// Heating of the previous slot, kWh thermal.
    pub heating_kwh: f64,
    /// When the row was written, ms since the Unix epoch.
    pub created_at_ms: i64,
}

impl ZoneStateRow {
    /// Indoor air temperatures the controller accepts, °C (the service's `/setpoint` range).
    pub const T_IN_RANGE_C: (f64, f64) = (-10.0, 60.0);
    /// Outdoor temperatures the controller accepts, °C.
    pub const T_OUT_RANGE_C: (f64, f64) = (-60.0, 60.0);
    /// People per zone the controller accepts.
    pub const MAX_OCCUPANTS: i64 = 100_000;

    /// What is wrong with the row's values, if anything: a non-finite number, a temperature or
    /// humidity outside the accepted ranges, or a negative head count. A controller answers such a
    /// row with its fallback instead of feeding it to a policy.
    pub fn problem(&self) -> Option<String> {
        let ranged = [
            ("t_in_c", self.t_in_c, Self::T_IN_RANGE_C, "°C"),
            ("rh_in_pct", self.rh_in_pct, (0.0, 100.0), "%"),
            ("t_out_c", self.t_out_c, Self::T_OUT_RANGE_C, "°C"),
            ("rh_out_pct", self.rh_out_pct, (0.0, 100.0), "%"),
        ];
        for (column, v, (lo, hi), unit) in ranged {
            if !(lo..=hi).contains(&v) {
                return Some(format!("{column} = {v} is outside {lo}..{hi} {unit}"));
            }
        }
        let finite = [
            ("t_mrt_c", self.t_mrt_c),
            ("hvac_kwh", self.hvac_kwh),
            ("cooling_load_kwh", self.cooling_load_kwh),
            ("heating_kwh", self.heating_kwh),
        ];
        if let Some((column, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Some(format!("{column} = {v} is not a finite number"));
        }
        if !(0..=Self::MAX_OCCUPANTS).contains(&self.occupants) {
            return Some(format!(
                "occupants = {} is outside 0..{}",
                self.occupants,
                Self::MAX_OCCUPANTS
            ));
        }
        None
    }
}

/// A `zone_state` row that cannot be used: a value of the wrong type (SQLite stores text in a
/// number column) or out of range. Its key is known, so it can still be answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BadStateRow {
    /// The zone.
    pub zone_id: String,
    /// The slot.
    pub slot_idx: i64,
    /// What is wrong, naming the column.
    pub reason: String,
}

/// A pending `zone_state` row: usable, or bad but answerable.
pub type PendingState = Result<ZoneStateRow, BadStateRow>;

/// The set-points of a zone for a slot (`setpoint` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetpointRow {
    /// The zone.
    pub zone_id: String,
    /// The slot the set-points apply to.
    pub slot_idx: i64,
    /// Temperature set-point, °C.
    pub t_set_c: f64,
    /// Relative-humidity set-point, %.
    pub rh_set_pct: f64,
    /// Who decided (a policy name and version, `fallback`, or [`SIMULATOR_HOLD`]).
    pub decided_by: String,
    /// Whether the set-points are a fallback rather than the policy's own answer.
    pub is_fallback: bool,
    /// Whether the HVAC runs during the slot: tracking the set-points when true, off (no fan,
    /// no coil, the zone floats) when false.
    pub hvac_on: bool,
    /// When the row was written, ms since the Unix epoch.
    pub created_at_ms: i64,
}

impl SetpointRow {
    /// The command the building applies: the set-points, or `None` for the HVAC off.
    pub fn command(&self) -> Option<SetPoint> {
        self.hvac_on.then_some(SetPoint {
            t_set_c: self.t_set_c,
            rh_set_pct: self.rh_set_pct,
        })
    }
}

/// `decided_by` of the rows the simulator writes when no set-point arrived in time and it kept the
/// previous ones.
pub const SIMULATOR_HOLD: &str = "simulator-hold";

/// The simulator's restart point for a zone (`sim_checkpoint` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointRow {
    /// The zone.
    pub zone_id: String,
    /// The slot whose state row was written with this checkpoint.
    pub slot_idx: i64,
    /// The simulator's serialized zone state.
    pub state_json: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> ZoneStateRow {
        ZoneStateRow {
            zone_id: "z".into(),
            slot_idx: 3,
            slot_start_unix_s: 0,
            t_in_c: 26.0,
            rh_in_pct: 60.0,
            t_out_c: 31.0,
            rh_out_pct: 80.0,
            t_mrt_c: 26.0,
            occupants: 10,
            hvac_kwh: 1.0,
            cooling_load_kwh: 3.0,
            heating_kwh: 0.0,
            created_at_ms: 0,
        }
    }

    #[test]
    fn a_plausible_row_has_no_problem_and_each_bad_value_is_named() {
        assert_eq!(row().problem(), None);
        type Spoil = fn(&mut ZoneStateRow);
        let cases: [(Spoil, &str); 6] = [
            (|r| r.t_in_c = f64::NAN, "t_in_c = NaN is outside -10..60 °C"),
            (|r| r.t_in_c = 500.0, "t_in_c = 500 is outside -10..60 °C"),
            (|r| r.rh_in_pct = -3.0, "rh_in_pct = -3 is outside 0..100 %"),
            (
                |r| r.t_out_c = f64::INFINITY,
                "t_out_c = inf is outside -60..60 °C",
            ),
            (|r| r.hvac_kwh = f64::NAN, "hvac_kwh = NaN is not a finite number"),
            (|r| r.occupants = -1, "occupants = -1 is outside 0..100000"),
        ];
        for (spoil, reason) in cases {
            let mut r = row();
            spoil(&mut r);
            assert_eq!(r.problem().as_deref(), Some(reason));
        }
    }
}
