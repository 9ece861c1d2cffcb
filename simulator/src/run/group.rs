//! The zones the lockstep loop steps, as one group that advances all its zones each slot:
//! [`LockstepGroup`], with its two kinds, RC zones ([`RcZones`], each zone an independent model
//! that restores its own checkpoint) and the zones of one EnergyPlus simulation
//! ([`EnergyPlusZones`], which resume together by replay).

use serde::{Deserialize, Serialize};

use crate::energyplus::EnergyPlusBuilding;
use crate::engine::{Engine, EngineError};
use crate::env::{Environment, Observation, SetPoint, SlotReport, ZoneState};

/// The zones of a run, stepped together one slot at a time. Zone `i` is the `i`-th id of the
/// run.
pub trait LockstepGroup: Send {
    /// How many zones the group steps.
    fn n_zones(&self) -> usize;
    /// Zone `i`'s name in the `zone` table, before its id.
    fn label(&self, i: usize) -> String;
    /// Zone `i`'s conditioned floor area, m².
    fn floor_area_m2(&self, i: usize) -> f64;
    /// Starts a fresh episode of every zone at `slot_idx`.
    fn start(&mut self, slot_idx: u64) -> Result<(), EngineError>;
    /// Zone `i`'s sensors at the start of the slot about to be simulated.
    fn observe(&self, i: usize) -> Observation;
    /// The set-points of zone `i`'s last slot with the HVAC on, for a hold row.
    fn last_setpoint(&self, i: usize) -> SetPoint;
    /// Simulates one slot with each zone's HVAC tracking its command, or off for `None` (one
    /// command per zone), and returns each zone's report.
    fn step(&mut self, commands: &[Option<SetPoint>]) -> Result<Vec<SlotReport>, EngineError>;
    /// Zone `i`'s restart point, written with each of its state rows.
    fn checkpoint_json(&self, i: usize) -> String;
    /// Resumes every zone from its checkpoint (one per zone, in order), all of slot `slot_idx`;
    /// the error names the zone whose checkpoint cannot be used, and why.
    fn resume(&mut self, checkpoints: &[&str], slot_idx: u64) -> Result<Resumed, (usize, String)>;
}

/// How a group resumed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resumed {
    /// Every zone is at the checkpoints' slot.
    Restored,
    /// Every zone started afresh at this slot; the recorded set-points of every zone up to the
    /// checkpoints' slot must be replayed.
    Replay(u64),
}

/// RC zones, each an independent model with its own occupancy draw.
#[derive(Debug, Clone)]
pub struct RcZones(pub Vec<Environment>);

impl LockstepGroup for RcZones {
    fn n_zones(&self) -> usize {
        self.0.len()
    }

    fn label(&self, i: usize) -> String {
        self.0[i].building().name.clone()
    }

    fn floor_area_m2(&self, i: usize) -> f64 {
        self.0[i].floor_area_m2()
    }

    fn start(&mut self, slot_idx: u64) -> Result<(), EngineError> {
        for env in &mut self.0 {
            env.reset(slot_idx);
        }
        Ok(())
    }

    fn observe(&self, i: usize) -> Observation {
        self.0[i].observe()
    }

    fn last_setpoint(&self, i: usize) -> SetPoint {
        self.0[i].state().last_setpoint
    }

    fn step(&mut self, commands: &[Option<SetPoint>]) -> Result<Vec<SlotReport>, EngineError> {
        assert_eq!(commands.len(), self.0.len(), "one command per zone");
        self.0
            .iter_mut()
            .zip(commands)
            .map(|(env, &command)| Engine::step(env, command))
            .collect()
    }

    fn checkpoint_json(&self, i: usize) -> String {
        serde_json::to_string(&self.0[i].state()).expect("a zone state serializes")
    }

    fn resume(&mut self, checkpoints: &[&str], _slot_idx: u64) -> Result<Resumed, (usize, String)> {
        for (i, (env, json)) in self.0.iter_mut().zip(checkpoints).enumerate() {
            let state: ZoneState =
                serde_json::from_str(json).map_err(|e| (i, format!("unreadable state: {e}")))?;
            env.restore(state);
        }
        Ok(Resumed::Restored)
    }
}

