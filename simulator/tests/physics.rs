//! Physical checks of the simulator over whole years of weather.

use setpoint_sim::env::{SLOTS_PER_DAY, SLOTS_PER_YEAR};
use setpoint_sim::{data_path, simulate, BuildingConfig, Environment, SetPoint, Weather};

fn singapore_or_synthetic() -> Weather {
    match data_path::singapore_epw() {
        Some(path) => Weather::from_epw_file(path).unwrap(),
        None => {
            eprintln!("SKIPPED part: Singapore IWEC file not found (set SETPOINT_DATA_DIR); using the synthetic year");
            Weather::synthetic(0)
        }
    }
}

#[test]
fn every_setpoint_and_hvac_off_stay_physical_for_a_year() {
    let lab = BuildingConfig::paper_lab();
    let env = Environment::new(&lab, singapore_or_synthetic(), 1).unwrap();
    let mut setpoints: Vec<Option<SetPoint>> = vec![None];
    for t in [18.0, 21.0, 24.0, 27.0, 30.0] {
        for rh in [40.0, 60.0, 80.0] {
            setpoints.push(Some(SetPoint {
                t_set_c: t,
                rh_set_pct: rh,
            }));
        }
    }
    for sp in setpoints {
        let mut env = env.clone();
        env.reset(0);
        for slot in 0..SLOTS_PER_YEAR {
            let r = match sp {
                Some(sp) => env.step(sp),
                None => env.step_hvac_off(),
            };
            let o = r.next;
            let values = [
                o.t_in_c,
                o.rh_in_pct,
                o.t_mrt_c,
                r.hvac_kwh,
                r.cooling_load_kwh(),
                r.heating_kwh,
            ];
            assert!(values.iter().all(|v| v.is_finite()), "{sp:?} slot {slot}: {r:?}");
            assert!(
                (0.0..=100.0 + 1e-9).contains(&o.rh_in_pct),
                "{sp:?} slot {slot}: rh {}",
                o.rh_in_pct
            );
            assert!(r.hvac_kwh >= 0.0 && r.cooling_sensible_kwh >= 0.0 && r.cooling_latent_kwh >= 0.0);
            let b = r.balance;
            let scale = 1.0
                + b.air_stored_kj
                    .abs()
                    .max(b.mass_stored_kj.abs())
                    .max(b.air_inflow_kj.abs());
            assert!(b.max_residual_kj() < 1e-6 * scale, "{sp:?} slot {slot}: {b:?}");
            if sp.is_none() {
                assert_eq!(r.hvac_kwh, 0.0);
            }
        }
    }
}

#[test]
fn with_enough_capacity_the_setpoint_is_reached_within_two_slots() {
    let mut lab = BuildingConfig::paper_lab();
    lab.hvac.cooling_capacity_kw = 200.0;
    lab.hvac.heating_capacity_kw = 200.0;
    let env = Environment::new(&lab, singapore_or_synthetic(), 2).unwrap();
    // From the 26 °C initial state at several times of day, down to cooling set-points and up to
    // a heating set-point (29 °C, the default 3 K dead band below a 32 °C cooling set-point).
    for start_slot in [0, 20, 28, 5000, 9000] {
        for (cooling_set, target) in [(18.0, 18.0), (21.0, 21.0), (24.0, 24.0), (32.0, 29.0)] {
            let mut env = env.clone();
            env.reset(start_slot);
            let sp = SetPoint {
                t_set_c: cooling_set,
                rh_set_pct: 60.0,
            };
            env.step(sp);
            let t = env.step(sp).next.t_in_c;
            assert!(
                (t - target).abs() <= 0.5,
                "slot {start_slot}, set {cooling_set}: reached {t}, not {target}"
            );
        }
    }
}

#[test]
fn floating_building_stays_warmer_than_the_outdoor_daily_mean() {
    let weather = singapore_or_synthetic();
    let mut env = Environment::new(&BuildingConfig::paper_lab(), weather, 3).unwrap();
    env.reset(0);
    let warmup_days = 5;
    for day in 0..365 {
        let (mut t_in, mut t_out) = (0.0, 0.0);
        for _ in 0..SLOTS_PER_DAY {
            let r = env.step_hvac_off();
            t_in += r.next.t_in_c;
            t_out += r.next.t_out_c;
        }
        if day >= warmup_days {
            assert!(
                t_in > t_out,
                "day {day}: indoor mean {} ≤ outdoor mean {}",
                t_in / 48.0,
                t_out / 48.0
            );
        }
    }
}

