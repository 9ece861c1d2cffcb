//! Control agents: the seam trait [`Agent`] (`act`/`observe`/`train`/`save`/`load`), the learners
//! that implement it (DDPG, DQN, tabular Q-learning and SARSA), the fixed and set-back rules, and
//! the pieces they share: the replay buffer, exploration noise, device selection, checkpoint
//! errors, and a generic episode runner that also times where a training step goes.

pub mod best_fixed;
pub mod ddpg;
pub mod dqn;
pub mod fixed;
pub mod frozen;
pub mod grid;
pub mod network;
pub mod noise;
pub mod oracle;
pub mod replay;
pub mod schedule;
pub mod selection;
pub mod setback;
pub mod tabular;

use crate::env::{Environment, Step};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Errors of the agents: bad configuration, devices, checkpoints.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A configuration value is out of range; the message names the field and what to do.
    #[error("invalid agent configuration: {0}")]
    InvalidConfig(String),
    /// CUDA was asked for but is not available.
    #[error("device {requested} was requested but CUDA is not available in this build or machine; use device \"cpu\"")]
    DeviceUnavailable {
        /// The device named in the configuration.
        requested: String,
    },
    /// A file could not be read or written.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A checkpoint file exists but cannot be used.
    #[error("corrupt or incompatible checkpoint {path}: {reason}")]
    CorruptCheckpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A checkpoint directory holds a policy of another agent kind.
    #[error("checkpoint in {path} holds a {found} policy, not {expected}")]
    WrongAgent {
        /// The directory.
        path: PathBuf,
        /// The kind asked for.
        expected: String,
        /// The kind found.
        found: String,
    },
    /// An error inside libtorch.
    #[error("torch: {0}")]
    Torch(#[from] tch::TchError),
}

/// Where the networks live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceConfig {
    /// The CPU (default).
    #[default]
    Cpu,
    /// The first CUDA device; an error where none is available.
    Cuda,
}

impl DeviceConfig {
    /// The tch device, or [`AgentError::DeviceUnavailable`] when CUDA is asked for and absent.
    pub fn resolve(self) -> Result<tch::Device, AgentError> {
        match self {
            Self::Cpu => Ok(tch::Device::Cpu),
            Self::Cuda if tch::Cuda::is_available() => Ok(tch::Device::Cuda(0)),
            Self::Cuda => Err(AgentError::DeviceUnavailable {
                requested: "cuda".into(),
            }),
        }
    }
}

/// One transition handed to [`Agent::observe`], in the environment's physical units.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// Observation before the action.
    pub observation: &'a [f32],
    /// Action taken.
    pub action: &'a [f32],
    /// Reward received.
    pub reward: f32,
    /// Observation after the action.
    pub next_observation: &'a [f32],
    /// The next state is terminal (no bootstrapping).
    pub terminal: bool,
    /// The episode ended here (terminal or truncated).
    pub episode_end: bool,
}

/// Time spent inside one learner's updates, summed over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct UpdateTimings {
    /// Gradient updates performed.
    pub updates: u64,
    /// Sampling mini-batches and building their tensors.
    pub replay_sample: Duration,
    /// Critic (or Q-network) update: targets, loss, backward, optimizer step.
    pub critic_update: Duration,
    /// Actor update: loss, backward, optimizer step.
    pub actor_update: Duration,
    /// Soft or hard target-network updates.
    pub target_update: Duration,
}

/// A control policy that can learn from transitions.
pub trait Agent: Send {
    /// A short, stable name (`"ddpg"`, `"dqn"`, `"qlearning"`, `"sarsa"`, `"fixed"`).
    fn name(&self) -> &'static str;

    /// Chooses an action (physical units) for an observation; `explore` adds the agent's
    /// exploration (noise, ε-greedy), off for evaluation.
    fn act(&mut self, observation: &[f32], explore: bool) -> Vec<f32>;

