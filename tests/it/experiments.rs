//! The paper's evaluation at the quick scale: every experiment runs end to end, writes its data,
//! figures and sections, `REPORT.md` puts them together, and the trends the paper claims hold.
//! Exact figures are not asserted; they depend on the scale.

use std::sync::Arc;

use setpoint::agent::oracle::{Command, Oracle, OracleConfig};
use setpoint::agent::setback::{SetbackRule, Unoccupied};
use setpoint::env::building::{BuildingProblem, ComfortSlots};
use setpoint::experiment::{self, report, ExperimentName, Findings, Scale, Settings};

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
        comfort_weight: setpoint::env::building::PAPER_COMFORT_WEIGHT,
        humidity_weight: setpoint::env::building::REALISTIC_HUMIDITY_WEIGHT,
        radiant_feature: false,
    };
    let mut sections = Vec::new();
    let mut findings = Vec::new();
    // The baselines experiment has a test of its own.
    for name in ExperimentName::ALL
        .into_iter()
        .filter(|n| *n != ExperimentName::Baselines)
    {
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

/// Quick settings on the IWEC year where it is present (the synthetic year otherwise).
fn quick_settings(out: &std::path::Path) -> Settings {
    Settings {
        out: out.to_path_buf(),
        scale: Scale::quick(),
        weather: setpoint::sim::data_path::singapore_epw(),
        comfort_data: None,
        comfort: Arc::new(setpoint::comfort::embedded_model().unwrap()),
        seed: 0,
        comfort_weight: setpoint::env::building::PAPER_COMFORT_WEIGHT,
        humidity_weight: setpoint::env::building::REALISTIC_HUMIDITY_WEIGHT,
        radiant_feature: false,
    }
}

/// The baselines experiment at the quick scale writes the table of every controller under every
/// judge, the oracle is not beaten on any test day, and the report carries the goals beside the
/// paper's claims. Asked for the mean radiant temperature, the network learners observe it and
/// the tabular ones keep the other features.
#[test]
fn quick_baselines_table_has_every_controller_under_every_judge() {
    let dir = tempfile::tempdir().unwrap();
    let settings = Settings {
        radiant_feature: true,
        ..quick_settings(dir.path())
    };
    let (section, found) = experiment::run(&settings, ExperimentName::Baselines).unwrap();
    // The quick table, for whoever reads the test's output.
    eprintln!("{}", section.markdown);
    let Findings::Baselines(b) = &found else {
        panic!("baselines wrote {found:?}")
    };
    for (learner, observes) in [
        ("ddpg", true),
        ("dqn", true),
        ("qlearning", false),
        ("sarsa", false),
    ] {
        let policy =
            setpoint::train::PolicyDir::new(dir.path().join(format!("baselines/policy-{learner}-seed0")));
        let features = policy.read_problem().unwrap().problem.features;
        assert_eq!(features.radiant_temperature, observes, "{learner}");
        assert!(
            features.hour_of_day && features.occupancy && features.workday,
            "{learner}"
        );
    }
    assert!(
        section
            .markdown
            .contains("mean radiant temperature for DDPG and DQN"),
        "{}",
        section.markdown
    );
    let network = setpoint::comfort::embedded_model().unwrap();
    let judges = vec![
        "pmv".to_owned(),
        setpoint::comfort::ComfortModel::name(&network).to_owned(),
    ];
    assert_eq!(b.judges, judges);
    let controllers = [
        "fixed",
        "best-fixed",
        "setback",
        "ddpg",
        "ddpgfd",
        "dqn",
        "qlearning",
        "sarsa",
        "mpc",
        "oracle",
    ];
    assert_eq!(
        b.rows.iter().map(|r| r.agent.as_str()).collect::<Vec<_>>(),
        controllers
    );
    for row in &b.rows {
        assert_eq!(row.runs, 1, "{}", row.agent);
        // Keyed in name order.
        let mut sorted = judges.clone();
        sorted.sort();
        assert_eq!(
            row.judges.keys().cloned().collect::<Vec<_>>(),
            sorted,
            "{}",
            row.agent
        );
        assert!(
            row.hvac_kwh.0 > 0.0 && row.mean_reward.0.is_finite(),
            "{}",
            row.agent
        );
        assert!(
            ["fixed", "best-fixed", "setback"]
                .iter()
                .all(|rule| row.hvac_vs_rule_pct.contains_key(*rule)),
            "{}",
            row.agent
        );
        assert!((0.0..=1.0).contains(&row.occupied_humidity_violation_share.0));
        // A room held at one clamped humidity has a mean equal to its maximum up to rounding.
        assert!(
            row.max_rh_in_pct.0 >= row.mean_rh_in_pct.0 - 1e-9,
            "{}: max {} < mean {}",
            row.agent,
            row.max_rh_in_pct.0,
            row.mean_rh_in_pct.0
        );
    }
    assert!(b
        .row("best-fixed")
        .unwrap()
        .parameters
        .as_deref()
        .unwrap()
        .contains("°C"));
    assert!(b
        .row("setback")
        .unwrap()
        .parameters
        .as_deref()
        .unwrap()
        .contains("occupied"));
    assert_eq!(b.slack.days, 10);
    assert_eq!(b.slack.days_beaten_by_a_learner, 0, "{:?}", b.slack);
    assert_eq!(b.slack.days_beaten, 0, "{:?}", b.slack);
    assert!(b.slack.min >= -1e-9, "{:?}", b.slack);
    // Per day, from the CSV: the oracle's column is at least every other run's.
    let days = std::fs::read_to_string(dir.path().join("baselines/baselines_days.csv")).unwrap();
    let mut lines = days.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let oracle = header.iter().position(|h| *h == "oracle").unwrap();
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        for (k, name) in header.iter().enumerate().skip(1) {
            assert!(
                v[oracle] >= v[k] - 1e-6,
                "test day {}: oracle {} < {name} {}",
                v[0],
                v[oracle],
                v[k]
            );
        }
        rows += 1;
    }
    assert_eq!(rows, 10);
    // The table: a line per controller, a column per judge.
    for name in controllers {
        assert!(section.markdown.contains(&format!("| {name}")), "{name}");
    }
    for judge in &judges {
        assert!(
            section
                .markdown
                .contains(&format!("occupied violations ({judge})")),
            "{judge}"
        );
    }
    // The oracle starts from the mpc's days too: the mpc reaches at most all of its gap.
    let mpc = b.mpc_gap_closed.unwrap();
    assert!(
        mpc <= 1.0 + 1e-9 && b.ddpg_gap_closed_to_mpc.unwrap().is_finite(),
        "{mpc}"
    );
    assert!(
        section.markdown.contains("The mpc closes"),
        "{}",
        section.markdown
    );
    // DDPG from the mpc's demonstrations has its row, its gap and its goals.
    assert!(b.ddpgfd_gap_closed.unwrap().is_finite());
    assert!(
        section
            .markdown
            .contains("DDPG from the mpc's demonstrations (`ddpgfd`) closes"),
        "{}",
        section.markdown
    );
    assert!(
        b.goals
            .iter()
            .any(|g| g.goal.starts_with("DDPG from the mpc's demonstrations closes")),
        "{:?}",
        b.goals
    );
    assert!(dir.path().join("baselines/policy-ddpgfd-seed0").is_dir());
    assert!(b.goals.len() >= 5, "{:?}", b.goals);
    let markdown = report::report_markdown(&settings, &[section], std::slice::from_ref(&found));
    assert!(markdown.contains("### Beside them: the realistic problem"));
    assert!(markdown.contains("closes at least 90 % of the gap"));
    assert!(dir.path().join("baselines/baselines.csv").is_file());
    // The mean test day adds up, hour by hour, to each controller's figures.
    let profile = std::fs::read_to_string(dir.path().join("baselines/day_profile.csv")).unwrap();
    let mut lines = profile.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let hours: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(hours.len(), 24);
    let column_sum = |key: String| -> f64 {
        let k = header
            .iter()
            .position(|h| *h == key)
            .unwrap_or_else(|| panic!("{key}"));
        hours.iter().map(|row| row[k].parse::<f64>().unwrap()).sum()
    };
    for row in &b.rows {
        let kwh = column_sum(format!("{}_kwh", row.agent)) * b.slack.days as f64;
        assert!(
            (kwh - row.hvac_kwh.0).abs() < 0.01 * row.hvac_kwh.0,
            "{}: {kwh}",
            row.agent
        );
        let reward = column_sum(format!("{}_reward", row.agent));
        assert!(
            (reward - row.mean_reward.0).abs() < 1e-3,
            "{}: {reward}",
            row.agent
        );
    }
    for plot in ["day_energy.png", "day_sensation.png"] {
        assert!(dir.path().join("baselines").join(plot).is_file(), "{plot}");
    }
    assert!(markdown.contains("The mean test day"), "{markdown}");
}

