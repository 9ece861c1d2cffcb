//! `GET /zones` and `GET /zones/{id}/history`: the bridge's zones and their recent rows, and a
//! zone's slots over a window (`from`, `to`, `max_points`), joined and downsampled for charts.

use std::sync::Arc;

use axum::extract::{Path, Query, State};
use axum::routing::get;
use axum::{Json, Router};
use serde::Serialize;

use super::error::{from_db, ApiError};
use super::history::HistoryQuery;
use crate::service::AppState;
use crate::sim::bridge::{self, SetpointRow, ZoneRow, ZoneStateRow};

/// The zones.
#[derive(Debug, Serialize)]
pub struct ZoneList {
    /// Every registered zone.
    pub zones: Vec<Zone>,
}

/// A zone's recent rows, newest first.
#[derive(Debug, Serialize)]
pub struct ZoneHistory {
    /// The zone.
    pub zone_id: String,
    /// Its newest state rows.
    pub states: Vec<ZoneState>,
    /// Its newest set-point rows.
    pub setpoints: Vec<ZoneSetpoint>,
    /// The slots of the window, oldest first, when the query names `from`, `to` or `max_points`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<super::history::HistoryWindow>,
}

/// A thermal zone (`Zone` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct Zone {
    /// Identifier.
    pub zone_id: String,
    /// Name for people.
    pub name: String,
    /// Conditioned floor area, m².
    pub floor_area_m2: f64,
    /// Who writes the zone's state.
    pub source: String,
}

impl From<&ZoneRow> for Zone {
    fn from(row: &ZoneRow) -> Self {
        Self {
            zone_id: row.zone_id.clone(),
            name: row.name.clone(),
            floor_area_m2: row.floor_area_m2,
            source: row.source.clone(),
        }
    }
}

/// The sensors of a zone at the start of a slot (`ZoneState` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct ZoneState {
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

impl From<&ZoneStateRow> for ZoneState {
    fn from(row: &ZoneStateRow) -> Self {
        Self {
            zone_id: row.zone_id.clone(),
            slot_idx: row.slot_idx,
            slot_start_unix_s: row.slot_start_unix_s,
            t_in_c: row.t_in_c,
            rh_in_pct: row.rh_in_pct,
            t_out_c: row.t_out_c,
            rh_out_pct: row.rh_out_pct,
            t_mrt_c: row.t_mrt_c,
            occupants: row.occupants,
            hvac_kwh: row.hvac_kwh,
            cooling_load_kwh: row.cooling_load_kwh,
            heating_kwh: row.heating_kwh,
            created_at_ms: row.created_at_ms,
        }
    }
}

/// The set-points of a zone for a slot (`ZoneSetpoint` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct ZoneSetpoint {
    /// The zone.
    pub zone_id: String,
    /// The slot the set-points apply to.
    pub slot_idx: i64,
    /// Temperature set-point, °C.
    pub t_set_c: f64,
    /// Relative-humidity set-point, %.
    pub rh_set_pct: f64,
    /// Who decided (a policy's `name@version`, `fallback`, or `simulator-hold`).
    pub decided_by: String,
    /// Whether the set-points are a fallback rather than the policy's own answer.
    pub is_fallback: bool,
    /// Whether the HVAC runs during the slot (false: off, the zone floats).
    pub hvac_on: bool,
    /// When the row was written, ms since the Unix epoch.
    pub created_at_ms: i64,
}

impl From<&SetpointRow> for ZoneSetpoint {
    fn from(row: &SetpointRow) -> Self {
        Self {
            zone_id: row.zone_id.clone(),
            slot_idx: row.slot_idx,
            t_set_c: row.t_set_c,
            rh_set_pct: row.rh_set_pct,
            decided_by: row.decided_by.clone(),
            is_fallback: row.is_fallback,
            hvac_on: row.hvac_on,
            created_at_ms: row.created_at_ms,
        }
    }
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/zones", get(list))
        .route("/zones/{id}/history", get(history))
}

async fn list(State(state): State<Arc<AppState>>) -> Result<Json<ZoneList>, ApiError> {
    let zones = from_db(&state, bridge::list_zones(&state.db)).await?;
    Ok(Json(ZoneList {
        zones: zones.iter().map(Zone::from).collect(),
    }))
}

async fn history(
    State(state): State<Arc<AppState>>,
    Path(zone_id): Path<String>,
    query: Result<Query<HistoryQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<ZoneHistory>, ApiError> {
    let Query(query) = query?;
    let limit = query.limit.unwrap_or(48);
    if !(1..=1000).contains(&limit) {
        return Err(ApiError::invalid("limit", format!("{limit} is outside 1..1000")));
    }
    let (states, setpoints) = from_db(&state, bridge::zone_history(&state.db, &zone_id, limit)).await?;
    if states.is_empty() && setpoints.is_empty() {
        let zones = from_db(&state, bridge::list_zones(&state.db)).await?;
        if !zones.iter().any(|z| z.zone_id == zone_id) {
            return Err(ApiError::NotFound(format!("no zone {zone_id:?}")));
        }
    }
    let window = if query.from.is_some() || query.to.is_some() || query.max_points.is_some() {
        Some(super::history::window(&state, &zone_id, &query).await?)
    } else {
        None
    };
    Ok(Json(ZoneHistory {
        zone_id,
        states: states.iter().map(ZoneState::from).collect(),
        setpoints: setpoints.iter().map(ZoneSetpoint::from).collect(),
        window,
    }))
}
