//! Integration tests of the comfort models, the data loader and the `setpoint comfort` commands.
//!
//! Tests that need the public data sets find them through [`setpoint::sim::data_path::find`] and
//! skip, saying so on stderr, when they are absent.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use setpoint::comfort::dataset;
use setpoint::comfort::pmv::{pmv_ppd, RangePolicy};
use setpoint::comfort::ComfortInputs;

fn data_file(relative: &str) -> Option<PathBuf> {
    let found = setpoint::sim::data_path::find(relative).filter(|path| path.is_file());
    if found.is_none() {
        eprintln!(
            "SKIPPED: {relative} is not in a data directory ($SETPOINT_DATA_DIR, ./data or ../shared/data)"
        );
    }
    found
}

fn setpoint() -> Command {
    Command::new(env!("CARGO_BIN_EXE_setpoint"))
}

/// `setpoint comfort SUBCOMMAND FLAG PATH` (a data or model file), for the test to add to.
fn comfort(subcommand: &str, flag: &str, path: &Path) -> Command {
    let mut command = setpoint();
    command.args(["comfort", subcommand, flag]).arg(path);
    command
}

/// The JSON file at `path`.
fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The method names of an evaluation report, in order.
fn method_names(report: &serde_json::Value) -> Vec<&str> {
    report["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect()
}

/// The standard error of a command that must have succeeded (the assertion shows it otherwise).
fn succeeded(output: &Output) -> String {
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{stderr}");
    stderr
}

/// The JSON that a command that must have succeeded printed.
fn stdout_json(output: &Output) -> serde_json::Value {
    succeeded(output);
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn pmv_matches_the_iso_7730_validation_table() {
    let Some(path) = data_file("comfort-validation/pmv_ppd_iso7730.json") else {
        return;
    };
    let table = read_json(&path);
    let pmv_tolerance = table["tolerance"]["pmv"].as_f64().unwrap();
    let ppd_tolerance = table["tolerance"]["ppd"].as_f64().unwrap();
    let rows = table["data"].as_array().unwrap();
    assert!(rows.len() >= 10);
    for row in rows {
        let input = |name: &str| row["inputs"][name].as_f64().unwrap();
        let inputs = ComfortInputs::indoors(
            input("tdb"),
            input("tr"),
            input("rh"),
            input("vr"),
            input("met"),
            input("clo"),
        );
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
    assert!(data.records.iter().all(|r| (-3.0..=3.0).contains(&r.sensation)));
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
    let value = stdout_json(&output);
    assert!((value["pmv"].as_f64().unwrap() - -0.75).abs() < 0.1);
    assert!((value["ppd"].as_f64().unwrap() - 16.9).abs() < 1.0);
}

#[test]
fn cli_pmv_out_of_range_exits_with_status_2() {
    let args = [
        "comfort", "pmv", "--ta", "35", "--tr", "22", "--rh", "50", "--vel", "0.1", "--met", "1.2", "--clo",
        "0.5",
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
    succeeded(&output);
}

/// Every `step`-th complete RP-884 row written as a small plain CSV in a new temporary directory,
/// so the command-line tests train quickly in the debug profile.
fn rp884_subset(step: usize) -> Option<(tempfile::TempDir, PathBuf)> {
    let path = data_file("ashrae-db2/rp884_measurements.csv.gz")?;
    let dir = tempfile::tempdir().unwrap();
    let data = dataset::load(&path).unwrap();
    let mut text = String::from("building_id,ta,tr,rh,vel,met,clo,thermal_sensation,t_out,rh_out\n");
    let cell = |value: Option<f64>| value.map(|v| v.to_string()).unwrap_or_default();
    for record in data.records.iter().step_by(step) {
        let i = &record.inputs;
        let (t_out, rh_out) = (cell(i.t_out_c), cell(i.rh_out_pct));
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{},{t_out},{rh_out}\n",
            record.building_id, i.ta_c, i.tr_c, i.rh_pct, i.vel_m_s, i.met, i.clo, record.sensation
        ));
    }
    let subset = dir.path().join("subset.csv");
    std::fs::write(&subset, text).unwrap();
    Some((dir, subset))
}

const QUICK_NETWORK: [&str; 4] = ["--hidden", "5,5", "--max-iterations", "15"];
const QUICK_BASELINES: [&str; 6] = ["--svr-rows", "300", "--gpr-rows", "200", "--forest-trees", "10"];

#[test]
fn cli_evaluate_reports_every_method_and_draws_the_figures() {
    let Some((dir, subset)) = rp884_subset(12) else {
        return;
    };
    let plots = dir.path().join("plots");
    let output = comfort("evaluate", "--data", &subset)
        .args(["--split", "building", "--seed", "0", "--json", "--plots"])
        .arg(&plots)
        .args(QUICK_NETWORK)
        .args(QUICK_BASELINES)
        .output()
        .unwrap();
    let report = stdout_json(&output);
    assert_eq!(report["split"], "building");
    let n_train = report["n_train"].as_u64().unwrap();
    let n_test = report["n_test"].as_u64().unwrap();
    assert_eq!(n_train + n_test, 18_445_u64.div_ceil(12));
    assert_eq!(
        method_names(&report),
        ["bayesian_net", "linear", "svr", "gpr", "ensemble", "pmv"]
    );
    for method in report["methods"].as_array().unwrap() {
        for key in ["mse", "mae", "r2", "accuracy"] {
            assert!(method[key].as_f64().unwrap().is_finite(), "{method}: {key}");
        }
        // Every method must beat a constant guess of 0 by a wide margin or be PMV/linear-like.
        assert!(method["mse"].as_f64().unwrap() < 3.0, "{method}");
    }
    for name in [
        "error_distribution.png",
        "mse_by_method.png",
        "training_curve.png",
    ] {
        let bytes = std::fs::read(plots.join(name)).unwrap();
        assert!(bytes.len() > 5_000 && bytes.starts_with(b"\x89PNG"), "{name}");
    }
}

#[test]
fn cli_cross_validation_scores_every_row_once_and_pools_the_folds() {
    let Some((dir, subset)) = rp884_subset(24) else {
        return;
    };
    let plots = dir.path().join("plots");
    let evaluate = |folds: &str| {
        comfort("evaluate", "--data", &subset)
            .args(["--split", "building", "--folds", folds, "--json", "--plots"])
            .arg(&plots)
            .args(QUICK_NETWORK)
            .args(QUICK_BASELINES)
            .output()
            .unwrap()
    };
    let report = stdout_json(&evaluate("3"));
    let n_rows = 18_445_u64.div_ceil(24);
    assert_eq!(
        (report["split"].as_str(), report["folds"].as_u64()),
        (Some("building"), Some(3))
    );
    assert_eq!(report["n_rows"].as_u64(), Some(n_rows));
    let folds = report["fold_reports"].as_array().unwrap();
    let n_test: Vec<f64> = folds.iter().map(|f| f["n_test"].as_f64().unwrap()).collect();
    assert_eq!(
        n_test.iter().sum::<f64>(),
        n_rows as f64,
        "every row is tested once"
    );
    for fold in folds {
        assert_eq!(
            fold["n_train"].as_u64().unwrap() + fold["n_test"].as_u64().unwrap(),
            n_rows
        );
    }
    let methods = report["methods"].as_array().unwrap();
    let names = method_names(&report);
    assert_eq!(names, ["bayesian_net", "linear", "svr", "gpr", "ensemble", "pmv"]);
    let mut best = 0;
    for (i, method) in methods.iter().enumerate() {
        let fold_mse: Vec<f64> = folds
            .iter()
            .map(|f| f["methods"][i]["mse"].as_f64().unwrap())
            .collect();
        let listed: Vec<f64> = method["fold_mse"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(listed, fold_mse, "{method}");
        if names[i] != "pmv" {
            // Each fold's MSE weighted by its rows is the pooled MSE.
            let pooled: f64 = fold_mse.iter().zip(&n_test).map(|(m, n)| m * n).sum::<f64>() / n_rows as f64;
            let mse = method["mse"].as_f64().unwrap();
            assert!((mse - pooled).abs() < 1e-9, "{method}: {mse} against {pooled}");
        }
        let mean = fold_mse.iter().sum::<f64>() / 3.0;
        let sd = (fold_mse.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        assert!(
            (method["mse_std"].as_f64().unwrap() - sd).abs() < 1e-9,
            "{method}"
        );
        best += method["folds_best"].as_u64().unwrap();
    }
    assert_eq!(best, 3, "one method is the best of each fold");
    let bytes = std::fs::read(plots.join("mse_by_method.png")).unwrap();
    assert!(bytes.len() > 5_000 && bytes.starts_with(b"\x89PNG"));

    for folds in ["1", "100000"] {
        let output = evaluate(folds);
        assert_eq!(output.status.code(), Some(2), "--folds {folds}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains("folds") && stderr.contains("buildings"),
            "{stderr}"
        );
    }
}

/// `setpoint comfort train` of the quick network on `data` into `model`, with `args` besides.
fn train_quickly(data: &Path, model: &Path, args: &[&str]) -> Output {
    comfort("train", "--data", data)
        .args(args)
        .arg("--out")
        .arg(model)
        .args(QUICK_NETWORK)
        .output()
        .unwrap()
}

#[test]
fn cli_train_predict_and_score_a_saved_model() {
    let Some((dir, subset)) = rp884_subset(10) else {
        return;
    };
    let model = dir.path().join("model.json");
    succeeded(&train_quickly(&subset, &model, &["--seed", "3"]));
    let saved = read_json(&model);
    assert_eq!(saved["format_version"], 2);
    assert_eq!(saved["config"]["seed"], 3);
    let members = saved["members"].as_array().unwrap();
    assert_eq!(
        members.len(),
        saved["config"]["committee_size"].as_u64().unwrap() as usize
    );
    assert_eq!(members[1]["seed"], 4);
    assert_eq!(saved["provenance"]["data_sha256"].as_str().unwrap().len(), 64);

    let predict = |ta: &str| -> f64 {
        let output = comfort("predict", "--model", &model)
            .args(["--ta", ta, "--rh", "50", "--json"])
            .output()
            .unwrap();
        let value = stdout_json(&output);
        assert_eq!(value["inputs"]["clo"], 0.5);
        value["sensation"].as_f64().unwrap()
    };
    assert!(predict("28") > predict("20") + 0.5);

    let output = comfort("evaluate", "--model", &model)
        .arg("--data")
        .arg(&subset)
        .arg("--json")
        .output()
        .unwrap();
    let report = stdout_json(&output);
    assert_eq!(method_names(&report), ["bayesian_net", "pmv"]);
    assert_eq!(report["n_test"].as_u64().unwrap(), 18_445_u64.div_ceil(10));
}

#[test]
fn cli_network_with_the_outdoor_air_needs_it() {
    let Some((dir, subset)) = rp884_subset(10) else {
        return;
    };
    let model = dir.path().join("t_out.json");
    let output = train_quickly(&subset, &model, &["--t-out-input", "--rh-out-input"]);
    let stderr = succeeded(&output);
    assert!(stderr.contains("have an outdoor air temperature"), "{stderr}");
    assert!(stderr.contains("have an outdoor relative humidity"), "{stderr}");
    let saved = read_json(&model);
    let names = saved["input_names"].as_array().unwrap();
    assert_eq!(names[names.len() - 2..], ["t_out", "rh_out"]);
    assert_eq!(saved["layer_sizes"][0], 8);

    let predict = |outdoor: &[&str]| {
        comfort("predict", "--model", &model)
            .args(["--ta", "25", "--rh", "60", "--json"])
            .args(outdoor)
            .output()
            .unwrap()
    };
    for (outdoor, missing) in [(&["--rh-out", "80"], "--t-out"), (&["--t-out", "30"], "--rh-out")] {
        let refused = predict(outdoor);
        assert_eq!(refused.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(stderr.contains(&format!("give it with {missing}")), "{stderr}");
    }
    let sensation = |output: Output| -> f64 {
        let value = stdout_json(&output);
        value["sensation"].as_f64().unwrap()
    };
    let (cool, hot) = (
        sensation(predict(&["--t-out", "12", "--rh-out", "80"])),
        sensation(predict(&["--t-out", "34", "--rh-out", "80"])),
    );
    assert!(cool.is_finite() && hot.is_finite() && cool != hot, "{cool} {hot}");

    let output = comfort("evaluate", "--model", &model)
        .arg("--json")
        .arg("--data")
        .arg(&subset)
        .output()
        .unwrap();
    let report = stdout_json(&output);
    assert!(report["n_filled_inputs"].as_u64().is_some(), "{report}");

    // A file without outdoor temperatures cannot train a network that takes them, and nothing
    // is written.
    let plain = dir.path().join("plain.csv");
    std::fs::write(
        &plain,
        "building_id,ta,tr,rh,vel,met,clo,thermal_sensation\n1,22,22,50,0.1,1.1,0.5,0\n",
    )
    .unwrap();
    let refused = dir.path().join("refused.json");
    let output = comfort("train", "--data", &plain)
        .args(["--t-out-input", "--out"])
        .arg(&refused)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("`t_out` column"));
    assert!(!refused.exists());
}

#[test]
fn cli_refuses_a_corrupt_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("broken.json");
    std::fs::write(&model, r#"{"format_version": 1}"#).unwrap();
    let output = comfort("predict", "--model", &model)
        .args(["--ta", "22", "--rh", "50"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("is not a comfort network"));
}

fn committed_model() -> setpoint::comfort::BayesNet {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/comfort_bayes_net.json");
    setpoint::comfort::BayesNet::load(&path).unwrap()
}

#[test]
fn committed_model_loads_and_drives_the_control_comfort() {
    use setpoint::comfort::{ComfortModel, ControlComfort, ControlComfortConfig, OutdoorAir};
    let net = committed_model();
    assert_eq!(net.training.n_train, 18_445);
    assert_eq!(net.members.len(), net.config.committee_size);
    assert_eq!(net.name(), "bayesian_net");
    let comfort = ControlComfort::new(std::sync::Arc::new(net), ControlComfortConfig::default());
    let outdoor = OutdoorAir {
        t_c: 30.0,
        rh_pct: 80.0,
    };
    let cool = comfort.sensation(20.0, 50.0, None, outdoor);
    let neutral = comfort.sensation(24.0, 50.0, None, outdoor);
    let warm = comfort.sensation(29.0, 60.0, None, outdoor);
    assert!(cool < neutral && neutral < warm, "{cool} {neutral} {warm}");
    assert!((-3.5..3.5).contains(&cool) && (-3.5..3.5).contains(&warm));
}

#[test]
fn committed_outdoor_models_take_the_outdoor_air_and_need_it() {
    use setpoint::comfort::bayes_net::{RH_OUT_INPUT_NAME, T_OUT_INPUT_NAME};
    use setpoint::comfort::{BayesNet, ComfortModel};
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let office = ComfortInputs {
        t_out_c: Some(31.0),
        rh_out_pct: Some(75.0),
        ..ComfortInputs::indoors(25.0, 25.0, 60.0, 0.1, 1.1, 0.5)
    };
    for (file, takes) in [
        ("comfort_bayes_net_t_out.json", &[T_OUT_INPUT_NAME][..]),
        (
            "comfort_bayes_net_outdoor.json",
            &[T_OUT_INPUT_NAME, RH_OUT_INPUT_NAME][..],
        ),
        (
            "comfort_bayes_net_outdoor_monotone.json",
            &[T_OUT_INPUT_NAME, RH_OUT_INPUT_NAME][..],
        ),
    ] {
        let net = BayesNet::load(&models.join(file)).unwrap();
        assert_eq!(net.training.n_train, 18_445, "{file}");
        assert_eq!(&net.input_names[6..], takes, "{file}");
        assert_eq!(net.missing_input(&office), None, "{file}");
        let sensation = net.sensation(&office);
        assert!((-3.0..3.0).contains(&sensation), "{file}: {sensation}");
        let indoors_only = ComfortInputs {
            t_out_c: None,
            rh_out_pct: None,
            ..office
        };
        assert_eq!(
            net.missing_input(&indoors_only).map(|input| input.name),
            Some(T_OUT_INPUT_NAME)
        );
        let no_rh_out = ComfortInputs {
            rh_out_pct: None,
            ..office
        };
        let needs_rh_out = takes.contains(&RH_OUT_INPUT_NAME);
        assert_eq!(net.missing_input(&no_rh_out).is_some(), needs_rh_out, "{file}");
    }
}

#[test]
fn the_default_network_is_monotone_and_the_paper_network_is_not() {
    use setpoint::comfort::monotonicity::{check, Grid};
    let grid = Grid::indoor();
    let default = check(&setpoint::comfort::embedded_model().unwrap(), &grid);
    assert!(default.checked > 4_000_000, "{}", default.checked);
    assert_eq!(default.violations, 0, "{default:?}");
    assert!(default.worst.is_none());
    // The paper's unconstrained network: humid air "feels cooler" at 25 °C, among others.
    let paper = check(&setpoint::comfort::embedded_paper_model().unwrap(), &grid);
    assert_eq!(paper.checked, default.checked);
    assert!(paper.violations > 0 && paper.by_input["rh"] > 0, "{paper:?}");
    let worst = paper.worst.unwrap();
    assert!(worst.change * f64::from(worst.direction) < 0.0, "{worst:?}");
    let by_name = setpoint::comfort::by_name("bayesian_net_paper").unwrap();
    assert_eq!(by_name.name(), "bayesian_net_paper");
    assert_eq!(
        setpoint::comfort::by_name("bayesian_net").unwrap().name(),
        "bayesian_net"
    );
}

#[test]
fn the_committed_monotone_outdoor_network_is_monotone_in_the_indoor_inputs() {
    use setpoint::comfort::monotonicity::{check, Grid};
    use setpoint::comfort::BayesNet;
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let net = BayesNet::load(&models.join("comfort_bayes_net_outdoor_monotone.json")).unwrap();
    // Training checked the whole grid; here every other temperature and humidity of it.
    assert_eq!(
        net.metrics.get("monotonicity_violations"),
        Some(&0.0),
        "{:?}",
        net.metrics
    );
    let coarse = |names: &[String]| {
        let mut grid = Grid::for_inputs(names);
        for axis in grid
            .axes
            .iter_mut()
            .filter(|a| matches!(a.name, "ta" | "tr" | "rh"))
        {
            axis.values = axis.values.iter().step_by(2).copied().collect();
        }
        grid
    };
    let result = check(&net, &coarse(&net.input_names));
    assert!(result.checked > 4_000_000, "{}", result.checked);
    assert_eq!(result.violations, 0, "{result:?}");
    // Its unconstrained counterpart on the same grid is not monotone.
    let free = BayesNet::load(&models.join("comfort_bayes_net_outdoor.json")).unwrap();
    assert!(check(&free, &coarse(&free.input_names)).violations > 0);
}

#[test]
fn the_committed_default_network_is_additive_monotone_and_a_plane_in_the_room() {
    use setpoint::comfort::monotonicity::{check, Grid};
    use setpoint::comfort::ComfortModel;
    let net = committed_model();
    assert_eq!(net, setpoint::comfort::embedded_model().unwrap());
    assert_eq!(net.training.n_train, 18_445);
    assert_eq!(net.config.additive_inputs, ["vel", "met"]);
    assert!(net.config.linear_skip && net.config.monotone);
    let result = check(&net, &Grid::indoor());
    assert!(result.checked > 4_000_000, "{}", result.checked);
    assert_eq!(result.violations, 0, "{result:?}");
    // The air temperature and the humidity enter through the plane alone: a step in one does
    // not depend on the other.
    let at = |ta: f64, rh: f64| net.sensation(&ComfortInputs::indoors(ta, ta, rh, 0.1, 1.1, 0.5));
    let (dry, humid) = (at(26.0, 40.0) - at(24.0, 40.0), at(26.0, 70.0) - at(24.0, 70.0));
    assert!(dry > 0.1 && (dry - humid).abs() < 1e-9, "{dry} vs {humid}");
    assert!(at(25.0, 70.0) >= at(25.0, 40.0));
}

#[test]
fn the_default_set_point_bounds_lie_in_the_training_support() {
    use setpoint::env::building::BuildingProblemConfig;
    let net = setpoint::comfort::embedded_model().unwrap();
    let problem = BuildingProblemConfig::default();
    let ((t_low, t_high), (rh_low, rh_high)) = (problem.t_set_bounds_c, problem.rh_set_bounds_pct);
    let at = |ta: f64, rh: f64| {
        let inputs = ComfortInputs::indoors(ta, ta, rh, problem.air_speed_m_s, problem.met, problem.clo);
        net.support_check(&inputs)
            .expect("the committed model records its support")
    };
    let mut checked = 0;
    for i in 0..=24 {
        for j in 0..=16 {
            let ta = t_low + (t_high - t_low) * f64::from(i) / 24.0;
            let rh = rh_low + (rh_high - rh_low) * f64::from(j) / 16.0;
            let check = at(ta, rh);
            assert!(check.in_support, "{ta} °C, {rh} %: {check:?}");
            checked += 1;
        }
    }
    assert_eq!(checked, 25 * 17);
    // Beyond the data: saturated air, a hot room, the ISO 7730 limits of clothing and activity.
    assert!(!at(25.0, 97.0).in_support);
    assert!(!at(36.0, 60.0).in_support);
    let extreme = ComfortInputs::indoors(24.0, 24.0, 50.0, 0.1, 3.5, 1.9);
    let check = net.support_check(&extreme).unwrap();
    assert!(
        !check.in_support && check.outside_ranges == ["met", "clo"],
        "{check:?}"
    );
    // Inside every range but where no occupant was surveyed: heavy clothing in a hot humid room.
    let unsurveyed = ComfortInputs::indoors(34.0, 34.0, 80.0, 0.1, 1.1, 1.7);
    let check = net.support_check(&unsurveyed).unwrap();
    assert!(check.outside_ranges.is_empty() && !check.in_support, "{check:?}");
}

#[test]
fn cli_reports_monotonicity_and_support() {
    let Some((dir, subset)) = rp884_subset(25) else {
        return;
    };
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let violations = |file: &str| -> u64 {
        let output = comfort("evaluate", "--model", &models.join(file))
            .arg("--data")
            .arg(&subset)
            .arg("--json")
            .output()
            .unwrap();
        let report = stdout_json(&output);
        assert!(report["monotonicity"]["checked"].as_u64().unwrap() > 4_000_000);
        report["monotonicity"]["violations"].as_u64().unwrap()
    };
    assert_eq!(violations("comfort_bayes_net.json"), 0);
    assert!(violations("comfort_bayes_net_paper.json") > 0);

    let model = dir.path().join("model.json");
    let output = train_quickly(&subset, &model, &["--json"]);
    let summary = stdout_json(&output);
    assert_eq!(summary["monotone"], true);
    assert_eq!(summary["monotonicity"]["violations"], 0, "{summary}");
    assert!(summary["monotonicity"]["worst"].is_null());
    let saved = read_json(&model);
    assert_eq!(saved["config"]["monotone"], true);
    assert_eq!(saved["metrics"]["monotonicity_violations"], 0.0);

    // With the linear skip: one more weight per input, still monotone on the grid.
    let skip = dir.path().join("skip.json");
    let summary = stdout_json(&train_quickly(&subset, &skip, &["--json", "--linear-skip"]));
    assert_eq!(summary["monotonicity"]["violations"], 0, "{summary}");
    let with_skip = read_json(&skip);
    assert_eq!(with_skip["config"]["linear_skip"], true);
    let weights = |file: &serde_json::Value| file["members"][0]["weights"].as_array().unwrap().len();
    assert_eq!(weights(&with_skip), weights(&saved) + 6);

    let predict = |rh: &str| {
        let output = comfort("predict", "--model", &models.join("comfort_bayes_net.json"))
            .args(["--ta", "25", "--rh", rh, "--json"])
            .output()
            .unwrap();
        stdout_json(&output)
    };
    let (usual, saturated) = (predict("50"), predict("98"));
    assert_eq!(usual["in_support"], true, "{usual}");
    assert_eq!(saturated["in_support"], false, "{saturated}");
    assert_eq!(saturated["support"]["outside_ranges"][0], "rh");
    assert!(saturated["sensation"].as_f64().unwrap() >= usual["sensation"].as_f64().unwrap());
}

#[test]
fn predict_takes_the_embedded_networks_by_name() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let predict = |model: &Path| {
        let output = comfort("predict", "--model", model)
            .args(["--ta", "25", "--rh", "80", "--json"])
            .output()
            .unwrap();
        stdout_json(&output)
    };
    let by_name = predict(Path::new("bayesian_net"));
    let by_file = predict(&models.join("comfort_bayes_net.json"));
    assert_eq!(by_name["model"], "bayesian_net");
    assert_eq!(by_name["sensation"], by_file["sensation"]);
    let paper = predict(Path::new("bayesian_net_paper"));
    assert_eq!(paper["model"], "bayesian_net_paper");
    assert_eq!(
        paper["sensation"],
        predict(&models.join("comfort_bayes_net_paper.json"))["sensation"]
    );
    // The paper's network has humid air feel cooler; the default does not.
    assert!(
        paper["sensation"].as_f64() < by_name["sensation"].as_f64(),
        "{paper} {by_name}"
    );
    let output = comfort("predict", "--model", Path::new("no_such_network"))
        .args(["--ta", "25", "--rh", "50"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&output.stderr).contains("no_such_network"),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
