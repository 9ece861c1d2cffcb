//! `GET /fleet`: every zone at a glance, for the dashboard's overview: the latest state row, the
//! set-points in force and who decided them, the predicted comfort, the energy of the current
//! (simulated) day, the age of the latest row, and whether the zone is stale or on its fallback.
//! Two database statements for the whole fleet (`bridge::fleet_latest`, `bridge::energy_since`),
//! whatever the number of zones.

use std::collections::HashMap;
use std::sync::Arc;

use axum::extract::State;
use axum::routing::get;
use axum::{Json, Router};
use serde::Serialize;

use super::error::{from_db, ApiError};
use crate::service::AppState;
use crate::sim::bridge::{self, now_ms, FleetRow, ZoneStateRow};

/// Seconds in a slot.
pub const SLOT_S: i64 = 1800;

/// The fleet (`Fleet` in `openapi.yaml`).
#[derive(Debug, Serialize)]
pub struct Fleet {
    /// When the answer was made, ms since the Unix epoch.
    pub generated_at_ms: i64,
    /// The newest slot of any zone; null before the first state row.
    pub newest_slot_idx: Option<i64>,
    /// Start of the local day (`bridge.utc_offset_h`) of the newest slot, Unix seconds: the day
    /// whose energy `energy_today_kwh` sums.
    pub day_start_unix_s: Option<i64>,
    /// A zone whose newest slot lags the fleet's newest by this many slots is stale.
    pub stale_after_slots: i64,
    /// The comfort model behind `sensation`.
    pub comfort_model: String,
    /// Every zone, by id.
    pub zones: Vec<FleetZone>,
}

/// One zone of the fleet (`FleetZone` in `openapi.yaml`); the state fields are null before the
/// zone's first state row, the set-point fields before its first set-point row.
#[derive(Debug, Serialize)]
pub struct FleetZone {
    /// Identifier.
    pub zone_id: String,
    /// Name for people.
    pub name: String,
    /// Conditioned floor area, m².
    pub floor_area_m2: f64,
    /// Slot of the newest state row.
    pub slot_idx: Option<i64>,
    /// Its start, Unix seconds.
    pub slot_start_unix_s: Option<i64>,
    /// Indoor air temperature, °C.
    pub t_in_c: Option<f64>,
    /// Indoor relative humidity, %.
    pub rh_in_pct: Option<f64>,
    /// Outdoor temperature, °C.
    pub t_out_c: Option<f64>,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: Option<f64>,
    /// People present.
    pub occupants: Option<i64>,
    /// Slot of the newest set-point row.
    pub setpoint_slot_idx: Option<i64>,
    /// Temperature set-point in force, °C.
    pub t_set_c: Option<f64>,
    /// Humidity set-point in force, %.
    pub rh_set_pct: Option<f64>,
    /// Who decided it: a policy's `name@version`, `fallback…`, or `simulator-hold`.
    pub decided_by: Option<String>,
    /// Whether the HVAC runs in the slot of the newest set-point row (false: switched off).
    pub hvac_on: Option<bool>,
    /// The comfort model's predicted sensation at the newest state (−3..+3).
    pub sensation: Option<f64>,
    /// ISO 7730 predicted percentage of dissatisfied at the newest state, %.
    pub ppd: Option<f64>,
    /// HVAC electricity since the start of the local day of the fleet's newest slot, kWh.
    pub energy_today_kwh: f64,
    /// Seconds since the newest state row was written.
    pub state_age_s: Option<f64>,
    /// No state row yet, or the newest lags the fleet (or is older than `bridge.stale_after_s`).
    pub stale: bool,
    /// The set-points in force are a fallback or a simulator hold, not the policy's answer.
    pub fallback: bool,
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new().route("/fleet", get(fleet))
}

/// The first slot of the local day that `state`'s slot lies in.
fn day_first_slot(state: &ZoneStateRow, utc_offset_h: f64) -> (i64, i64) {
    let offset_s = (utc_offset_h * 3600.0).round() as i64;
    let into_day_s = (state.slot_start_unix_s + offset_s).rem_euclid(86_400);
    let day_start = state.slot_start_unix_s - into_day_s;
    (state.slot_idx - into_day_s / SLOT_S, day_start)
}

