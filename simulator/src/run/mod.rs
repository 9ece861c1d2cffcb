//! The lockstep loop of `setpoint-sim run`: the simulator's side of the SQL bridge.
//!
//! For each slot k it writes the state row of every zone (with its restart point, in one
//! transaction), waits for the set-point rows of slot k, applies them and advances. When no
//! set-point arrives within the timeout it keeps the previous one and records that it did with a
//! `simulator-hold` row. Restarted, it resumes from its last committed slot; when the database is
//! unreachable it retries with backoff.
//!
//! The zones are one [`LockstepGroup`] that advances all of them each slot ([`group`]): RC zones
//! ([`run`], or [`run_group`] with [`RcZones`]), each restoring its own checkpoint, or the zones
//! of one EnergyPlus simulation ([`run_group`] with [`EnergyPlusZones`]). An EnergyPlus state
//! cannot be saved, so those zones resume together by starting afresh and replaying the set-point
//! rows of the slots they had simulated (a run is deterministic, so it reaches the same state).

pub mod group;

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::bridge::{
    self, now_ms, retry, BridgeError, CheckpointRow, Database, PollInterval, SetpointRow, ZoneRow,
    ZoneStateRow, SIMULATOR_HOLD,
};
use crate::engine::EngineError;
use crate::env::{Environment, Observation, SetPoint, SlotReport, SLOT_SECONDS};
use crate::simulate::RunSummary;
pub use group::{EnergyPlusZones, LockstepGroup, RcZones, Resumed};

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
    /// Unix time (UTC) of slot 0, for `slot_start_unix_s`. `None`, the default: 1 January 00:00
    /// at UTC+8 (the service's default `bridge.utc_offset_h`) of a recent year that starts on
    /// the zone's own first weekday ([`calendar_origin_unix_s`]), so that the rows' local
    /// calendar, from which the service derives its hour and working-day features, is the one
    /// the zone's occupancy follows.
    pub origin_unix_s: Option<i64>,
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
            origin_unix_s: None,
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
    let envs: Vec<Environment> = (0..config.zones)
        .map(|i| zone_template.with_seed(config.seed + i as u64))
        .collect();
    run_group(db, RcZones(envs), config).await.map_err(|e| match e {
        RunError::Bridge(e) => e,
        RunError::Engine { .. } => unreachable!("the RC model cannot fail: {e}"),
    })
}

/// Runs the lockstep loop over the bridge database with the zones of `group`, one per id of
/// `config` (`config.zones` of them: a programming error otherwise, which panics).
pub async fn run_group<G: LockstepGroup>(
    db: &Database,
    mut group: G,
    config: &RunConfig,
) -> Result<RunOutcome, RunError> {
    let started = Instant::now();
    let ids = config.zone_ids();
    assert_eq!(group.n_zones(), ids.len(), "one zone per id of the run");
    let end_slot = config.start_slot + config.slots;
    let (mut slot, mut state_written) = (config.start_slot, false);
    let resumed = resume_point(db, &ids, &mut group).await?;
    if let Some((k, resumed)) = resumed {
        tracing::info!(
            slot = k,
            zones = ids.len(),
            "resuming from the last committed slot"
        );
        if let Resumed::Replay(from) = resumed {
            replay(db, &ids, &mut group, from, k).await?;
        }
        slot = k;
        state_written = true;
    } else {
        group
            .start(config.start_slot)
            .map_err(|e| engine_failed(&ids, config.start_slot, e))?;
    }
    let floor_area: f64 = (0..ids.len()).map(|i| group.floor_area_m2(i)).sum();
    let zones: Vec<ZoneRow> = ids
        .iter()
        .enumerate()
        .map(|(i, id)| ZoneRow {
            zone_id: id.clone(),
            name: format!("{} ({})", group.label(i), id),
            floor_area_m2: group.floor_area_m2(i),
            source: "setpoint-sim".into(),
        })
        .collect();
    retry("register zones", || bridge::register_zones(db, &zones)).await?;

    let first_slot = slot;
    let mut last_reports: Vec<Option<SlotReport>> = vec![None; ids.len()];
    let mut totals = RunSummary::default();
    let mut held = 0;
    let pace = config.speed.map(|x| Duration::from_secs_f64(SLOT_SECONDS / x));
    let mut next_deadline = Instant::now();

    while slot < end_slot {
        if !state_written {
            let (states, checkpoints) = state_rows(&group, &ids, &last_reports, slot as i64, config);
            retry("write zone states", || {
                bridge::write_states(db, &states, &checkpoints)
            })
            .await?;
        }
        let setpoints =
            await_setpoints(db, slot as i64, &ids, &group, config.setpoint_timeout, &mut held).await?;
        let t_out: Vec<f64> = (0..ids.len()).map(|i| group.observe(i).t_out_c).collect();
        let reports = group.step(&setpoints).map_err(|e| engine_failed(&ids, slot, e))?;
        for ((last, report), t_out) in last_reports.iter_mut().zip(reports).zip(t_out) {
            totals.add(&report, t_out);
            *last = Some(report);
        }
        slot += 1;
        state_written = false;
        if let Some(pace) = pace {
            next_deadline += pace;
            tokio::time::sleep_until(next_deadline.into()).await;
        }
    }
    // The state at the end of the run, so that the energy of the last slot is recorded too.
    let (states, checkpoints) = state_rows(&group, &ids, &last_reports, slot as i64, config);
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
        totals: totals.finish(floor_area),
    })
}

