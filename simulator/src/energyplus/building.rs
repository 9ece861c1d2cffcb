//! [`EnergyPlusBuilding`]: the controlled zones of an EnergyPlus model in one simulation, stepped
//! together one 30-minute slot at a time, each zone with its own actuators, sensors and report.
//!
//! Each [`reset`](EnergyPlusBuilding::reset) starts EnergyPlus afresh (new state, warm-up, run
//! period) on its own thread ([`super::runner`]); each [`step`](EnergyPlusBuilding::step) sends
//! every zone's command of the slot at once and waits for the slot's readings of every zone. The
//! one-zone [`EnergyPlusEngine`](super::EnergyPlusEngine) is this building with one zone.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;

use super::runner::{self, Claim, Command, Event, Names, Readings, RunContext};
use super::{actuation, ffi, idf, EnergyPlusConfig, EnergyPlusError, Installation, TIME_STEPS_PER_HOUR};
use crate::building::Hvac;
use crate::env::{slots_in_hours, Observation, SetPoint, SlotReport, SLOTS_PER_DAY};
use crate::hvac;
use crate::thermal::EnergyBalance;

/// The folder EnergyPlus writes into.
#[derive(Debug)]
enum OutDir {
    Given(PathBuf),
    Temporary(tempfile::TempDir),
    Kept(PathBuf),
}

impl OutDir {
    fn path(&self) -> &Path {
        match self {
            Self::Given(p) | Self::Kept(p) => p,
            Self::Temporary(t) => t.path(),
        }
    }

    /// Keeps a temporary folder after the engine is gone, so that its messages can be read.
    fn keep(&mut self) {
        if let Self::Temporary(_) = self {
            let Self::Temporary(t) = std::mem::replace(self, Self::Kept(PathBuf::new())) else {
                unreachable!()
            };
            *self = Self::Kept(t.keep());
        }
    }
}

/// The episode in progress.
struct Run {
    commands: Sender<Command>,
    events: Receiver<Event>,
    thread: Option<JoinHandle<()>>,
    /// The slot about to be simulated.
    slot_idx: u64,
    /// Each zone's readings at the start of that slot.
    last: Vec<Readings>,
    /// Each zone's observation at the start of that slot.
    observations: Vec<Observation>,
    /// The run period is over or failed.
    ended: bool,
}

/// The set-points of a fresh episode and of the slots skipped to reach its start, as in the RC
/// model's reset.
const DEFAULT_SETPOINT: SetPoint = SetPoint::FIXED_RULE;

/// The controlled zones of an EnergyPlus model, stepped together one 30-minute slot at a time.
///
/// Zone `i` is the `i`-th of [`idf::zones_to_control`]: every zone with a thermostat, in the
/// order of the file, or the one zone of [`EnergyPlusConfig::zone`]. The zones it does not
/// control follow their own schedules. One simulation per process runs at a time
/// ([`EnergyPlusError::Busy`]).
pub struct EnergyPlusBuilding {
    config: EnergyPlusConfig,
    installation: Installation,
    zones: Vec<idf::ZoneControls>,
    out_dir: OutDir,
    run: Option<Run>,
    floor_area_m2: Vec<f64>,
    last_setpoints: Vec<SetPoint>,
    /// Dropped last: the process's right to run EnergyPlus.
    claim: Claim,
}

impl std::fmt::Debug for EnergyPlusBuilding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnergyPlusBuilding")
            .field("idf", &self.config.idf)
            .field("zones", &self.zone_names())
            .field("out_dir", &self.out_dir.path())
            .finish_non_exhaustive()
    }
}

impl EnergyPlusBuilding {
    /// Every conditioned zone of the input file, or only `config.zone` when it names one
    /// ([`idf::zones_to_control`]). Checks the installation, the files and the controls; starts
    /// nothing until `reset`.
    pub fn new(config: EnergyPlusConfig) -> Result<Self, EnergyPlusError> {
        Self::with_zones(config, idf::zones_to_control_of_file)
    }

