//! The statements of the bridge, as free functions over a [`Database`]. Every write is safe to
//! retry: the exchange rows (`zone_state`, `setpoint`) are keyed by `(zone_id, slot_idx)` and a
//! row whose key exists is skipped, a `zone` that exists is kept, and a zone's one
//! `sim_checkpoint` row only moves forward (a write for its slot or an earlier one leaves it).

use sqlx::any::AnyRow;
use sqlx::{Any, QueryBuilder, Row};

use super::{
    now_ms, Backend, BadStateRow, BridgeError, CheckpointRow, Database, PendingState, SetpointRow, ZoneRow,
    ZoneStateRow,
};

/// The columns of `zone_state`, in the order [`write_states`] binds them.
const STATE_COLUMNS: &str = "zone_id, slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, t_out_c, rh_out_pct, \
     t_mrt_c, occupants, hvac_kwh, cooling_load_kwh, heating_kwh, created_at_ms";

/// The columns of `setpoint`, in the order [`write_setpoints`] binds them.
const SETPOINT_COLUMNS: &str =
    "zone_id, slot_idx, t_set_c, rh_set_pct, decided_by, is_fallback, hvac_on, created_at_ms";

/// Rows per multi-row INSERT: well under SQLite's 32,766 bound parameters with 13 columns.
const INSERT_CHUNK: usize = 500;

/// The end of an INSERT that skips rows whose key exists, in the backend's dialect. Unlike
/// MySQL's `INSERT IGNORE` it skips only duplicates: a row that breaks another constraint (an
/// unknown zone) still fails the statement.
fn on_duplicate_do_nothing(backend: Backend) -> &'static str {
    match backend {
        Backend::MySql => " ON DUPLICATE KEY UPDATE zone_id = zone_id",
        Backend::Sqlite => " ON CONFLICT DO NOTHING",
    }
}

/// The end of the checkpoint INSERT, in the backend's dialect: a zone keeps one restart point,
/// which a row for a later slot replaces and a row for the same or an earlier slot (a retried or
/// stale write) leaves as it is, so the checkpoint never moves backwards.
fn checkpoint_moves_forward_only(backend: Backend) -> &'static str {
    match backend {
        // MySQL assigns left to right and each assignment sees the ones before it: the
        // comparisons read the old slot_idx, which is therefore assigned last.
        Backend::MySql => {
            " ON DUPLICATE KEY UPDATE \
             state_json = IF(VALUES(slot_idx) > slot_idx, VALUES(state_json), state_json), \
             created_at_ms = IF(VALUES(slot_idx) > slot_idx, VALUES(created_at_ms), created_at_ms), \
             slot_idx = GREATEST(slot_idx, VALUES(slot_idx))"
        }
        Backend::Sqlite => {
            " ON CONFLICT (zone_id) DO UPDATE SET slot_idx = excluded.slot_idx, \
             state_json = excluded.state_json, created_at_ms = excluded.created_at_ms \
             WHERE excluded.slot_idx > sim_checkpoint.slot_idx"
        }
    }
}

/// Registers zones; existing zones are left as they are.
#[tracing::instrument(skip(db, zones), fields(n = zones.len()))]
pub async fn register_zones(db: &Database, zones: &[ZoneRow]) -> Result<(), BridgeError> {
    let mut tx = db.pool().begin().await?;
    for chunk in zones.chunks(INSERT_CHUNK) {
        let mut q = QueryBuilder::<Any>::new("INSERT INTO ");
        q.push("zone (zone_id, name, floor_area_m2, source, created_at_ms) ");
        let now = now_ms();
        q.push_values(chunk, |mut b, z| {
            b.push_bind(z.zone_id.clone())
                .push_bind(z.name.clone())
                .push_bind(z.floor_area_m2)
                .push_bind(z.source.clone())
                .push_bind(now);
        });
        q.push(on_duplicate_do_nothing(db.backend()));
        q.build().execute(&mut *tx).await?;
    }
    tx.commit().await?;
    Ok(())
}

/// Every zone, by id.
#[tracing::instrument(skip(db))]
pub async fn list_zones(db: &Database) -> Result<Vec<ZoneRow>, BridgeError> {
    let rows = sqlx::query("SELECT zone_id, name, floor_area_m2, source FROM zone ORDER BY zone_id")
        .fetch_all(db.pool())
        .await?;
    rows.iter()
        .map(|r| {
            Ok(ZoneRow {
                zone_id: r.try_get("zone_id")?,
                name: r.try_get("name")?,
                floor_area_m2: r.try_get("floor_area_m2")?,
                source: r.try_get("source")?,
            })
        })
        .collect()
}

