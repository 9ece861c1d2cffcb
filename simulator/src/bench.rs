//! `setpoint-sim bench`: in-process simulation speed and the lockstep throughput of the bridge
//! with a trivial echo controller, measured in one run; and with `--engine energyplus`, the
//! EnergyPlus lockstep speed against the RC model's ([`energyplus_speed`]).

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tokio::sync::watch;

use crate::bridge::{self, now_ms, retry, BridgeError, Database, PollInterval, SetpointRow};
use crate::energyplus::{EnergyPlusBuilding, EnergyPlusError};
use crate::env::{Environment, SetPoint, SLOTS_PER_YEAR};
use crate::run::{self, RunConfig};

/// The benchmark's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// In-process simulation speed on one core, zone-slots per second.
    pub sim_zone_slots_per_s: f64,
    /// Nanoseconds per zone-slot in-process.
    pub sim_ns_per_zone_slot: f64,
    /// Lockstep throughput over the database, per backend and zone count.
    pub db: Vec<DbBench>,
}

/// Lockstep throughput of one backend with one zone count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DbBench {
    /// `mysql` or `sqlite`.
    pub backend: String,
    /// Zones stepped in lockstep.
    pub zones: usize,
    /// Slots completed per second (every zone advanced by one slot).
    pub slots_per_s: f64,
    /// Zone-slots per second.
    pub zone_slots_per_s: f64,
    /// Slots run.
    pub slots: u64,
}

/// Steps one zone for `slots` slots and returns zone-slots per second.
pub fn sim_speed(template: &Environment, slots: u64) -> f64 {
    let mut env = template.clone();
    env.reset(0);
    let sp = SetPoint {
        t_set_c: 24.0,
        rh_set_pct: 60.0,
    };
    // Warm the caches and the branch predictors first.
    for _ in 0..1000 {
        std::hint::black_box(env.step(sp));
    }
    let started = Instant::now();
    let mut kwh = 0.0;
    for _ in 0..slots {
        kwh += env.step(std::hint::black_box(sp)).hvac_kwh;
    }
    std::hint::black_box(kwh);
    slots as f64 / started.elapsed().as_secs_f64()
}

/// A controller that answers every pending state row with the same set-points, until `stop`.
pub async fn echo_controller(
    db: Database,
    setpoint: SetPoint,
    mut stop: watch::Receiver<bool>,
) -> Result<u64, BridgeError> {
    let mut written = 0u64;
    let mut poll = PollInterval::new();
    while !*stop.borrow() {
        let pending = retry("read pending states", || bridge::pending_states(&db, 10_000)).await?;
        if pending.is_empty() {
            tokio::select! {
                _ = tokio::time::sleep(poll.next_wait()) => {}
                _ = stop.changed() => {}
            }
            continue;
        }
        poll.reset();
        let rows: Vec<SetpointRow> = pending
            .iter()
            .map(|s| {
                s.as_ref()
                    .map_or_else(|b| (&b.zone_id, b.slot_idx), |s| (&s.zone_id, s.slot_idx))
            })
            .map(|(zone_id, slot_idx)| SetpointRow {
                zone_id: zone_id.clone(),
                slot_idx,
                t_set_c: setpoint.t_set_c,
                rh_set_pct: setpoint.rh_set_pct,
                decided_by: "echo".into(),
                is_fallback: false,
                hvac_on: true,
                created_at_ms: now_ms(),
            })
            .collect();
        retry("write set-points", || bridge::write_setpoints(&db, &rows)).await?;
        written += rows.len() as u64;
    }
    Ok(written)
}

/// Runs the lockstep loop against a fresh database with an echo controller.
pub async fn db_throughput(
    db: &Database,
    template: &Environment,
    zones: usize,
    slots: u64,
) -> Result<DbBench, BridgeError> {
    let (stop_tx, stop_rx) = watch::channel(false);
    let controller = tokio::spawn(echo_controller(
        db.clone(),
        SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        },
        stop_rx,
    ));
    let config = RunConfig {
        zones,
        zone_prefix: format!("bench-{zones}-"),
        slots,
        setpoint_timeout: Duration::from_secs(30),
        ..RunConfig::default()
    };
    let outcome = run::run(db, template, &config).await;
    let _ = stop_tx.send(true);
    controller.await.expect("the echo controller does not panic")?;
    let outcome = outcome?;
    let slots_per_s = outcome.slots as f64 / outcome.wall_s;
    Ok(DbBench {
        backend: db.backend().name().into(),
        zones,
        slots_per_s,
        zone_slots_per_s: slots_per_s * zones as f64,
        slots: outcome.slots,
    })
}

/// `bench --engine energyplus`: a year of EnergyPlus lockstep at 24 °C / 60 % in every controlled
/// zone of the model, and the RC model on the same weather, in the same run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyPlusBench {
    /// Zones stepped together in the EnergyPlus simulation.
    pub zones: usize,
    /// Slots stepped.
    pub slots: u64,
    /// EnergyPlus lockstep speed, slots (of every zone at once) per second, after warm-up.
    pub energyplus_slots_per_s: f64,
    /// The same in zone-slots per second: `energyplus_slots_per_s` times `zones`.
    pub energyplus_zone_slots_per_s: f64,
    /// Seconds from the start of EnergyPlus to its first slot (input processing and warm-up).
    pub energyplus_startup_s: f64,
    /// The RC model's speed on the same slots, slots of one zone per second.
    pub rc_slots_per_s: f64,
    /// How many times faster the RC model steps a zone-slot.
    pub rc_speedup: f64,
}

/// Steps a year of `eplus` (or its run period, when shorter) at 24 °C / 60 % in every zone, then,
/// with EnergyPlus stopped, the RC zone `rc` over as many slots.
pub fn energyplus_speed(
    mut eplus: EnergyPlusBuilding,
    rc: &Environment,
) -> Result<EnergyPlusBench, EnergyPlusError> {
    let commands = vec![
        Some(SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        });
        eplus.n_zones()
    ];
    let started = Instant::now();
    eplus.reset(0)?;
    let energyplus_startup_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let mut slots = 0;
    while slots < SLOTS_PER_YEAR {
        match eplus.step(&commands) {
            Ok(reports) => std::hint::black_box(reports),
            Err(EnergyPlusError::Ended { .. }) => break,
            Err(e) => return Err(e),
        };
        slots += 1;
    }
    let energyplus_slots_per_s = slots as f64 / started.elapsed().as_secs_f64();
    let zones = eplus.n_zones();
    drop(eplus);
    let rc_slots_per_s = sim_speed(rc, slots.max(SLOTS_PER_YEAR));
    let energyplus_zone_slots_per_s = energyplus_slots_per_s * zones as f64;
    Ok(EnergyPlusBench {
        zones,
        slots,
        energyplus_slots_per_s,
        energyplus_zone_slots_per_s,
        energyplus_startup_s,
        rc_slots_per_s,
        rc_speedup: rc_slots_per_s / energyplus_zone_slots_per_s,
    })
}
