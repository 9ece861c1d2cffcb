//! Integration tests of the building decision problem and the `train`/`evaluate` commands, with a
//! test PMV as comfort model. The ignored tests measure the goals and the building benchmark:
//! `cargo test --release --test it building:: -- --ignored --nocapture`.

use crate::support;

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
        t_out_c: None,
        rh_out_pct: None,
    };
    let pmv = setpoint::comfort::ComfortModel::sensation(&m, &inputs);
    assert!((pmv + 0.75).abs() < 0.02, "{pmv}");
}

#[test]
fn the_trace_of_an_evaluation_holds_its_slots_and_adds_up_to_its_figures() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("setback.csv");
    let metrics = evaluate(&[
        "--agent",
        "setback",
        "--comfort-slots",
        "occupied",
        "--hours",
        "48",
        "--trace",
        path.to_str().unwrap(),
    ]);
    let trace = support::Trace::read(&path);
    assert_eq!(trace.rows.len(), metrics.slots);
    let kwh = trace.sum("hvac_kwh");
    assert!(
        (kwh - metrics.hvac_kwh).abs() < 1e-3,
        "{kwh} against {}",
        metrics.hvac_kwh
    );
    // The set-back rule is off in the small hours, on while the lab is occupied.
    let at = |hour: &str| trace.rows.iter().find(|r| trace.get(r, "hour") == hour).unwrap();
    assert_eq!(trace.get(at("3.0"), "hvac_on"), "0");
    assert_eq!(trace.get(at("12.0"), "hvac_on"), "1");
    assert!(!dir.path().join("setback.csv.partial").exists());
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
    assert!((0.0..=1.0).contains(&metrics.humidity_violation_share));
    assert!(metrics.mean_rh_in_pct > 30.0 && metrics.max_rh_in_pct >= metrics.mean_rh_in_pct);
    assert!(
        (0.005..0.02).contains(&metrics.mean_humidity_ratio),
        "{metrics:?}"
    );
}