/// Writes state rows and, in the same transaction, the simulator's checkpoints (the restart point
/// of the slot whose state is written). State rows already present are kept unchanged; a
/// checkpoint advances only to a later slot.
#[tracing::instrument(skip_all, fields(n = states.len()))]
pub async fn write_states(
    db: &Database,
    states: &[ZoneStateRow],
    checkpoints: &[CheckpointRow],
) -> Result<(), BridgeError> {
    let mut tx = db.pool().begin().await?;
    for chunk in states.chunks(INSERT_CHUNK) {
        let mut q = QueryBuilder::<Any>::new(format!("INSERT INTO zone_state ({STATE_COLUMNS}) "));
        q.push_values(chunk, |mut b, s| {
            b.push_bind(s.zone_id.clone())
                .push_bind(s.slot_idx)
                .push_bind(s.slot_start_unix_s)
                .push_bind(s.t_in_c)
                .push_bind(s.rh_in_pct)
                .push_bind(s.t_out_c)
                .push_bind(s.rh_out_pct)
                .push_bind(s.t_mrt_c)
                .push_bind(s.occupants)
                .push_bind(s.hvac_kwh)
                .push_bind(s.cooling_load_kwh)
                .push_bind(s.heating_kwh)
                .push_bind(s.created_at_ms);
        });
        q.push(on_duplicate_do_nothing(db.backend()));
        q.build().execute(&mut *tx).await?;
    }
    for chunk in checkpoints.chunks(INSERT_CHUNK) {
        let mut q = QueryBuilder::<Any>::new(
            "INSERT INTO sim_checkpoint (zone_id, slot_idx, state_json, created_at_ms) ",
        );
        let now = now_ms();
        q.push_values(chunk, |mut b, c| {
            b.push_bind(c.zone_id.clone())
                .push_bind(c.slot_idx)
                .push_bind(c.state_json.clone())
                .push_bind(now);
        });
        q.push(checkpoint_moves_forward_only(db.backend()));
        q.build().execute(&mut *tx).await?;
    }
    tx.commit().await?;
    Ok(())
}

/// Writes set-point rows; a row for a (zone, slot) that already has one is ignored, so the first
/// writer wins and every slot keeps exactly one set-point.
#[tracing::instrument(skip_all, fields(n = setpoints.len()))]
pub async fn write_setpoints(db: &Database, setpoints: &[SetpointRow]) -> Result<(), BridgeError> {
    let mut tx = db.pool().begin().await?;
    for chunk in setpoints.chunks(INSERT_CHUNK) {
        let mut q = QueryBuilder::<Any>::new(format!("INSERT INTO setpoint ({SETPOINT_COLUMNS}) "));
        q.push_values(chunk, |mut b, s| {
            b.push_bind(s.zone_id.clone())
                .push_bind(s.slot_idx)
                .push_bind(s.t_set_c)
                .push_bind(s.rh_set_pct)
                .push_bind(s.decided_by.clone())
                .push_bind(i64::from(s.is_fallback))
                .push_bind(i64::from(s.hvac_on))
                .push_bind(s.created_at_ms);
        });
        q.push(on_duplicate_do_nothing(db.backend()));
        q.build().execute(&mut *tx).await?;
        // The trigger dequeues every row it inserts; this also dequeues a key whose set-point
        // existed before its state row (the insert above then skipped it).
        let mut q = QueryBuilder::<Any>::new("DELETE FROM zone_state_pending WHERE ");
        for (i, s) in chunk.iter().enumerate() {
            q.push(if i == 0 {
                "(slot_idx = "
            } else {
                " OR (slot_idx = "
            });
            q.push_bind(s.slot_idx).push(" AND zone_id = ");
            q.push_bind(s.zone_id.clone()).push(")");
        }
        q.build().execute(&mut *tx).await?;
    }
    tx.commit().await?;
    Ok(())
}

