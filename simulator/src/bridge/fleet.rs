//! The read-side queries of an operator's dashboard: every zone's latest rows in one statement,
//! the energy of every zone since a slot in another, and one zone's slots over a window with
//! their set-points joined. Each statement reads through the `(zone_id, slot_idx)` keys, so the
//! fleet costs two statements whatever the number of zones, never one per zone.

use sqlx::any::AnyRow;
use sqlx::Row;

use super::{BridgeError, Database, SetpointRow, ZoneRow, ZoneStateRow};

/// A zone with its newest state row and its newest set-point row (either absent before the first
/// slot, or when the newest state row does not decode).
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRow {
    /// The zone.
    pub zone: ZoneRow,
    /// Its newest state row.
    pub state: Option<ZoneStateRow>,
    /// Its newest set-point row.
    pub setpoint: Option<SetpointRow>,
}

/// One slot of a zone: its state row and, once answered, the set-points that applied to it.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotRow {
    /// The state row at the start of the slot.
    pub state: ZoneStateRow,
    /// The set-point row of the slot, if any yet.
    pub setpoint: Option<SetpointRow>,
}

/// The state columns, prefixed for the joins (`s.`), in [`state_from`]'s order.
const STATE_SELECT: &str = "s.slot_idx AS s_slot_idx, s.slot_start_unix_s AS s_slot_start_unix_s, \
     s.t_in_c AS s_t_in_c, s.rh_in_pct AS s_rh_in_pct, s.t_out_c AS s_t_out_c, s.rh_out_pct AS s_rh_out_pct, \
     s.t_mrt_c AS s_t_mrt_c, s.occupants AS s_occupants, s.hvac_kwh AS s_hvac_kwh, \
     s.cooling_load_kwh AS s_cooling_load_kwh, s.heating_kwh AS s_heating_kwh, s.created_at_ms AS s_created_at_ms";

/// The set-point columns, prefixed for the joins (`p.`), in [`setpoint_from`]'s order.
const SETPOINT_SELECT: &str =
    "p.slot_idx AS p_slot_idx, p.t_set_c AS p_t_set_c, p.rh_set_pct AS p_rh_set_pct, \
     p.decided_by AS p_decided_by, p.is_fallback AS p_is_fallback, p.hvac_on AS p_hvac_on, \
     p.created_at_ms AS p_created_at_ms";

/// Every zone, by id, with its newest state and set-point rows: one statement, whose correlated
/// `MAX(slot_idx)` lookups each read one end of a primary-key range.
#[tracing::instrument(skip(db))]
pub async fn fleet_latest(db: &Database) -> Result<Vec<FleetRow>, BridgeError> {
    let sql = format!(
        "SELECT z.zone_id AS zone_id, z.name AS name, z.floor_area_m2 AS floor_area_m2, z.source AS source, \
         {STATE_SELECT}, {SETPOINT_SELECT} \
         FROM zone z \
         LEFT JOIN zone_state s ON s.zone_id = z.zone_id \
           AND s.slot_idx = (SELECT MAX(s2.slot_idx) FROM zone_state s2 WHERE s2.zone_id = z.zone_id) \
         LEFT JOIN setpoint p ON p.zone_id = z.zone_id \
           AND p.slot_idx = (SELECT MAX(p2.slot_idx) FROM setpoint p2 WHERE p2.zone_id = z.zone_id) \
         ORDER BY z.zone_id"
    );
    let rows = sqlx::query(&sql).fetch_all(db.pool()).await?;
    rows.iter()
        .map(|r| {
            let zone = ZoneRow {
                zone_id: r.try_get("zone_id")?,
                name: r.try_get("name")?,
                floor_area_m2: r.try_get("floor_area_m2")?,
                source: r.try_get("source")?,
            };
            // A state row that does not decode (SQLite keeps whatever a writer stores) shows as
            // absent; the bridge loop has answered it with a labelled fallback.
            let state = state_from(r, &zone.zone_id).ok().flatten();
            let setpoint = setpoint_from(r, &zone.zone_id).ok().flatten();
            Ok(FleetRow {
                zone,
                state,
                setpoint,
            })
        })
        .collect()
}

