//! The dual set-point thermostat and the off state over weeks and years of weather: off uses no
//! electricity and lets the zone float toward the outdoors, a night set-back saves energy, the
//! dead band between the set-points costs no coil energy, and the heat balance still closes.

use setpoint_sim::building::HeatingSetpoint;
use setpoint_sim::env::{SLOTS_PER_DAY, SLOTS_PER_YEAR};
use setpoint_sim::{data_path, psychro, BuildingConfig, Environment, SetPoint, Weather};

fn singapore_or_synthetic() -> Weather {
    match data_path::singapore_epw() {
        Some(path) => Weather::from_epw_file(path).unwrap(),
        None => {
            eprintln!("SKIPPED part: Singapore IWEC file not found (set SETPOINT_DATA_DIR); using the synthetic year");
            Weather::synthetic(0)
        }
    }
}

fn sp(t_set_c: f64, rh_set_pct: f64) -> SetPoint {
    SetPoint { t_set_c, rh_set_pct }
}

/// The lab with heating: 10 kW, and the heating set-point `dead_band_k` below the cooling one.
fn heated_lab(dead_band_k: f64) -> BuildingConfig {
    let mut lab = BuildingConfig::paper_lab();
    lab.hvac.heating_capacity_kw = 10.0;
    lab.hvac.heating_setpoint = HeatingSetpoint::DeadBandK(dead_band_k);
    lab
}

/// Whether the paper lab's weekday schedule has people in the hour of `slot`'s start.
fn scheduled(lab: &BuildingConfig, slot: u64) -> bool {
    let day = slot / SLOTS_PER_DAY;
    let weekday = (u64::from(lab.occupancy.first_weekday) + day) % 7;
    let hour = ((slot % SLOTS_PER_DAY) / 2) as usize;
    let profile = if weekday < 5 {
        &lab.occupancy.weekday_profile
    } else {
        &lab.occupancy.weekend_profile
    };
    profile[hour] > 0.0
}

/// Year totals (HVAC kWh, heating kWh thermal) of a schedule of commands.
fn year(lab: &BuildingConfig, weather: &Weather, command: impl Fn(u64) -> Option<SetPoint>) -> (f64, f64) {
    let mut env = Environment::new(lab, weather.clone(), 0).unwrap();
    env.reset(0);
    let (mut kwh, mut heat) = (0.0, 0.0);
    for slot in 0..SLOTS_PER_YEAR {
        let r = env.step_command(command(slot));
        kwh += r.hvac_kwh;
        heat += r.heating_kwh;
    }
    (kwh, heat)
}

#[test]
fn with_the_hvac_off_no_electricity_is_used_and_the_zone_floats_toward_the_outdoors() {
    let weather = singapore_or_synthetic();
    // The real lab: not a watt-hour in a year of floating, however humid it gets.
    let lab = BuildingConfig::paper_lab();
    let mut env = Environment::new(&lab, weather.clone(), 4).unwrap();
    env.reset(0);
    for slot in 0..SLOTS_PER_YEAR {
        let r = env.step_hvac_off();
        assert_eq!(r.applied, None);
        let energy = [
            r.hvac_kwh,
            r.chiller_kwh,
            r.fan_kwh,
            r.heating_kwh,
            r.cooling_load_kwh(),
        ];
        assert!(energy.iter().all(|&e| e == 0.0), "slot {slot}: {r:?}");
    }
    // Without internal or solar gains, a zone started far from the outdoor conditions closes the
    // gap day after day and ends at the outdoor daily mean temperature and humidity ratio.
    let mut bare = lab.clone();
    bare.occupancy.weekday_profile = vec![0.0; 24];
    bare.occupancy.weekend_profile = vec![0.0; 24];
    bare.equipment.computers = 0;
    bare.lighting.w_m2 = 0.0;
    bare.windows.iter_mut().for_each(|w| w.shgc = 0.0);
    bare.walls.iter_mut().for_each(|w| w.solar_absorptance = 0.0);
    if let Some(roof) = bare.roof.as_mut() {
        roof.solar_absorptance = 0.0;
    }
    let mut env = Environment::new(&bare, weather, 4).unwrap();
    env.reset(0);
    let mut state = env.state();
    state.theta_air_c = 15.0;
    state.theta_mass_c = 15.0;
    state.humidity_ratio = 0.006;
    env.restore(state);
    let p = env.pressure_pa();
    let mut gaps = Vec::new();
    for _ in 0..60 {
        let (mut t_gap, mut w_gap) = (0.0, 0.0);
        for _ in 0..SLOTS_PER_DAY {
            let r = env.step_hvac_off();
            let (n, n_per_day) = (r.next, SLOTS_PER_DAY as f64);
            t_gap += (n.t_in_c - n.t_out_c) / n_per_day;
            let w_in = psychro::humidity_ratio(n.t_in_c, n.rh_in_pct / 100.0, p);
            let w_out = psychro::humidity_ratio(n.t_out_c, n.rh_out_pct / 100.0, p);
            w_gap += (w_in - w_out) / n_per_day;
        }
        gaps.push((t_gap, w_gap));
    }
    assert!(gaps[0].0 < -5.0, "starts well below the outdoors: {:?}", gaps[0]);
    assert!(
        gaps[1].0.abs() < gaps[0].0.abs() && gaps[4].0.abs() < gaps[1].0.abs(),
        "{gaps:?}"
    );
    let last = gaps[gaps.len() - 1];
    assert!(last.0.abs() < 1.0 && last.1.abs() < 5e-4, "{last:?}");
}