async fn fleet(State(state): State<Arc<AppState>>) -> Result<Json<Fleet>, ApiError> {
    let rows = from_db(&state, bridge::fleet_latest(&state.db)).await?;
    let newest = rows
        .iter()
        .filter_map(|r| r.state.as_ref())
        .max_by_key(|s| s.slot_idx);
    let day = newest.map(|s| day_first_slot(s, state.config.bridge.utc_offset_h));
    let energy: HashMap<String, f64> = match day {
        // The row of the day's first slot carries the energy of the day before.
        Some((first_slot, _)) => from_db(&state, bridge::energy_since(&state.db, first_slot))
            .await?
            .into_iter()
            .collect(),
        None => HashMap::new(),
    };
    let newest_slot_idx = newest.map(|s| s.slot_idx);
    let zones = rows
        .iter()
        .map(|row| fleet_zone(&state, row, newest_slot_idx, &energy))
        .collect();
    Ok(Json(Fleet {
        generated_at_ms: now_ms(),
        newest_slot_idx,
        day_start_unix_s: day.map(|(_, start)| start),
        stale_after_slots: state.config.bridge.stale_after_slots,
        comfort_model: state.comfort.model_name().to_owned(),
        zones,
    }))
}

fn fleet_zone(
    state: &AppState,
    row: &FleetRow,
    newest_slot_idx: Option<i64>,
    energy: &HashMap<String, f64>,
) -> FleetZone {
    let s = row.state.as_ref();
    let p = row.setpoint.as_ref();
    let (sensation, ppd) = s.map_or((None, None), |s| state.comfort_at(s));
    let now = now_ms();
    let stale_after_ms = (state.config.bridge.stale_after_s * 1000.0) as i64;
    let stale = match (s, newest_slot_idx) {
        (Some(s), Some(newest)) => {
            newest - s.slot_idx >= state.config.bridge.stale_after_slots
                || (stale_after_ms > 0 && now - s.created_at_ms > stale_after_ms)
        }
        _ => true,
    };
    FleetZone {
        zone_id: row.zone.zone_id.clone(),
        name: row.zone.name.clone(),
        floor_area_m2: row.zone.floor_area_m2,
        slot_idx: s.map(|s| s.slot_idx),
        slot_start_unix_s: s.map(|s| s.slot_start_unix_s),
        t_in_c: s.map(|s| s.t_in_c),
        rh_in_pct: s.map(|s| s.rh_in_pct),
        t_out_c: s.map(|s| s.t_out_c),
        rh_out_pct: s.map(|s| s.rh_out_pct),
        occupants: s.map(|s| s.occupants),
        setpoint_slot_idx: p.map(|p| p.slot_idx),
        t_set_c: p.map(|p| p.t_set_c),
        hvac_on: p.map(|p| p.hvac_on),
        rh_set_pct: p.map(|p| p.rh_set_pct),
        decided_by: p.map(|p| p.decided_by.clone()),
        sensation,
        ppd,
        energy_today_kwh: energy.get(&row.zone.zone_id).copied().unwrap_or(0.0),
        state_age_s: s.map(|s| (now - s.created_at_ms).max(0) as f64 / 1000.0),
        stale,
        fallback: p.is_some_and(|p| p.is_fallback || p.decided_by == bridge::SIMULATOR_HOLD),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_local_day_starts_at_local_midnight() {
        let mut row = ZoneStateRow {
            zone_id: "z".into(),
            slot_idx: 50,
            // 2026-01-01T00:00+08:00 is slot 0; slot 50 is 01:00 on the 2nd, local time.
            slot_start_unix_s: 1_767_196_800 + 50 * SLOT_S,
            t_in_c: 24.0,
            rh_in_pct: 60.0,
            t_out_c: 30.0,
            rh_out_pct: 70.0,
            t_mrt_c: 24.0,
            occupants: 0,
            hvac_kwh: 0.0,
            cooling_load_kwh: 0.0,
            heating_kwh: 0.0,
            created_at_ms: 0,
        };
        assert_eq!(day_first_slot(&row, 8.0), (48, 1_767_196_800 + 48 * SLOT_S));
        row.slot_idx = 47;
        row.slot_start_unix_s = 1_767_196_800 + 47 * SLOT_S;
        assert_eq!(day_first_slot(&row, 8.0), (0, 1_767_196_800));
    }
}
