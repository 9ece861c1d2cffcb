//! The lockstep loop of `setpoint-sim run`: the simulator's side of the SQL bridge.
//!
//! For each slot k it writes the state row of every zone (with its restart point, in one
//! transaction), waits for the set-point rows of slot k, applies them and advances. When no
//! set-point arrives within the timeout it keeps the previous one and records that it did with a
//! `simulator-hold` row. Restarted, it resumes from its last committed slot; when the database is
//! unreachable it retries with backoff.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::bridge::{
    self, now_ms, retry, BridgeError, CheckpointRow, Database, PollInterval, SetpointRow, ZoneRow,
    ZoneStateRow, SIMULATOR_HOLD,
};
use crate::env::{Environment, Observation, SetPoint, SlotReport, ZoneState, SLOT_SECONDS};
use crate::simulate::RunSummary;

/// How a run is laid out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Number of zones stepped in lockstep.
    pub zones: usize,
    /// Zone ids are this prefix followed by a three-digit number from 001.
    pub zone_prefix: String,
    /// First slot of the run (slots since 1 January 00:00 of the weather year).
    pub start_slot: u64,
    /// Slots to simulate.
    pub slots: u64,
    /// Pace at this many times real time; as fast as possible when `None`.
    pub speed: Option<f64>,
    /// How long to wait for a slot's set-points before holding the previous ones.
    pub setpoint_timeout: Duration,
    /// Unix time (UTC) of slot 0, for `slot_start_unix_s`.
    pub origin_unix_s: i64,
    /// Seed of the first zone's occupancy; zone i uses `seed + i`.
    pub seed: u64,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            zones: 1,
            zone_prefix: "zone-".into(),
            start_slot: 0,
            slots: 48 * 7,
            speed: None,
            setpoint_timeout: Duration::from_secs(10),
            // 2026-01-01T00:00:00+08:00, a year starting on a Thursday; only labels the rows.
            origin_unix_s: 1_767_196_800,
            seed: 0,
        }
    }
}

