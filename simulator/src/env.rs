//! The simulation environment: one thermal zone driven by the weather, its occupants and the HVAC
//! set-points, advanced one 30-minute slot at a time.
//!
//! The physics does no I/O: everything the zone depends on (weather, solar gains, schedules) is
//! computed once per slot of the year when the environment is built and shared between clones,
//! so a clone costs a few hundred bytes and a step a few hundred nanoseconds.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Binomial, Distribution};
use serde::{Deserialize, Serialize};

use crate::building::{BuildingConfig, BuildingError};
use crate::hvac::{self, CONDENSATION_HEAT_J_KG};
use crate::psychro;
use crate::solar;
use crate::thermal::{Discrete, EnergyBalance, Network, AIR_CP_J_KG_K, AIR_DENSITY_KG_M3};
use crate::weather::{Weather, HOURS_PER_YEAR};

/// Length of a control slot, s.
pub const SLOT_SECONDS: f64 = 1800.0;
/// Slots per hour.
pub const SLOTS_PER_HOUR: u64 = 2;
/// Slots per day.
pub const SLOTS_PER_DAY: u64 = 24 * SLOTS_PER_HOUR;
/// Slots in the (non-leap) weather year; slot indices wrap around it.
pub const SLOTS_PER_YEAR: u64 = SLOTS_PER_HOUR * HOURS_PER_YEAR as u64;

/// The whole slots nearest to `hours` of simulated time.
pub fn slots_in_hours(hours: f64) -> u64 {
    (hours * SLOTS_PER_HOUR as f64).round() as u64
}

/// The set-points the HVAC tracks during a slot. The temperature is the cooling set-point of the
/// dual set-point thermostat; the heating set-point, where the building has heating, follows
/// from it and the building file ([`crate::building::Hvac::heating_setpoint_c`]). The HVAC off
/// is no set-point at all ([`Environment::step_hvac_off`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SetPoint {
    /// Air temperature (cooling) set-point, °C.
    pub t_set_c: f64,
    /// Relative-humidity set-point, %.
    pub rh_set_pct: f64,
}

impl SetPoint {
    /// The widest set-points the plant accepts; anything outside is clamped to them.
    pub const T_RANGE_C: (f64, f64) = (10.0, 35.0);
    /// See [`SetPoint::T_RANGE_C`].
    pub const RH_RANGE_PCT: (f64, f64) = (20.0, 95.0);
    /// The paper's fixed rule, 24 °C / 60 %: the lab's normal operation, held before an
    /// EnergyPlus episode and in the calibration's normal-operation run.
    pub const FIXED_RULE: SetPoint = SetPoint {
        t_set_c: 24.0,
        rh_set_pct: 60.0,
    };

    /// Clamps to the plant's range; a non-finite component keeps `previous`'s.
    pub fn sanitized(self, previous: SetPoint) -> SetPoint {
        let pick =
            |v: f64, prev: f64, (lo, hi): (f64, f64)| if v.is_finite() { v.clamp(lo, hi) } else { prev };
        SetPoint {
            t_set_c: pick(self.t_set_c, previous.t_set_c, Self::T_RANGE_C),
            rh_set_pct: pick(self.rh_set_pct, previous.rh_set_pct, Self::RH_RANGE_PCT),
        }
    }
}

/// What the zone's sensors show at the start of a slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Slots since 1 January 00:00 of the first simulated year.
    pub slot_idx: u64,
    /// Indoor air temperature, °C.
    pub t_in_c: f64,
    /// Indoor relative humidity, %.
    pub rh_in_pct: f64,
    /// Outdoor dry-bulb temperature, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// Mean radiant temperature, °C.
    pub t_mrt_c: f64,
    /// People present during this slot.
    pub occupants: u32,
    /// Local time of the slot's start, hours 0..24.
    pub hour_of_day: f64,
    /// Day of the week, 0 Monday … 6 Sunday.
    pub weekday: u32,
}