#[test]
fn a_humid_set_point_breaks_the_humidity_limit_and_a_dry_one_keeps_it() {
    let humid = evaluate(&["--agent", "fixed", "--fixed-setpoint", "25,80", "--hours", "48"]);
    let dry = evaluate(&["--agent", "fixed", "--fixed-setpoint", "24,50", "--hours", "48"]);
    assert!(humid.occupied_humidity_violation_share > 0.5, "{humid:?}");
    assert!(humid.mean_humidity_ratio > 0.012, "{humid:?}");
    assert!(dry.occupied_humidity_violation_share < 0.05, "{dry:?}");
    assert!(dry.max_rh_in_pct < humid.max_rh_in_pct);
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
fn training_deploys_the_best_checked_policy_and_records_the_checks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let selection = ["--select-every", "1", "--select-from", "1", "--select-days", "2"];
    let mut args = vec!["--agent", "ddpg", "--hours", "96", "--out", out];
    args.extend(selection);
    train_args(&args).run_with(support::comfort()).unwrap();
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("selection.json")).unwrap()).unwrap();
    let checks = record["checks"].as_array().unwrap();
    assert_eq!(
        checks.len(),
        4,
        "one check after each of the four episodes: {record}"
    );
    let best = checks
        .iter()
        .map(|c| c["mean_return"].as_f64().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(record["chosen"]["mean_return"].as_f64(), Some(best));
    assert_eq!(record["validation_days"].as_array().unwrap().len(), 2);
    assert_eq!(record["config"]["every_episodes"], 1);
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

/// A day of DDPG trained into `dir/start`: the policy the fine-tuning tests start from.
fn a_day_of_ddpg(dir: &std::path::Path) -> std::path::PathBuf {
    let start = dir.join("start");
    let out = start.to_str().unwrap();
    train_args(&["--agent", "ddpg", "--hours", "24", "--out", out])
        .run_with(support::comfort())
        .unwrap();
    start
}

/// A day of fine-tuning the DDPG policy in `start` into `out`, with more arguments.
fn fine_tune_a_day(start: &std::path::Path, out: &std::path::Path, more: &[&str]) {
    let mut args = vec!["--agent", "ddpg", "--hours", "24", "--init-from"];
    args.extend([start.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    args.extend_from_slice(more);
    train_args(&args).run_with(support::comfort()).unwrap();
}

#[test]
fn a_seed_given_with_init_from_restarts_the_learners_draws() {
    let dir = tempfile::tempdir().unwrap();
    let start = a_day_of_ddpg(dir.path());
    // The exploring return of a day of fine-tuning from `start` into `name`, with more arguments.
    let fine_tune = |name: &str, more: &[&str]| {
        let out = dir.path().join(name);
        fine_tune_a_day(&start, &out, more);
        let curve = std::fs::read_to_string(out.join("training_curve.csv")).unwrap();
        let row = curve.lines().nth(1).unwrap().to_string();
        row.split(',').nth(2).unwrap().to_string()
    };
    // Without --seed the learner continues the checkpoint's stream, the same each time; --seed 0
    // is the problem those runs have, so only the learner's draws differ.
    let continued = fine_tune("continued", &[]);
    assert_eq!(continued, fine_tune("again", &[]));
    let reseeded = fine_tune("reseeded", &["--seed", "0"]);
    assert_ne!(continued, reseeded);
    assert_eq!(reseeded, fine_tune("reseeded_again", &["--seed", "0"]));
}

/// Fine-tuning a policy taught from demonstrations drops them unless told to keep them: by
/// default the new engine's transitions alone train it, as in the transfer experiment.
#[test]
fn fine_tuning_drops_the_policys_demonstrations_unless_told_to_keep_them() {
    use setpoint::agent::Transition;
    use setpoint::env::Environment;
    use setpoint::train::PolicyDir;
    let dir = tempfile::tempdir().unwrap();
    let start = a_day_of_ddpg(dir.path());
    // The trained policy is taught a day of the fixed rule's commands as demonstrations.
    let policy = PolicyDir::new(&start);
    let mut agent = policy.load_agent().unwrap();
    let spec = policy.read_problem_if_present().unwrap().unwrap();
    let mut problem = spec.build(support::comfort()).unwrap();
    let mut observation = problem.reset();
    let action = [24.0f32, 60.0];
    loop {
        let step = problem.step(&action);
        agent
            .observe_demonstration(Transition {
                observation: &observation,
                action: &action,
                reward: step.reward,
                next_observation: &step.observation,
                terminal: false,
                episode_end: step.done(),
            })
            .unwrap();
        if step.done() {
            break;
        }
        observation = step.observation;
    }
    agent.save(&start).unwrap();
    assert!(start.join("demonstrations.bin").is_file());
    // Whether a day of fine-tuning from `start` into `name` kept them in its checkpoint.
    let kept = |name: &str, more: &[&str]| {
        let out = dir.path().join(name);
        fine_tune_a_day(&start, &out, more);
        let header: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("agent.json")).unwrap()).unwrap();
        let has = header["has_demonstrations"].as_bool().unwrap();
        assert_eq!(has, out.join("demonstrations.bin").is_file(), "{name}");
        has
    };
    assert!(!kept("by_default", &[]));
    assert!(kept("kept", &["--tune-demonstrations", "keep"]));
    assert!(!kept("dropped", &["--tune-demonstrations", "drop"]));
    // Without a policy to start from there is nothing to drop or keep.
    let alone = [
        "setpoint",
        "train",
        "--agent",
        "ddpg",
        "--tune-demonstrations",
        "keep",
        "--out",
        "x",
    ];
    let error = Cli::try_parse_from(alone).unwrap_err();
    assert!(error.to_string().contains("--init-from"), "{error}");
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

    let error = train_args(&["--agent", "ddpg", "--select-days", "0", "--out", out])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(format!("{error:#}").contains("--select-days"), "{error:#}");
    assert!(!std::path::Path::new(out).exists(), "nothing written");

    // Demonstrations: only DDPG learns from them, the paper's problem has no HVAC switch for the
    // planner's night off, and a resumed run has its own.
    let error = train_args(&["--agent", "dqn", "--demonstrations", "mpc", "--out", out])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(format!("{error:#}").contains("--agent dqn"), "{error:#}");
    let error = train_args(&["--agent", "ddpg", "--demonstrations", "mpc", "--out", out])
        .run_with(support::comfort())
        .unwrap_err();
    assert!(format!("{error:#}").contains("--hvac-off-action"), "{error:#}");
    assert!(!std::path::Path::new(out).exists(), "nothing written");
    let both = [
        "setpoint",
        "train",
        "--agent",
        "ddpg",
        "--demonstrations",
        "mpc",
        "--resume",
    ];
    let conflict = Cli::try_parse_from(both.iter().chain(&["--out", out])).unwrap_err();
    assert!(conflict.to_string().contains("--resume"), "{conflict}");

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

/// The oracle, and the same planner without foresight of the occupants to come, beat the rule.
#[test]
fn the_planners_beat_the_fixed_rule_on_a_test_day() {
    let fixed = evaluate(&["--agent", "fixed", "--hours", "24"]);
    let search = [
        "--hours",
        "24",
        "--oracle-population",
        "32",
        "--oracle-iterations",
        "3",
    ];
    for (agent, extra) in [("oracle", &[][..]), ("mpc", &["--mpc-futures", "2"][..])] {
        let args: Vec<&str> = ["--agent", agent]
            .iter()
            .chain(&search)
            .chain(extra)
            .copied()
            .collect();
        let planner = evaluate(&args);
        assert_eq!(planner.agent, agent);
        assert!(
            planner.mean_reward > fixed.mean_reward,
            "{agent} {} vs fixed {}",
            planner.mean_reward,
            fixed.mean_reward
        );
    }
}

/// Mean and sample standard deviation.
fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Measures the building goals: for each seed, trains every learner on the training days and
/// evaluates it, the fixed rule and the oracle on the test days; prints one JSON line per run and
/// a summary (mean ± sample std over seeds), and writes everything to `target/goals.json`.
/// Knobs: SETPOINT_GOALS_SEEDS (default "0,1,2"), SETPOINT_GOALS_TRAIN_HOURS (10000),
/// SETPOINT_GOALS_TEST_HOURS (5000), SETPOINT_GOALS_AGENTS ("fixed,oracle,ddpg,dqn,qlearning,sarsa"),
/// SETPOINT_GOALS_EXTRA (extra flags for train and evaluate, e.g. "--comfort-slots occupied").
#[test]
#[ignore = "minutes of training; run with --release -- --ignored --nocapture"]
fn measure_building_goals() {
    let seeds: Vec<u64> = std::env::var("SETPOINT_GOALS_SEEDS")
        .unwrap_or_else(|_| "0,1,2".into())
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let train_hours: f64 = env_or("SETPOINT_GOALS_TRAIN_HOURS", 10_000.0);
    let test_hours: f64 = env_or("SETPOINT_GOALS_TEST_HOURS", 5_000.0);
    let agents = std::env::var("SETPOINT_GOALS_AGENTS")
        .unwrap_or_else(|_| "fixed,oracle,ddpg,dqn,qlearning,sarsa".into());
    let extra = std::env::var("SETPOINT_GOALS_EXTRA").unwrap_or_default();
    let extra: Vec<&str> = extra.split_whitespace().collect();
    let agent_config = std::env::var("SETPOINT_GOALS_DDPG_CONFIG").ok();
    let root = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("goals");
    let mut results: Vec<(String, u64, BuildingMetrics, f64)> = Vec::new();
    for &seed in &seeds {
        for agent in agents.split(',') {
            let seed_s = seed.to_string();
            let started = std::time::Instant::now();
            let test_h = test_hours.to_string();
            let mut eval: Vec<&str> = vec!["--agent", agent, "--hours", &test_h, "--seed", &seed_s];
            let out = root.join(format!("{agent}-{seed}"));
            let out_s = out.to_str().unwrap().to_string();
            if !matches!(agent, "fixed" | "oracle") {
                let train_h = train_hours.to_string();
                let mut train = vec![
                    "--agent", agent, "--hours", &train_h, "--seed", &seed_s, "--out", &out_s,
                ];
                if agent == "ddpg" {
                    if let Some(c) = &agent_config {
                        train.extend(["--agent-config", c.as_str()]);
                    }
                }
                train.extend(extra.iter().copied());
                train_args(&train).run_with(support::comfort()).unwrap();
                eval.extend(["--policy", &out_s]);
            } else {
                eval.extend(extra.iter().copied());
            }
            let metrics = evaluate(&eval);
            let seconds = started.elapsed().as_secs_f64();
            println!(
                "{}",
                serde_json::json!({ "seed": seed, "seconds": seconds, "metrics": metrics })
            );
            results.push((agent.to_string(), seed, metrics, seconds));
        }
    }
    println!("\nagent      mean_reward        hvac_kwh            violation_share   occ_violation     mean_ppd   seconds");
    for agent in agents.split(',') {
        let rows: Vec<&BuildingMetrics> = results.iter().filter(|r| r.0 == agent).map(|r| &r.2).collect();
        let f = |g: fn(&BuildingMetrics) -> f64| mean_std(&rows.iter().map(|m| g(m)).collect::<Vec<_>>());
        let (r, rs) = f(|m| m.mean_reward);
        let (e, es) = f(|m| m.hvac_kwh);
        let (v, vs) = f(|m| m.violation_share);
        let (o, os) = f(|m| m.occupied_violation_share);
        let (p, _) = f(|m| m.mean_ppd);
        let secs: f64 = results.iter().filter(|x| x.0 == agent).map(|x| x.3).sum::<f64>() / rows.len() as f64;
        println!(
            "{agent:10} {r:8.3} ± {rs:6.3}  {e:8.0} ± {es:6.0}  {v:.4} ± {vs:.4}  {o:.4} ± {os:.4}  {p:6.2}  {secs:6.1}"
        );
    }
    // Per-seed goal ratios against the fixed rule and the oracle.
    for &seed in &seeds {
        let get = |a: &str| {
            results
                .iter()
                .find(|r| r.0 == a && r.1 == seed)
                .map(|r| r.2.clone())
        };
        if let (Some(fixed), Some(ddpg)) = (get("fixed"), get("ddpg")) {
            let saving = 1.0 - ddpg.hvac_kwh / fixed.hvac_kwh;
            let dv = 100.0 * (ddpg.violation_share - fixed.violation_share);
            let gap = get("oracle")
                .map(|o| (ddpg.mean_reward - fixed.mean_reward) / (o.mean_reward - fixed.mean_reward));
            println!("seed {seed}: ddpg saves {:.1} % electricity vs fixed, violation {dv:+.2} pp, closes {:?} of the fixed→oracle gap", 100.0 * saving, gap);
        }
    }
    let json: Vec<_> = results
        .iter()
        .map(|(a, s, m, t)| serde_json::json!({ "agent": a, "seed": s, "seconds": t, "metrics": m }))
        .collect();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/goals.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
}

/// The building half of `setpoint bench ddpg` with the test comfort model: 20,000 slots of DDPG
/// with the paper's settings.
#[test]
#[ignore = "benchmark; run with --release -- --ignored --nocapture"]
fn bench_building_20k_slots() {
    let slots: usize = env_or("SETPOINT_BENCH_SLOTS", 20_000);
    let threads: i32 = env_or("SETPOINT_BENCH_THREADS", 1);
    let timing = setpoint::cli::bench::bench_building_with(slots, 0, threads, support::comfort()).unwrap();
    println!("{}", serde_json::to_string_pretty(&timing).unwrap());
}

/// Every file of a directory, by name, with its bytes.
fn files_of(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_training_job_writes_the_policy_directory_that_train_writes() {
    use setpoint::service::jobs::{JobRequest, JobState, Jobs};
    let root = tempfile::tempdir().unwrap();
    let jobs = Jobs::new(root.path().join("jobs"));
    let request = JobRequest {
        agent: "qlearning".into(),
        hours: 48.0,
        beta: 0.05,
        threshold: 0.5,
        seed: 2,
        comfort: "pmv".into(),
    };
    let metrics = std::sync::Arc::new(setpoint::service::metrics::Metrics::new());
    let id = jobs.submit(request, metrics).unwrap().id;
    let status = loop {
        let status = jobs.get(id).unwrap();
        if !matches!(status.state, JobState::Queued | JobState::Running) {
            break status;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    };
    assert_eq!(status.state, JobState::Succeeded, "{status:?}");
    let cli_dir = root.path().join("cli");
    let out = cli_dir.to_str().unwrap().to_owned();
    tokio::task::spawn_blocking(move || {
        train_args(&[
            "--agent",
            "qlearning",
            "--hours",
            "48",
            "--seed",
            "2",
            "--beta",
            "0.05",
            "--threshold",
            "0.5",
            "--comfort",
            "pmv",
            "--out",
            &out,
        ])
        .run()
    })
    .await
    .unwrap()
    .unwrap();
    let from_job = files_of(std::path::Path::new(&status.policy_dir));
    let from_cli = files_of(&cli_dir);
    assert_eq!(
        from_job.keys().collect::<Vec<_>>(),
        from_cli.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for name in [
        "problem.json",
        "selection.json",
        "training_curve.csv",
        "agent.json",
        "evaluation.json",
    ] {
        assert!(from_cli.contains_key(name), "{name} is written");
    }
    for (name, bytes) in &from_cli {
        assert!(
            from_job[name] == *bytes,
            "{name} differs between the job and `setpoint train`"
        );
    }
}

#[test]
fn best_fixed_is_tuned_on_training_days_within_the_humidity_limit() {
    let bounds = [
        "--t-set-bounds",
        "23..27",
        "--rh-set-bounds",
        "50..65",
        "--hours",
        "48",
    ];
    let mut args = vec!["--agent", "best-fixed"];
    args.extend(bounds);
    let best = evaluate(&args);
    assert_eq!(best.agent, "best-fixed");
    // A pair of the 0.5 K × 5 % grid, held all day.
    assert_eq!((best.mean_t_set_c * 2.0).fract(), 0.0, "{best:?}");
    assert_eq!(best.mean_rh_set_pct % 5.0, 0.0, "{best:?}");
    assert!(best.occupied_humidity_violation_share <= 0.05, "{best:?}");
    let mut args = vec!["--agent", "fixed"];
    args.extend(bounds);
    let fixed = evaluate(&args);
    assert!(
        best.mean_reward >= fixed.mean_reward - 0.5,
        "{best:?} against {fixed:?}"
    );
}

#[test]
fn setback_is_tuned_on_training_days_and_uses_less_than_best_fixed_where_comfort_counts_when_occupied() {
    let args = [
        "--comfort-slots",
        "occupied",
        "--t-set-bounds",
        "23..27",
        "--rh-set-bounds",
        "50..65",
        "--hours",
        "48",
    ];
    let run = |agent: &'static str| {
        let mut full = vec!["--agent", agent];
        full.extend(args);
        evaluate(&full)
    };
    let (setback, best) = (run("setback"), run("best-fixed"));
    assert_eq!(setback.agent, "setback");
    assert!(setback.occupied_humidity_violation_share <= 0.05, "{setback:?}");
    // Off or set back outside the schedule: less electricity than any constant rule that keeps
    // people as comfortable.
    assert!(setback.hvac_kwh < best.hvac_kwh, "{setback:?} against {best:?}");
    assert!(
        setback.occupied_violation_share <= best.occupied_violation_share + 0.05,
        "{setback:?} against {best:?}"
    );
}

#[test]
fn the_humidity_term_is_on_where_comfort_counts_when_occupied_and_off_in_the_papers_problem() {
    let paper = evaluate_args(&["--agent", "fixed"]).problem.problem_config(None);
    assert_eq!(paper.humidity_weight, 0.0);
    let realistic = evaluate_args(&["--agent", "fixed", "--comfort-slots", "occupied"])
        .problem
        .problem_config(None);
    assert_eq!(
        realistic.humidity_weight,
        setpoint::env::building::REALISTIC_HUMIDITY_WEIGHT
    );
    let explicit = evaluate_args(&[
        "--agent",
        "fixed",
        "--comfort-slots",
        "occupied",
        "--humidity-weight",
        "0",
    ])
    .problem
    .problem_config(None);
    assert_eq!(explicit.humidity_weight, 0.0);
    // A trained policy's problem keeps its own weight.
    let base = setpoint::env::building::BuildingProblemConfig::default();
    let reloaded = evaluate_args(&["--agent", "fixed", "--comfort-slots", "occupied"])
        .problem
        .problem_config(Some(&base));
    assert_eq!(reloaded.humidity_weight, 0.0);
    // A humid constant rule pays for the humidity limit under the realistic problem only.
    let humid = ["--agent", "fixed", "--fixed-setpoint", "25,80", "--hours", "48"];
    let mut occupied = humid.to_vec();
    occupied.extend(["--comfort-slots", "occupied"]);
    let mut unweighted = occupied.clone();
    unweighted.extend(["--humidity-weight", "0"]);
    let (weighted, unweighted, paper) = (evaluate(&occupied), evaluate(&unweighted), evaluate(&humid));
    assert_eq!(weighted.hvac_kwh, unweighted.hvac_kwh);
    assert!(
        weighted.mean_reward <= unweighted.mean_reward,
        "{weighted:?} {unweighted:?}"
    );
    // The realistic problem clamps the humid rule's 80 % to the limit, as the service would: the
    // room stays within it and pays for its dehumidification; the paper's problem does not clamp.
    assert_eq!(paper.mean_rh_set_pct, 80.0);
    assert!(paper.occupied_humidity_violation_share > 0.9, "{paper:?}");
    assert!(weighted.mean_rh_set_pct < 65.0, "{weighted:?}");
    assert!(weighted.occupied_humidity_violation_share < 0.01, "{weighted:?}");
    assert!(weighted.hvac_kwh > paper.hvac_kwh, "{weighted:?} {paper:?}");
}

#[test]
fn evaluations_are_judged_by_pmv_with_the_humidity_limit_and_by_the_network() {
    let humid = evaluate(&["--agent", "fixed", "--fixed-setpoint", "25,80", "--hours", "48"]);
    let dry = evaluate(&["--agent", "fixed", "--fixed-setpoint", "24,55", "--hours", "48"]);
    for m in [&humid, &dry] {
        assert_eq!(
            m.judges.keys().collect::<Vec<_>>(),
            ["bayesian_net", "pmv"],
            "{m:?}"
        );
        for kpis in m.judges.values() {
            assert!((0.0..=1.0).contains(&kpis.occupied_violation_share));
            assert!(kpis.mean_ppd >= 5.0 && kpis.mean_comfort.is_finite());
        }
    }
    // 25 °C at 80 % is outside the ASHRAE 55 comfort zone (about 0.016 kg/kg) in every occupied
    // slot, whatever PMV itself says; 24 °C at 55 % is inside it.
    assert!(humid.judges["pmv"].occupied_violation_share > 0.99, "{humid:?}");
    assert!(dry.judges["pmv"].occupied_violation_share < 0.2, "{dry:?}");
    let json = serde_json::to_value(&humid).unwrap();
    assert!(json["judges"]["pmv"]["violation_share"].is_number(), "{json}");
}

#[test]
fn a_policy_trained_on_a_building_file_keeps_its_building() {
    let dir = tempfile::tempdir().unwrap();
    let leaky = dir.path().join("leaky_lab.toml");
    let text = setpoint::sim::building::PAPER_LAB_TOML
        .replace("air_changes_per_h = 0.67", "air_changes_per_h = 3.0");
    assert_ne!(
        text,
        setpoint::sim::building::PAPER_LAB_TOML,
        "the template changed"
    );
    std::fs::write(&leaky, text).unwrap();
    let leaky = leaky.to_str().unwrap();
    let paper = dir.path().join("paper_lab.toml");
    std::fs::write(&paper, setpoint::sim::building::PAPER_LAB_TOML).unwrap();
    let paper = paper.to_str().unwrap();

    // The flag changes the physics: humid outdoor air leaking in costs cooling.
    let fixed = evaluate(&["--agent", "fixed", "--hours", "48"]);
    let fixed_leaky = evaluate(&["--agent", "fixed", "--hours", "48", "--building", leaky]);
    assert!(
        fixed_leaky.hvac_kwh > fixed.hvac_kwh * 1.02,
        "{} vs {}",
        fixed_leaky.hvac_kwh,
        fixed.hvac_kwh
    );

    // The policy directory holds the building, so evaluating it needs no file ...
    let policy = dir.path().join("policy");
    let out = policy.to_str().unwrap();
    train_args(&[
        "--agent",
        "qlearning",
        "--hours",
        "48",
        "--building",
        leaky,
        "--out",
        out,
    ])
    .run_with(support::comfort())
    .unwrap();
    let problem: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(policy.join("problem.json")).unwrap()).unwrap();
    assert_eq!(
        problem["building"]["infiltration"]["air_changes_per_h"], 3.0,
        "{problem}"
    );
    let policy_in = |building: Option<&str>| {
        let mut args = vec!["--agent", "qlearning", "--policy", out, "--hours", "48"];
        args.extend(building.map(|b| ["--building", b]).into_iter().flatten());
        evaluate(&args)
    };
    let own = policy_in(None);
    assert_eq!(own.hvac_kwh, policy_in(Some(leaky)).hvac_kwh);
    // ... and --building replaces it.
    let elsewhere = policy_in(Some(paper));
    assert_ne!(own.hvac_kwh, elsewhere.hvac_kwh);

    // A building file that does not parse is named, and nothing is written.
    let broken = dir.path().join("broken.toml");
    std::fs::write(&broken, "[envelope\n").unwrap();
    let never = dir.path().join("never");
    let error = train_args(&[
        "--agent",
        "qlearning",
        "--hours",
        "24",
        "--building",
        broken.to_str().unwrap(),
        "--out",
        never.to_str().unwrap(),
    ])
    .run_with(support::comfort())
    .unwrap_err();
    let message = format!("{error:#}");
    assert!(
        message.contains("--building") && message.contains("broken.toml"),
        "{message}"
    );
    assert!(!never.exists(), "nothing written");
}
