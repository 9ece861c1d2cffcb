//! Deep Q-Network: Mnih et al. 2015, "Human-level control through deep reinforcement learning",
//! Nature 518:529-533 — a Q-network over a discrete action set trained from experience replay
//! toward r + γ(1 − terminal)·max_a′ Q⁻(s′, a′) of a target network copied every C steps, with
//! the Huber loss and ε-greedy exploration. Here the actions are the paper's set-point grid and the
//! optimizer is Adam (Mnih et al. used RMSProp).

use super::grid::ActionGrid;
use super::network;
use super::replay::{Batch, ReplayBuffer};
use super::schedule::LinearSchedule;
use super::{Agent, AgentError, DeviceConfig, RngState, Transition, UpdateTimings};
use crate::env::Bounds;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;
use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

/// Every DQN hyper-parameter; saved with each checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Hidden-layer widths (ReLU).
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    pub lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Mini-batch size.
    pub batch_size: usize,
    /// Replay capacity.
    pub replay_capacity: usize,
    /// Steps before learning starts.
    pub learning_starts: usize,
    /// Environment steps between target-network copies (C).
    pub target_update_steps: usize,
    /// ε at the first episode.
    pub epsilon_start: f64,
    /// ε after `epsilon_decay_episodes`.
    pub epsilon_end: f64,
    /// Episodes over which ε falls linearly.
    pub epsilon_decay_episodes: usize,
    /// Seed.
    pub seed: u64,
    /// Where the network runs.
    pub device: DeviceConfig,
    /// libtorch intra-op threads.
    pub num_threads: i32,
}

impl Default for DqnConfig {
    fn default() -> Self {
        Self {
            hidden: vec![128, 128],
            lr: 1e-3,
            gamma: 0.7,
            batch_size: 128,
            replay_capacity: 100_000,
            learning_starts: 500,
            target_update_steps: 500,
            epsilon_start: 1.0,
            epsilon_end: 0.05,
            epsilon_decay_episodes: 300,
            seed: 0,
            device: DeviceConfig::Cpu,
            num_threads: 1,
        }
    }
}

impl DqnConfig {
    /// Checks every value, naming the field to fix.
    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |m: &str| Err(AgentError::InvalidConfig(m.into()));
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("dqn.hidden must list at least one positive width");
        }
        if self.hidden.len() > super::MAX_HIDDEN_LAYERS
            || self.hidden.iter().any(|&w| w > super::MAX_HIDDEN_WIDTH)
        {
            return bad("dqn.hidden must list at most 16 layers of at most 16384 units");
        }
        if self.replay_capacity > super::MAX_REPLAY_CAPACITY {
            return bad("dqn.replay_capacity must be at most 10000000");
        }
        if self.lr <= 0.0 || !(0.0..=1.0).contains(&self.gamma) {
            return bad("dqn.lr must be positive and dqn.gamma in [0, 1]");
        }
        if self.batch_size == 0 || self.replay_capacity < self.batch_size || self.target_update_steps == 0 {
            return bad(
                "dqn.batch_size and target_update_steps must be positive, batch_size ≤ replay_capacity",
            );
        }
        Ok(())
    }

    /// The schedule of ε over (zero-based) episodes: `epsilon_start` → `epsilon_end` over
    /// `epsilon_decay_episodes`.
    pub fn epsilon_schedule(&self) -> LinearSchedule {
        LinearSchedule::new(self.epsilon_start, self.epsilon_end, self.epsilon_decay_episodes)
    }
}

fn q_network(path: &nn::Path, input: usize, output: usize, hidden: &[usize]) -> nn::Sequential {
    let mut net = nn::seq();
    let mut width = input as i64;
    for (k, &h) in hidden.iter().enumerate() {
        net = net
            .add(nn::linear(
                path / network::hidden_layer(k),
                width,
                h as i64,
                Default::default(),
            ))
            .add_fn(|x| x.relu());
        width = h as i64;
    }
    net.add(nn::linear(
        path / network::OUTPUT_LAYER,
        width,
        output as i64,
        Default::default(),
    ))
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    agent: String,
    config: DqnConfig,
    observation_bounds: Bounds,
    grid: ActionGrid,
    episodes: usize,
    steps: u64,
    rng: RngState,
}