/// What happened during one slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlotReport {
    /// The sensors at the start of the next slot.
    pub next: Observation,
    /// The set-points applied (after clamping to the plant's range); `None` with the HVAC off.
    pub applied: Option<SetPoint>,
    /// Electricity of the HVAC: chiller, heater and fan, kWh.
    pub hvac_kwh: f64,
    /// Electricity of the chiller plant, kWh.
    pub chiller_kwh: f64,
    /// Electricity of the supply fan, kWh.
    pub fan_kwh: f64,
    /// Sensible heat removed by the cooling coil, kWh thermal.
    pub cooling_sensible_kwh: f64,
    /// Latent heat removed by the cooling coil (condensed moisture), kWh thermal.
    pub cooling_latent_kwh: f64,
    /// Heat added by the heater, kWh thermal.
    pub heating_kwh: f64,
    /// The plant's COP during the slot.
    pub cop: f64,
    /// Whether the plant ran at its capacity and could not reach a set-point.
    pub capacity_limited: bool,
    /// Heat balance of the two capacitive nodes over the slot.
    pub balance: EnergyBalance,
}

impl SlotReport {
    /// Total cooling load of the coil, kWh thermal.
    pub fn cooling_load_kwh(&self) -> f64 {
        self.cooling_sensible_kwh + self.cooling_latent_kwh
    }
}

/// The zone's dynamic state: everything a checkpoint needs to resume a run exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZoneState {
    /// The slot about to be simulated.
    pub slot_idx: u64,
    /// Air node temperature, °C.
    pub theta_air_c: f64,
    /// Mass node temperature, °C.
    pub theta_mass_c: f64,
    /// Humidity ratio of the room air, kg/kg.
    pub humidity_ratio: f64,
    /// People present during the slot about to be simulated.
    pub occupants: u32,
    /// The set-points of the previous slot.
    pub last_setpoint: SetPoint,
    /// Seed of the occupancy random stream, set at the last reset.
    pub rng_stream: u64,
    /// Position in the occupancy random stream.
    pub rng_word_pos: u128,
}

/// Everything that drives the zone during one slot of the year, precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SlotDrivers {
    t_out_c: f64,
    rh_out_pct: f64,
    w_out: f64,
    /// Solar heat through the windows, W.
    solar_windows_w: f64,
    /// Solar heat absorbed by the opaque envelope and conducted in (sol-air), less the long-wave
    /// loss of the whole envelope to the sky, W.
    solar_opaque_w: f64,
    /// Scheduled fraction of the occupants present.
    occupancy_fraction: f64,
    hour_of_day: f64,
    weekday: u32,
}

/// The immutable part of an environment, shared between clones.
#[derive(Debug)]
struct Model {
    building: BuildingConfig,
    network: Network,
    substep: Discrete,
    drivers: Vec<SlotDrivers>,
    pressure_pa: f64,
    /// Infiltration mass flow of dry air, kg/s.
    infiltration_kg_s: f64,
    /// exp(−Δ·ṁ/m): decay of an indoor humidity disturbance over one sub-step.
    moisture_decay: f64,
    /// Humidity ratio the coil cannot dry below, kg/kg.
    coil_min_w: f64,
    /// A wet coil's supply air: its temperature, °C, and humidity ratio (saturated), kg/kg.
    coil_supply: Option<(f64, f64)>,
}

/// Why an environment could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The building description is invalid.
    #[error(transparent)]
    Building(#[from] BuildingError),
}

/// A simulated zone. Deterministic for a given seed, `Send`, and cheap to clone.
#[derive(Debug, Clone)]
pub struct Environment {
    model: Arc<Model>,
    state: ZoneState,
    rng: ChaCha8Rng,
    seed: u64,
}

/// The default initial state: a conditioned room at the start of a day.
const INITIAL_T_C: f64 = 26.0;
const INITIAL_RH: f64 = 0.60;

impl Environment {
    /// Builds the environment of `building` under `weather`; `seed` drives occupancy.
    pub fn new(building: &BuildingConfig, weather: Weather, seed: u64) -> Result<Self, SimError> {
        building.validate()?;
        let model = Arc::new(Model::new(building.clone(), &weather));
        let mut env = Self {
            state: ZoneState {
                slot_idx: 0,
                theta_air_c: INITIAL_T_C,
                theta_mass_c: INITIAL_T_C,
                humidity_ratio: 0.0,
                occupants: 0,
                last_setpoint: SetPoint {
                    t_set_c: 24.0,
                    rh_set_pct: 60.0,
                },
                rng_stream: seed,
                rng_word_pos: 0,
            },
            rng: ChaCha8Rng::seed_from_u64(seed),
            model,
            seed,
        };
        env.reset(0);
        Ok(env)
    }

