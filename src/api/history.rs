//! The window of `GET /zones/{id}/history?from=&to=&max_points=`: a zone's slots, each with its
//! state, the set-points that applied, the HVAC electricity the slot used, the predicted comfort
//! and the humidity limit, oldest first. A window longer than `max_points` slots is averaged into
//! buckets of consecutive slots, so that a year of slots draws as fast as a day.

use serde::{Deserialize, Serialize};

use super::error::{from_db, ApiError};
use crate::service::AppState;
use crate::sim::bridge::{self, SlotRow, ZoneStateRow};

/// The comfort threshold D of the charts' band: the paper's, and training's default.
pub const COMFORT_THRESHOLD: f64 = 0.5;

/// Default and bounds of `max_points`.
pub const MAX_POINTS: (usize, usize, usize) = (2_000, 2, 10_000);

/// `?limit=&from=&to=&max_points=` of the history.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryQuery {
    /// Rows of each kind, 1..=1000 (default 48, a day).
    pub limit: Option<i64>,
    /// Start of the window: slots starting at or after it, Unix seconds.
    pub from: Option<i64>,
    /// End of the window: slots starting at or before it, Unix seconds.
    pub to: Option<i64>,
    /// Most points of the window, 2..=10000 (default 2000); longer windows are averaged into
    /// buckets of consecutive slots.
    pub max_points: Option<usize>,
}

/// A zone's slots over a window (`HistoryWindow` in `openapi.yaml`).
#[derive(Debug, Serialize)]
pub struct HistoryWindow {
    /// The window's start as asked, Unix seconds; null when open.
    pub from: Option<i64>,
    /// The window's end as asked, Unix seconds; null when open.
    pub to: Option<i64>,
    /// Slots with a state row in the window.
    pub window_slots: usize,
    /// Consecutive slots averaged into each point (1: every slot is a point).
    pub bucket_slots: usize,
    /// The comfort threshold D: comfortable when |sensation| ≤ D.
    pub comfort_threshold: f64,
    /// The comfort model behind `sensation`.
    pub comfort_model: String,
    /// The building's offset from UTC, hours (`bridge.utc_offset_h`): its local clock.
    pub utc_offset_h: f64,
    /// The points, oldest first.
    pub points: Vec<HistoryPoint>,
}

/// One slot, or the mean of a bucket of slots (`HistoryPoint` in `openapi.yaml`).
#[derive(Debug, Serialize)]
pub struct HistoryPoint {
    /// The (first) slot.
    pub slot_idx: i64,
    /// Its start, Unix seconds.
    pub slot_start_unix_s: i64,
    /// Indoor air temperature at the start, °C.
    pub t_in_c: f64,
    /// Indoor relative humidity at the start, %.
    pub rh_in_pct: f64,
    /// Outdoor temperature, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// People present (the mean over a bucket).
    pub occupants: f64,
    /// Whether anyone was present (in any slot of a bucket).
    pub occupied: bool,
    /// Temperature set-point of the slot, °C; null before it is answered.
    pub t_set_c: Option<f64>,
    /// Humidity set-point of the slot, %; null before it is answered.
    pub rh_set_pct: Option<f64>,
    /// Whether the set-points (of any slot of a bucket) were a fallback or a hold.
    pub fallback: bool,
    /// HVAC electricity the slot used, kWh (per slot over a bucket); null until the next state
    /// row, which carries it, has arrived.
    pub hvac_kwh: Option<f64>,
    /// Predicted sensation at the start of the slot (−3..+3).
    pub sensation: Option<f64>,
    /// ISO 7730 PPD at the start of the slot, %.
    pub ppd: Option<f64>,
    /// The highest indoor relative humidity within the humidity limit at `t_in_c`, %.
    pub rh_limit_pct: f64,
}