impl RunConfig {
    /// The ids of the run's zones.
    pub fn zone_ids(&self) -> Vec<String> {
        (1..=self.zones)
            .map(|i| format!("{}{i:03}", self.zone_prefix))
            .collect()
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Zones stepped.
    pub zones: usize,
    /// First slot this process simulated (after a resume, the slot it resumed at).
    pub first_slot: u64,
    /// Slots this process simulated.
    pub slots: u64,
    /// Zone-slots for which no set-point arrived in time and the previous one was held.
    pub held: u64,
    /// Whether the run resumed from a checkpoint.
    pub resumed: bool,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Totals over all zones and slots of this process.
    pub totals: RunSummary,
}

/// Runs the lockstep loop over the bridge database. `zone_template` is cloned for each zone.
pub async fn run(
    db: &Database,
    zone_template: &Environment,
    config: &RunConfig,
) -> Result<RunOutcome, BridgeError> {
    let started = Instant::now();
    let ids = config.zone_ids();
    let floor_area = zone_template.floor_area_m2();
    let zones: Vec<ZoneRow> = ids
        .iter()
        .map(|id| ZoneRow {
            zone_id: id.clone(),
            name: format!("{} ({})", zone_template.building().name, id),
            floor_area_m2: floor_area,
            source: "setpoint-sim".into(),
        })
        .collect();
    retry("register zones", || bridge::register_zones(db, &zones)).await?;

    let mut envs: Vec<Environment> = (0..ids.len())
        .map(|i| zone_template.with_seed(config.seed + i as u64))
        .collect();
    let end_slot = config.start_slot + config.slots;
    let (mut slot, mut state_written) = (config.start_slot, false);
    let resumed = resume_point(db, &ids, &mut envs).await?;
    if let Some(k) = resumed {
        tracing::info!(
            slot = k,
            zones = ids.len(),
            "resuming from the last committed slot"
        );
        slot = k;
        state_written = true;
    } else {
        for env in &mut envs {
            env.reset(config.start_slot);
        }
    }

    let first_slot = slot;
    let mut last_reports: Vec<Option<SlotReport>> = vec![None; envs.len()];
    let mut totals = RunSummary::default();
    let mut held = 0;
    let pace = config.speed.map(|x| Duration::from_secs_f64(SLOT_SECONDS / x));
    let mut next_deadline = Instant::now();

    while slot < end_slot {
        if !state_written {
            let (states, checkpoints) = state_rows(&envs, &ids, &last_reports, slot as i64, config);
            retry("write zone states", || {
                bridge::write_states(db, &states, &checkpoints)
            })
            .await?;
        }
        let setpoints =
            await_setpoints(db, slot as i64, &ids, &envs, config.setpoint_timeout, &mut held).await?;
        for (i, env) in envs.iter_mut().enumerate() {
            let t_out = env.observe().t_out_c;
            let report = env.step(setpoints[i]);
            totals.add(&report, t_out);
            last_reports[i] = Some(report);
        }
        slot += 1;
        state_written = false;
        if let Some(pace) = pace {
            next_deadline += pace;
            tokio::time::sleep_until(next_deadline.into()).await;
        }
    }
    // The state at the end of the run, so that the energy of the last slot is recorded too.
    let (states, checkpoints) = state_rows(&envs, &ids, &last_reports, slot as i64, config);
    if last_reports.iter().any(Option::is_some) {
        retry("write final zone states", || {
            bridge::write_states(db, &states, &checkpoints)
        })
        .await?;
    }
    Ok(RunOutcome {
        zones: ids.len(),
        first_slot,
        slots: slot - first_slot,
        held,
        resumed: resumed.is_some(),
        wall_s: started.elapsed().as_secs_f64(),
        totals: totals.finish(floor_area * ids.len() as f64),
    })
}

/// Restores the zones from their checkpoints; the slot to continue at, or `None` for a new run.
async fn resume_point(
    db: &Database,
    ids: &[String],
    envs: &mut [Environment],
) -> Result<Option<u64>, BridgeError> {
    let rows = retry("read checkpoints", || bridge::checkpoints(db, ids)).await?;
    if rows.is_empty() {
        return Ok(None);
    }
    let slot = rows[0].slot_idx;
    let inconsistent = |reason: String| BridgeError::BadRow {
        table: "sim_checkpoint",
        zone_id: rows[0].zone_id.clone(),
        slot_idx: slot,
        reason,
    };
    if rows.len() != ids.len() || rows.iter().any(|r| r.slot_idx != slot) {
        return Err(inconsistent(format!(
            "{} of {} zones have a checkpoint, not all at slot {slot}: these zones were run with another \
             layout; use another --zone-prefix or a fresh database",
            rows.len(),
            ids.len()
        )));
    }
    for row in &rows {
        let i = ids
            .iter()
            .position(|id| *id == row.zone_id)
            .expect("queried by these ids");
        let state: ZoneState = serde_json::from_str(&row.state_json)
            .map_err(|e| inconsistent(format!("unreadable state: {e}")))?;
        envs[i].restore(state);
    }
    Ok(Some(slot as u64))
}

fn state_rows(
    envs: &[Environment],
    ids: &[String],
    last_reports: &[Option<SlotReport>],
    slot_idx: i64,
    config: &RunConfig,
) -> (Vec<ZoneStateRow>, Vec<CheckpointRow>) {
    let now = now_ms();
    let mut states = Vec::with_capacity(envs.len());
    let mut checkpoints = Vec::with_capacity(envs.len());
    for (i, env) in envs.iter().enumerate() {
        let o: Observation = env.observe();
        let last = last_reports[i].as_ref();
        states.push(ZoneStateRow {
            zone_id: ids[i].clone(),
            slot_idx,
            slot_start_unix_s: config.origin_unix_s + slot_idx * SLOT_SECONDS as i64,
            t_in_c: o.t_in_c,
            rh_in_pct: o.rh_in_pct,
            t_out_c: o.t_out_c,
            rh_out_pct: o.rh_out_pct,
            t_mrt_c: o.t_mrt_c,
            occupants: i64::from(o.occupants),
            hvac_kwh: last.map_or(0.0, |r| r.hvac_kwh),
            cooling_load_kwh: last.map_or(0.0, SlotReport::cooling_load_kwh),
            heating_kwh: last.map_or(0.0, |r| r.heating_kwh),
            created_at_ms: now,
        });
        checkpoints.push(CheckpointRow {
            zone_id: ids[i].clone(),
            slot_idx,
            state_json: serde_json::to_string(&env.state()).expect("a zone state serializes"),
        });
    }
    (states, checkpoints)
}

/// Polls for the set-points of `slot_idx`; after `timeout`, writes hold rows for the zones still
/// missing and uses whatever the table then holds (a controller row that won the race included).
async fn await_setpoints(
    db: &Database,
    slot_idx: i64,
    ids: &[String],
    envs: &[Environment],
    timeout: Duration,
    held: &mut u64,
) -> Result<Vec<SetPoint>, BridgeError> {
    let deadline = Instant::now() + timeout;
    let mut poll = PollInterval::new();
    let mut timed_out = false;
    loop {
        let rows = retry("read set-points", || {
            bridge::setpoints_for_slot(db, slot_idx, ids)
        })
        .await?;
        if rows.len() == ids.len() || timed_out {
            let mut out: Vec<Option<SetPoint>> = vec![None; ids.len()];
            for row in rows {
                if let Some(i) = ids.iter().position(|id| *id == row.zone_id) {
                    if row.decided_by == SIMULATOR_HOLD {
                        *held += 1;
                    }
                    out[i] = Some(SetPoint {
                        t_set_c: row.t_set_c,
                        rh_set_pct: row.rh_set_pct,
                    });
                }
            }
            if let Some(i) = out.iter().position(Option::is_none) {
                return Err(BridgeError::BadRow {
                    table: "setpoint",
                    zone_id: ids[i].clone(),
                    slot_idx,
                    reason: "no set-point row after writing the hold row".into(),
                });
            }
            return Ok(out.into_iter().flatten().collect());
        }
        if Instant::now() >= deadline {
            let present: Vec<&str> = rows.iter().map(|r| r.zone_id.as_str()).collect();
            let holds: Vec<SetpointRow> = ids
                .iter()
                .zip(envs)
                .filter(|(id, _)| !present.contains(&id.as_str()))
                .map(|(id, env)| {
                    let last = env.state().last_setpoint;
                    SetpointRow {
                        zone_id: id.clone(),
                        slot_idx,
                        t_set_c: last.t_set_c,
                        rh_set_pct: last.rh_set_pct,
                        decided_by: SIMULATOR_HOLD.into(),
                        is_fallback: true,
                        created_at_ms: now_ms(),
                    }
                })
                .collect();
            tracing::warn!(
                slot = slot_idx,
                missing = holds.len(),
                timeout_s = timeout.as_secs_f64(),
                "no set-point arrived in time; holding the previous set-points"
            );
            retry("write hold set-points", || bridge::write_setpoints(db, &holds)).await?;
            timed_out = true;
            continue;
        }
        tokio::time::sleep(
            poll.next_wait()
                .min(deadline.saturating_duration_since(Instant::now())),
        )
        .await;
    }
}