    /// Another zone of the same building and weather with its own occupancy seed, sharing this
    /// one's precomputed drivers; it starts at slot 0.
    pub fn with_seed(&self, seed: u64) -> Self {
        let mut env = Self {
            model: Arc::clone(&self.model),
            state: self.state,
            rng: ChaCha8Rng::seed_from_u64(seed),
            seed,
        };
        env.reset(0);
        env
    }

    /// A copy of this zone whose occupants to come are drawn from the random stream `stream`
    /// instead of this one's: the same state, the same occupants present now, another equally
    /// likely future. A planner that knows the occupancy schedule but not who will come scores
    /// its plans on such futures.
    pub fn with_occupancy_stream(&self, stream: u64) -> Self {
        let mut env = self.clone();
        env.rng = ChaCha8Rng::seed_from_u64(stream);
        env.state.rng_stream = stream;
        env.state.rng_word_pos = 0;
        env
    }

    /// The building being simulated.
    pub fn building(&self) -> &BuildingConfig {
        &self.model.building
    }

    /// Atmospheric pressure at the site's elevation, Pa.
    pub fn pressure_pa(&self) -> f64 {
        self.model.pressure_pa
    }

    /// Conditioned floor area, m².
    pub fn floor_area_m2(&self) -> f64 {
        self.model.building.geometry.floor_area_m2
    }

    /// The RC network derived from the building.
    pub fn network(&self) -> &Network {
        &self.model.network
    }

    /// Restarts at `slot_idx` from the default initial state (26 °C air and mass, 60 % RH); the
    /// occupancy stream restarts from the seed, so a reset to the same slot replays exactly.
    pub fn reset(&mut self, slot_idx: u64) -> Observation {
        let rng_stream = self.seed ^ slot_idx.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.rng = ChaCha8Rng::seed_from_u64(rng_stream);
        let w = psychro::humidity_ratio(INITIAL_T_C, INITIAL_RH, self.model.pressure_pa);
        self.state = ZoneState {
            slot_idx,
            theta_air_c: INITIAL_T_C,
            theta_mass_c: INITIAL_T_C,
            humidity_ratio: w,
            occupants: 0,
            last_setpoint: SetPoint {
                t_set_c: 24.0,
                rh_set_pct: 60.0,
            },
            rng_stream,
            rng_word_pos: 0,
        };
        self.state.occupants = self.draw_occupants(slot_idx);
        self.observe()
    }

    /// The dynamic state, for checkpoints.
    pub fn state(&self) -> ZoneState {
        let mut state = self.state;
        state.rng_word_pos = self.rng.get_word_pos();
        state
    }

    /// Restores a state taken with [`Environment::state`] from an environment with the same
    /// building and weather.
    pub fn restore(&mut self, state: ZoneState) -> Observation {
        self.rng = ChaCha8Rng::seed_from_u64(state.rng_stream);
        self.rng.set_word_pos(state.rng_word_pos);
        self.state = state;
        self.observe()
    }

    /// Outdoor conditions during any slot (perfect forecasts, for the oracle and the features).
    pub fn outdoor(&self, slot_idx: u64) -> (f64, f64) {
        let d = self.drivers(slot_idx);
        (d.t_out_c, d.rh_out_pct)
    }

    /// The scheduled fraction of the occupants present during any slot (the building's weekday
    /// or weekend profile; the occupants actually present are drawn around it).
    pub fn scheduled_occupancy(&self, slot_idx: u64) -> f64 {
        self.drivers(slot_idx).occupancy_fraction
    }

    /// The current sensor readings.
    pub fn observe(&self) -> Observation {
        self.observe_with(psychro::saturation_pressure_pa(self.state.theta_air_c))
    }

    /// The sensor readings, given the saturation pressure at the air temperature.
    fn observe_with(&self, air_saturation_pressure_pa: f64) -> Observation {
        let d = self.drivers(self.state.slot_idx);
        let s = &self.state;
        let (_, phi_st, _) = self.heat_inputs(d, s.occupants);
        let theta_s =
            self.model
                .network
                .surface_temperature(s.theta_air_c, s.theta_mass_c, d.t_out_c, phi_st);
        Observation {
            slot_idx: s.slot_idx,
            t_in_c: s.theta_air_c,
            rh_in_pct: 100.0
                * psychro::vapour_pressure_from_humidity_ratio(s.humidity_ratio, self.model.pressure_pa)
                / air_saturation_pressure_pa,
            t_out_c: d.t_out_c,
            rh_out_pct: d.rh_out_pct,
            // ISO 13790 §C.3: θ_op = 0.3θ_a + 0.7θ_s, and θ_op = (θ_a + θ_mrt)/2.
            t_mrt_c: 1.4 * theta_s - 0.4 * s.theta_air_c,
            occupants: s.occupants,
            hour_of_day: d.hour_of_day,
            weekday: d.weekday,
        }
    }