#[test]
fn a_night_setback_at_30c_uses_less_than_none() {
    let weather = singapore_or_synthetic();
    let lab = BuildingConfig::paper_lab();
    let comfort = sp(24.0, 60.0);
    let setback = |slot| {
        Some(if scheduled(&lab, slot) {
            comfort
        } else {
            sp(30.0, 80.0)
        })
    };
    let off_at_night = |slot| scheduled(&lab, slot).then_some(comfort);
    let (none_kwh, none_heat) = year(&lab, &weather, |_| Some(comfort));
    let (setback_kwh, setback_heat) = year(&lab, &weather, setback);
    let (off_kwh, _) = year(&lab, &weather, off_at_night);
    eprintln!("24/60 all year {none_kwh:.0} kWh, set back to 30/80 {setback_kwh:.0}, off {off_kwh:.0}");
    assert_eq!(
        (none_heat, setback_heat),
        (0.0, 0.0),
        "the tropical lab never heats"
    );
    assert!(setback_kwh < 0.95 * none_kwh, "{setback_kwh} vs {none_kwh}");
    assert!(off_kwh <= setback_kwh + 1e-9, "{off_kwh} vs {setback_kwh}");
    // The single set-point that both heats and cools (a zero dead band with a heater) warms the
    // lab to 30 °C at night: the set-back that used more energy than none.
    let single = heated_lab(0.0);
    let setback_single = |slot| {
        Some(if scheduled(&single, slot) {
            comfort
        } else {
            sp(30.0, 80.0)
        })
    };
    let (single_kwh, single_heat) = year(&single, &weather, setback_single);
    assert!(
        single_heat > 100.0 && single_kwh > setback_kwh,
        "{single_kwh} {single_heat}"
    );
}

#[test]
fn between_the_setpoints_the_coil_and_heater_are_idle() {
    let weather = singapore_or_synthetic();
    // One control step per slot, so a slot that ends strictly inside the dead band had no
    // coil or heater output (either would have brought the air to a set-point).
    let mut lab = heated_lab(3.0);
    lab.hvac.substeps_per_slot = 1;
    let mut single = lab.clone();
    single.hvac.heating_setpoint = HeatingSetpoint::DeadBandK(0.0);
    // Cooling at 28 °C, heating at 25 °C; a humidity set-point the room never reaches.
    let command = sp(28.0, 95.0);
    let (mut banded, mut single_env) = (
        Environment::new(&lab, weather.clone(), 6).unwrap(),
        Environment::new(&single, weather, 6).unwrap(),
    );
    banded.reset(0);
    single_env.reset(0);
    let (mut inside, mut single_heat) = (0, 0.0);
    for _ in 0..SLOTS_PER_YEAR {
        let start = banded.observe().t_in_c;
        let r = banded.step(command);
        let end = r.next.t_in_c;
        if [start, end].iter().all(|t| (25.01..27.99).contains(t)) {
            inside += 1;
            assert_eq!((r.cooling_sensible_kwh, r.heating_kwh), (0.0, 0.0), "{r:?}");
            assert_eq!(r.hvac_kwh, r.chiller_kwh + r.fan_kwh, "{r:?}");
        }
        single_heat += single_env.step(command).heating_kwh;
    }
    assert!(
        inside > 1_000,
        "the zone spends time in the dead band: {inside} slots"
    );
    // Without the dead band the same set-point heats the lab up to 28 °C.
    assert!(single_heat > 100.0, "{single_heat}");
}

