//! Integration tests of the control agents on Pendulum-v1: DDPG learns the swing-up within the
//! benchmark budget, checkpoints round-trip and resume, corrupt checkpoints fail clearly, and the
//! value-based baselines run end to end.

use setpoint::agent::ddpg::{Ddpg, DdpgConfig};
use setpoint::agent::dqn::{Dqn, DqnConfig};
use setpoint::agent::grid::ActionGrid;
use setpoint::agent::{evaluate_returns, train_steps, Agent, AgentError, LoopTimings};
use setpoint::env::pendulum::Pendulum;
use setpoint::env::Environment;

fn pendulum_agent(seed: u64) -> (Pendulum, Ddpg) {
    let env = Pendulum::new(seed);
    let config = DdpgConfig {
        seed,
        ..DdpgConfig::pendulum()
    };
    let agent = Ddpg::new(config, env.observation_bounds(), env.action_bounds()).unwrap();
    (env, agent)
}

#[test]
fn ddpg_solves_pendulum_in_20k_steps() {
    let (mut env, mut agent) = pendulum_agent(0);
    let mut timings = LoopTimings::default();
    let started = std::time::Instant::now();
    train_steps(&mut env, &mut agent, 20_000, &mut timings, |_, _, _| {});
    let train_s = started.elapsed().as_secs_f64();
    let mut eval_env = Pendulum::new(10_000);
    let (mean, std) = evaluate_returns(&mut eval_env, &mut agent, 10);
    eprintln!("ddpg pendulum: eval return {mean:.1} ± {std:.1} after 20k steps, trained in {train_s:.1} s");
    assert!(
        mean >= -200.0,
        "mean return {mean:.1} over 10 episodes is below −200"
    );
}

#[test]
fn ddpg_checkpoint_round_trip_and_resume() {
    let (mut env, mut agent) = pendulum_agent(1);
    let mut timings = LoopTimings::default();
    train_steps(&mut env, &mut agent, 1_400, &mut timings, |_, _, _| {});
    agent.save_replay = true;
    let dir = tempfile::tempdir().unwrap();
    agent.save(dir.path()).unwrap();
    let mut loaded = Ddpg::from_checkpoint(dir.path()).unwrap();
    assert_eq!(loaded.episodes_done(), 7);
    assert_eq!(loaded.progress(), agent.progress());
    let obs = [0.3, -0.9, 1.5];
    assert_eq!(loaded.act(&obs, false), agent.act(&obs, false));
    assert_eq!(loaded.q_value(&obs, &[0.5]), agent.q_value(&obs, &[0.5]));
    // Resuming continues the counters.
    train_steps(&mut env, &mut loaded, 200, &mut timings, |_, _, _| {});
    assert_eq!(loaded.episodes_done(), 8);
    assert_eq!(loaded.progress().steps, 1_600);
}

#[test]
fn corrupt_checkpoint_is_a_clear_error() {
    let (_, agent) = pendulum_agent(2);
    let dir = tempfile::tempdir().unwrap();
    agent.save(dir.path()).unwrap();
    std::fs::write(dir.path().join("critic.safetensors"), b"not a tensor file").unwrap();
    let error = Ddpg::from_checkpoint(dir.path()).unwrap_err();
    assert!(matches!(error, AgentError::CorruptCheckpoint { .. }), "{error}");
    assert!(error.to_string().contains("critic.safetensors"), "{error}");

    std::fs::write(dir.path().join("agent.json"), b"{ half").unwrap();
    let error = Ddpg::from_checkpoint(dir.path()).unwrap_err();
    assert!(error.to_string().contains("agent.json"), "{error}");

    let missing = Ddpg::from_checkpoint(&dir.path().join("nowhere")).unwrap_err();
    assert!(missing.to_string().contains("nowhere"), "{missing}");
}

#[test]
fn bad_config_is_rejected_with_the_field_named() {
    let env = Pendulum::new(0);
    let config = DdpgConfig {
        tau: 0.0,
        ..DdpgConfig::pendulum()
    };
    let error = Ddpg::new(config, env.observation_bounds(), env.action_bounds()).unwrap_err();
    assert!(error.to_string().contains("tau"), "{error}");
}

#[test]
fn dqn_runs_and_round_trips_on_a_torque_grid() {
    let mut env = Pendulum::new(3);
    let grid = ActionGrid::stepped(&[(-2.0, 2.0, 1.0)]);
    let config = DqnConfig {
        learning_starts: 200,
        ..DqnConfig::default()
    };
    let mut agent = Dqn::new(config, env.observation_bounds(), grid).unwrap();
    let mut timings = LoopTimings::default();
    train_steps(&mut env, &mut agent, 600, &mut timings, |_, _, _| {});
    assert_eq!(agent.episodes_done(), 3);
    assert!(agent.timings().updates > 0);
    let dir = tempfile::tempdir().unwrap();
    agent.save(dir.path()).unwrap();
    let mut loaded = Dqn::from_checkpoint(dir.path()).unwrap();
    let obs = [1.0, 0.0, 0.0];
    assert_eq!(loaded.act(&obs, false), agent.act(&obs, false));
}

#[test]
fn cuda_is_used_only_when_present_and_its_absence_is_explained() {
    use setpoint::agent::DeviceConfig;
    assert_eq!(DeviceConfig::default().resolve().unwrap(), tch::Device::Cpu);
    match DeviceConfig::Cuda.resolve() {
        Ok(device) => assert!(tch::Cuda::is_available() && device.is_cuda()),
        Err(error) => {
            assert!(!tch::Cuda::is_available());
            assert!(error.to_string().contains("CUDA is not available"), "{error}");
        }
    }
}