/// The set-points of `slot_idx` for the given zones (those that exist so far).
#[tracing::instrument(skip(db, zone_ids), fields(n = zone_ids.len()))]
pub async fn setpoints_for_slot(
    db: &Database,
    slot_idx: i64,
    zone_ids: &[String],
) -> Result<Vec<SetpointRow>, BridgeError> {
    let mut out = Vec::with_capacity(zone_ids.len());
    for chunk in zone_ids.chunks(INSERT_CHUNK) {
        let mut q = QueryBuilder::<Any>::new(format!(
            "SELECT {SETPOINT_COLUMNS} FROM setpoint WHERE slot_idx = "
        ));
        q.push_bind(slot_idx).push(" AND zone_id IN (");
        let mut sep = q.separated(", ");
        for id in chunk {
            sep.push_bind(id.clone());
        }
        q.push(")");
        for row in q.build().fetch_all(db.pool()).await? {
            out.push(setpoint_from_row(&row)?);
        }
    }
    Ok(out)
}

/// The state rows that have no set-point yet, oldest slot first, at most `limit`: the
/// controller's work queue. They are read from `zone_state_pending`, which triggers keep (see
/// `migrations/`), so the cost is that of the pending rows, never of the history, and a row is
/// found whatever its slot and whenever it arrives. A row whose values cannot be used comes back
/// as a [`BadStateRow`] naming the column, so that it can be answered instead of stalling the rest.
#[tracing::instrument(skip(db))]
pub async fn pending_states(db: &Database, limit: i64) -> Result<Vec<PendingState>, BridgeError> {
    let rows = sqlx::query(
        "SELECT q.zone_id AS zone_id, q.slot_idx AS slot_idx, s.slot_start_unix_s, s.t_in_c, s.rh_in_pct, \
         s.t_out_c, s.rh_out_pct, s.t_mrt_c, s.occupants, s.hvac_kwh, s.cooling_load_kwh, s.heating_kwh, \
         s.created_at_ms \
         FROM zone_state_pending q JOIN zone_state s ON s.zone_id = q.zone_id AND s.slot_idx = q.slot_idx \
         ORDER BY q.slot_idx, q.zone_id LIMIT ?",
    )
    .bind(limit)
    .fetch_all(db.pool())
    .await?;
    rows.iter().map(checked_state_from_row).collect()
}

/// A pending row, checked: `Err` (of the outer result) only when its key cannot be read.
fn checked_state_from_row(r: &AnyRow) -> Result<PendingState, BridgeError> {
    let zone_id: String = r.try_get("zone_id")?;
    let slot_idx: i64 = r.try_get("slot_idx")?;
    let bad = |reason: String| {
        Ok(Err(BadStateRow {
            zone_id: zone_id.clone(),
            slot_idx,
            reason,
        }))
    };
    match state_from_row(r) {
        Ok(row) => match row.problem() {
            Some(reason) => bad(reason),
            None => Ok(Ok(row)),
        },
        Err(e) => bad(undecodable(r, &e)),
    }
}

/// Names the first column of a state row that does not decode, and why.
fn undecodable(r: &AnyRow, e: &BridgeError) -> String {
    const INTEGER: [&str; 3] = ["slot_start_unix_s", "occupants", "created_at_ms"];
    for column in STATE_COLUMNS.split(", ").skip(2) {
        let fails = if INTEGER.contains(&column) {
            r.try_get::<i64, _>(column).is_err()
        } else {
            r.try_get::<f64, _>(column).is_err()
        };
        if fails {
            let kind = if INTEGER.contains(&column) {
                "an integer"
            } else {
                "a number"
            };
            return format!("{column} is not {kind}");
        }
    }
    format!("the row does not decode: {e}")
}

/// The newest `limit` state rows and set-point rows of a zone, newest first.
#[tracing::instrument(skip(db))]
pub async fn zone_history(
    db: &Database,
    zone_id: &str,
    limit: i64,
) -> Result<(Vec<ZoneStateRow>, Vec<SetpointRow>), BridgeError> {
    // A state row that does not decode (SQLite keeps whatever a writer stores) is left out of the
    // history rather than failing it: the bridge loop has answered it with a fallback.
    let states: Vec<ZoneStateRow> =
        newest_rows_of_zone(db, "zone_state", STATE_COLUMNS, zone_id, limit, |r| {
            Ok(state_from_row(r).ok())
        })
        .await?
        .into_iter()
        .flatten()
        .collect();
    let setpoints = newest_rows_of_zone(
        db,
        "setpoint",
        SETPOINT_COLUMNS,
        zone_id,
        limit,
        setpoint_from_row,
    )
    .await?;
    Ok((states, setpoints))
}

