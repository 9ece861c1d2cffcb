//! The paper's evaluation at the quick scale: every experiment runs end to end, writes its data,
//! figures and sections, `REPORT.md` puts them together, and the trends the paper claims hold.
//! Exact figures are not asserted; they depend on the scale.

use std::sync::Arc;

use setpoint::experiment::{self, report, ExperimentName, Scale, Settings};

#[test]
fn quick_experiments_write_the_report_and_the_trends_hold() {
    let dir = tempfile::tempdir().unwrap();
    let weather = setpoint::sim::data_path::singapore_epw();
    if weather.is_none() {
        eprintln!("NOTE: the IWEC weather file is absent; the control experiments run on the synthetic year");
    }
    let comfort_data = setpoint::comfort::dataset::rp884_measurements_path();
    if comfort_data.is_none() {
        eprintln!("SKIPPED (comfort experiment only): the RP-884 records are absent");
    }
    let settings = Settings {
        out: dir.path().to_path_buf(),
        scale: Scale::quick(),
        weather,
        comfort_data: comfort_data.clone(),
        comfort: Arc::new(setpoint::comfort::embedded_model().unwrap()),
        seed: 0,
    };
    let mut sections = Vec::new();
    let mut findings = Vec::new();
    for name in ExperimentName::ALL {
        let (section, found) = experiment::run(&settings, name).unwrap();
        assert!(dir.path().join(name.as_str()).join("section.md").is_file());
        sections.push(section);
        findings.push(found);
    }
    let markdown = report::report_markdown(&settings, &sections, &findings);

    // Every figure the report embeds exists and is a real image.
    let mut figures = 0;
    for link in markdown.split("](").skip(1) {
        let target = &link[..link.find(')').unwrap()];
        let path = dir.path().join(target);
        assert!(path.is_file(), "the report links {target}, which was not written");
        if target.ends_with(".png") {
            figures += 1;
            assert!(
                std::fs::metadata(&path).unwrap().len() > 5_000,
                "{target} is too small to be a plot"
            );
        }
    }
    let expected_figures = if comfort_data.is_some() {
        6 + 1 + 4 + 2 + 4
    } else {
        1 + 4 + 2 + 4
    };
    assert_eq!(figures, expected_figures, "figures embedded in the report");
    for csv in [
        "threshold/threshold.csv",
        "weight/weight.csv",
        "methods/methods.csv",
        "convergence/convergence.csv",
    ] {
        let text = std::fs::read_to_string(dir.path().join(csv)).unwrap();
        assert!(text.lines().count() > 1, "{csv} has no rows");
    }
    assert!(markdown.contains("## The paper's claims, side by side"));

    // Every learner deployed the best policy of its validation checks.
    for policy in ["policy-ddpg-seed0", "policy-dqn-seed0", "policy-ddpg_tuned-seed0"] {
        let path = dir.path().join("methods").join(policy).join("selection.json");
        let record: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let checks = record["checks"].as_array().unwrap();
        assert!(checks.len() >= 2, "{policy}: {checks:?}");
        let best = checks
            .iter()
            .map(|c| c["mean_return"].as_f64().unwrap())
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(record["chosen"]["mean_return"].as_f64(), Some(best), "{policy}");
    }

    // The trends, not the numbers.
    let checks = report::trend_checks(&findings);
    assert_eq!(checks.len(), 4, "{checks:?}");
    for check in &checks {
        assert!(check.holds, "{}: {}", check.trend, check.measured);
    }
}
