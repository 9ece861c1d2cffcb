//! The controller's side of the SQL bridge: answer every new `zone_state` row with a `setpoint`
//! row, batched across zones, with the fallback for stale state or a failed inference.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::watch;

use super::events::{ServiceEvent, ZoneUpdate};
use super::policy::{constrain, Decision, PolicyInput};
use super::AppState;
use crate::env::observation::{is_workday, local_hour, local_weekday};
use crate::sim::bridge::{
    self, now_ms, retry, BadStateRow, PendingState, PollInterval, SetpointRow, ZoneStateRow,
};
use crate::sim::SetPoint;

/// `decided_by` of fallback rows.
pub const FALLBACK: &str = "fallback";

/// How long after the last batch the loop keeps polling fast: the building usually writes the
/// next rows within milliseconds of reading its set-points.
const BUSY_WINDOW: Duration = Duration::from_secs(1);
/// The longest wait between two polls of an idle loop: four polls a second.
pub const IDLE_POLL: Duration = Duration::from_millis(250);

/// The wait between two polls: growing from 250 µs to `busy_max` while rows came within the last
/// [`BUSY_WINDOW`], then doubling up to [`IDLE_POLL`]; back to the shortest after a batch.
#[derive(Debug)]
pub struct Backoff {
    busy: PollInterval,
    busy_max: Duration,
    idle: Duration,
}

impl Backoff {
    /// A backoff whose busy waits are at most `busy_max` (at most [`IDLE_POLL`]).
    pub fn new(busy_max: Duration) -> Self {
        let busy_max = busy_max.clamp(Duration::from_millis(1), IDLE_POLL);
        Self {
            busy: PollInterval::new(),
            busy_max,
            idle: busy_max,
        }
    }

    /// The next wait, `since_work` after the last batch.
    pub fn next_wait(&mut self, since_work: Duration) -> Duration {
        if since_work < BUSY_WINDOW {
            self.busy.next_wait().min(self.busy_max)
        } else {
            self.idle = (self.idle * 2).min(IDLE_POLL);
            self.idle
        }
    }

    /// Back to the shortest wait, after a batch.
    pub fn reset(&mut self) {
        self.busy.reset();
        self.idle = self.busy_max;
    }
}