    /// The building whose zones `find(idf, config.zone)` picks in the input file.
    pub(super) fn with_zones(
        config: EnergyPlusConfig,
        find: impl FnOnce(&Path, Option<&str>) -> Result<Vec<idf::ZoneControls>, String>,
    ) -> Result<Self, EnergyPlusError> {
        let installation = Installation::find()?;
        let claim = runner::claim().ok_or(EnergyPlusError::Busy)?;
        if !config.weather.is_file() {
            return Err(EnergyPlusError::Input {
                path: config.weather.clone(),
                message: "no such weather file".into(),
            });
        }
        let input_error = |message: String| EnergyPlusError::Input {
            path: config.idf.clone(),
            message,
        };
        let zones = find(&config.idf, config.zone.as_deref()).map_err(input_error)?;
        // Every zone's controls carry the file's one Timestep.
        if let Some(controls) = zones
            .first()
            .filter(|c| c.time_steps_per_hour != TIME_STEPS_PER_HOUR)
        {
            return Err(input_error(format!(
                "Timestep is {} per hour; the engine's slots are 30 minutes: set Timestep to {TIME_STEPS_PER_HOUR}",
                controls.time_steps_per_hour
            )));
        }
        let out_dir = match &config.out_dir {
            Some(dir) => {
                std::fs::create_dir_all(dir).map_err(|e| EnergyPlusError::Input {
                    path: dir.clone(),
                    message: format!("cannot create the output folder: {e}"),
                })?;
                OutDir::Given(dir.clone())
            }
            None => OutDir::Temporary(
                tempfile::Builder::new()
                    .prefix("setpoint-energyplus-")
                    .tempdir()
                    .map_err(|e| EnergyPlusError::Input {
                        path: std::env::temp_dir(),
                        message: format!("cannot create a temporary folder: {e}"),
                    })?,
            ),
        };
        let n_zones = zones.len();
        Ok(Self {
            config,
            installation,
            zones,
            out_dir,
            run: None,
            floor_area_m2: vec![0.0; n_zones],
            last_setpoints: vec![DEFAULT_SETPOINT; n_zones],
            claim,
        })
    }

    /// The installation in use.
    pub fn installation(&self) -> &Installation {
        &self.installation
    }

    /// How many zones are controlled.
    pub fn n_zones(&self) -> usize {
        self.zones.len()
    }

    /// The name of zone `i` in the input file.
    pub fn zone(&self, i: usize) -> &str {
        &self.zones[i].zone
    }

    /// The minimum cooling supply air temperature of zone `i`'s ideal loads system, °C, when it
    /// has one ([`idf::ZoneControls::cooling_supply_air_c`]).
    pub fn cooling_supply_air_c(&self, i: usize) -> Option<f64> {
        self.zones[i].cooling_supply_air_c
    }

    /// The names of the controlled zones, in order.
    pub fn zone_names(&self) -> Vec<&str> {
        self.zones.iter().map(|c| c.zone.as_str()).collect()
    }

    /// EnergyPlus's message file of the current or last run.
    pub fn err_file(&self) -> PathBuf {
        self.out_dir.path().join("eplusout.err")
    }

    /// Zone `i`'s floor area, m², as EnergyPlus computed it (0 before the first reset).
    pub fn floor_area_m2(&self, i: usize) -> f64 {
        self.floor_area_m2[i]
    }

