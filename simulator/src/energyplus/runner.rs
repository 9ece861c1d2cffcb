//! One EnergyPlus run on its own thread, in lockstep with the engine through two channels.
//!
//! The API's callbacks take no user-data pointer, so what they need lives in one global
//! [`RunContext`] behind a lock, and a process runs one simulation at a time ([`claim`]). The
//! context holds every controlled zone; each message carries one entry per zone, in the order of
//! [`RunContext::new`]'s names. Each zone time step of the weather-file run period (`kindOfSim`
//! 3, after warm-up):
//!
//! 1. *Begin* (`BeginZoneTimestepBeforeSetCurrentWeather`, before schedules and weather are
//!    updated): on the first step, fetch every zone's handles (`apiDataFullyReady`) and send the
//!    initial readings; then block until the engine sends the set-points of every zone for this
//!    step and set the actuators. Set here, both the thermostat override and the humidistat's schedule value take
//!    effect in this very step (a schedule actuator set after `SetCurrentWeather` would land a
//!    step late).
//! 2. *End of each system time step*: add each zone's ideal loads energies of the system step
//!    (the zone step may be split into several) and keep its highest supply air flow.
//! 3. *End of the zone time step* (after zone reporting): send each zone's readings at the end of
//!    the step with its energies and EnergyPlus's own clock, which the engine checks against its slot
//!    count.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvError, Sender, TryRecvError};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use super::ffi::StateRef;

/// The weather-file run period's `kindOfSim`.
const KIND_RUN_PERIOD: i32 = 3;

/// What the engine tells the EnergyPlus thread at the start of a step.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Set these values, one per zone, and simulate the step.
    Apply(Vec<Actuation>),
    /// Stop the simulation.
    Stop,
}

/// The actuator values for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// Thermostat heating set-point, °C.
    pub heating_c: f64,
    /// Thermostat cooling set-point, °C.
    pub cooling_c: f64,
    /// Humidistat dehumidifying set-point, %.
    pub dehumidifying_rh_pct: f64,
}

/// What the EnergyPlus thread tells the engine.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The run period has begun: each zone as warm-up left it; waiting for the first set-points.
    Started(Vec<Readings>),
    /// A step is done: each zone's readings at its end.
    Stepped(Vec<Readings>),
    /// The run cannot go on (a missing handle, a second run period); the message says why.
    Failed(String),
    /// `energyplus()` returned with this status.
    Finished(i32),
}

/// One zone's sensor values and energies read from EnergyPlus, with the outdoor conditions and
/// the clock.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Readings {
    /// Zone air temperature, °C.
    pub t_in_c: f64,
    /// Zone air relative humidity, %.
    pub rh_in_pct: f64,
    /// Zone mean radiant temperature, °C.
    pub t_mrt_c: f64,
    /// Outdoor dry bulb, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// People in the zone during the step.
    pub occupants: f64,
    /// Sensible heat removed by the cooling coil during the step, J.
    pub cooling_sensible_j: f64,
    /// Latent heat removed by the cooling coil during the step, J.
    pub cooling_latent_j: f64,
    /// Heat added during the step, J.
    pub heating_j: f64,
    /// The highest supply air flow of the ideal loads system over the step's system time steps,
    /// kg/s; `None` for a zone served by other equipment.
    pub supply_air_max_kg_s: Option<f64>,
    /// Day of the year at the end of the step, 1 for 1 January.
    pub day_of_year: i32,
    /// Day of the week at the end of the step, 1 Sunday … 7 Saturday.
    pub day_of_week: i32,
    /// Hours since midnight at the end of the step (24 at the end of the day's last step).
    pub time_h: f64,
    /// Zone time steps per hour.
    pub time_steps_per_hour: i32,
    /// The zone's floor area, m² (0 when EnergyPlus does not say).
    pub floor_area_m2: f64,
}

/// The output variables and actuators of a controlled zone, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Names {
    /// The zone.
    pub zone: String,
    /// The humidistat's dehumidifying set-point schedule and its class.
    pub dehumidifying_schedule: (String, String),
    /// The ideal loads air system, whose coil energies are read; `None` reads the zone's air
    /// system sensible energies instead (no latent load).
    pub ideal_loads: Option<String>,
}