    /// Simulates one slot with the HVAC tracking `setpoint`.
    pub fn step(&mut self, setpoint: SetPoint) -> SlotReport {
        let applied = setpoint.sanitized(self.state.last_setpoint);
        self.advance(Some(applied))
    }

    /// Simulates one slot with the HVAC switched off: no fan, no coil, no heater and no
    /// dehumidification, so the zone floats and uses no electricity.
    pub fn step_hvac_off(&mut self) -> SlotReport {
        self.advance(None)
    }

    /// Simulates one slot with the HVAC tracking `setpoint`, or off when `None`.
    pub fn step_command(&mut self, setpoint: Option<SetPoint>) -> SlotReport {
        match setpoint {
            Some(sp) => self.step(sp),
            None => self.step_hvac_off(),
        }
    }

    fn drivers(&self, slot_idx: u64) -> &SlotDrivers {
        &self.model.drivers[(slot_idx % SLOTS_PER_YEAR) as usize]
    }

    fn draw_occupants(&mut self, slot_idx: u64) -> u32 {
        let occ = &self.model.building.occupancy;
        let fraction = self.model.drivers[(slot_idx % SLOTS_PER_YEAR) as usize].occupancy_fraction;
        if !occ.stochastic {
            return (fraction * occ.occupants as f64).round() as u32;
        }
        if fraction <= 0.0 {
            return 0;
        }
        if fraction >= 1.0 {
            return occ.occupants;
        }
        // Each occupant is present independently with the scheduled probability.
        Binomial::new(u64::from(occ.occupants), fraction).map_or(0, |b| b.sample(&mut self.rng) as u32)
    }

    /// Heat inputs to the air, surface and mass nodes without the HVAC (ISO 13790 eqs. C.1–C.3), W.
    fn heat_inputs(&self, d: &SlotDrivers, occupants: u32) -> (f64, f64, f64) {
        let b = &self.model.building;
        let full = b.occupancy.occupants.max(1) as f64;
        let present = occupants as f64 / full;
        let people_w = occupants as f64 * b.occupancy.sensible_w_per_person;
        let active = b.equipment.computers as f64 * present;
        let idle = b.equipment.computers as f64 - active;
        let equipment_w = active * b.equipment.active_w_per_computer + idle * b.equipment.idle_w_per_computer;
        let light_fraction =
            b.lighting.unoccupied_fraction + (1.0 - b.lighting.unoccupied_fraction) * present;
        let lighting_w = b.lighting.w_m2 * b.geometry.floor_area_m2 * light_fraction;
        let internal_w = people_w + equipment_w + lighting_w;
        let radiant_w = 0.5 * internal_w + d.solar_windows_w + d.solar_opaque_w;
        let net = &self.model.network;
        (
            0.5 * internal_w,
            net.surface_share * radiant_w,
            net.mass_share * radiant_w,
        )
    }

    fn moisture_gain_kg_s(&self, occupants: u32) -> f64 {
        occupants as f64 * self.model.building.occupancy.latent_w_per_person / CONDENSATION_HEAT_J_KG
    }