/// The window the query names, read and downsampled.
pub async fn window(
    state: &AppState,
    zone_id: &str,
    query: &HistoryQuery,
) -> Result<HistoryWindow, ApiError> {
    let (default_points, min_points, most_points) = MAX_POINTS;
    let max_points = query.max_points.unwrap_or(default_points);
    if !(min_points..=most_points).contains(&max_points) {
        return Err(ApiError::invalid(
            "max_points",
            format!("{max_points} is outside {min_points}..{most_points}"),
        ));
    }
    let (from, to) = (query.from.unwrap_or(i64::MIN), query.to.unwrap_or(i64::MAX));
    if from > to {
        return Err(ApiError::invalid("from", format!("{from} is after to = {to}")));
    }
    let rows = from_db(state, bridge::zone_slots(&state.db, zone_id, from, to)).await?;
    // A state row carries the energy of the slot before it: slot k's is row k + 1's.
    let energy: Vec<Option<f64>> = rows
        .iter()
        .enumerate()
        .map(|(i, row)| {
            rows.get(i + 1)
                .filter(|next| next.state.slot_idx == row.state.slot_idx + 1)
                .map(|next| next.state.hvac_kwh)
        })
        .collect();
    let bucket_slots = rows.len().div_ceil(max_points).max(1);
    let points = rows
        .chunks(bucket_slots)
        .zip(energy.chunks(bucket_slots))
        .map(|(bucket, energy)| point(state, bucket, energy))
        .collect();
    Ok(HistoryWindow {
        from: query.from,
        to: query.to,
        window_slots: rows.len(),
        bucket_slots,
        comfort_threshold: COMFORT_THRESHOLD,
        comfort_model: state.comfort.model_name().to_owned(),
        utc_offset_h: state.config.bridge.utc_offset_h,
        points,
    })
}

/// The mean of the values that are present; `None` when none is.
fn mean(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let (sum, n) = values
        .flatten()
        .fold((0.0, 0usize), |(sum, n), v| (sum + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// One point from a non-empty bucket of consecutive slots.
fn point(state: &AppState, bucket: &[SlotRow], energy: &[Option<f64>]) -> HistoryPoint {
    let first = &bucket[0].state;
    let avg =
        |f: fn(&ZoneStateRow) -> f64| mean(bucket.iter().map(|r| Some(f(&r.state)))).unwrap_or(f64::NAN);
    let mean_state = ZoneStateRow {
        t_in_c: avg(|s| s.t_in_c),
        rh_in_pct: avg(|s| s.rh_in_pct),
        t_out_c: avg(|s| s.t_out_c),
        rh_out_pct: avg(|s| s.rh_out_pct),
        t_mrt_c: avg(|s| s.t_mrt_c),
        ..first.clone()
    };
    let (sensation, ppd) = state.comfort_at(&mean_state);
    let limit = state.config.control.humidity_limit;
    HistoryPoint {
        slot_idx: first.slot_idx,
        slot_start_unix_s: first.slot_start_unix_s,
        t_in_c: mean_state.t_in_c,
        rh_in_pct: mean_state.rh_in_pct,
        t_out_c: mean_state.t_out_c,
        rh_out_pct: mean_state.rh_out_pct,
        occupants: avg(|s| s.occupants as f64),
        occupied: bucket.iter().any(|r| r.state.occupants > 0),
        t_set_c: mean(bucket.iter().map(|r| r.setpoint.as_ref().map(|p| p.t_set_c))),
        rh_set_pct: mean(bucket.iter().map(|r| r.setpoint.as_ref().map(|p| p.rh_set_pct))),
        fallback: bucket.iter().any(|r| {
            r.setpoint
                .as_ref()
                .is_some_and(|p| p.is_fallback || p.decided_by == bridge::SIMULATOR_HOLD)
        }),
        hvac_kwh: mean(energy.iter().copied()),
        sensation,
        ppd,
        rh_limit_pct: limit.max_rh_set_pct(mean_state.t_in_c),
    }
}