/// Runs until `shutdown` turns true; a batch in progress is committed first (each batch is one
/// transaction, so an interruption can only roll it back whole).
pub async fn run(state: Arc<AppState>, mut shutdown: watch::Receiver<bool>) {
    let mut backoff = Backoff::new(Duration::from_millis(state.config.bridge.max_poll_ms));
    let mut last_work = Instant::now();
    let mut previous: HashMap<String, SetPoint> = HashMap::new();
    tracing::info!("bridge loop started");
    while !*shutdown.borrow() {
        let pending = match bridge::pending_states(&state.db, state.config.bridge.batch_limit).await {
            Ok(rows) => rows,
            Err(e) => {
                state.metrics.bridge_errors.inc();
                tracing::warn!(error = %e, "bridge: reading pending states failed; retrying");
                sleep_or_stop(&mut shutdown, Duration::from_millis(500)).await;
                continue;
            }
        };
        if pending.is_empty() {
            let wait = backoff.next_wait(last_work.elapsed());
            sleep_or_stop(&mut shutdown, wait).await;
            continue;
        }
        backoff.reset();
        last_work = Instant::now();
        let rows = decide(&state, &pending, &mut previous);
        // Retrying is safe: set-point writes are keyed by (zone, slot) and skip existing rows.
        if let Err(e) = retry("write set-points", || bridge::write_setpoints(&state.db, &rows)).await {
            state.metrics.bridge_errors.inc();
            tracing::error!(error = %e, "bridge: a batch of set-points was rejected");
            sleep_or_stop(&mut shutdown, Duration::from_secs(1)).await;
            continue;
        }
        state.metrics.bridge_batches.inc();
        let slots = pending.iter().map(|p| key(p).1);
        let (oldest, newest) = (slots.clone().min().unwrap_or(0), slots.max().unwrap_or(0));
        if state.events.subscribers() > 0 {
            state.events.publish(&ServiceEvent::Slots {
                oldest_slot_idx: oldest,
                newest_slot_idx: newest,
                rows: rows.len(),
                fallbacks: rows.iter().filter(|r| r.is_fallback).count(),
                zones: zone_updates(&state, &pending, &rows),
            });
        }
        state.metrics.bridge_lag_slots.set(newest - oldest);
        let oldest_ms = pending
            .iter()
            .filter_map(|p| p.as_ref().ok())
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

/// Each zone's newest usable state row of a batch with its answer and the comfort at it, by zone.
fn zone_updates(state: &AppState, pending: &[PendingState], rows: &[SetpointRow]) -> Vec<ZoneUpdate> {
    let answers: HashMap<(&str, i64), &SetpointRow> = rows
        .iter()
        .map(|r| ((r.zone_id.as_str(), r.slot_idx), r))
        .collect();
    let mut newest: BTreeMap<&str, &ZoneStateRow> = BTreeMap::new();
    for s in pending.iter().filter_map(|p| p.as_ref().ok()) {
        let e = newest.entry(s.zone_id.as_str()).or_insert(s);
        if s.slot_idx > e.slot_idx {
            *e = s;
        }
    }
    newest
        .into_values()
        .filter_map(|s| {
            let answer = answers.get(&(s.zone_id.as_str(), s.slot_idx))?;
            let (sensation, ppd) = state.comfort_at(s);
            Some(ZoneUpdate {
                zone_id: s.zone_id.clone(),
                slot_idx: s.slot_idx,
                slot_start_unix_s: s.slot_start_unix_s,
                t_in_c: s.t_in_c,
                rh_in_pct: s.rh_in_pct,
                t_out_c: s.t_out_c,
                rh_out_pct: s.rh_out_pct,
                occupants: s.occupants,
                hvac_kwh: s.hvac_kwh,
                created_at_ms: s.created_at_ms,
                t_set_c: answer.t_set_c,
                rh_set_pct: answer.rh_set_pct,
                decided_by: answer.decided_by.clone(),
                is_fallback: answer.is_fallback,
                hvac_on: answer.hvac_on,
                sensation,
                ppd,
            })
        })
        .collect()
}

/// The zone and slot of a pending row, usable or not.
fn key(p: &PendingState) -> (&str, i64) {
    match p {
        Ok(s) => (s.zone_id.as_str(), s.slot_idx),
        Err(b) => (b.zone_id.as_str(), b.slot_idx),
    }
}

/// `decided_by` of the fallback row that answers a bad state row, with the reason (the column
/// holds 128 characters).
pub fn quarantined_by(reason: &str) -> String {
    format!("{FALLBACK}: bad state row: {reason}")
        .chars()
        .take(128)
        .collect()
}

async fn sleep_or_stop(shutdown: &mut watch::Receiver<bool>, wait: Duration) {
    tokio::select! {
        _ = tokio::time::sleep(wait) => {}
        _ = shutdown.changed() => {}
    }
}

/// Set-point rows for a batch of pending states: the policy for fresh states, the fallback for
/// stale ones, bad ones (quarantined: logged and labelled with the reason) or when the policy
/// fails, all clamped to the bounds and the per-slot change limit.
fn decide(
    state: &AppState,
    pending: &[PendingState],
    previous: &mut HashMap<String, SetPoint>,
) -> Vec<SetpointRow> {
    let control = &state.config.control;
    let mut newest: HashMap<&str, i64> = HashMap::new();
    for p in pending {
        let (zone, slot) = key(p);
        let e = newest.entry(zone).or_insert(slot);
        *e = (*e).max(slot);
    }
    let (good, bad): (Vec<&PendingState>, Vec<&PendingState>) = pending.iter().partition(|p| p.is_ok());
    let good: Vec<&ZoneStateRow> = good.into_iter().filter_map(|p| p.as_ref().ok()).collect();
    let bad: Vec<&BadStateRow> = bad.into_iter().filter_map(|p| p.as_ref().err()).collect();
    let now = now_ms();
    let stale_after_ms = (state.config.bridge.stale_after_s * 1000.0) as i64;
    let is_stale = |s: &ZoneStateRow| {
        newest[s.zone_id.as_str()] - s.slot_idx >= state.config.bridge.stale_after_slots
            || (stale_after_ms > 0 && now - s.created_at_ms > stale_after_ms)
    };
    let (fresh, stale): (Vec<&ZoneStateRow>, Vec<&ZoneStateRow>) =
        good.into_iter().partition(|s| !is_stale(s));

    let policy = state.policy.get();
    let utc_offset_h = state.config.bridge.utc_offset_h;
    let inputs: Vec<PolicyInput> = fresh
        .iter()
        .map(|s| PolicyInput {
            t_in_c: s.t_in_c,
            rh_in_pct: s.rh_in_pct,
            t_out_c: s.t_out_c,
            rh_out_pct: s.rh_out_pct,
            hour_of_day: Some(local_hour(s.slot_start_unix_s, utc_offset_h)),
            occupants: Some(s.occupants as f64),
            workday: Some(is_workday(local_weekday(s.slot_start_unix_s, utc_offset_h))),
            t_mrt_c: Some(s.t_mrt_c),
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
    let mut push = |zone_id: &str, slot_idx: i64, decision: Option<Decision>, by: Option<String>| {
        let is_fallback = decision.is_none();
        let decision = decision.unwrap_or(Decision::on(control.fallback));
        let chosen = constrain(decision.setpoint, previous.get(zone_id).copied(), control);
        previous.insert(zone_id.to_owned(), chosen);
        rows.push(SetpointRow {
            zone_id: zone_id.to_owned(),
            slot_idx,
            t_set_c: chosen.t_set_c,
            rh_set_pct: chosen.rh_set_pct,
            decided_by: by.unwrap_or_else(|| {
                if is_fallback {
                    FALLBACK.to_owned()
                } else {
                    label.clone()
                }
            }),
            is_fallback,
            hvac_on: decision.hvac_on,
            created_at_ms: now,
        });
    };
    for (s, sp) in fresh.iter().zip(decisions) {
        push(&s.zone_id, s.slot_idx, sp, None);
    }
    for s in &stale {
        push(&s.zone_id, s.slot_idx, None, None);
    }
    for b in &bad {
        // Logged once: the fallback row answers it, so it leaves the queue.
        tracing::warn!(zone = %b.zone_id, slot = b.slot_idx, reason = %b.reason, "bridge: quarantined a bad state row; answered with the fallback");
        push(&b.zone_id, b.slot_idx, None, Some(quarantined_by(&b.reason)));
    }
    let n_fresh_ok = if inference_failed { 0 } else { fresh.len() as u64 };
    state.metrics.decided("bridge", None, n_fresh_ok);
    if inference_failed {
        state
            .metrics
            .decided("bridge", Some("inference"), fresh.len() as u64);
    }
    state.metrics.decided("bridge", Some("stale"), stale.len() as u64);
    state.metrics.decided("bridge", Some("bad_row"), bad.len() as u64);
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_backoff_polls_fast_while_busy_and_four_times_a_second_when_idle() {
        let mut b = Backoff::new(Duration::from_millis(10));
        let busy: Vec<Duration> = (0..40).map(|_| b.next_wait(Duration::ZERO)).collect();
        assert_eq!(busy[0], Duration::from_micros(250));
        assert_eq!(*busy.last().unwrap(), Duration::from_millis(10));
        let idle: Vec<Duration> = (0..10).map(|_| b.next_wait(BUSY_WINDOW)).collect();
        assert_eq!(idle[0], Duration::from_millis(20));
        assert!(idle.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(*idle.last().unwrap(), IDLE_POLL);
        b.reset();
        assert_eq!(b.next_wait(Duration::ZERO), Duration::from_micros(250));
        assert_eq!(Backoff::new(Duration::from_secs(9)).busy_max, IDLE_POLL);
    }

    #[test]
    fn a_quarantine_label_names_the_reason_and_fits_the_column() {
        assert_eq!(
            quarantined_by("t_in_c is not a number"),
            "fallback: bad state row: t_in_c is not a number"
        );
        assert_eq!(quarantined_by(&"é".repeat(300)).chars().count(), 128);
    }
}