    fn advance(&mut self, setpoint: Option<SetPoint>) -> SlotReport {
        let model = Arc::clone(&self.model);
        let m = &*model;
        let hvac_cfg = &m.building.hvac;
        let net = &m.network;
        let disc = &m.substep;
        let dt = disc.dt_s;
        let d = *self.drivers(self.state.slot_idx);
        let (phi_ia, phi_st, phi_m) = self.heat_inputs(&d, self.state.occupants);
        let moisture_in = self.moisture_gain_kg_s(self.state.occupants);
        let cooling_cap_w = hvac_cfg.cooling_capacity_kw * 1000.0;
        let heating_cap_w = hvac_cfg.heating_capacity_kw * 1000.0;
        let heating_set_c = setpoint.and_then(|sp| hvac_cfg.heating_setpoint_c(sp.t_set_c));

        let mut x = [self.state.theta_air_c, self.state.theta_mass_c];
        let mut w = self.state.humidity_ratio;
        let (mut sensible_cool_j, mut latent_j, mut heat_j, mut fan_j) = (0.0, 0.0, 0.0, 0.0);
        let mut limited = false;
        let mut balance = EnergyBalance::default();
        let (mut target_t, mut target_w_at_t, mut target_psat) = (f64::NAN, f64::NAN, f64::NAN);

        for _ in 0..hvac_cfg.substeps_per_slot {
            // Sensible: the dual set-point thermostat's constant power over the sub-step. Off
            // (`None`), nothing runs: no coil, no heater, no fan, no dehumidification.
            let u_free = [d.t_out_c, phi_ia, phi_st, phi_m];
            let (mut q_hvac, mut g_dry) = (0.0, 0.0);
            let (mut below_saturation_t, mut below_saturation_w) = (f64::NAN, f64::NEG_INFINITY);
            if let Some(sp) = setpoint {
                let (free_end, gain) = disc.air_response(x, u_free);
                let (q, capped) = hvac::thermostat_power_w(
                    free_end,
                    gain,
                    sp.t_set_c,
                    heating_set_c,
                    cooling_cap_w,
                    heating_cap_w,
                );
                q_hvac = q;
                limited |= capped;
                let t_end = free_end + gain * q_hvac;
                // Latent: the moisture removal that brings the humidity ratio to the set-point's at
                // the end of the sub-step (exact solution of the linear moisture balance), no drier
                // than the coil's apparatus dew point allows, within what capacity is left.
                // The air usually ends every sub-step at the set-point: compute its moisture target
                // once for that temperature.
                if t_end != target_t {
                    target_t = t_end;
                    target_psat = psychro::saturation_pressure_pa(t_end);
                    target_w_at_t = psychro::humidity_ratio_from_vapour_pressure(
                        sp.rh_set_pct / 100.0 * target_psat,
                        m.pressure_pa,
                    );
                }
                below_saturation_t = t_end;
                below_saturation_w = target_w_at_t;
                let target_w = target_w_at_t.max(m.coil_min_w);
                let free_w = self.moisture_after(w, d.w_out, moisture_in, 0.0);
                let wanted_dry = (free_w - target_w) * m.infiltration_kg_s / (1.0 - m.moisture_decay);
                let wanted_dry = if hvac_cfg.humidifier {
                    wanted_dry
                } else {
                    wanted_dry.max(0.0)
                };
                // A wet coil dries the air it cools: the supply flow that carries the sensible
                // load leaves it saturated at the supply temperature, never drier than that.
                let wanted_dry = match m.coil_supply {
                    Some((t_supply, w_supply)) if q_hvac < 0.0 => {
                        let flow_kg_s = -q_hvac / (AIR_CP_J_KG_K * (x[0] - t_supply).max(1.0));
                        let to_supply = (free_w - w_supply) * m.infiltration_kg_s / (1.0 - m.moisture_decay);
                        wanted_dry.max((flow_kg_s * (w - w_supply)).min(to_supply))
                    }
                    _ => wanted_dry,
                };
                let latent_room_w = (cooling_cap_w + q_hvac.min(0.0)).max(0.0);
                let max_dry = latent_room_w / CONDENSATION_HEAT_J_KG;
                g_dry = wanted_dry.min(max_dry);
                limited |= wanted_dry > max_dry + 1e-12;
            }
            let u = [d.t_out_c, phi_ia + q_hvac, phi_st, phi_m];
            let x_next = disc.step(x, u);
            let mut w_next = self.moisture_after(w, d.w_out, moisture_in, g_dry);
            // Air cannot hold more than saturation: the excess condenses on the coil. A zone held
            // at its humidity set-point (at most 95 %) is below saturation, which spares the check.
            let mut condensed_kg = 0.0;
            let surely_unsaturated =
                w_next <= below_saturation_w && (x_next[0] - below_saturation_t).abs() < 1e-9;
            let w_sat = if surely_unsaturated {
                f64::INFINITY
            } else {
                psychro::saturation_humidity_ratio(x_next[0], m.pressure_pa)
            };
            if w_next > w_sat {
                // On the coil while it runs (a load on the chiller); with the HVAC off, on the
                // room's surfaces, which costs no electricity.
                if setpoint.is_some() {
                    condensed_kg = (w_next - w_sat) * m.moisture_mass_kg();
                }
                w_next = w_sat;
            }

            let mean = disc.mean_state(x, x_next, u);
            let theta_s = net.surface_temperature(mean[0], mean[1], d.t_out_c, phi_st);
            balance.air_stored_kj += net.c_air * (x_next[0] - x[0]) / 1000.0;
            balance.air_inflow_kj += dt / 1000.0
                * (net.h_ve * (d.t_out_c - mean[0]) + net.h_is * (theta_s - mean[0]) + phi_ia + q_hvac);
            balance.mass_stored_kj += net.c_mass * (x_next[1] - x[1]) / 1000.0;
            balance.mass_inflow_kj +=
                dt / 1000.0 * (net.h_ms * (theta_s - mean[1]) + net.h_em * (d.t_out_c - mean[1]) + phi_m);

            sensible_cool_j += (-q_hvac).max(0.0) * dt;
            heat_j += q_hvac.max(0.0) * dt;
            latent_j += g_dry.max(0.0) * CONDENSATION_HEAT_J_KG * dt + condensed_kg * CONDENSATION_HEAT_J_KG;
            if q_hvac != 0.0 || g_dry > 0.0 {
                let coil_w = q_hvac.abs() + g_dry.max(0.0) * CONDENSATION_HEAT_J_KG;
                fan_j += hvac::fan_power_kw(hvac_cfg, coil_w) * 1000.0 * dt;
            }
            x = x_next;
            w = w_next.max(0.0);
        }

        let cop = hvac::cooling_cop(hvac_cfg, d.t_out_c);
        let to_kwh = 1.0 / 3.6e6;
        let chiller_kwh = (sensible_cool_j + latent_j) / cop * to_kwh;
        let heater_kwh = heat_j / hvac_cfg.heating_efficiency * to_kwh;
        let fan_kwh = fan_j * to_kwh;

        let air_psat = if x[0] == target_t {
            target_psat
        } else {
            psychro::saturation_pressure_pa(x[0])
        };
        let next_slot = self.state.slot_idx + 1;
        self.state.theta_air_c = x[0];
        self.state.theta_mass_c = x[1];
        self.state.humidity_ratio = w;
        self.state.slot_idx = next_slot;
        if let Some(sp) = setpoint {
            self.state.last_setpoint = sp;
        }
        self.state.occupants = self.draw_occupants(next_slot);

        SlotReport {
            next: self.observe_with(air_psat),
            applied: setpoint,
            hvac_kwh: chiller_kwh + heater_kwh + fan_kwh,
            chiller_kwh,
            fan_kwh,
            cooling_sensible_kwh: sensible_cool_j * to_kwh,
            cooling_latent_kwh: latent_j * to_kwh,
            heating_kwh: heat_j * to_kwh,
            cop,
            capacity_limited: limited,
            balance,
        }
    }