    /// Starts a fresh EnergyPlus run and returns each zone at the start of `slot_idx`, after
    /// simulating the slots before it at 24 °C / 60 % in every zone.
    pub fn reset(&mut self, slot_idx: u64) -> Result<Vec<Observation>, EnergyPlusError> {
        self.stop();
        self.last_setpoints.fill(DEFAULT_SETPOINT);
        let state = ffi::State::new(&self.installation)?;
        let names: Vec<Names> = self
            .zones
            .iter()
            .map(|c| Names {
                zone: c.zone.clone(),
                dehumidifying_schedule: (
                    c.dehumidifying_schedule.clone(),
                    c.dehumidifying_schedule_class.clone(),
                ),
                ideal_loads: c.ideal_loads.clone(),
            })
            .collect();
        for zone in &names {
            for (variable, key) in zone
                .sensors()
                .into_iter()
                .chain(zone.energies())
                .chain(zone.supply_flow())
            {
                state.request_variable(variable, key);
            }
        }
        state.register_callbacks(
            runner::begin_timestep,
            runner::end_system_timestep,
            runner::end_zone_timestep,
        );
        let (command_tx, command_rx) = mpsc::channel();
        let (event_tx, event_rx) = mpsc::channel();
        runner::install(&self.claim, RunContext::new(names, command_rx, event_tx.clone()));
        let args: Vec<std::ffi::OsString> = vec![
            "-w".into(),
            self.config.weather.clone().into(),
            "-d".into(),
            self.out_dir.path().into(),
            self.config.idf.clone().into(),
        ];
        let thread = std::thread::Builder::new()
            .name("energyplus".into())
            .spawn(move || {
                let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
                let status = state.run(&args);
                drop(state);
                let _ = event_tx.send(Event::Finished(status));
            })
            .map_err(|e| EnergyPlusError::Input {
                path: self.config.idf.clone(),
                message: format!("cannot start the EnergyPlus thread: {e}"),
            })?;
        let n_zones = self.zones.len();
        self.run = Some(Run {
            commands: command_tx,
            events: event_rx,
            thread: Some(thread),
            slot_idx: 0,
            last: vec![Readings::default(); n_zones],
            observations: vec![observation(0, &Readings::default(), false); n_zones],
            ended: false,
        });
        let started = match self.next_event() {
            Event::Started(readings) => readings,
            Event::Finished(0) => {
                self.stop();
                return Err(EnergyPlusError::Control {
                    message: "EnergyPlus finished without a weather-file run period: the input file needs a \
                              RunPeriod, and SimulationControl's Run Simulation for Weather File Run Periods \
                              set to Yes"
                        .into(),
                    err_file: self.err_file(),
                });
            }
            other => return Err(self.failure(other)),
        };
        self.floor_area_m2 = started.iter().map(|r| r.floor_area_m2).collect();
        // Before its first step the clock still reads the end of the last warm-up day, which is
        // the run period's first day; run periods start at midnight.
        let first = (started[0].day_of_year.max(1) - 1) as u64 * SLOTS_PER_DAY;
        let run = self.run.as_mut().expect("just started");
        run.slot_idx = first;
        run.last = started;
        if slot_idx < first {
            return Err(EnergyPlusError::StartSlot {
                slot_idx,
                first,
                end: first,
            });
        }
        let hold = vec![Some(DEFAULT_SETPOINT); n_zones];
        while self.run.as_ref().is_some_and(|r| r.slot_idx < slot_idx) {
            self.step(&hold).map_err(|e| match e {
                EnergyPlusError::Ended { slot_idx: end } => {
                    EnergyPlusError::StartSlot { slot_idx, first, end }
                }
                other => other,
            })?;
        }
        self.last_setpoints.fill(DEFAULT_SETPOINT);
        let run = self.run.as_mut().expect("running");
        let day_changed = run.slot_idx != first && run.slot_idx % SLOTS_PER_DAY == 0;
        run.observations = run
            .last
            .iter()
            .map(|r| observation(run.slot_idx, r, day_changed))
            .collect();
        Ok(run.observations.clone())
    }

    /// Zone `i` at the start of the slot about to be simulated; `None` before the first reset.
    pub fn observe(&self, i: usize) -> Option<Observation> {
        self.run.as_ref().map(|r| r.observations[i])
    }

    /// The highest supply air flow of zone `i`'s ideal loads system during the last slot, kg/s:
    /// 0 when nothing ran (the fan of a real system would have stood still); `None` before the
    /// first step and for a zone served by other equipment.
    pub fn supply_air_max_kg_s(&self, i: usize) -> Option<f64> {
        self.run.as_ref().and_then(|r| r.last[i].supply_air_max_kg_s)
    }