/// Why the lockstep loop stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The database failed or holds rows the loop cannot use.
    #[error(transparent)]
    Bridge(#[from] BridgeError),
    /// The engine of the zones failed.
    #[error("zones {}, slot {slot_idx}: {source}", zone_ids.join(", "))]
    Engine {
        /// The zones it was stepping.
        zone_ids: Vec<String>,
        /// The slot it was simulating.
        slot_idx: u64,
        /// What the engine said.
        source: EngineError,
    },
}

fn engine_failed(zone_ids: &[String], slot_idx: u64, source: EngineError) -> RunError {
    RunError::Engine {
        zone_ids: zone_ids.to_vec(),
        slot_idx,
        source,
    }
}

/// Resumes the zones from their checkpoints: the slot to continue at and how the group resumed;
/// `None` for a new run.
async fn resume_point<G: LockstepGroup>(
    db: &Database,
    ids: &[String],
    group: &mut G,
) -> Result<Option<(u64, Resumed)>, RunError> {
    let rows = retry("read checkpoints", || bridge::checkpoints(db, ids)).await?;
    if rows.is_empty() {
        return Ok(None);
    }
    let slot = rows[0].slot_idx;
    let inconsistent = |zone_id: &str, reason: String| BridgeError::BadRow {
        table: "sim_checkpoint",
        zone_id: zone_id.to_owned(),
        slot_idx: slot,
        reason,
    };
    if rows.len() != ids.len() || rows.iter().any(|r| r.slot_idx != slot) {
        return Err(RunError::Bridge(inconsistent(
            &rows[0].zone_id,
            format!(
                "{} of {} zones have a checkpoint, not all at slot {slot}: these zones were run with another \
                 layout; use another --zone-prefix or a fresh database",
                rows.len(),
                ids.len()
            ),
        )));
    }
    // The checkpoints in the order of the ids.
    let checkpoints: Vec<&str> = ids
        .iter()
        .map(|id| {
            rows.iter()
                .find(|r| r.zone_id == *id)
                .map(|r| r.state_json.as_str())
                .expect("one checkpoint per id, queried by these ids")
        })
        .collect();
    let resumed = group
        .resume(&checkpoints, slot as u64)
        .map_err(|(i, reason)| inconsistent(&ids[i], reason))?;
    Ok(Some((slot as u64, resumed)))
}