#[test]
fn fixed_24c_60pct_uses_a_plausible_electricity_intensity() {
    let mut env = Environment::new(&BuildingConfig::paper_lab(), singapore_or_synthetic(), 0).unwrap();
    let sp = SetPoint {
        t_set_c: 24.0,
        rh_set_pct: 60.0,
    };
    let year = simulate::run_fixed(&mut env, 0, SLOTS_PER_YEAR, Some(sp));
    eprintln!(
        "fixed 24 °C / 60 %: {:.1} kWh/(m²·a) of HVAC electricity",
        year.hvac_kwh_per_m2_year
    );
    assert!((50.0..=150.0).contains(&year.hvac_kwh_per_m2_year), "{year:?}");
    assert!(
        (year.mean_t_in - 24.0).abs() < 0.05 && (year.mean_rh_in - 60.0).abs() < 1.0,
        "{year:?}"
    );
}

#[test]
fn runs_are_deterministic_and_clones_continue_identically() {
    let weather = Weather::synthetic(11);
    let lab = BuildingConfig::paper_lab();
    let sp = SetPoint {
        t_set_c: 25.0,
        rh_set_pct: 65.0,
    };
    let mut a = Environment::new(&lab, weather.clone(), 5).unwrap();
    let mut b = Environment::new(&lab, weather, 5).unwrap();
    a.reset(100);
    b.reset(100);
    for _ in 0..30 {
        assert_eq!(a.step(sp), b.step(sp));
    }
    let saved = a.state();
    let mut fork = a.clone();
    let ahead: Vec<_> = (0..20).map(|_| fork.step(sp)).collect();
    let replay: Vec<_> = (0..20).map(|_| a.step(sp)).collect();
    assert_eq!(ahead, replay);
    // Restoring a checkpoint into a fresh environment replays the same slots.
    let mut restored = Environment::new(&lab, Weather::synthetic(11), 5).unwrap();
    restored.restore(saved);
    let again: Vec<_> = (0..20).map(|_| restored.step(sp)).collect();
    assert_eq!(again, replay);
}

#[test]
fn synthetic_year_matches_singapore_monthly_means() {
    let Some(path) = data_path::singapore_epw() else {
        eprintln!("SKIPPED: Singapore IWEC file not found (set SETPOINT_DATA_DIR); cannot compare the synthetic year");
        return;
    };
    let real = Weather::from_epw_file(path).unwrap().monthly_means();
    for seed in [0, 1, 2] {
        let synthetic = Weather::synthetic(seed).monthly_means();
        for month in 0..12 {
            let (t_real, rh_real) = real[month];
            let (t_syn, rh_syn) = synthetic[month];
            assert!(
                (t_real - t_syn).abs() <= 1.0,
                "seed {seed} month {}: {t_syn:.2} vs {t_real:.2} °C",
                month + 1
            );
            assert!(
                (rh_real - rh_syn).abs() <= 5.0,
                "seed {seed} month {}: {rh_syn:.1} vs {rh_real:.1} %",
                month + 1
            );
        }
    }
}

#[test]
fn reads_the_singapore_weather_file() {
    let Some(path) = data_path::singapore_epw() else {
        eprintln!("SKIPPED: Singapore IWEC file not found (set SETPOINT_DATA_DIR)");
        return;
    };
    let w = Weather::from_epw_file(path).unwrap();
    assert_eq!(w.location().city, "SINGAPORE");
    assert_eq!(w.location().wmo, "486980");
    assert_eq!(w.location().time_zone_h, 8.0);
    assert_eq!(w.hourly().len(), 8760);
    assert_eq!(w.hourly()[0].dry_bulb_c, 24.7);
    assert_eq!(w.hourly()[0].dew_point_c, 23.6);
    let mean_t: f64 = w.hourly().iter().map(|h| h.dry_bulb_c).sum::<f64>() / 8760.0;
    assert!((mean_t - 27.5).abs() < 0.2, "{mean_t}");
    // Instantaneous values are read at the end of the hour and interpolated inside it.
    let mid = w.at_hour(1.5).dry_bulb_c;
    assert!((mid - (24.7 + 24.4) / 2.0).abs() < 1e-9, "{mid}");
}