impl Names {
    /// `(variable, key)` of each sensor, in the order of [`Handles::sensors`].
    pub fn sensors(&self) -> [(&'static str, &str); 6] {
        let zone = self.zone.as_str();
        [
            ("Zone Air Temperature", zone),
            ("Zone Air Relative Humidity", zone),
            ("Zone Mean Radiant Temperature", zone),
            ("Site Outdoor Air Drybulb Temperature", "Environment"),
            ("Site Outdoor Air Relative Humidity", "Environment"),
            ("Zone People Occupant Count", zone),
        ]
    }

    /// `(variable, key)` of the ideal loads system's supply air flow, when there is one.
    pub fn supply_flow(&self) -> Option<(&'static str, &str)> {
        self.ideal_loads
            .as_deref()
            .map(|ideal| ("Zone Ideal Loads Supply Air Mass Flow Rate", ideal))
    }

    /// `(variable, key)` of sensible cooling, latent cooling and heating energy per system step.
    pub fn energies(&self) -> [(&'static str, &str); 3] {
        match &self.ideal_loads {
            Some(ideal) => [
                (
                    "Zone Ideal Loads Supply Air Sensible Cooling Energy",
                    ideal.as_str(),
                ),
                (
                    "Zone Ideal Loads Supply Air Latent Cooling Energy",
                    ideal.as_str(),
                ),
                (
                    "Zone Ideal Loads Supply Air Sensible Heating Energy",
                    ideal.as_str(),
                ),
            ],
            None => [
                ("Zone Air System Sensible Cooling Energy", self.zone.as_str()),
                ("Zone Air System Latent Cooling Energy", self.zone.as_str()),
                ("Zone Air System Sensible Heating Energy", self.zone.as_str()),
            ],
        }
    }
}

/// Handles, valid once `apiDataFullyReady`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Handles {
    sensors: [i32; 6],
    /// Energy handles; latent is `None` for the zone air system fallback, which has none.
    energies: [Option<i32>; 3],
    supply_flow: Option<i32>,
    heating: i32,
    cooling: i32,
    dehumidifying: i32,
    floor_area_m2: f64,
}

impl Handles {
    fn get(state: StateRef, names: &Names) -> Result<Self, String> {
        let mut sensors = [0; 6];
        for (slot, (variable, key)) in sensors.iter_mut().zip(names.sensors()) {
            *slot = state
                .variable_handle(variable, key)
                .ok_or_else(|| format!("EnergyPlus has no output variable {variable:?} for {key:?}"))?;
        }
        let mut energies = [None; 3];
        for (i, (slot, (variable, key))) in energies.iter_mut().zip(names.energies()).enumerate() {
            *slot = state.variable_handle(variable, key);
            if slot.is_none() && !(names.ideal_loads.is_none() && i == 1) {
                return Err(format!(
                    "EnergyPlus has no output variable {variable:?} for {key:?}"
                ));
            }
        }
        let supply_flow = match names.supply_flow() {
            Some((variable, key)) => Some(
                state
                    .variable_handle(variable, key)
                    .ok_or_else(|| format!("EnergyPlus has no output variable {variable:?} for {key:?}"))?,
            ),
            None => None,
        };
        let zone = names.zone.as_str();
        let thermostat = |control: &str| {
            state
                .actuator_handle("Zone Temperature Control", control, zone)
                .ok_or_else(|| {
                    format!(
                        "zone {zone:?} has no actuator Zone Temperature Control / {control}: \
                         its ZoneControl:Thermostat needs a ThermostatSetpoint:DualSetpoint"
                    )
                })
        };
        let (schedule, class) = &names.dehumidifying_schedule;
        let dehumidifying = state
            .actuator_handle(class, "Schedule Value", schedule)
            .ok_or_else(|| {
                format!("the humidistat's schedule {class} {schedule:?} has no Schedule Value actuator")
            })?;
        Ok(Self {
            sensors,
            energies,
            supply_flow,
            heating: thermostat("Heating Setpoint")?,
            cooling: thermostat("Cooling Setpoint")?,
            dehumidifying,
            floor_area_m2: state.internal_variable("Zone Floor Area", zone).unwrap_or(0.0),
        })
    }
}

/// Everything the callbacks of the running simulation use.
pub struct RunContext {
    zones: Vec<Names>,
    commands: Receiver<Command>,
    events: Sender<Event>,
    /// Each zone's handles, once fetched.
    handles: Option<Vec<Handles>>,
    environment: i32,
    /// Each zone's energies of the step so far, J.
    energies_j: Vec<[f64; 3]>,
    /// Each zone's highest supply air flow of the step so far, kg/s.
    supply_max_kg_s: Vec<f64>,
    /// Set once the engine asked to stop or the run failed: the callbacks then do nothing.
    stopping: bool,
}

impl RunContext {
    /// The context of a run that controls and reads the zones of `zones`, takes commands and
    /// sends events.
    pub fn new(zones: Vec<Names>, commands: Receiver<Command>, events: Sender<Event>) -> Self {
        let n = zones.len();
        Self {
            zones,
            commands,
            events,
            handles: None,
            environment: 0,
            energies_j: vec![[0.0; 3]; n],
            supply_max_kg_s: vec![0.0; n],
            stopping: false,
        }
    }
}

/// How long a side of the lockstep polls for the other's message before it sleeps.
const POLL_BEFORE_SLEEP: Duration = Duration::from_micros(200);

/// Receives the next message, polling for [`POLL_BEFORE_SLEEP`] (yielding the core between polls)
/// before blocking. The two sides answer each other within tens of microseconds a slot, and a
/// blocking receive pays a sleep and a wake-up on each of the two hand-offs of every slot, which
/// costs more than EnergyPlus's own step.
pub fn recv_soon<T>(rx: &Receiver<T>) -> Result<T, RecvError> {
    let started = Instant::now();
    let mut polls = 0u32;
    loop {
        match rx.try_recv() {
            Ok(message) => return Ok(message),
            Err(TryRecvError::Disconnected) => return Err(RecvError),
            Err(TryRecvError::Empty) => {}
        }
        polls += 1;
        if polls < 64 {
            std::hint::spin_loop();
        } else if started.elapsed() < POLL_BEFORE_SLEEP {
            std::thread::yield_now();
        } else {
            return rx.recv();
        }
    }
}

static CONTEXT: Mutex<Option<RunContext>> = Mutex::new(None);
static CLAIMED: AtomicBool = AtomicBool::new(false);

/// The right to run EnergyPlus in this process, held by one engine at a time.
#[derive(Debug)]
pub struct Claim(());

/// Takes the process's one EnergyPlus slot, or `None` when another engine holds it.
pub fn claim() -> Option<Claim> {
    CLAIMED
        .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
        .is_ok()
        .then_some(Claim(()))
}

impl Drop for Claim {
    fn drop(&mut self) {
        *context() = None;
        CLAIMED.store(false, Ordering::Release);
    }
}

fn context() -> MutexGuard<'static, Option<RunContext>> {
    CONTEXT.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Installs the context of the next run (the claim proves no other run is going on).
pub fn install(_claim: &Claim, run: RunContext) {
    *context() = Some(run);
}

/// Removes the context of a finished run.
pub fn uninstall(_claim: &Claim) {
    *context() = None;
}

/// Runs `f` on the context when the state is in the run period, past warm-up, and the run is
/// not stopping. A panic must not cross the C boundary: it is caught and stops the run.
fn in_run_period(raw: *mut std::ffi::c_void, f: impl FnOnce(StateRef, &mut RunContext)) {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let Some(state) = StateRef::from_callback(raw) else {
            return;
        };
        let mut guard = context();
        let Some(run) = guard.as_mut() else {
            return;
        };
        if run.stopping || !state.data_ready() || state.warming_up() || state.kind_of_sim() != KIND_RUN_PERIOD
        {
            return;
        }
        if run.handles.is_some() && state.environment_num() != run.environment {
            fail(
                state,
                run,
                "the input file has a second run period; the engine simulates only the first".into(),
            );
            return;
        }
        f(state, run);
    }));
    if outcome.is_err() {
        if let Some(state) = StateRef::from_callback(raw) {
            state.stop_simulation();
        }
        if let Some(run) = context().as_mut() {
            run.stopping = true;
            let _ = run.events.send(Event::Failed("a callback panicked".into()));
        }
    }
}

