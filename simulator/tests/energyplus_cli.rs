//! `setpoint-sim run --engine energyplus` through a SQLite bridge with a controller on the other
//! side, its resume by replay, and `setpoint-sim calibrate` end to end, against the real
//! EnergyPlus. Each test prints `SKIPPED: …` and passes when EnergyPlus or the Singapore weather
//! file is absent (CI installs both).

use std::path::PathBuf;
use std::time::Duration;

use setpoint_sim::bridge::{self, now_ms, Database, PollInterval, SetpointRow};
use setpoint_sim::energyplus::Installation;
use setpoint_sim::{data_path, BuildingConfig};
use tokio::sync::watch;

fn sim() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_setpoint-sim"))
}

/// The Singapore weather file when EnergyPlus is installed, or `None` after saying why not.
fn energyplus_and_singapore(test: &str) -> Option<PathBuf> {
    if let Err(e) = Installation::find() {
        eprintln!("SKIPPED: {test}: {e}");
        return None;
    }
    let epw = data_path::singapore_epw();
    if epw.is_none() {
        eprintln!(
            "SKIPPED: {test}: the Singapore IWEC file is not in the data directory (set SETPOINT_DATA_DIR)"
        );
    }
    epw
}

/// The cooling set-point the test's controller sends for a slot: 23 °C and 25 °C in turn.
fn t_set_for(slot_idx: i64) -> f64 {
    if slot_idx % 2 == 0 {
        23.0
    } else {
        25.0
    }
}

/// Answers every pending state row with [`t_set_for`] its slot, until `stop`.
async fn alternating_controller(db: Database, mut stop: watch::Receiver<bool>) -> u64 {
    let (mut written, mut poll) = (0, PollInterval::new());
    while !*stop.borrow() {
        let pending = bridge::pending_states(&db, 100).await.unwrap();
        if pending.is_empty() {
            tokio::select! {
                _ = tokio::time::sleep(poll.next_wait()) => {}
                _ = stop.changed() => {}
            }
            continue;
        }
        poll.reset();
        let rows: Vec<SetpointRow> = pending
            .into_iter()
            .map(|s| s.expect("EnergyPlus writes usable rows"))
            .map(|s| SetpointRow {
                t_set_c: t_set_for(s.slot_idx),
                zone_id: s.zone_id,
                slot_idx: s.slot_idx,
                rh_set_pct: 60.0,
                decided_by: "test".into(),
                is_fallback: false,
                hvac_on: true,
                created_at_ms: now_ms(),
            })
            .collect();
        bridge::write_setpoints(&db, &rows).await.unwrap();
        written += rows.len() as u64;
    }
    written
}

/// 2 January, a Monday, 14:00: the lab is full and cooling.
const START_HOUR: u64 = 38;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn run_steps_an_energyplus_zone_in_lockstep_over_sqlite_and_resumes_by_replaying() {
    let test = "run_steps_an_energyplus_zone_in_lockstep_over_sqlite_and_resumes_by_replaying";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("bridge.db").display());
    lockstep_and_resume(&url, &epw).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn run_steps_an_energyplus_zone_in_lockstep_over_mariadb_and_resumes_by_replaying() {
    let test = "run_steps_an_energyplus_zone_in_lockstep_over_mariadb_and_resumes_by_replaying";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    // The server of the integration tests (`SETPOINT_TEST_MYSQL_URL`), a fresh database on it.
    let server = std::env::var("SETPOINT_TEST_MYSQL_URL")
        .unwrap_or_else(|_| "mysql://root@127.0.0.1:3306/test".into());
    let url = bridge::with_database_name(&server, &format!("setpoint_eplus_run_{}", std::process::id()));
    if let Err(e) = bridge::create_database(&url).await {
        eprintln!(
            "SKIPPED: {test}: no MariaDB/MySQL server at {} ({e}); set SETPOINT_TEST_MYSQL_URL",
            bridge::redact(&server)
        );
        return;
    }
    lockstep_and_resume(&url, &epw).await;
    bridge::drop_database(&url).await.unwrap();
}