/// The HVAC electricity of every zone carried by its state rows after `after_slot_idx`, kWh, by
/// zone id (zones without such rows are absent). A state row carries the energy of the slot
/// before it, so `after_slot_idx = k` sums the slots from `k` on.
#[tracing::instrument(skip(db))]
pub async fn energy_since(db: &Database, after_slot_idx: i64) -> Result<Vec<(String, f64)>, BridgeError> {
    let rows = sqlx::query(
        "SELECT zone_id, SUM(hvac_kwh) AS kwh FROM zone_state WHERE slot_idx > ? GROUP BY zone_id ORDER BY zone_id",
    )
    .bind(after_slot_idx)
    .fetch_all(db.pool())
    .await?;
    rows.iter()
        .map(|r| {
            // SUM over a column SQLite typed loosely may come back as an integer.
            let kwh = r
                .try_get::<f64, _>("kwh")
                .or_else(|_| r.try_get::<i64, _>("kwh").map(|k| k as f64))
                .unwrap_or(f64::NAN);
            Ok((r.try_get("zone_id")?, kwh))
        })
        .collect()
}

/// A zone's slots whose start lies in `from_unix_s..=to_unix_s`, oldest first, with the
/// set-points of each (one statement; the rows that do not decode are left out).
#[tracing::instrument(skip(db))]
pub async fn zone_slots(
    db: &Database,
    zone_id: &str,
    from_unix_s: i64,
    to_unix_s: i64,
) -> Result<Vec<SlotRow>, BridgeError> {
    let sql = format!(
        "SELECT {STATE_SELECT}, {SETPOINT_SELECT} \
         FROM zone_state s LEFT JOIN setpoint p ON p.zone_id = s.zone_id AND p.slot_idx = s.slot_idx \
         WHERE s.zone_id = ? AND s.slot_start_unix_s >= ? AND s.slot_start_unix_s <= ? \
         ORDER BY s.slot_idx"
    );
    let rows = sqlx::query(&sql)
        .bind(zone_id)
        .bind(from_unix_s)
        .bind(to_unix_s)
        .fetch_all(db.pool())
        .await?;
    Ok(rows
        .iter()
        .filter_map(|r| {
            let state = state_from(r, zone_id).ok().flatten()?;
            let setpoint = setpoint_from(r, zone_id).ok().flatten();
            Some(SlotRow { state, setpoint })
        })
        .collect())
}

/// The `s_`-prefixed state columns of a joined row; `None` when the join found no row.
fn state_from(r: &AnyRow, zone_id: &str) -> Result<Option<ZoneStateRow>, BridgeError> {
    let Some(slot_idx) = r.try_get::<Option<i64>, _>("s_slot_idx")? else {
        return Ok(None);
    };
    Ok(Some(ZoneStateRow {
        zone_id: zone_id.to_owned(),
        slot_idx,
        slot_start_unix_s: r.try_get("s_slot_start_unix_s")?,
        t_in_c: r.try_get("s_t_in_c")?,
        rh_in_pct: r.try_get("s_rh_in_pct")?,
        t_out_c: r.try_get("s_t_out_c")?,
        rh_out_pct: r.try_get("s_rh_out_pct")?,
        t_mrt_c: r.try_get("s_t_mrt_c")?,
        occupants: r.try_get("s_occupants")?,
        hvac_kwh: r.try_get("s_hvac_kwh")?,
        cooling_load_kwh: r.try_get("s_cooling_load_kwh")?,
        heating_kwh: r.try_get("s_heating_kwh")?,
        created_at_ms: r.try_get("s_created_at_ms")?,
    }))
}

/// The `p_`-prefixed set-point columns of a joined row; `None` when the join found no row.
fn setpoint_from(r: &AnyRow, zone_id: &str) -> Result<Option<SetpointRow>, BridgeError> {
    let Some(slot_idx) = r.try_get::<Option<i64>, _>("p_slot_idx")? else {
        return Ok(None);
    };
    Ok(Some(SetpointRow {
        zone_id: zone_id.to_owned(),
        slot_idx,
        t_set_c: r.try_get("p_t_set_c")?,
        rh_set_pct: r.try_get("p_rh_set_pct")?,
        decided_by: r.try_get("p_decided_by")?,
        is_fallback: r.try_get::<i64, _>("p_is_fallback")? != 0,
        hvac_on: r.try_get::<i64, _>("p_hvac_on")? != 0,
        created_at_ms: r.try_get("p_created_at_ms")?,
    }))
}