/// Steps every zone of the group, restarted at slot `from`, up to `to` with the set-point rows
/// already recorded for those slots.
async fn replay<G: LockstepGroup>(
    db: &Database,
    ids: &[String],
    group: &mut G,
    from: u64,
    to: u64,
) -> Result<(), RunError> {
    tracing::info!(
        from,
        to,
        zones = ids.len(),
        "replaying the recorded set-points to rebuild the zones' state"
    );
    for slot in from..to {
        let rows = retry("read set-points", || {
            bridge::setpoints_for_slot(db, slot as i64, ids)
        })
        .await?;
        let commands = ids
            .iter()
            .map(|id| {
                rows.iter()
                    .find(|r| r.zone_id == *id)
                    .map(SetpointRow::command)
                    .ok_or_else(|| BridgeError::BadRow {
                        table: "setpoint",
                        zone_id: id.clone(),
                        slot_idx: slot as i64,
                        reason: "no set-point row to replay this slot with: cannot rebuild the zone's state"
                            .into(),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        group.step(&commands).map_err(|e| engine_failed(ids, slot, e))?;
    }
    Ok(())
}

/// 1 January 00:00 at UTC+8 of a recent year starting on each weekday, 0 Monday … 6 Sunday:
/// 2018, 2019, 2020, 2015, 2021, 2022 and 2023.
const JANUARY_1_UTC8: [i64; 7] = [
    1_514_736_000,
    1_546_272_000,
    1_577_808_000,
    1_420_041_600,
    1_609_430_400,
    1_640_966_400,
    1_672_502_400,
];

/// The default origin of a run's rows for a calendar whose 1 January is `first_weekday`
/// (0 Monday … 6 Sunday): 1 January 00:00 at UTC+8 of a recent year that starts on that day.
pub fn calendar_origin_unix_s(first_weekday: u32) -> i64 {
    JANUARY_1_UTC8[(first_weekday % 7) as usize]
}

/// The weekday of 1 January in the calendar of an observation.
fn first_weekday(o: &Observation) -> u32 {
    let day = o.slot_idx / crate::env::SLOTS_PER_DAY;
    ((u64::from(o.weekday) + 7 - day % 7) % 7) as u32
}

fn state_rows<G: LockstepGroup>(
    group: &G,
    ids: &[String],
    last_reports: &[Option<SlotReport>],
    slot_idx: i64,
    config: &RunConfig,
) -> (Vec<ZoneStateRow>, Vec<CheckpointRow>) {
    let now = now_ms();
    let mut states = Vec::with_capacity(ids.len());
    let mut checkpoints = Vec::with_capacity(ids.len());
    for i in 0..ids.len() {
        let o: Observation = group.observe(i);
        let last = last_reports[i].as_ref();
        states.push(ZoneStateRow {
            zone_id: ids[i].clone(),
            slot_idx,
            slot_start_unix_s: config
                .origin_unix_s
                .unwrap_or_else(|| calendar_origin_unix_s(first_weekday(&o)))
                + slot_idx * SLOT_SECONDS as i64,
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
            state_json: group.checkpoint_json(i),
        });
    }
    (states, checkpoints)
}

/// Polls for the commands of `slot_idx` (set-points, or `None` for the HVAC off); after `timeout`,
/// writes hold rows for the zones still missing, which keep the last set-points with the HVAC on
/// (the safe side for comfort), and uses whatever the table then holds (a controller row that won
/// the race included).
async fn await_setpoints<G: LockstepGroup>(
    db: &Database,
    slot_idx: i64,
    ids: &[String],
    group: &G,
    timeout: Duration,
    held: &mut u64,
) -> Result<Vec<Option<SetPoint>>, BridgeError> {
    let deadline = Instant::now() + timeout;
    let mut poll = PollInterval::new();
    let mut timed_out = false;
    loop {
        let rows = retry("read set-points", || {
            bridge::setpoints_for_slot(db, slot_idx, ids)
        })
        .await?;
        if rows.len() == ids.len() || timed_out {
            let mut out: Vec<Option<Option<SetPoint>>> = vec![None; ids.len()];
            for row in rows {
                if let Some(i) = ids.iter().position(|id| *id == row.zone_id) {
                    if row.decided_by == SIMULATOR_HOLD {
                        *held += 1;
                    }
                    out[i] = Some(row.command());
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
                .enumerate()
                .filter(|(_, id)| !present.contains(&id.as_str()))
                .map(|(i, id)| {
                    let last = group.last_setpoint(i);
                    SetpointRow {
                        zone_id: id.clone(),
                        slot_idx,
                        t_set_c: last.t_set_c,
                        rh_set_pct: last.rh_set_pct,
                        decided_by: SIMULATOR_HOLD.into(),
                        is_fallback: true,
                        hvac_on: true,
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
