//! Integration tests of the building decision problem and the `train`/`evaluate` commands, with a
//! test PMV as comfort model. The ignored tests measure the goals and the building benchmark:
//! `cargo test --release --test building -- --ignored --nocapture`.

mod support;

use clap::Parser;
use setpoint::cli::evaluate::EvaluateArgs;
use setpoint::cli::train::TrainArgs;
use setpoint::cli::{Cli, Command};
use setpoint::comfort::ComfortInputs;
use setpoint::env::metrics::BuildingMetrics;

fn train_args(args: &[&str]) -> TrainArgs {
    let mut full = vec!["setpoint", "train"];
    full.extend_from_slice(args);
    match Cli::try_parse_from(full).unwrap().command {
        Command::Train(t) => t,
        other => panic!("{other:?}"),
    }
}

fn evaluate_args(args: &[&str]) -> EvaluateArgs {
    let mut full = vec!["setpoint", "evaluate"];
    full.extend_from_slice(args);
    match Cli::try_parse_from(full).unwrap().command {
        Command::Evaluate(e) => e,
        other => panic!("{other:?}"),
    }
}

fn evaluate(args: &[&str]) -> BuildingMetrics {
    evaluate_args(args).run_with(support::comfort()).unwrap()
}

#[test]
fn test_pmv_matches_iso7730_reference_values() {
    // ISO 7730 table D.1, first row: 22 °C, 22 °C, 0.1 m/s, 60 %, 1.2 met, 0.5 clo → PMV −0.75.
    let m = support::TestPmv;
    let inputs = ComfortInputs {
        ta_c: 22.0,
        tr_c: 22.0,
        rh_pct: 60.0,
        vel_m_s: 0.1,
        met: 1.2,
        clo: 0.5,
    };
    let pmv = setpoint::comfort::ComfortModel::sensation(&m, &inputs);
    assert!((pmv + 0.75).abs() < 0.02, "{pmv}");
}

#[test]
fn fixed_rule_evaluates_with_sane_figures() {
    let metrics = evaluate(&["--agent", "fixed", "--hours", "48", "--json"]);
    assert_eq!(metrics.episodes, 2);
    assert_eq!(metrics.slots, 96);
    assert!(metrics.hvac_kwh > 0.0);
    assert!(metrics.mean_reward < 0.0);
    assert!((metrics.mean_t_set_c - 24.0).abs() < 1e-9);
    assert!((0.0..=1.0).contains(&metrics.violation_share));
    assert!(metrics.mean_ppd >= 5.0);
}

#[test]
fn every_learner_trains_saves_and_evaluates() {
    for agent in ["ddpg", "dqn", "qlearning", "sarsa"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        train_args(&["--agent", agent, "--hours", "48", "--seed", "1", "--out", out])
            .run_with(support::comfort())
            .unwrap();
        assert!(dir.path().join("training_curve.csv").exists());
        let curve = std::fs::read_to_string(dir.path().join("training_curve.csv")).unwrap();
        assert_eq!(curve.lines().count(), 3, "{agent}: header and two episodes");
        let metrics = evaluate(&["--agent", agent, "--policy", out, "--hours", "24"]);
        assert_eq!(metrics.agent, agent);
        assert_eq!(metrics.slots, 48);
    }
}

#[test]
fn ddpg_training_resumes_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    train_args(&["--agent", "ddpg", "--hours", "24", "--out", out])
        .run_with(support::comfort())
        .unwrap();
    train_args(&["--agent", "ddpg", "--hours", "72", "--out", out, "--resume"])
        .run_with(support::comfort())
        .unwrap();
    let curve = std::fs::read_to_string(dir.path().join("training_curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), 4, "{curve}");
    let header: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("agent.json")).unwrap()).unwrap();
    assert_eq!(header["progress"]["episodes"], 3);
    assert_eq!(header["config"]["tau"], 0.001);
}

#[test]
fn bad_configuration_fails_before_training_and_says_what_to_fix() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let out = out.to_str().unwrap();
    let error = train_args(&["--agent", "ddpg", "--beta=-1", "--out", out])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(format!("{error:#}").contains("--beta"), "{error:#}");
    let error = train_args(&["--agent", "ddpg", "--t-set-bounds", "30..18", "--out", out])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(
        format!("{error:#}").contains("temperature set-point bounds"),
        "{error:#}"
    );
    assert!(
        !std::path::Path::new(out).exists(),
        "nothing written before validation"
    );

    let unknown = Cli::try_parse_from(["setpoint", "train", "--agent", "ppo", "--out", out]).unwrap_err();
    assert!(unknown.to_string().contains("ppo"), "{unknown}");

    let error = evaluate_args(&["--agent", "ddpg"])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(format!("{error:#}").contains("--policy"), "{error:#}");
    let error = evaluate_args(&["--agent", "ddpg", "--policy", out])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(format!("{error:#}").contains("never"), "{error:#}");
}

#[test]
fn oracle_beats_the_fixed_rule_on_a_test_day() {
    let fixed = evaluate(&["--agent", "fixed", "--hours", "24"]);
    let oracle = evaluate(&[
        "--agent",
        "oracle",
        "--hours",
        "24",
        "--oracle-population",
        "32",
        "--oracle-iterations",
        "3",
    ]);
    assert!(
        oracle.mean_reward > fixed.mean_reward,
        "oracle {} vs fixed {}",
        oracle.mean_reward,
        fixed.mean_reward
    );
}
