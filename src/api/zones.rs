//! `GET /zones` and `GET /zones/{id}/history`: the bridge's zones and their recent rows.

use std::sync::Arc;

use axum::extract::{Path, Query, State};
use axum::routing::get;
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use super::error::ApiError;
use crate::service::AppState;
use crate::sim::bridge::{self, SetpointRow, ZoneRow, ZoneStateRow};

/// The zones.
#[derive(Debug, Serialize)]
pub struct ZoneList {
    /// Every registered zone.
    pub zones: Vec<ZoneRow>,
}

/// A zone's recent rows, newest first.
#[derive(Debug, Serialize)]
pub struct ZoneHistory {
    /// The zone.
    pub zone_id: String,
    /// Its newest state rows.
    pub states: Vec<ZoneStateRow>,
    /// Its newest set-point rows.
    pub setpoints: Vec<SetpointRow>,
}

/// `?limit=` of the history.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryQuery {
    /// Rows of each kind, 1..=1000 (default 48, a day).
    pub limit: Option<i64>,
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/zones", get(list))
        .route("/zones/{id}/history", get(history))
}

async fn list(State(state): State<Arc<AppState>>) -> Result<Json<ZoneList>, ApiError> {
    let zones = bridge::list_zones(&state.db)
        .await
        .map_err(|e| ApiError::Unavailable(e.into()))?;
    Ok(Json(ZoneList { zones }))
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
    let (states, setpoints) = bridge::zone_history(&state.db, &zone_id, limit)
        .await
        .map_err(|e| ApiError::Unavailable(e.into()))?;
    if states.is_empty() && setpoints.is_empty() {
        let zones = bridge::list_zones(&state.db)
            .await
            .map_err(|e| ApiError::Unavailable(e.into()))?;
        if !zones.iter().any(|z| z.zone_id == zone_id) {
            return Err(ApiError::NotFound(format!("no zone {zone_id:?}")));
        }
    }
    Ok(Json(ZoneHistory {
        zone_id,
        states,
        setpoints,
    }))
}