#[test]
fn the_long_wave_loss_to_the_sky_lowers_the_sensible_load_by_what_iso_13790_gives() {
    let weather = singapore_or_synthetic();
    let year_at_24 = |building: &BuildingConfig| {
        let mut env = Environment::new(building, weather.clone(), 0).unwrap();
        env.reset(0);
        let sp = SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        };
        (0..SLOTS_PER_YEAR)
            .map(|_| env.step(sp).cooling_sensible_kwh)
            .sum::<f64>()
    };
    let lab = BuildingConfig::paper_lab();
    assert_eq!(
        lab.envelope.sky_temperature_difference_k, 0.0,
        "off in the paper's lab"
    );
    let mut tropical = lab.clone();
    tropical.envelope.sky_temperature_difference_k = 13.0;
    let (without, with) = (year_at_24(&lab), year_at_24(&tropical));
    // ISO 13790 eq. 46: R_se·h_r·Δθ_er·(roof U·A + ½ walls' and windows' U·A), all year.
    let e = &lab.envelope;
    let ua = lab.roof.as_ref().map_or(0.0, |r| r.u_w_m2k * r.area_m2)
        + 0.5 * lab.walls.iter().map(|w| w.u_w_m2k * w.area_m2).sum::<f64>()
        + 0.5 * lab.windows.iter().map(|w| w.u_w_m2k * w.area_m2).sum::<f64>();
    let expected_kwh = e.external_surface_resistance_m2k_w * 4.5 * 13.0 * ua * 8760.0 / 1000.0;
    let saved = without - with;
    assert!(saved > 0.0, "{without} → {with}");
    // Held at 24 °C all year, nearly all of the loss reaches the coil.
    assert!(
        (saved - expected_kwh).abs() < 0.2 * expected_kwh,
        "saved {saved:.0} kWh, eq. 46 gives {expected_kwh:.0} kWh"
    );
    tropical.envelope.sky_temperature_difference_k = -1.0;
    let error = tropical.validate().unwrap_err().to_string();
    assert!(error.contains("envelope.sky_temperature_difference_k"), "{error}");
}

/// Another occupancy stream keeps the zone and the occupants present now, and changes only who
/// comes later: the same stream replays the same future, another draws another one, and a slot
/// the schedule leaves empty stays empty in every future.
#[test]
fn another_occupancy_stream_changes_only_the_occupants_to_come() {
    let lab = BuildingConfig::paper_lab();
    assert!(lab.occupancy.stochastic, "the lab's occupants are drawn");
    let mut env = Environment::new(&lab, Weather::synthetic(3), 7).unwrap();
    // A working day, just before the first arrivals.
    let day = (0..7)
        .map(|d| 10 + d)
        .find(|&d| env.scheduled_occupancy(d * SLOTS_PER_DAY + 20) > 0.0)
        .expect("a working day within a week");
    env.reset(day * SLOTS_PER_DAY + 14);
    let sp = SetPoint {
        t_set_c: 25.0,
        rh_set_pct: 60.0,
    };
    let day_of = |mut e: Environment| -> Vec<(u32, u64)> {
        (0..30)
            .map(|_| {
                let o = e.observe();
                e.step(sp);
                (o.occupants, o.slot_idx)
            })
            .collect()
    };
    let now = env.observe();
    let a = env.with_occupancy_stream(1);
    assert_eq!(
        a.observe(),
        now,
        "the zone and the occupants present now are kept"
    );
    let first = day_of(a.clone());
    assert_eq!(
        day_of(env.with_occupancy_stream(1)),
        first,
        "a stream replays its future"
    );
    let futures: Vec<Vec<(u32, u64)>> = (2..6).map(|s| day_of(env.with_occupancy_stream(s))).collect();
    assert!(
        futures.iter().any(|f| *f != first),
        "another stream draws other occupants"
    );
    for future in futures.iter().chain([&first]) {
        for &(occupants, slot) in future {
            if env.scheduled_occupancy(slot) <= 0.0 {
                assert_eq!(occupants, 0, "slot {slot} is scheduled empty");
            }
        }
    }
}
