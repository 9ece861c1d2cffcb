//! Integration tests of the comfort models, the data loader and the `setpoint comfort` commands.
//!
//! Tests that need the public data sets find them through [`setpoint::comfort::data_dir`] and
//! skip, saying so on stderr, when they are absent.

use std::path::PathBuf;
use std::process::Command;

use setpoint::comfort::dataset;
use setpoint::comfort::pmv::{pmv_ppd, RangePolicy};
use setpoint::comfort::ComfortInputs;

fn data_file(relative: &str) -> Option<PathBuf> {
    let Some(dir) = setpoint::comfort::data_dir() else {
        eprintln!("SKIPPED: no data directory ($SETPOINT_DATA_DIR, ./data or ../shared/data); {relative} is needed");
        return None;
    };
    let path = dir.join(relative);
    if !path.is_file() {
        eprintln!("SKIPPED: {} is absent", path.display());
        return None;
    }
    Some(path)
}

fn setpoint() -> Command {
    Command::new(env!("CARGO_BIN_EXE_setpoint"))
}

#[test]
fn pmv_matches_the_iso_7730_validation_table() {
    let Some(path) = data_file("comfort-validation/pmv_ppd_iso7730.json") else {
        return;
    };
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let pmv_tolerance = table["tolerance"]["pmv"].as_f64().unwrap();
    let ppd_tolerance = table["tolerance"]["ppd"].as_f64().unwrap();
    let rows = table["data"].as_array().unwrap();
    assert!(rows.len() >= 10);
    for row in rows {
        let input = |name: &str| row["inputs"][name].as_f64().unwrap();
        let inputs = ComfortInputs {
            ta_c: input("tdb"),
            tr_c: input("tr"),
            rh_pct: input("rh"),
            vel_m_s: input("vr"),
            met: input("met"),
            clo: input("clo"),
        };
        let result = pmv_ppd(&inputs, RangePolicy::Enforce).unwrap();
        let expected_pmv = row["outputs"]["pmv"].as_f64().unwrap();
        let expected_ppd = row["outputs"]["ppd"].as_f64().unwrap();
        assert!(
            (result.pmv - expected_pmv).abs() <= pmv_tolerance,
            "{inputs:?}: pmv {} vs {expected_pmv}",
            result.pmv
        );
        assert!(
            (result.ppd - expected_ppd).abs() <= ppd_tolerance,
            "{inputs:?}: ppd {} vs {expected_ppd}",
            result.ppd
        );
    }
}

#[test]
fn loader_keeps_the_complete_rp884_rows() {
    let Some(path) = data_file("ashrae-db2/rp884_measurements.csv.gz") else {
        return;
    };
    let data = dataset::load(&path).unwrap();
    assert_eq!(data.n_rows_read, 25_288);
    assert_eq!(data.records.len(), 18_445);
    assert_eq!(data.n_rows_skipped_missing, 25_288 - 18_445);
    assert_eq!(data.file_sha256.len(), 64);
    assert!(data
        .records
        .iter()
        .all(|r| (-3.0..=3.0).contains(&r.sensation)));
}

#[test]
fn loader_reads_plain_csv_too() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plain.csv");
    std::fs::write(
        &path,
        "building_id,ta,tr,rh,vel,met,clo,thermal_sensation\n7,22,22,50,0.1,1.1,0.5,0\n",
    )
    .unwrap();
    let data = dataset::load(&path).unwrap();
    assert_eq!(data.records.len(), 1);
    assert_eq!(data.records[0].building_id, "7");
}

#[test]
fn cli_pmv_prints_json() {
    let output = setpoint()
        .args([
            "comfort", "pmv", "--ta", "22", "--tr", "22", "--rh", "60", "--vel", "0.1",
        ])
        .args(["--met", "1.2", "--clo", "0.5", "--json"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!((value["pmv"].as_f64().unwrap() - -0.75).abs() < 0.1);
    assert!((value["ppd"].as_f64().unwrap() - 16.9).abs() < 1.0);
}

#[test]
fn cli_pmv_out_of_range_exits_with_status_2() {
    let args = [
        "comfort", "pmv", "--ta", "35", "--tr", "22", "--rh", "50", "--vel", "0.1", "--met", "1.2",
        "--clo", "0.5",
    ];
    let output = setpoint().args(args).output().unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("ta = 35") && stderr.contains("10..=30"),
        "{stderr}"
    );

    let output = setpoint()
        .args(args)
        .arg("--allow-out-of-range")
        .output()
        .unwrap();
    assert!(output.status.success());
}
