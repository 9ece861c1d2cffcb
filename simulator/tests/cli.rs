//! The `setpoint-sim` command line, run as a process.

use std::process::Command;

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_setpoint-sim"))
}

#[test]
fn simulate_prints_one_json_object_with_the_totals() {
    let out = sim()
        .args([
            "simulate", "--hours", "48", "--t-set", "24", "--rh-set", "60", "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "hvac_kwh",
        "hvac_kwh_per_m2",
        "cooling_load_kwh",
        "heating_kwh",
        "mean_t_in",
        "mean_rh_in",
        "floor_area_m2",
        "slots",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["slots"], 96);
    assert_eq!(v["floor_area_m2"], 307.0);
    assert!(v["hvac_kwh"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_malformed_weather_file_is_named_with_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.epw");
    std::fs::write(&path, "LOCATION,X,-,Y,src,1,north,2,3,4\n").unwrap();
    let out = sim().args(["simulate", "--weather"]).arg(&path).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 1") && err.contains("latitude"), "{err}");
}

#[test]
fn a_bad_building_file_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("b.toml");
    let text = setpoint_sim::building::PAPER_LAB_TOML.replace("floor_area_m2 = 307.0", "floor_area_m2 = 0.0");
    std::fs::write(&path, text).unwrap();
    let out = sim()
        .args(["simulate", "--hours", "1", "--building"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("geometry.floor_area_m2"), "{err}");
}

#[test]
fn run_rejects_bad_arguments_before_touching_the_database() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("x.db");
    let url = format!("sqlite://{}", db.display());
    let out = sim()
        .args(["run", "--database-url", &url, "--zones", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--zones"));
    assert!(!db.exists(), "no database file is created for a rejected run");
}

#[test]
fn run_over_sqlite_holds_without_a_controller() {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("run.db").display());
    let out = sim()
        .args([
            "run",
            "--database-url",
            &url,
            "--hours",
            "1",
            "--setpoint-timeout-s",
            "0.05",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["slots"], 2);
    assert_eq!(v["held"], 2);
    // Run again: everything is committed, so it resumes at the end and does nothing more.
    let again = sim()
        .args(["run", "--database-url", &url, "--hours", "1", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(
        (v["resumed"].as_bool(), v["slots"].as_u64()),
        (Some(true), Some(0))
    );
}

#[test]
fn simulate_with_a_setback_saves_energy_and_a_bad_setback_is_named() {
    let hvac_kwh = |extra: &[&str]| {
        let out = sim()
            .args(["simulate", "--hours", "72", "--json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (
            v["hvac_kwh"].as_f64().unwrap(),
            v["heating_kwh"].as_f64().unwrap(),
        )
    };
    let (held, _) = hvac_kwh(&[]);
    let (warm, warm_heat) = hvac_kwh(&["--setback", "30/80"]);
    let (off, off_heat) = hvac_kwh(&["--setback", "off"]);
    assert!(off < warm && warm < held, "off {off}, 30/80 {warm}, held {held}");
    assert_eq!((warm_heat, off_heat), (0.0, 0.0));
    let out = sim().args(["simulate", "--setback", "30"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("T/RH") && err.contains("off"), "{err}");
    // The calibration's normal operation is a set-point pair too, checked before anything runs.
    let out = sim()
        .args(["calibrate", "--out", "never.toml", "--operation", "24"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--operation") && err.contains("T/RH"), "{err}");
    assert!(!std::path::Path::new("never.toml").exists());
}