/// Two `run --engine energyplus` processes against `url` with the alternating controller: the
/// second resumes where the first stopped.
async fn lockstep_and_resume(url: &str, epw: &std::path::Path) {
    let db = Database::connect(url).await.unwrap();
    let (stop_tx, stop_rx) = watch::channel(false);
    let controller = tokio::spawn(alternating_controller(db.clone(), stop_rx));
    let run = |hours: u64| {
        let mut command = tokio::process::Command::new(env!("CARGO_BIN_EXE_setpoint-sim"));
        command
            .args([
                "run",
                "--engine",
                "energyplus",
                "--database-url",
                url,
                "--weather",
            ])
            .arg(epw)
            .args([
                "--start-hour",
                &START_HOUR.to_string(),
                "--hours",
                &hours.to_string(),
            ])
            .args(["--setpoint-timeout-s", "120", "--json"]);
        async move {
            let out = tokio::time::timeout(Duration::from_secs(300), command.output())
                .await
                .expect("the run ends")
                .unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
        }
    };
    let first = run(2).await;
    assert_eq!(
        (&first["slots"], &first["held"], &first["resumed"]),
        (&4.into(), &0.into(), &false.into()),
        "{first}"
    );
    assert_eq!(first["first_slot"], START_HOUR * 2);
    // Longer this time: it resumes at the last committed slot, replaying the recorded set-points.
    let second = run(4).await;
    assert_eq!(
        (&second["slots"], &second["held"], &second["resumed"]),
        (&4.into(), &0.into(), &true.into()),
        "{second}"
    );
    assert_eq!(second["first_slot"], START_HOUR * 2 + 4);
    let _ = stop_tx.send(true);
    // One answer per state row: the 8 slots stepped, and the final state if it came in time.
    let answers = controller.await.unwrap();
    assert!((8..=9).contains(&answers), "{answers} answers");

    let zones = bridge::list_zones(&db).await.unwrap();
    assert_eq!(zones.len(), 1, "{zones:?}");
    assert!(zones[0].name.contains("EnergyPlus zone Lab"), "{zones:?}");
    assert!((zones[0].floor_area_m2 - 307.0).abs() < 1.0, "{zones:?}");
    let (mut states, mut setpoints) = bridge::zone_history(&db, "zone-001", 100).await.unwrap();
    states.reverse();
    setpoints.reverse();
    setpoints.retain(|sp| sp.slot_idx < (START_HOUR * 2 + 8) as i64);
    assert_eq!(
        (states.len(), setpoints.len()),
        (9, 8),
        "slots 76..=84 and their answers"
    );
    for (k, sp) in setpoints.iter().enumerate() {
        assert_eq!(sp.slot_idx, states[k].slot_idx);
        let after = &states[k + 1];
        // Each slot ends at the set-point its answer asked for, across the resume too: the
        // replay rebuilt the zone that the first run left.
        assert!(
            (after.t_in_c - sp.t_set_c).abs() < 0.4,
            "slot {}: asked {} °C, the zone reached {} °C",
            sp.slot_idx,
            sp.t_set_c,
            after.t_in_c
        );
        assert!(after.hvac_kwh > 0.0 && after.cooling_load_kwh > 0.0, "{after:?}");
        assert!((after.t_out_c - states[k].t_out_c).abs() < 3.0, "{after:?}");
    }
    db.close().await;
}

#[test]
fn run_with_energyplus_steps_one_zone_and_says_so() {
    let out = sim()
        .args(["run", "--engine", "energyplus", "--zones", "3", "--hours", "1"])
        .args(["--database-url", "sqlite::memory:"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("one zone") && stderr.contains("--zones 1") && stderr.contains("--zone NAME"),
        "{stderr}"
    );
}

#[test]
fn run_names_the_zones_of_a_model_with_several_thermostats() {
    let test = "run_names_the_zones_of_a_model_with_several_thermostats";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let idf = dir.path().join("two_zones.idf");
    let second = "ZoneControl:Thermostat, Office Thermostat, Office, Lab Thermostat Control Type, \
                  ThermostatSetpoint:DualSetpoint, Lab Dual Setpoint;";
    std::fs::write(
        &idf,
        format!("{}\n{second}\n", setpoint_sim::energyplus::PAPER_LAB_IDF),
    )
    .unwrap();
    let out = sim()
        .args(["run", "--engine", "energyplus", "--hours", "1", "--idf"])
        .arg(&idf)
        .arg("--weather")
        .arg(&epw)
        .args(["--database-url", "sqlite::memory:"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("Lab, Office") && stderr.contains("--zone NAME"),
        "{stderr}"
    );
}

#[test]
fn calibrate_writes_a_building_the_rc_engine_loads_and_reports_guideline_14_statistics() {
    let test = "calibrate_writes_a_building_the_rc_engine_loads_and_reports_guideline_14_statistics";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out_toml = dir.path().join("calibrated.toml");
    let out = sim()
        .args(["calibrate", "--weather"])
        .arg(&epw)
        .arg("--out")
        .arg(&out_toml)
        .args(["--start-day", "7", "--warmup-days", "1", "--fit-days", "3"])
        .args(["--validation-days", "2", "--max-evaluations", "120"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for period in ["base_fit", "base_validation", "fit", "validation"] {
        let p = &report[period];
        assert_eq!(
            p["hours"],
            if period.ends_with("fit") { 72 } else { 48 },
            "{report}"
        );
        for key in [
            "cooling_cv_rmse_pct",
            "cooling_nmbe_pct",
            "t_rmse_k",
            "rh_rmse_pct",
        ] {
            assert!(
                p[key].as_f64().is_some_and(f64::is_finite),
                "{period}.{key}: {report}"
            );
        }
        assert!(
            p["heating_cv_rmse_pct"].is_null(),
            "the lab never heats: {report}"
        );
    }
    let (base, fitted) = (
        report["objective_base"].as_f64().unwrap(),
        report["objective_fitted"].as_f64().unwrap(),
    );
    assert!(
        fitted <= base,
        "the fit cannot end worse than its start: {report}"
    );
    assert!(report["evaluations"].as_u64().unwrap() <= 130, "{report}");
    let building = BuildingConfig::from_file(&out_toml).unwrap();
    assert!(
        !building.occupancy.stochastic,
        "EnergyPlus's schedules are deterministic"
    );
    let text = std::fs::read_to_string(&out_toml).unwrap();
    assert!(
        text.starts_with("# Calibrated by") && text.contains("paper_lab.idf"),
        "{text}"
    );
    let simulated = sim()
        .args(["simulate", "--hours", "24", "--json", "--building"])
        .arg(&out_toml)
        .output()
        .unwrap();
    assert!(
        simulated.status.success(),
        "{}",
        String::from_utf8_lossy(&simulated.stderr)
    );
}
