//! The rows of the table contract, as Rust types. Field names are the column names.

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
    /// When the row was written, ms since the Unix epoch.
    pub created_at_ms: i64,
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