    /// The set-points of zone `i`'s last slot with the HVAC on (24 °C / 60 % after a reset), as
    /// applied.
    pub fn last_setpoint(&self, i: usize) -> SetPoint {
        self.last_setpoints[i]
    }

    /// Simulates one slot with each zone's HVAC tracking its command (clamped as the RC plant
    /// clamps it), or off for `None`, and returns each zone's report. All the commands land in
    /// this very slot.
    ///
    /// # Panics
    /// When `commands` does not hold one command per zone.
    pub fn step(&mut self, commands: &[Option<SetPoint>]) -> Result<Vec<SlotReport>, EnergyPlusError> {
        assert_eq!(commands.len(), self.zones.len(), "one command per zone");
        let Some(run) = self.run.as_mut().filter(|r| !r.ended) else {
            return Err(EnergyPlusError::Ended {
                slot_idx: self.run.as_ref().map_or(0, |r| r.slot_idx),
            });
        };
        let applied: Vec<Option<SetPoint>> = commands
            .iter()
            .zip(&self.last_setpoints)
            .map(|(command, &last)| command.map(|sp| sp.sanitized(last)))
            .collect();
        let actuations = applied
            .iter()
            .map(|&sp| actuation(&self.config.plant, sp))
            .collect();
        if run.commands.send(Command::Apply(actuations)).is_err() {
            run.ended = true;
        }
        let readings = match self.next_event() {
            Event::Stepped(readings) if readings.len() == applied.len() => readings,
            other => return Err(self.failure(other)),
        };
        let run = self.run.as_mut().expect("running");
        let reported = slot_at(&readings[0]);
        if reported != run.slot_idx + 1 {
            let expected = run.slot_idx + 1;
            return Err(self.clock_error(expected, reported));
        }
        let starts = std::mem::replace(&mut run.last, readings);
        run.slot_idx += 1;
        let mut reports = Vec::with_capacity(applied.len());
        for (i, (start, sp)) in starts.iter().zip(&applied).enumerate() {
            if let Some(sp) = sp {
                self.last_setpoints[i] = *sp;
            }
            let report = slot_report(&self.config.plant, run.slot_idx, start, &run.last[i], *sp);
            run.observations[i] = report.next;
            reports.push(report);
        }
        Ok(reports)
    }

    fn next_event(&mut self) -> Event {
        let run = self.run.as_mut().expect("a run is in progress");
        runner::recv_soon(&run.events).unwrap_or(Event::Finished(-1))
    }

    /// The error for an unexpected event; the run is over.
    fn failure(&mut self, event: Event) -> EnergyPlusError {
        let slot_idx = self.run.as_ref().map_or(0, |r| r.slot_idx);
        if let Some(run) = self.run.as_mut() {
            run.ended = true;
        }
        self.stop();
        match event {
            Event::Finished(0) => EnergyPlusError::Ended { slot_idx },
            Event::Finished(status) => {
                self.out_dir.keep();
                EnergyPlusError::Run {
                    status,
                    severe: severe_messages(&self.err_file()),
                    err_file: self.err_file(),
                }
            }
            Event::Failed(message) => {
                self.out_dir.keep();
                EnergyPlusError::Control {
                    message,
                    err_file: self.err_file(),
                }
            }
            Event::Started(_) | Event::Stepped(_) => EnergyPlusError::Control {
                message: "EnergyPlus sent readings out of turn".into(),
                err_file: self.err_file(),
            },
        }
    }

    fn clock_error(&mut self, expected: u64, reported: u64) -> EnergyPlusError {
        self.stop();
        self.out_dir.keep();
        EnergyPlusError::Clock {
            expected,
            reported,
            err_file: self.err_file(),
        }
    }