/// Plays a test day with a controller; its reward and commands (`None`: the HVAC off).
fn play(
    problem: &BuildingProblem,
    day: u64,
    mut controller: impl FnMut(&BuildingProblem, usize) -> Command,
) -> (f64, Vec<Command>) {
    let mut p = problem.clone();
    p.reset_to_day(day);
    let (mut reward, mut commands) = (0.0, Vec::new());
    for slot in 0.. {
        let command = controller(&p, slot);
        commands.push(command);
        let step = p.step_command(command.map(|a| p.setpoint(&a)));
        reward += p.last_outcome().unwrap().reward;
        if step.done() {
            break;
        }
    }
    (reward, commands)
}

/// On a small case the oracle is never beaten: not by the fixed rule, not by a tuned constant
/// rule, not by a controller handed to it as a warm start, not by a stronger planner's day handed
/// to it.
#[test]
fn the_oracle_is_never_beaten_on_a_small_case() {
    let mut spec = setpoint::train::ProblemSpec::paper(0, "pmv");
    spec.problem.comfort_slots = ComfortSlots::Occupied;
    let problem = spec.build(Arc::new(setpoint::comfort::Pmv)).unwrap();
    let weak = OracleConfig {
        population: 8,
        iterations: 1,
        grid_levels: 3,
        ..OracleConfig::default()
    };
    let strong = OracleConfig {
        horizon: 12,
        population: 24,
        iterations: 3,
        ..OracleConfig::default()
    };
    // Off outside the schedule, pre-cooling two hours ahead.
    let setback_rule = SetbackRule {
        t_set_c: 25.0,
        rh_set_pct: 60.0,
        unoccupied: Unoccupied::Off,
        lead_slots: 4,
    };
    let test_days = problem.config().layout.test_days();
    for &day in &test_days[100..103] {
        let (fixed, fixed_plan) = play(&problem, day, |_, _| Some([24.0, 60.0]));
        let (tuned, tuned_plan) = play(&problem, day, |_, _| Some([25.5, 55.0]));
        let (wander, wander_plan) = play(&problem, day, |_, k| {
            Some([23.0 + 2.5 * ((k as f32) * 0.3).sin(), 50.0 + (k % 7) as f32])
        });
        let (setback, setback_plan) = play(&problem, day, |p, _| {
            setback_rule
                .command_for(p)
                .map(|sp| [sp.t_set_c as f32, sp.rh_set_pct as f32])
        });
        let mut planner = Oracle::new(strong.clone());
        let (planned, planned_plan) = play(&problem, day, |p, _| planner.act(p));
        let warm = [fixed_plan, tuned_plan, wander_plan, setback_plan, planned_plan];
        let mut oracle = Oracle::new(weak.clone());
        let (reward, _) = play(&problem, day, |p, slot| {
            if slot == 0 {
                oracle.start_day(p, &warm);
            }
            oracle.act(p)
        });
        for (name, other) in [
            ("fixed", fixed),
            ("tuned", tuned),
            ("wander", wander),
            ("setback", setback),
            ("planner", planned),
        ] {
            assert!(
                reward >= other - 1e-9,
                "day {day}: oracle {reward} < {name} {other}"
            );
        }
    }
}