/// The DQN agent.
pub struct Dqn {
    config: DqnConfig,
    observation_bounds: Bounds,
    grid: ActionGrid,
    device: Device,
    vs: nn::VarStore,
    target_vs: nn::VarStore,
    net: nn::Sequential,
    target: nn::Sequential,
    opt: nn::Optimizer,
    replay: ReplayBuffer,
    rng: ChaCha8Rng,
    batch: Batch,
    episodes: usize,
    steps: u64,
    scratch_obs: Vec<f32>,
    scratch_next: Vec<f32>,
    timings: UpdateTimings,
}

impl std::fmt::Debug for Dqn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dqn")
            .field("config", &self.config)
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

impl Dqn {
    /// A fresh agent over the given observation bounds and action grid.
    pub fn new(config: DqnConfig, observation_bounds: Bounds, grid: ActionGrid) -> Result<Self, AgentError> {
        config.validate()?;
        let device = config.device.resolve()?;
        tch::set_num_threads(config.num_threads);
        let o = observation_bounds.dim();
        let vs = nn::VarStore::new(device);
        let mut target_vs = nn::VarStore::new(device);
        let (net, target) = {
            let _init = super::TORCH_INIT.lock().unwrap_or_else(|e| e.into_inner());
            tch::manual_seed(config.seed as i64);
            (
                q_network(&vs.root(), o, grid.len(), &config.hidden),
                q_network(&target_vs.root(), o, grid.len(), &config.hidden),
            )
        };
        target_vs.copy(&vs)?;
        let opt = nn::Adam::default().build(&vs, config.lr)?;
        Ok(Self {
            replay: ReplayBuffer::new(config.replay_capacity, o, 1),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            config,
            observation_bounds,
            grid,
            device,
            vs,
            target_vs,
            net,
            target,
            opt,
            batch: Batch::default(),
            episodes: 0,
            steps: 0,
            scratch_obs: vec![0.0; o],
            scratch_next: vec![0.0; o],
            timings: UpdateTimings::default(),
        })
    }

    /// Builds an agent from a checkpoint directory.
    pub fn from_checkpoint(dir: &Path) -> Result<Self, AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, "dqn")?;
        let mut agent = Self::new(header.config, header.observation_bounds, header.grid)?;
        agent.load(dir)?;
        Ok(agent)
    }

    fn greedy(&mut self, observation: &[f32]) -> usize {
        self.observation_bounds
            .normalize_into(observation, &mut self.scratch_obs);
        let x = Tensor::from_slice(&self.scratch_obs)
            .view([1, -1])
            .to_device(self.device);
        tch::no_grad(|| self.net.forward(&x).argmax(1, false).int64_value(&[0])) as usize
    }

    fn update(&mut self) {
        let t0 = Instant::now();
        let n = self.config.batch_size as i64;
        self.replay
            .sample_into(&mut self.rng, n as usize, &mut self.batch);
        let m = |v: &[f32], d: Device| Tensor::from_slice(v).view([n, -1]).to_device(d);
        let obs = m(&self.batch.observations, self.device);
        let actions = m(&self.batch.actions, self.device).to_kind(Kind::Int64);
        let rewards = m(&self.batch.rewards, self.device);
        let next = m(&self.batch.next_observations, self.device);
        let not_terminal = 1.0 - m(&self.batch.terminals, self.device);
        let t1 = Instant::now();
        let target = tch::no_grad(|| {
            let next_q = self.target.forward(&next).max_dim(1, true).0;
            rewards + next_q * not_terminal * self.config.gamma
        });
        let q = self.net.forward(&obs).gather(1, &actions, false);
        let loss = q.smooth_l1_loss(&target, tch::Reduction::Mean, 1.0);
        self.opt.backward_step(&loss);
        let t2 = Instant::now();
        if self.steps % self.config.target_update_steps as u64 == 0 {
            let _ = self.target_vs.copy(&self.vs);
        }
        let t3 = Instant::now();
        self.timings.updates += 1;
        self.timings.replay_sample += t1 - t0;
        self.timings.critic_update += t2 - t1;
        self.timings.target_update += t3 - t2;
    }
}