    /// Stops the run in progress: the EnergyPlus thread is told to stop and joined, and its
    /// state deleted, before the global context is cleared.
    fn stop(&mut self) {
        if let Some(mut run) = self.run.take() {
            let _ = run.commands.send(Command::Stop);
            if let Some(thread) = run.thread.take() {
                let _ = thread.join();
            }
            runner::uninstall(&self.claim);
        }
    }
}

impl Drop for EnergyPlusBuilding {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The slot that starts when EnergyPlus's clock reads as in `r` at the end of a step, counted from
/// 1 January 00:00.
fn slot_at(r: &Readings) -> u64 {
    let day = (r.day_of_year.max(1) - 1) as u64;
    day * SLOTS_PER_DAY + slots_in_hours(r.time_h)
}

/// The observation at the start of `slot_idx`, from the readings at the end of the slot before;
/// `next_day` when that slot ended at midnight (EnergyPlus's clock then still shows the day that
/// ended).
fn observation(slot_idx: u64, r: &Readings, next_day: bool) -> Observation {
    let slot_of_day = slot_idx % SLOTS_PER_DAY;
    // EnergyPlus's day of the week is 1 Sunday … 7 Saturday.
    let day_of_week_then = (r.day_of_week - 1 + i32::from(next_day)).rem_euclid(7);
    Observation {
        slot_idx,
        t_in_c: r.t_in_c,
        rh_in_pct: r.rh_in_pct,
        t_out_c: r.t_out_c,
        rh_out_pct: r.rh_out_pct,
        t_mrt_c: r.t_mrt_c,
        occupants: r.occupants.round().max(0.0) as u32,
        hour_of_day: slot_of_day as f64 / 2.0,
        weekday: ((day_of_week_then + 6) % 7) as u32,
    }
}

/// The report of the slot that ended at `next_slot`, from a zone's readings at its start and end.
fn slot_report(
    plant: &Hvac,
    next_slot: u64,
    start: &Readings,
    end: &Readings,
    applied: Option<SetPoint>,
) -> SlotReport {
    let to_kwh = 1.0 / 3.6e6;
    let (sensible_j, latent_j, heating_j) = (end.cooling_sensible_j, end.cooling_latent_j, end.heating_j);
    // The plant sees the mean outdoor temperature of the slot.
    let cop = hvac::cooling_cop(plant, 0.5 * (start.t_out_c + end.t_out_c));
    let chiller_kwh = (sensible_j + latent_j) * to_kwh / cop;
    let coil_w = (sensible_j + latent_j + heating_j) / crate::env::SLOT_SECONDS;
    let fan_kwh = if coil_w > 0.0 {
        hvac::fan_power_kw(plant, coil_w) * crate::env::SLOT_SECONDS / 3600.0
    } else {
        0.0
    };
    let heating_kwh = heating_j * to_kwh;
    let capacity_limited = applied
        .is_some_and(|sp| (end.t_in_c - sp.t_set_c).abs() > 0.5 || end.rh_in_pct > sp.rh_set_pct + 2.0);
    SlotReport {
        next: observation(next_slot, end, next_slot % SLOTS_PER_DAY == 0),
        applied,
        hvac_kwh: chiller_kwh + heating_kwh / plant.heating_efficiency + fan_kwh,
        chiller_kwh,
        fan_kwh,
        cooling_sensible_kwh: sensible_j * to_kwh,
        cooling_latent_kwh: latent_j * to_kwh,
        heating_kwh,
        cop,
        capacity_limited,
        // EnergyPlus closes its own heat balance; the RC model's node balance has no counterpart.
        balance: EnergyBalance::default(),
    }
}

/// The first severe and fatal messages of `eplusout.err`, as ": message; message", or empty.
fn severe_messages(err_file: &Path) -> String {
    let Ok(text) = std::fs::read_to_string(err_file) else {
        return String::new();
    };
    let messages: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("** Severe  **") || l.contains("**  Fatal  **"))
        .map(|l| l.split("**").last().unwrap_or(l).trim())
        .take(3)
        .collect();
    if messages.is_empty() {
        String::new()
    } else {
        format!(": {}", messages.join("; "))
    }
}