/// The checkpoint of an EnergyPlus zone: where its run began, to replay it from there, and which
/// zone of the input file it is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct EnergyPlusCheckpoint {
    /// Always `energyplus`, so that an RC checkpoint is not mistaken for one.
    engine: EnergyPlusTag,
    /// The first slot of the run.
    start_slot: u64,
    /// The zone's name in the input file (absent in the checkpoints of one-zone runs written
    /// before runs had several zones).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    zone: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum EnergyPlusTag {
    Energyplus,
}

/// The zones of one EnergyPlus simulation, with the slot its current run began at. An EnergyPlus
/// state cannot be saved: every zone's checkpoint records that slot, and the group resumes by
/// starting afresh there and replaying every zone's recorded set-points (a run is deterministic,
/// so it reaches the state the interrupted run left).
#[derive(Debug)]
pub struct EnergyPlusZones {
    building: EnergyPlusBuilding,
    start_slot: u64,
}

impl EnergyPlusZones {
    /// The controlled zones of `building`.
    pub fn new(building: EnergyPlusBuilding) -> Self {
        Self {
            building,
            start_slot: 0,
        }
    }
}

impl LockstepGroup for EnergyPlusZones {
    fn n_zones(&self) -> usize {
        self.building.n_zones()
    }

    fn label(&self, i: usize) -> String {
        format!("EnergyPlus zone {}", self.building.zone(i))
    }

    fn floor_area_m2(&self, i: usize) -> f64 {
        self.building.floor_area_m2(i)
    }

    fn start(&mut self, slot_idx: u64) -> Result<(), EngineError> {
        self.building.reset(slot_idx)?;
        self.start_slot = slot_idx;
        Ok(())
    }

    fn observe(&self, i: usize) -> Observation {
        self.building
            .observe(i)
            .expect("the loop starts or resumes the zones before it observes them")
    }

    fn last_setpoint(&self, i: usize) -> SetPoint {
        self.building.last_setpoint(i)
    }

    fn step(&mut self, commands: &[Option<SetPoint>]) -> Result<Vec<SlotReport>, EngineError> {
        Ok(self.building.step(commands)?)
    }

    fn checkpoint_json(&self, i: usize) -> String {
        serde_json::to_string(&EnergyPlusCheckpoint {
            engine: EnergyPlusTag::Energyplus,
            start_slot: self.start_slot,
            zone: Some(self.building.zone(i).to_owned()),
        })
        .expect("a checkpoint serializes")
    }

    fn resume(&mut self, checkpoints: &[&str], slot_idx: u64) -> Result<Resumed, (usize, String)> {
        let mut start_slot = None;
        for (i, json) in checkpoints.iter().enumerate() {
            let checkpoint: EnergyPlusCheckpoint = serde_json::from_str(json).map_err(|e| {
                (
                    i,
                    format!(
                        "not the checkpoint of an EnergyPlus zone ({e}): this zone was run by another engine"
                    ),
                )
            })?;
            let zone = self.building.zone(i);
            if let Some(recorded) = checkpoint
                .zone
                .as_deref()
                .filter(|z| !z.eq_ignore_ascii_case(zone))
            {
                return Err((
                    i,
                    format!(
                        "the checkpoint is of EnergyPlus zone {recorded:?}, where this run's zone is {zone:?}: \
                         the run was made with another input file or --zone"
                    ),
                ));
            }
            if checkpoint.start_slot > slot_idx {
                return Err((
                    i,
                    format!(
                        "the run began at slot {} after its checkpoint",
                        checkpoint.start_slot
                    ),
                ));
            }
            match start_slot {
                None => start_slot = Some(checkpoint.start_slot),
                Some(first) if first != checkpoint.start_slot => {
                    return Err((
                        i,
                        format!(
                        "the run began at slot {} where the first zone's began at {first}: the zones of one \
                             EnergyPlus simulation replay together",
                        checkpoint.start_slot
                    ),
                    ))
                }
                Some(_) => {}
            }
        }
        let start_slot = start_slot.expect("a resume has a checkpoint per zone");
        self.start(start_slot)
            .map_err(|e| (0, format!("cannot restart EnergyPlus to replay the run: {e}")))?;
        Ok(Resumed::Replay(start_slot))
    }
}