fn fail(state: StateRef, run: &mut RunContext, message: String) {
    run.stopping = true;
    state.stop_simulation();
    let _ = run.events.send(Event::Failed(message));
}

fn read(state: StateRef, handles: &Handles, energies_j: [f64; 3], supply_max_kg_s: f64) -> Readings {
    let s = handles.sensors.map(|h| state.variable(h));
    Readings {
        t_in_c: s[0],
        rh_in_pct: s[1],
        t_mrt_c: s[2],
        t_out_c: s[3],
        rh_out_pct: s[4],
        occupants: s[5],
        cooling_sensible_j: energies_j[0],
        cooling_latent_j: energies_j[1],
        heating_j: energies_j[2],
        supply_air_max_kg_s: handles.supply_flow.map(|_| supply_max_kg_s),
        day_of_year: state.day_of_year(),
        day_of_week: state.day_of_week(),
        time_h: end_of_step_h(state),
        time_steps_per_hour: state.time_steps_per_hour(),
        floor_area_m2: handles.floor_area_m2,
    }
}

/// Hours since midnight at the end of the current zone time step, from the zone-step counters.
fn end_of_step_h(state: StateRef) -> f64 {
    let per_hour = f64::from(state.time_steps_per_hour().max(1));
    f64::from(state.hour()) + f64::from(state.zone_time_step_num()) / per_hour
}