impl Agent for Dqn {
    fn name(&self) -> &'static str {
        "dqn"
    }

    fn act(&mut self, observation: &[f32], explore: bool) -> Vec<f32> {
        let epsilon = self.config.epsilon_schedule().at(self.episodes);
        let index = if explore && self.rng.random::<f64>() < epsilon {
            self.rng.random_range(0..self.grid.len())
        } else {
            self.greedy(observation)
        };
        self.grid.action(index)
    }

    fn observe(&mut self, t: Transition<'_>) {
        self.observation_bounds
            .normalize_into(t.observation, &mut self.scratch_obs);
        self.observation_bounds
            .normalize_into(t.next_observation, &mut self.scratch_next);
        let index = self.grid.nearest(t.action) as f32;
        self.replay.push(
            &self.scratch_obs,
            &[index],
            t.reward,
            &self.scratch_next,
            t.terminal,
        );
        self.steps += 1;
    }

    fn forget_transitions(&mut self) {
        self.replay.clear();
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    fn train(&mut self) {
        if self.replay.len() >= self.config.learning_starts.max(self.config.batch_size) {
            self.update();
        }
    }

    fn end_episode(&mut self) {
        self.episodes += 1;
    }

    fn episodes_done(&self) -> usize {
        self.episodes
    }

    fn exploration(&self) -> f64 {
        self.config.epsilon_schedule().at(self.episodes)
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        super::write_checkpoint_json(
            dir,
            &Header {
                agent: "dqn".into(),
                config: self.config.clone(),
                observation_bounds: self.observation_bounds.clone(),
                grid: self.grid.clone(),
                episodes: self.episodes,
                steps: self.steps,
                rng: RngState::capture(&self.rng),
            },
        )?;
        self.vs.save(dir.join("q.safetensors"))?;
        self.target_vs.save(dir.join("q_target.safetensors"))?;
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, "dqn")?;
        let json = dir.join(super::CHECKPOINT_FILE);
        if header.grid != self.grid
            || header.observation_bounds != self.observation_bounds
            || header.config.hidden != self.config.hidden
        {
            return Err(AgentError::CorruptCheckpoint {
                path: json,
                reason: "network shape or grid differs from this agent's".into(),
            });
        }
        for (file, vs) in [
            ("q.safetensors", &mut self.vs),
            ("q_target.safetensors", &mut self.target_vs),
        ] {
            let path = dir.join(file);
            vs.load(&path).map_err(|e| AgentError::CorruptCheckpoint {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        }
        self.rng = header
            .rng
            .restore()
            .ok_or_else(|| AgentError::CorruptCheckpoint {
                path: json,
                reason: "bad rng state".into(),
            })?;
        self.episodes = header.episodes;
        self.steps = header.steps;
        Ok(())
    }

    fn timings(&self) -> UpdateTimings {
        self.timings
    }

    fn policy_snapshot(&self) -> Option<super::PolicySnapshot> {
        Some(super::PolicySnapshot::new(super::copy_variables(&self.vs)))
    }

    fn restore_policy(&mut self, snapshot: super::PolicySnapshot) {
        if let Some(copies) = snapshot.into_inner::<Vec<(String, tch::Tensor)>>() {
            super::restore_variables(&self.vs, &copies);
        }
    }
}