    /// Humidity ratio after one sub-step of the room's moisture balance,
    /// m·dW/dt = ṁ_inf(W_out − W) + G_occ − G_dry, solved exactly for constant inputs.
    fn moisture_after(&self, w: f64, w_out: f64, gain_kg_s: f64, dry_kg_s: f64) -> f64 {
        let m = &self.model;
        let equilibrium = w_out + (gain_kg_s - dry_kg_s) / m.infiltration_kg_s;
        equilibrium + (w - equilibrium) * m.moisture_decay
    }
}

impl Model {
    fn new(building: BuildingConfig, weather: &Weather) -> Self {
        let network = Network::from_building(&building);
        let substep = network.discretize(SLOT_SECONDS / building.hvac.substeps_per_slot as f64);
        let loc = weather.location().clone();
        let pressure_pa = psychro::pressure_at_altitude_pa(loc.elevation_m);
        let volume = building.volume_m3();
        let infiltration_kg_s = AIR_DENSITY_KG_M3 * volume * building.infiltration.air_changes_per_h / 3600.0;
        let moisture_mass = building.thermal_mass.moisture_capacity_multiplier * AIR_DENSITY_KG_M3 * volume;
        let moisture_decay = (-substep.dt_s * infiltration_kg_s / moisture_mass).exp();
        let coil_min_w =
            psychro::saturation_humidity_ratio(building.hvac.coil_apparatus_dew_point_c, pressure_pa);
        let coil_supply = building.hvac.coil_supply_air_c.map(|t| {
            (
                t,
                psychro::saturation_humidity_ratio(t, pressure_pa).max(coil_min_w),
            )
        });
        let sky_w = sky_loss_w(&building);

        let drivers = (0..SLOTS_PER_YEAR)
            .map(|slot| {
                let start_h = slot as f64 * SLOT_SECONDS / 3600.0;
                // The slot is driven by the conditions at its middle.
                let mid_h = start_h + 0.25;
                let wx = weather.at_hour(mid_h);
                let sun = solar::sun_direction(mid_h, loc.latitude_deg, loc.longitude_deg, loc.time_zone_h);
                let irradiance = |tilt: f64, azimuth: f64| {
                    solar::surface_irradiance_w_m2(
                        sun,
                        wx.dni_w_m2,
                        wx.dhi_w_m2,
                        wx.ghi_w_m2,
                        tilt,
                        azimuth,
                        building.envelope.ground_reflectance,
                    )
                };
                let solar_windows_w: f64 = building
                    .windows
                    .iter()
                    .map(|w| w.area_m2 * w.shgc * w.shading_factor * irradiance(90.0, w.azimuth_deg))
                    .sum();
                // Sol-air gain of opaque elements, α·R_se·U·A·I (ISO 13790 eq. 44), and the
                // long-wave loss to the sky (eq. 46; none with the default Δθ_er = 0).
                let r_se = building.envelope.external_surface_resistance_m2k_w;
                let walls_w: f64 = building
                    .walls
                    .iter()
                    .map(|w| {
                        w.solar_absorptance * r_se * w.u_w_m2k * w.area_m2 * irradiance(90.0, w.azimuth_deg)
                    })
                    .sum();
                let roof_w = building.roof.as_ref().map_or(0.0, |r| {
                    r.solar_absorptance * r_se * r.u_w_m2k * r.area_m2 * irradiance(0.0, 0.0)
                });
                let day = slot / SLOTS_PER_DAY;
                let weekday = ((building.occupancy.first_weekday as u64 + day) % 7) as u32;
                let hour_of_day = start_h % 24.0;
                let profile = if weekday < 5 {
                    &building.occupancy.weekday_profile
                } else {
                    &building.occupancy.weekend_profile
                };
                SlotDrivers {
                    t_out_c: wx.dry_bulb_c,
                    rh_out_pct: wx.rh_pct,
                    w_out: wx.humidity_ratio(),
                    solar_windows_w,
                    solar_opaque_w: walls_w + roof_w - sky_w,
                    occupancy_fraction: profile[hour_of_day as usize],
                    hour_of_day,
                    weekday,
                }
            })
            .collect();
        Self {
            building,
            network,
            substep,
            drivers,
            pressure_pa,
            infiltration_kg_s,
            moisture_decay,
            coil_min_w,
            coil_supply,
        }
    }