/// Calling point 1: send the initial readings on the first step, then wait for the set-points.
pub extern "C" fn begin_timestep(raw: *mut std::ffi::c_void) {
    in_run_period(raw, |state, run| {
        if run.handles.is_none() {
            match run.zones.iter().map(|names| Handles::get(state, names)).collect() {
                Ok(handles) => {
                    let handles: Vec<Handles> = handles;
                    let readings = handles.iter().map(|h| read(state, h, [0.0; 3], 0.0)).collect();
                    run.handles = Some(handles);
                    run.environment = state.environment_num();
                    let _ = run.events.send(Event::Started(readings));
                }
                Err(message) => return fail(state, run, message),
            }
        }
        let Some(handles) = run.handles.as_ref() else {
            return;
        };
        match recv_soon(&run.commands) {
            Ok(Command::Apply(actuations)) if actuations.len() == handles.len() => {
                for (h, a) in handles.iter().zip(&actuations) {
                    state.set_actuator(h.heating, a.heating_c);
                    state.set_actuator(h.cooling, a.cooling_c);
                    state.set_actuator(h.dehumidifying, a.dehumidifying_rh_pct);
                }
                run.energies_j.fill([0.0; 3]);
                run.supply_max_kg_s.fill(0.0);
            }
            Ok(Command::Apply(actuations)) => {
                let message = format!(
                    "the engine sent set-points for {} zones to a run of {}",
                    actuations.len(),
                    handles.len()
                );
                fail(state, run, message);
            }
            Ok(Command::Stop) | Err(_) => {
                run.stopping = true;
                state.stop_simulation();
            }
        }
    });
}

/// Calling point 2: add the system step's energies of each zone.
pub extern "C" fn end_system_timestep(raw: *mut std::ffi::c_void) {
    in_run_period(raw, |state, run| {
        let Some(handles) = run.handles.as_ref() else {
            return;
        };
        for ((h, sums), supply_max) in handles
            .iter()
            .zip(run.energies_j.iter_mut())
            .zip(run.supply_max_kg_s.iter_mut())
        {
            for (sum, handle) in sums.iter_mut().zip(h.energies) {
                if let Some(handle) = handle {
                    *sum += state.variable(handle);
                }
            }
            if let Some(flow) = h.supply_flow {
                *supply_max = supply_max.max(state.variable(flow));
            }
        }
    });
}

/// Calling point 3: send each zone's readings at the end of the step.
pub extern "C" fn end_zone_timestep(raw: *mut std::ffi::c_void) {
    in_run_period(raw, |state, run| {
        let Some(handles) = run.handles.as_ref() else {
            return;
        };
        let readings = handles
            .iter()
            .zip(&run.energies_j)
            .zip(&run.supply_max_kg_s)
            .map(|((h, &energies_j), &supply_max)| read(state, h, energies_j, supply_max))
            .collect();
        let _ = run.events.send(Event::Stepped(readings));
    });
}
