//! `setpoint-sim run --engine energyplus` through a SQLite bridge with a controller on the other
//! side, with one zone and with the two rooms of one simulation, its resume by replay, and
//! `setpoint-sim calibrate` end to end, against the real EnergyPlus. Each test prints `SKIPPED: …` and passes when EnergyPlus or the Singapore weather
//! file is absent (CI installs both).

use std::path::{Path, PathBuf};
use std::time::Duration;

use setpoint_sim::bridge::{self, now_ms, Database, PollInterval, SetpointRow, ZoneStateRow, SIMULATOR_HOLD};
use setpoint_sim::energyplus::{write_paper_lab_two_rooms_idf, Installation};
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
async fn alternating_controller(db: Database, stop: watch::Receiver<bool>) -> u64 {
    controller(db, stop, |_, slot_idx| Some(t_set_for(slot_idx))).await
}

/// The cooling set-point for a zone of the two-room runs: [`t_set_for`] in zone-001, its opposite
/// (25 °C and 23 °C in turn) in zone-002.
fn t_set_for_room(zone_id: &str, slot_idx: i64) -> f64 {
    if zone_id.ends_with("002") {
        t_set_for(slot_idx + 1)
    } else {
        t_set_for(slot_idx)
    }
}

/// Answers each pending state row with `answer(zone, slot)` at 60 %, or leaves it unanswered
/// when that is `None`, until `stop`; returns the rows it wrote.
async fn controller(
    db: Database,
    mut stop: watch::Receiver<bool>,
    answer: impl Fn(&str, i64) -> Option<f64>,
) -> u64 {
    let (mut written, mut poll) = (0, PollInterval::new());
    while !*stop.borrow() {
        let pending = bridge::pending_states(&db, 100).await.unwrap();
        let rows: Vec<SetpointRow> = pending
            .into_iter()
            .map(|s| s.expect("EnergyPlus writes usable rows"))
            .filter_map(|s| {
                Some(SetpointRow {
                    t_set_c: answer(&s.zone_id, s.slot_idx)?,
                    zone_id: s.zone_id,
                    slot_idx: s.slot_idx,
                    rh_set_pct: 60.0,
                    decided_by: "test".into(),
                    is_fallback: false,
                    hvac_on: true,
                    created_at_ms: now_ms(),
                })
            })
            .collect();
        if rows.is_empty() {
            tokio::select! {
                _ = tokio::time::sleep(poll.next_wait()) => {}
                _ = stop.changed() => {}
            }
            continue;
        }
        poll.reset();
        bridge::write_setpoints(&db, &rows).await.unwrap();
        written += rows.len() as u64;
    }
    written
}

/// `setpoint-sim run --engine energyplus` against `url` from [`START_HOUR`] for `hours`, with the
/// paper lab or `idf`; its JSON outcome.
async fn run_energyplus(
    url: &str,
    epw: &Path,
    idf: Option<&Path>,
    hours: u64,
    setpoint_timeout_s: u64,
) -> serde_json::Value {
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
        .args(["--setpoint-timeout-s", &setpoint_timeout_s.to_string(), "--json"]);
    if let Some(idf) = idf {
        command.arg("--idf").arg(idf);
    }
    let out = tokio::time::timeout(Duration::from_secs(300), command.output())
        .await
        .expect("the run ends")
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
}

/// A zone's state and set-point rows of the slots from `first`, oldest first.
async fn rows_of(db: &Database, zone_id: &str, first: i64) -> (Vec<ZoneStateRow>, Vec<SetpointRow>) {
    let (mut states, mut setpoints) = bridge::zone_history(db, zone_id, 1000).await.unwrap();
    states.reverse();
    setpoints.reverse();
    states.retain(|s| s.slot_idx >= first);
    setpoints.retain(|s| s.slot_idx >= first);
    (states, setpoints)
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
    let Some(url) = fresh_mariadb(test, "setpoint_eplus_run").await else {
        return;
    };
    lockstep_and_resume(&url, &epw).await;
    bridge::drop_database(&url).await.unwrap();
}