    /// Records a transition (replay, or an immediate tabular update).
    fn observe(&mut self, transition: Transition<'_>);

    /// Records a demonstrated transition (another controller's, e.g. a planner's) to learn from
    /// beside the agent's own experience; `Err` names the agent when it does not learn from
    /// demonstrations.
    fn observe_demonstration(&mut self, _transition: Transition<'_>) -> Result<(), AgentError> {
        Err(AgentError::InvalidConfig(format!(
            "{} does not learn from demonstrations (ddpg does)",
            self.name()
        )))
    }

    /// Drops the replay buffer, keeping the policy, the value estimates, the optimizer state and
    /// any demonstrations: fine-tuning in another engine then learns from that engine's
    /// transitions (and the demonstrations, if kept), and updates wait until they fill a first
    /// mini-batch.
    fn forget_transitions(&mut self) {}

    /// Drops the demonstrations the agent was taught from, if any: its mini-batches then hold its
    /// own transitions alone and its behaviour-cloning term ends.
    fn forget_demonstrations(&mut self) {}

    /// Restarts the learner's random draws (exploration, replay sampling) from `seed`, keeping
    /// everything it has learned: fine-tuning a saved policy under another seed, which would
    /// otherwise continue the checkpoint's stream. Agents without random draws ignore it.
    fn reseed(&mut self, _seed: u64) {}

    /// Performs the learner's gradient updates for one environment step, if it has any.
    fn train(&mut self);

    /// Tells the agent that an episode ended (noise reset, schedules, counters).
    fn end_episode(&mut self);

    /// Episodes completed so far (restored from checkpoints).
    fn episodes_done(&self) -> usize;

    /// Current exploration scale (OU σ or ε), for progress reports.
    fn exploration(&self) -> f64;

    /// Writes the policy, its configuration and its training state into a directory.
    fn save(&self, dir: &Path) -> Result<(), AgentError>;

    /// Restores what [`Agent::save`] wrote, replacing this agent's state.
    fn load(&mut self, dir: &Path) -> Result<(), AgentError>;

    /// Time spent in updates so far.
    fn timings(&self) -> UpdateTimings {
        UpdateTimings::default()
    }

    /// A copy of the greedy policy that threads can share without a lock, for serving; `None`
    /// when the agent has none (the caller then serializes calls to [`Agent::act`]).
    fn freeze(&self) -> Option<Box<dyn frozen::GreedyPolicy>> {
        None
    }

    /// The greedy actions of several observations at once (no exploration): what
    /// [`Agent::act`] without exploration returns for each, in one pass where the agent can.
    fn act_greedy_batch(&mut self, observations: &[Vec<f32>]) -> Vec<Vec<f32>> {
        observations.iter().map(|o| self.act(o, false)).collect()
    }

    /// A copy of the parameters of the greedy policy, which [`Agent::restore_policy`] makes the
    /// greedy policy again (policy selection); `None` when the agent cannot go back.
    fn policy_snapshot(&self) -> Option<PolicySnapshot> {
        None
    }

    /// Makes a snapshot taken by this agent's [`Agent::policy_snapshot`] its greedy policy again.
    /// Only the acting policy changes: the learner's other state (critic, optimizer, replay,
    /// counters) stays as training left it.
    fn restore_policy(&mut self, _snapshot: PolicySnapshot) {}
}

/// Parameters of a greedy policy saved by [`Agent::policy_snapshot`]; only the agent that took
/// it knows its contents.
pub struct PolicySnapshot(Box<dyn std::any::Any + Send>);

impl PolicySnapshot {
    /// Wraps an agent's own copy of its policy.
    pub fn new<T: std::any::Any + Send>(policy: T) -> Self {
        Self(Box::new(policy))
    }

    /// The wrapped value, if it is a `T`.
    pub fn into_inner<T: std::any::Any>(self) -> Option<T> {
        self.0.downcast().ok().map(|b| *b)
    }
}

impl std::fmt::Debug for PolicySnapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PolicySnapshot")
    }
}

/// Deep copies of every variable of a var store (weights and batch-norm statistics), by name.
pub(crate) fn copy_variables(vs: &tch::nn::VarStore) -> Vec<(String, tch::Tensor)> {
    let mut copies: Vec<(String, tch::Tensor)> = tch::no_grad(|| {
        vs.variables()
            .into_iter()
            .map(|(name, t)| (name, t.detach().copy()))
            .collect()
    });
    copies.sort_by(|a, b| a.0.cmp(&b.0));
    copies
}

/// Writes copies from [`copy_variables`] back into the same var store's tensors in place, so
/// tensors that alias others (flat weights) keep doing so.
pub(crate) fn restore_variables(vs: &tch::nn::VarStore, copies: &[(String, tch::Tensor)]) {
    let mut variables = vs.variables();
    tch::no_grad(|| {
        for (name, saved) in copies {
            if let Some(t) = variables.get_mut(name) {
                t.copy_(saved);
            }
        }
    });
}