/// The newest `limit` rows of `table` for a zone, newest first, read by `from_row`.
async fn newest_rows_of_zone<T>(
    db: &Database,
    table: &str,
    columns: &str,
    zone_id: &str,
    limit: i64,
    from_row: fn(&AnyRow) -> Result<T, BridgeError>,
) -> Result<Vec<T>, BridgeError> {
    let sql = format!("SELECT {columns} FROM {table} WHERE zone_id = ? ORDER BY slot_idx DESC LIMIT ?");
    sqlx::query(&sql)
        .bind(zone_id)
        .bind(limit)
        .fetch_all(db.pool())
        .await?
        .iter()
        .map(from_row)
        .collect()
}

/// The simulator's restart points of the given zones.
#[tracing::instrument(skip(db, zone_ids), fields(n = zone_ids.len()))]
pub async fn checkpoints(db: &Database, zone_ids: &[String]) -> Result<Vec<CheckpointRow>, BridgeError> {
    let mut out = Vec::with_capacity(zone_ids.len());
    for chunk in zone_ids.chunks(INSERT_CHUNK) {
        let mut q = QueryBuilder::<Any>::new(
            "SELECT zone_id, slot_idx, state_json FROM sim_checkpoint WHERE zone_id IN (",
        );
        let mut sep = q.separated(", ");
        for id in chunk {
            sep.push_bind(id.clone());
        }
        q.push(")");
        for row in q.build().fetch_all(db.pool()).await? {
            out.push(CheckpointRow {
                zone_id: row.try_get("zone_id")?,
                slot_idx: row.try_get("slot_idx")?,
                state_json: row.try_get("state_json")?,
            });
        }
    }
    Ok(out)
}

/// How many state rows wait for a set-point (the length of the controller's work queue).
#[tracing::instrument(skip(db))]
pub async fn pending_count(db: &Database) -> Result<i64, BridgeError> {
    let row = sqlx::query("SELECT COUNT(*) AS n FROM zone_state_pending")
        .fetch_one(db.pool())
        .await?;
    Ok(row.try_get("n")?)
}

/// Counts of the rows of each table for a set of zones: (zones, state rows, set-point rows).
#[tracing::instrument(skip(db))]
pub async fn row_counts(db: &Database) -> Result<(i64, i64, i64), BridgeError> {
    let count = |table: &'static str| async move {
        let row = sqlx::query(&format!("SELECT COUNT(*) AS n FROM {table}"))
            .fetch_one(db.pool())
            .await?;
        Ok::<i64, BridgeError>(row.try_get("n")?)
    };
    Ok((
        count("zone").await?,
        count("zone_state").await?,
        count("setpoint").await?,
    ))
}

fn state_from_row(r: &AnyRow) -> Result<ZoneStateRow, BridgeError> {
    Ok(ZoneStateRow {
        zone_id: r.try_get("zone_id")?,
        slot_idx: r.try_get("slot_idx")?,
        slot_start_unix_s: r.try_get("slot_start_unix_s")?,
        t_in_c: r.try_get("t_in_c")?,
        rh_in_pct: r.try_get("rh_in_pct")?,
        t_out_c: r.try_get("t_out_c")?,
        rh_out_pct: r.try_get("rh_out_pct")?,
        t_mrt_c: r.try_get("t_mrt_c")?,
        occupants: r.try_get("occupants")?,
        hvac_kwh: r.try_get("hvac_kwh")?,
        cooling_load_kwh: r.try_get("cooling_load_kwh")?,
        heating_kwh: r.try_get("heating_kwh")?,
        created_at_ms: r.try_get("created_at_ms")?,
    })
}

fn setpoint_from_row(r: &AnyRow) -> Result<SetpointRow, BridgeError> {
    let row = SetpointRow {
        zone_id: r.try_get("zone_id")?,
        slot_idx: r.try_get("slot_idx")?,
        t_set_c: r.try_get("t_set_c")?,
        rh_set_pct: r.try_get("rh_set_pct")?,
        decided_by: r.try_get("decided_by")?,
        is_fallback: r.try_get::<i64, _>("is_fallback")? != 0,
        hvac_on: r.try_get::<i64, _>("hvac_on")? != 0,
        created_at_ms: r.try_get("created_at_ms")?,
    };
    if !row.t_set_c.is_finite() || !row.rh_set_pct.is_finite() {
        return Err(BridgeError::BadRow {
            table: "setpoint",
            zone_id: row.zone_id,
            slot_idx: row.slot_idx,
            reason: "set-points must be finite numbers".into(),
        });
    }
    Ok(row)
}