#[test]
fn the_heat_balance_closes_with_heating_a_dead_band_and_the_hvac_off() {
    let weather = singapore_or_synthetic();
    let mut wet_coil = BuildingConfig::paper_lab();
    wet_coil.hvac.coil_supply_air_c = Some(13.0);
    for lab in [
        BuildingConfig::paper_lab(),
        heated_lab(3.0),
        heated_lab(0.0),
        wet_coil,
    ] {
        let mut env = Environment::new(&lab, weather.clone(), 8).unwrap();
        env.reset(0);
        let commands = [
            Some(sp(22.0, 55.0)),
            None,
            Some(sp(30.0, 80.0)),
            Some(sp(26.0, 65.0)),
        ];
        for slot in 0..SLOTS_PER_YEAR {
            // A different command every six hours.
            let r = env.step_command(commands[(slot / 12 % 4) as usize]);
            let b = r.balance;
            let scale = 1.0
                + b.air_stored_kj
                    .abs()
                    .max(b.mass_stored_kj.abs())
                    .max(b.air_inflow_kj.abs());
            assert!(b.max_residual_kj() < 1e-6 * scale, "slot {slot}: {b:?}");
            assert!(r.hvac_kwh >= 0.0 && r.heating_kwh >= 0.0 && r.next.t_in_c.is_finite());
        }
    }
}

#[test]
fn a_wet_coil_dries_the_air_it_cools() {
    let weather = singapore_or_synthetic();
    let dry_lab = BuildingConfig::paper_lab();
    let mut wet_lab = BuildingConfig::paper_lab();
    wet_lab.hvac.coil_supply_air_c = Some(13.0);
    let pressure = psychro::pressure_at_altitude_pa(weather.location().elevation_m);
    let w_supply = psychro::saturation_humidity_ratio(13.0, pressure);
    // A fortnight at 24 °C under a humidity set-point the humidistat rarely reaches.
    let fortnight = |lab: &BuildingConfig| {
        let mut env = Environment::new(lab, weather.clone(), 3).unwrap();
        env.reset(0);
        let (mut rh_sum, mut latent, mut min_w) = (0.0, 0.0, f64::INFINITY);
        let n = 14 * SLOTS_PER_DAY;
        for _ in 0..n {
            let r = env.step_command(Some(sp(24.0, 80.0)));
            rh_sum += r.next.rh_in_pct;
            latent += r.cooling_latent_kwh;
            let p_v = r.next.rh_in_pct / 100.0 * psychro::saturation_pressure_pa(r.next.t_in_c);
            min_w = min_w.min(psychro::humidity_ratio_from_vapour_pressure(p_v, pressure));
        }
        (rh_sum / n as f64, latent, min_w)
    };
    let (dry_rh, dry_latent, _) = fortnight(&dry_lab);
    let (wet_rh, wet_latent, wet_min_w) = fortnight(&wet_lab);
    assert!(
        dry_rh > 75.0,
        "the humidistat alone holds the room near 80 %: {dry_rh}"
    );
    assert!(wet_rh < dry_rh - 5.0, "{wet_rh} against {dry_rh}");
    assert!(
        wet_latent > 1.2 * dry_latent,
        "{wet_latent} against {dry_latent} kWh"
    );
    // The supply is saturated at 13 °C at most: the room never gets drier than that.
    assert!(wet_min_w > w_supply - 1e-6, "{wet_min_w} < {w_supply}");
    // A building file without the key keeps the humidistat-only coil.
    assert_eq!(dry_lab.hvac.coil_supply_air_c, None);
}