/// Where one environment step's time goes, outside the learner's updates.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct LoopTimings {
    /// Environment steps taken.
    pub steps: u64,
    /// Choosing actions (policy forward pass, noise).
    pub act: Duration,
    /// Stepping the environment.
    pub env_step: Duration,
    /// Storing transitions.
    pub observe: Duration,
    /// Learner updates (broken down by [`Agent::timings`]).
    pub train: Duration,
}

/// The outcome of one episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeOutcome {
    /// Sum of rewards.
    pub episode_return: f64,
    /// Steps taken.
    pub steps: usize,
}

/// One timed environment step: the agent acts (exploring when it learns), the environment steps,
/// and with `learn` the agent observes the transition and trains. `budget_ends` marks the last
/// step a budget allows, which ends the episode like a terminal or truncated step. Returns the
/// step and whether the episode ended.
pub fn timed_step(
    env: &mut dyn Environment,
    agent: &mut dyn Agent,
    observation: &[f32],
    learn: bool,
    budget_ends: bool,
    timings: &mut LoopTimings,
) -> (Step, bool) {
    let t0 = Instant::now();
    let action = agent.act(observation, learn);
    let t1 = Instant::now();
    let step = env.step(&action);
    let t2 = Instant::now();
    let episode_end = step.done() || budget_ends;
    if learn {
        agent.observe(Transition {
            observation,
            action: &action,
            reward: step.reward,
            next_observation: &step.observation,
            terminal: step.terminal,
            episode_end,
        });
    }
    let t3 = Instant::now();
    if learn {
        agent.train();
    }
    let t4 = Instant::now();
    timings.steps += 1;
    timings.act += t1 - t0;
    timings.env_step += t2 - t1;
    timings.observe += t3 - t2;
    timings.train += t4 - t3;
    (step, episode_end)
}

/// Runs one episode; with `learn` the agent observes and trains after every step.
/// `max_steps` cuts the episode short (a training budget that ends mid-episode).
pub fn run_episode(
    env: &mut dyn Environment,
    agent: &mut dyn Agent,
    learn: bool,
    max_steps: usize,
    timings: &mut LoopTimings,
) -> EpisodeOutcome {
    let mut observation = env.reset();
    let mut outcome = EpisodeOutcome {
        episode_return: 0.0,
        steps: 0,
    };
    while outcome.steps < max_steps {
        let budget_ends = outcome.steps + 1 >= max_steps;
        let (step, _) = timed_step(env, agent, &observation, learn, budget_ends, timings);
        outcome.episode_return += f64::from(step.reward);
        outcome.steps += 1;
        let done = step.done();
        observation = step.observation;
        if done {
            break;
        }
    }
    if learn {
        agent.end_episode();
    }
    outcome
}

/// Trains for `total_steps` environment steps (counting from zero), calling `on_episode` after
/// each episode with its index and outcome.
pub fn train_steps(
    env: &mut dyn Environment,
    agent: &mut dyn Agent,
    total_steps: usize,
    timings: &mut LoopTimings,
    mut on_episode: impl FnMut(usize, &EpisodeOutcome, &dyn Agent),
) {
    let mut done = 0;
    while done < total_steps {
        let outcome = run_episode(env, agent, true, total_steps - done, timings);
        done += outcome.steps;
        on_episode(agent.episodes_done(), &outcome, agent);
    }
}

/// Mean and population standard deviation of the returns of `episodes` greedy episodes.
pub fn evaluate_returns(env: &mut dyn Environment, agent: &mut dyn Agent, episodes: usize) -> (f64, f64) {
    let mut timings = LoopTimings::default();
    let returns: Vec<f64> = (0..episodes)
        .map(|_| run_episode(env, agent, false, usize::MAX, &mut timings).episode_return)
        .collect();
    mean_std(&returns)
}

/// Mean and population standard deviation of a sample (0, 0 when empty).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (0.0, 0.0);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// Held while an agent seeds libtorch's global generator and draws its initial weights, so that
/// agents built on several threads at once still start from the weights their seeds give.
pub(crate) static TORCH_INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The JSON header every checkpoint directory holds, naming the agent kind first so a loader can
/// dispatch on it.
pub const CHECKPOINT_FILE: &str = "agent.json";