    /// Effective moisture mass of the room air, kg of dry air.
    fn moisture_mass_kg(&self) -> f64 {
        self.building.thermal_mass.moisture_capacity_multiplier
            * AIR_DENSITY_KG_M3
            * self.building.volume_m3()
    }
}

/// The envelope's long-wave loss to the sky, W (ISO 13790 eq. 46, with the constant Δθ_er of
/// [`crate::building::Envelope::sky_temperature_difference_k`]): F_r·R_se·U·A·h_r·Δθ_er summed
/// over the roof (F_r = 1) and the walls and windows (F_r = 0.5), h_r = 5ε with ε = 0.9.
fn sky_loss_w(building: &BuildingConfig) -> f64 {
    const H_R_W_M2K: f64 = 5.0 * 0.9;
    let envelope = &building.envelope;
    let walls: f64 = building.walls.iter().map(|w| w.u_w_m2k * w.area_m2).sum();
    let windows: f64 = building.windows.iter().map(|w| w.u_w_m2k * w.area_m2).sum();
    let roof = building.roof.as_ref().map_or(0.0, |r| r.u_w_m2k * r.area_m2);
    envelope.external_surface_resistance_m2k_w
        * H_R_W_M2K
        * envelope.sky_temperature_difference_k
        * (0.5 * (walls + windows) + roof)
}