/// A fresh database on the server of the integration tests (`SETPOINT_TEST_MYSQL_URL`), or `None`
/// after saying why not.
async fn fresh_mariadb(test: &str, name: &str) -> Option<String> {
    let server = std::env::var("SETPOINT_TEST_MYSQL_URL")
        .unwrap_or_else(|_| "mysql://root@127.0.0.1:3306/test".into());
    let url = bridge::with_database_name(&server, &format!("{name}_{}", std::process::id()));
    match bridge::create_database(&url).await {
        Ok(()) => Some(url),
        Err(e) => {
            eprintln!(
                "SKIPPED: {test}: no MariaDB/MySQL server at {} ({e}); set SETPOINT_TEST_MYSQL_URL",
                bridge::redact(&server)
            );
            None
        }
    }
}

/// Two `run --engine energyplus` processes against `url` with the alternating controller: the
/// second resumes where the first stopped.
async fn lockstep_and_resume(url: &str, epw: &std::path::Path) {
    let db = Database::connect(url).await.unwrap();
    let (stop_tx, stop_rx) = watch::channel(false);
    let controller = tokio::spawn(alternating_controller(db.clone(), stop_rx));
    let run = |hours: u64| run_energyplus(url, epw, None, hours, 120);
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

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn run_steps_each_room_of_a_two_room_model_on_its_own_setpoints_and_holds_a_silent_one() {
    let test = "run_steps_each_room_of_a_two_room_model_on_its_own_setpoints_and_holds_a_silent_one";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let idf = write_paper_lab_two_rooms_idf(dir.path()).unwrap();
    let url = format!("sqlite://{}", dir.path().join("bridge.db").display());
    let db = Database::connect(&url).await.unwrap();
    let first = (START_HOUR * 2) as i64;
    // The east room (zone-002) gets no answer for the third slot: it holds, the west room goes on.
    let silent = ("zone-002", first + 2);
    let (stop_tx, stop_rx) = watch::channel(false);
    let answering = controller(db.clone(), stop_rx, move |zone_id, slot_idx| {
        ((zone_id, slot_idx) != silent).then(|| t_set_for_room(zone_id, slot_idx))
    });
    let controller = tokio::spawn(answering);
    let outcome = run_energyplus(&url, &epw, Some(&idf), 3, 5).await;
    let _ = stop_tx.send(true);
    controller.await.unwrap();
    assert_eq!(
        (&outcome["zones"], &outcome["slots"], &outcome["held"]),
        (&2.into(), &6.into(), &1.into()),
        "{outcome}"
    );

    let zones = bridge::list_zones(&db).await.unwrap();
    let names: Vec<(&str, &str)> = zones
        .iter()
        .map(|z| (z.zone_id.as_str(), z.name.as_str()))
        .collect();
    assert_eq!(
        names,
        [
            ("zone-001", "EnergyPlus zone West Lab (zone-001)"),
            ("zone-002", "EnergyPlus zone East Lab (zone-002)")
        ]
    );
    assert!(
        zones.iter().all(|z| (z.floor_area_m2 - 153.5).abs() < 0.5),
        "{zones:?}"
    );

    let (west, mut west_setpoints) = rows_of(&db, "zone-001", first).await;
    let (east, mut east_setpoints) = rows_of(&db, "zone-002", first).await;
    assert_eq!((west.len(), east.len()), (7, 7), "slots 76..=82 of each room");
    // The final state rows may have been answered too.
    west_setpoints.retain(|sp| sp.slot_idx < first + 6);
    east_setpoints.retain(|sp| sp.slot_idx < first + 6);
    assert_eq!((west_setpoints.len(), east_setpoints.len()), (6, 6));
    for (states, setpoints) in [(&west, &west_setpoints), (&east, &east_setpoints)] {
        for (k, sp) in setpoints.iter().enumerate() {
            assert_eq!(sp.slot_idx, states[k].slot_idx);
            let silent_slot = (sp.zone_id.as_str(), sp.slot_idx) == silent;
            assert_eq!(
                sp.decided_by,
                if silent_slot { SIMULATOR_HOLD } else { "test" },
                "{sp:?}"
            );
            if !silent_slot {
                assert_eq!(sp.t_set_c, t_set_for_room(&sp.zone_id, sp.slot_idx), "{sp:?}");
            }
            // Each room ends each slot at its own answer, the hold too (the last set-point).
            let after = &states[k + 1];
            assert!(
                (after.t_in_c - sp.t_set_c).abs() < 0.4,
                "{} slot {}: asked {} °C, the room reached {} °C",
                sp.zone_id,
                sp.slot_idx,
                sp.t_set_c,
                after.t_in_c
            );
        }
    }
    // The hold keeps the east room's last set-point: the slot before's.
    let hold = &east_setpoints[2];
    assert_eq!(hold.t_set_c, east_setpoints[1].t_set_c, "{hold:?}");
    // The rooms share the weather and the clock.
    for (w, e) in west.iter().zip(&east) {
        assert_eq!(
            (w.slot_idx, w.slot_start_unix_s, w.t_out_c),
            (e.slot_idx, e.slot_start_unix_s, e.t_out_c)
        );
    }
    db.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_two_room_run_stopped_and_resumed_writes_the_rows_of_an_uninterrupted_one() {
    let test = "a_two_room_run_stopped_and_resumed_writes_the_rows_of_an_uninterrupted_one";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let idf = write_paper_lab_two_rooms_idf(dir.path()).unwrap();
    // The uninterrupted run on SQLite, the stopped and resumed one on MariaDB (on SQLite too
    // where no server answers, after saying so).
    let sqlite = |name: &str| format!("sqlite://{}", dir.path().join(format!("{name}.db")).display());
    let mariadb = fresh_mariadb(test, "setpoint_eplus_rooms").await;
    let resumed_url = mariadb.clone().unwrap_or_else(|| sqlite("resumed"));
    let mut rows = Vec::new();
    for (name, url, runs) in [
        ("straight", sqlite("straight"), &[4][..]),
        ("resumed", resumed_url, &[2, 4][..]),
    ] {
        let db = Database::connect(&url).await.unwrap();
        let (stop_tx, stop_rx) = watch::channel(false);
        let controller = tokio::spawn(controller(db.clone(), stop_rx, |zone_id, slot_idx| {
            Some(t_set_for_room(zone_id, slot_idx))
        }));
        for (i, &hours) in runs.iter().enumerate() {
            let outcome = run_energyplus(&url, &epw, Some(&idf), hours, 120).await;
            assert_eq!(outcome["resumed"], i > 0, "{name}: {outcome}");
            assert_eq!(outcome["held"], 0, "{name}: {outcome}");
        }
        let _ = stop_tx.send(true);
        controller.await.unwrap();
        let mut of_run = Vec::new();
        for zone_id in ["zone-001", "zone-002"] {
            let (states, setpoints) = rows_of(&db, zone_id, (START_HOUR * 2) as i64).await;
            assert_eq!(states.len(), 9, "{name} {zone_id}: slots 76..=84");
            assert!(setpoints.len() >= 8, "{name} {zone_id}");
            of_run.push(states);
        }
        rows.push(of_run);
        db.close().await;
    }
    // The replay rebuilt both rooms exactly: every value of every row is the uninterrupted run's.
    let values = |s: &ZoneStateRow| {
        (
            s.slot_idx,
            s.t_in_c,
            s.rh_in_pct,
            s.t_mrt_c,
            s.t_out_c,
            s.occupants,
            s.hvac_kwh,
            s.cooling_load_kwh,
        )
    };
    for (straight, resumed) in rows[0].iter().zip(&rows[1]) {
        let straight: Vec<_> = straight.iter().map(values).collect();
        let resumed: Vec<_> = resumed.iter().map(values).collect();
        assert_eq!(straight, resumed);
    }
    if let Some(url) = mariadb {
        bridge::drop_database(&url).await.unwrap();
    }
}

#[test]
fn run_with_energyplus_steps_the_zones_of_the_input_file_and_checks_zones_against_them() {
    let dir = tempfile::tempdir().unwrap();
    let two_rooms = write_paper_lab_two_rooms_idf(dir.path()).unwrap();
    let check = |idf: Option<&Path>, zones: &str, expected: &[&str]| {
        let mut command = sim();
        command
            .args(["run", "--engine", "energyplus", "--zones", zones, "--hours", "1"])
            .args(["--database-url", "sqlite::memory:"]);
        if let Some(idf) = idf {
            command.arg("--idf").arg(idf);
        }
        let out = command.output().unwrap();
        assert_eq!(out.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(expected.iter().all(|e| stderr.contains(e)), "{stderr}");
    };
    // Checked on the input file alone, before EnergyPlus is looked for.
    check(None, "3", &["1 here (Lab), not 3", "--zones 1", "--zone NAME"]);
    check(
        Some(&two_rooms),
        "1",
        &["2 here (West Lab, East Lab), not 1", "--zones 2"],
    );
}

#[test]
fn run_names_a_conditioned_zone_without_a_humidistat() {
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
        .args(["--database-url", "sqlite::memory:"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("\"Office\"") && stderr.contains("ZoneControl:Humidistat"),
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
            "t_mrt_rmse_k",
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

#[test]
fn calibrating_the_paper_lab_meets_the_goals_on_its_validation_days() {
    // The default calibration (seed 0): 21 fitting days, then 14 validation days that the fit never
    // saw. The goals are twice as tight as ASHRAE Guideline 14's hourly criteria. This also holds
    // `paper_lab.idf` to the zone air algorithm that makes the goals reachable: under EnergyPlus's
    // default third-order backward difference the same fit stays near 21 % CV(RMSE).
    let test = "calibrating_the_paper_lab_meets_the_goals_on_its_validation_days";
    let Some(epw) = energyplus_and_singapore(test) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = sim()
        .args(["calibrate", "--seed", "0", "--weather"])
        .arg(&epw)
        .arg("--out")
        .arg(dir.path().join("calibrated.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let v = &report["validation"];
    let cv = v["cooling_cv_rmse_pct"].as_f64().unwrap();
    let nmbe = v["cooling_nmbe_pct"].as_f64().unwrap();
    let t_rmse = v["t_rmse_k"].as_f64().unwrap();
    assert!(
        cv <= 15.0,
        "hourly cooling CV(RMSE) {cv:.1} % above 15 %: {report}"
    );
    assert!(
        nmbe.abs() <= 5.0,
        "cooling NMBE {nmbe:.1} % beyond ±5 %: {report}"
    );
    assert!(
        t_rmse <= 0.5,
        "zone temperature RMSE {t_rmse:.2} K above 0.5 K: {report}"
    );
    assert_eq!(report["goals_met"], true, "{report}");
    let base = report["base_validation"]["cooling_cv_rmse_pct"].as_f64().unwrap();
    assert!(
        cv < base / 2.0,
        "the fit at least halves the base's {base:.1} %: {report}"
    );
    // The comfort models take the mean radiant temperature: the base lab's surfaces sit about
    // a kelvin below EnergyPlus's, the fitted ones within the air temperature's goal.
    let mrt = v["t_mrt_rmse_k"].as_f64().unwrap();
    let base_mrt = report["base_validation"]["t_mrt_rmse_k"].as_f64().unwrap();
    assert!(
        mrt <= 0.5 && mrt < base_mrt / 2.0,
        "mean radiant temperature RMSE {mrt:.2} K (base {base_mrt:.2} K): {report}"
    );
    // Held at 24 °C / 60 %, the rule the lab runs: the base lab is about 12 % low, the fitted
    // one within 2 % on the validation days, so that savings against that rule are not inflated.
    let held = report["operation_validation"]["cooling_nmbe_pct"]
        .as_f64()
        .unwrap();
    let base_held = report["operation_base_validation"]["cooling_nmbe_pct"]
        .as_f64()
        .unwrap();
    assert!(
        held.abs() <= 2.0 && held.abs() < base_held.abs() / 2.0,
        "cooling NMBE at 24 °C / 60 % {held:.1} % (base {base_held:.1} %): {report}"
    );
}
