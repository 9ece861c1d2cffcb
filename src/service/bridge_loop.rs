//! The controller's side of the SQL bridge: answer every new `zone_state` row with a `setpoint`
//! row, batched across zones, with the fallback for stale state or a failed inference.

use std::collections::HashMap;
use std::sync::Arc;

use tokio::sync::watch;

use super::policy::{constrain, PolicyInput};
use super::AppState;
use crate::sim::bridge::{self, now_ms, retry, PollInterval, SetpointRow, ZoneStateRow};
use crate::sim::SetPoint;

/// `decided_by` of fallback rows.
pub const FALLBACK: &str = "fallback";

/// Runs until `shutdown` turns true; a batch in progress is committed first (each batch is one
/// transaction, so an interruption can only roll it back whole).
pub async fn run(state: Arc<AppState>, mut shutdown: watch::Receiver<bool>) {
    let mut cursor = 0i64;
    let mut poll = PollInterval::new();
    let max_poll = std::time::Duration::from_millis(state.config.bridge.max_poll_ms.max(1));
    let mut previous: HashMap<String, SetPoint> = HashMap::new();
    tracing::info!("bridge loop started");
    while !*shutdown.borrow() {
        let pending = match bridge::pending_states(&state.db, cursor, state.config.bridge.batch_limit).await {
            Ok(rows) => rows,
            Err(e) => {
                state.metrics.bridge_errors.inc();
                tracing::warn!(error = %e, "bridge: reading pending states failed; retrying");
                sleep_or_stop(&mut shutdown, std::time::Duration::from_millis(500)).await;
                continue;
            }
        };
        if pending.is_empty() {
            sleep_or_stop(&mut shutdown, poll.next_wait().min(max_poll)).await;
            continue;
        }
        poll.reset();
        cursor = pending.iter().map(|s| s.slot_idx).min().unwrap_or(cursor);
        let rows = decide(&state, &pending, &mut previous);
        // Retrying is safe: set-point writes are keyed by (zone, slot) and skip existing rows.
        if let Err(e) = retry("write set-points", || bridge::write_setpoints(&state.db, &rows)).await {
            state.metrics.bridge_errors.inc();
            tracing::error!(error = %e, "bridge: a batch of set-points was rejected");
            sleep_or_stop(&mut shutdown, std::time::Duration::from_secs(1)).await;
            continue;
        }
        state.metrics.bridge_batches.inc();
        let newest = pending.iter().map(|s| s.slot_idx).max().unwrap_or(cursor);
        state.metrics.bridge_lag_slots.set(newest - cursor);
        let oldest_ms = pending
            .iter()
            .map(|s| s.created_at_ms)
            .min()
            .unwrap_or_else(now_ms);
        state
            .metrics
            .bridge_lag_seconds
            .set((now_ms() - oldest_ms).max(0) as f64 / 1000.0);
    }
    tracing::info!("bridge loop stopped");
}

/// Local hour of day, 0..24, of a Unix time.
pub fn local_hour(unix_s: i64, utc_offset_h: f64) -> f64 {
    (unix_s as f64 / 3600.0 + utc_offset_h).rem_euclid(24.0)
}

async fn sleep_or_stop(shutdown: &mut watch::Receiver<bool>, wait: std::time::Duration) {
    tokio::select! {
        _ = tokio::time::sleep(wait) => {}
        _ = shutdown.changed() => {}
    }
}

/// Set-point rows for a batch of pending states: the policy for fresh states, the fallback for
/// stale ones or when the policy fails, all clamped to the bounds and the per-slot change limit.
fn decide(
    state: &AppState,
    pending: &[ZoneStateRow],
    previous: &mut HashMap<String, SetPoint>,
) -> Vec<SetpointRow> {
    let control = &state.config.control;
    let mut newest: HashMap<&str, i64> = HashMap::new();
    for s in pending {
        let e = newest.entry(s.zone_id.as_str()).or_insert(s.slot_idx);
        *e = (*e).max(s.slot_idx);
    }
    let now = now_ms();
    let stale_after_ms = (state.config.bridge.stale_after_s * 1000.0) as i64;
    let is_stale = |s: &ZoneStateRow| {
        newest[s.zone_id.as_str()] - s.slot_idx >= state.config.bridge.stale_after_slots
            || (stale_after_ms > 0 && now - s.created_at_ms > stale_after_ms)
    };
    let (fresh, stale): (Vec<&ZoneStateRow>, Vec<&ZoneStateRow>) = pending.iter().partition(|s| !is_stale(s));

    let policy = state.policy.get();
    let inputs: Vec<PolicyInput> = fresh
        .iter()
        .map(|s| PolicyInput {
            t_in_c: s.t_in_c,
            rh_in_pct: s.rh_in_pct,
            t_out_c: s.t_out_c,
            rh_out_pct: s.rh_out_pct,
            hour_of_day: Some(local_hour(s.slot_start_unix_s, state.config.bridge.utc_offset_h)),
            occupants: Some(s.occupants as f64),
        })
        .collect();
    let decided = if inputs.is_empty() {
        Ok(Vec::new())
    } else {
        policy.decide(&inputs)
    };
    let (decisions, inference_failed) = match decided {
        Ok(sps) if sps.len() == fresh.len() => (sps.into_iter().map(Some).collect::<Vec<_>>(), false),
        Ok(_) => (vec![None; fresh.len()], true),
        Err(e) => {
            tracing::warn!(error = %e, "bridge: inference failed; using the fallback set-points");
            (vec![None; fresh.len()], true)
        }
    };
    let label = policy.info().label();
    let mut rows = Vec::with_capacity(pending.len());
    let mut push = |s: &ZoneStateRow, sp: Option<SetPoint>, previous: &mut HashMap<String, SetPoint>| {
        let is_fallback = sp.is_none();
        let chosen = constrain(
            sp.unwrap_or(control.fallback),
            previous.get(&s.zone_id).copied(),
            control,
        );
        previous.insert(s.zone_id.clone(), chosen);
        rows.push(SetpointRow {
            zone_id: s.zone_id.clone(),
            slot_idx: s.slot_idx,
            t_set_c: chosen.t_set_c,
            rh_set_pct: chosen.rh_set_pct,
            decided_by: if is_fallback {
                FALLBACK.to_owned()
            } else {
                label.clone()
            },
            is_fallback,
            created_at_ms: now,
        });
    };
    for (s, sp) in fresh.iter().zip(decisions) {
        push(s, sp, previous);
    }
    for s in &stale {
        push(s, None, previous);
    }
    let n_fresh_ok = if inference_failed { 0 } else { fresh.len() as u64 };
    state.metrics.decided("bridge", None, n_fresh_ok);
    if inference_failed {
        state
            .metrics
            .decided("bridge", Some("inference"), fresh.len() as u64);
    }
    state.metrics.decided("bridge", Some("stale"), stale.len() as u64);
    rows
}