/// Reads `agent.json` from a checkpoint directory into a typed value, with errors that name the
/// file.
pub(crate) fn read_checkpoint_json<T: serde::de::DeserializeOwned>(dir: &Path) -> Result<T, AgentError> {
    let path = dir.join(CHECKPOINT_FILE);
    let mut bytes = Vec::new();
    std::fs::File::open(&path)
        .and_then(|f| {
            std::io::Read::read_to_end(
                &mut std::io::Read::take(f, MAX_CHECKPOINT_JSON_BYTES + 1),
                &mut bytes,
            )
        })
        .map_err(|source| AgentError::Io {
            path: path.clone(),
            source,
        })?;
    if bytes.len() as u64 > MAX_CHECKPOINT_JSON_BYTES {
        return Err(AgentError::CorruptCheckpoint {
            path,
            reason: format!("larger than {} MiB", MAX_CHECKPOINT_JSON_BYTES >> 20),
        });
    }
    serde_json::from_slice(&bytes).map_err(|e| AgentError::CorruptCheckpoint {
        path,
        reason: e.to_string(),
    })
}

/// Writes a value as pretty JSON to `agent.json` in a directory, creating it.
pub(crate) fn write_checkpoint_json<T: serde::Serialize>(dir: &Path, value: &T) -> Result<(), AgentError> {
    std::fs::create_dir_all(dir).map_err(|source| AgentError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let path = dir.join(CHECKPOINT_FILE);
    let text = serde_json::to_string_pretty(value).expect("checkpoint headers serialize");
    std::fs::write(&path, text).map_err(|source| AgentError::Io { path, source })
}

/// The agent kind recorded in a checkpoint directory.
pub fn checkpoint_kind(dir: &Path) -> Result<String, AgentError> {
    #[derive(serde::Deserialize)]
    struct Header {
        agent: String,
    }
    Ok(read_checkpoint_json::<Header>(dir)?.agent)
}

/// Checks a checkpoint's recorded kind against the loader's.
pub(crate) fn expect_kind(dir: &Path, found: &str, expected: &str) -> Result<(), AgentError> {
    if found == expected {
        Ok(())
    } else {
        Err(AgentError::WrongAgent {
            path: dir.to_path_buf(),
            expected: expected.into(),
            found: found.into(),
        })
    }
}

/// Seedable random state that can be written to a checkpoint and restored exactly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RngState {
    /// The 32-byte ChaCha seed.
    pub seed: [u8; 32],
    /// The ChaCha stream.
    pub stream: u64,
    /// The word position, as a decimal string (u128).
    pub word_pos: String,
}

impl RngState {
    /// Captures a generator's position.
    pub fn capture(rng: &rand_chacha::ChaCha8Rng) -> Self {
        Self {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// Rebuilds the generator at the captured position.
    pub fn restore(&self) -> Option<rand_chacha::ChaCha8Rng> {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos.parse().ok()?);
        Some(rng)
    }
}

/// The most hidden layers of a network an agent configuration may ask for.
pub const MAX_HIDDEN_LAYERS: usize = 16;
/// The widest hidden layer an agent configuration may ask for.
pub const MAX_HIDDEN_WIDTH: usize = 16_384;
/// The largest replay buffer an agent configuration may ask for, in transitions.
pub const MAX_REPLAY_CAPACITY: usize = 10_000_000;
/// The most cells of a tabular learner's Q-table.
pub const MAX_TABLE_CELLS: usize = 50_000_000;
/// The largest checkpoint header (`agent.json`) read, in bytes.
pub const MAX_CHECKPOINT_JSON_BYTES: u64 = 256 << 20;

/// Loads whichever agent a checkpoint directory holds.
pub fn load_agent(dir: &Path) -> Result<Box<dyn Agent>, AgentError> {
    let kind = checkpoint_kind(dir)?;
    Ok(match kind.as_str() {
        "ddpg" => Box::new(ddpg::Ddpg::from_checkpoint(dir)?),
        "dqn" => Box::new(dqn::Dqn::from_checkpoint(dir)?),
        "qlearning" | "sarsa" => Box::new(tabular::Tabular::from_checkpoint(dir)?),
        "fixed" => {
            let mut rule = fixed::FixedRule::building_default();
            rule.load(dir)?;
            Box::new(rule)
        }
        other => {
            return Err(AgentError::CorruptCheckpoint {
                path: dir.join(CHECKPOINT_FILE),
                reason: format!("unknown agent kind {other:?}"),
            })
        }
    })
}
