//! Deep Deterministic Policy Gradient: Lillicrap, Hunt, Pritzel, Heess, Erez, Tassa, Silver &
//! Wierstra, "Continuous control with deep reinforcement learning", ICLR 2016 (arXiv:1509.02971),
//! with the settings of Gao, Li & Wen 2019, "Energy-Efficient Thermal Comfort Control in Smart
//! Buildings via Deep Reinforcement Learning" (arXiv:1901.04693) for the building.
//!
//! An actor μ(s) and a critic Q(s, a), each an MLP (default two hidden layers of 128 units, tanh,
//! batch normalization), trained off-policy from a replay buffer: the critic regresses on
//! r + γ(1 − terminal)·Q′(s′, μ′(s′)) from target networks, the actor ascends Q(s, μ(s)), and the
//! targets follow by Polyak averaging θ′ ← τθ + (1 − τ)θ′ under `no_grad`. Exploration adds an
//! Ornstein-Uhlenbeck process whose scale falls linearly over episodes. Observations and actions are
//! scaled to [−1, 1] from the environment's bounds; the actor's tanh output is mapped back.
//!
//! The critic sees the action concatenated with the observation at its input (as Stable-Baselines3
//! does), and batch normalization, when on, follows every hidden linear layer of both networks.

use super::noise::{NoiseConfig, OrnsteinUhlenbeck};
use super::replay::{Batch, ReplayBuffer};
use super::{Agent, AgentError, DeviceConfig, RngState, Transition, UpdateTimings};
use crate::env::Bounds;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;
use tch::nn::{self, Module, ModuleT, OptimizerConfig};
use tch::{Device, Kind, Tensor};

/// Hidden-layer non-linearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// tanh (the paper's choice).
    Tanh,
    /// ReLU (the usual choice for Pendulum baselines).
    Relu,
}

/// Every DDPG hyper-parameter; saved beside the weights of each checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Hidden-layer widths of both networks.
    pub hidden: Vec<usize>,
    /// Hidden-layer non-linearity.
    pub activation: Activation,
    /// Batch normalization after every hidden linear layer.
    pub batch_norm: bool,
    /// Actor Adam learning rate.
    pub actor_lr: f64,
    /// Critic Adam learning rate.
    pub critic_lr: f64,
    /// Discount factor γ per step.
    pub gamma: f64,
    /// Polyak factor τ of the target updates.
    pub tau: f64,
    /// Mini-batch size.
    pub batch_size: usize,
    /// Replay capacity, transitions.
    pub replay_capacity: usize,
    /// Steps with uniformly random actions before the policy acts and learning starts.
    pub learning_starts: usize,
    /// Gradient updates per environment step.
    pub updates_per_step: usize,
    /// Final layers initialized U[−s, s] (Lillicrap et al. use 3e-3); `None` keeps PyTorch's
    /// default initialization.
    pub final_layer_init: Option<f64>,
    /// Act greedily (evaluation) with the target actor, the Polyak average of the recent actors,
    /// instead of the last iterate.
    pub deploy_target_actor: bool,
    /// Rewards are multiplied by this before learning.
    pub reward_scale: f64,
    /// Exploration noise and its schedule (normalized action units).
    pub noise: NoiseConfig,
    /// Seed of the network initialization, replay sampling and noise.
    pub seed: u64,
    /// Where the networks run.
    pub device: DeviceConfig,
    /// libtorch intra-op threads (1 is fastest for these small networks on CPU).
    pub num_threads: i32,
}

impl Default for DdpgConfig {
    /// The paper's building settings (Gao, Li & Wen 2019; Lillicrap et al. 2015 where the paper is
    /// silent): 2×128 tanh with batch normalization, Adam 1e-3, τ = 0.001, batch 128, OU noise
    /// 0.7 → 0.1 over 300 episodes; γ = 0.7 (see docs/agents.md for why).
    fn default() -> Self {
        Self {
            hidden: vec![128, 128],
            activation: Activation::Tanh,
            batch_norm: true,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            gamma: 0.7,
            tau: 0.001,
            batch_size: 128,
            replay_capacity: 100_000,
            learning_starts: 128,
            updates_per_step: 1,
            final_layer_init: Some(3e-3),
            deploy_target_actor: false,
            reward_scale: 1.0,
            noise: NoiseConfig::default(),
            seed: 0,
            device: DeviceConfig::Cpu,
            num_threads: 1,
        }
    }
}

impl DdpgConfig {
    /// Settings for Pendulum-v1 close to rl-baselines3-zoo's DDPG (γ 0.98, τ 0.005, OU σ 0.1,
    /// Adam 1e-3) with the paper's 2×128 networks and batch 128, ReLU, no batch normalization.
    pub fn pendulum() -> Self {
        Self {
            hidden: vec![128, 128],
            activation: Activation::Relu,
            batch_norm: false,
            gamma: 0.98,
            tau: 0.005,
            learning_starts: 1000,
            replay_capacity: 200_000,
            final_layer_init: None,
            noise: NoiseConfig {
                theta: 0.15,
                sigma_start: 0.1,
                sigma_end: 0.1,
                decay_episodes: 0,
            },
            ..Self::default()
        }
    }

    /// Checks every value, naming the field to fix.
    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |msg: &str| Err(AgentError::InvalidConfig(msg.to_string()));
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("ddpg.hidden must list at least one positive layer width");
        }
        if !(self.actor_lr > 0.0 && self.critic_lr > 0.0) {
            return bad("ddpg.actor_lr and ddpg.critic_lr must be positive");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("ddpg.gamma must lie in [0, 1]");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("ddpg.tau must lie in (0, 1]");
        }
        if self.batch_size == 0 || self.replay_capacity < self.batch_size {
            return bad("ddpg.batch_size must be positive and at most ddpg.replay_capacity");
        }
        if self.noise.sigma_start < 0.0 || self.noise.sigma_end < 0.0 || self.noise.theta < 0.0 {
            return bad("ddpg.noise.theta, sigma_start and sigma_end must be non-negative");
        }
        if self.num_threads < 1 {
            return bad("ddpg.num_threads must be at least 1");
        }
        Ok(())
    }
}

/// An MLP with optional batch normalization after each hidden layer.
#[derive(Debug)]
struct Mlp {
    layers: Vec<nn::Linear>,
    norms: Vec<nn::BatchNorm>,
    out: nn::Linear,
    activation: Activation,
    squash: bool,
}

impl Mlp {
    fn new(path: &nn::Path, input: usize, output: usize, config: &DdpgConfig, squash: bool) -> Self {
        let mut layers = Vec::new();
        let mut norms = Vec::new();
        let mut width = input as i64;
        for (k, &h) in config.hidden.iter().enumerate() {
            layers.push(nn::linear(
                path / format!("fc{k}"),
                width,
                h as i64,
                Default::default(),
            ));
            if config.batch_norm {
                norms.push(nn::batch_norm1d(
                    path / format!("bn{k}"),
                    h as i64,
                    Default::default(),
                ));
            }
            width = h as i64;
        }
        let out_config = match config.final_layer_init {
            Some(s) => nn::LinearConfig {
                ws_init: nn::Init::Uniform { lo: -s, up: s },
                bs_init: Some(nn::Init::Uniform { lo: -s, up: s }),
                bias: true,
            },
            None => Default::default(),
        };
        let out = nn::linear(path / "out", width, output as i64, out_config);
        Self {
            layers,
            norms,
            out,
            activation: config.activation,
            squash,
        }
    }

    fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        let mut h = x.shallow_clone();
        for (k, layer) in self.layers.iter().enumerate() {
            h = layer.forward(&h);
            if let Some(norm) = self.norms.get(k) {
                h = norm.forward_t(&h, train);
            }
            h = match self.activation {
                Activation::Tanh => h.tanh(),
                Activation::Relu => h.relu(),
            };
        }
        let y = self.out.forward(&h);
        if self.squash {
            y.tanh()
        } else {
            y
        }
    }
}

/// A network, its target copy, and the pairs of tensors the soft update blends.
struct Networks {
    vs: nn::VarStore,
    target_vs: nn::VarStore,
    net: Mlp,
    target: Mlp,
    pairs: Vec<(Tensor, Tensor)>,
    buffers: Vec<(Tensor, Tensor)>,
    trainable: Vec<Tensor>,
}

impl Networks {
    fn new(
        device: Device,
        input: usize,
        output: usize,
        config: &DdpgConfig,
        squash: bool,
    ) -> Result<Self, AgentError> {
        let vs = nn::VarStore::new(device);
        let mut target_vs = nn::VarStore::new(device);
        let net = Mlp::new(&vs.root(), input, output, config, squash);
        let target = Mlp::new(&target_vs.root(), input, output, config, squash);
        target_vs.copy(&vs)?;
        let (pairs, buffers) = tensor_pairs(&target_vs, &vs);
        let trainable = vs.trainable_variables();
        Ok(Self {
            vs,
            target_vs,
            net,
            target,
            pairs,
            buffers,
            trainable,
        })
    }

    /// Turns gradient tracking of the network's trainable weights on or off.
    fn set_trainable(&mut self, on: bool) {
        for v in &mut self.trainable {
            let _ = v.requires_grad_(on);
        }
    }

    /// θ′ ← τθ + (1 − τ)θ′ for every trainable variable; batch-norm statistics are copied.
    fn soft_update(&mut self, tau: f64) {
        tch::no_grad(|| {
            for (target, source) in &mut self.pairs {
                let _ = target.lerp_(source, tau);
            }
            // Batch-norm running statistics describe the activations, not learned weights: the
            // targets take them as they are, so they never normalize with stale statistics.
            for (target, source) in &mut self.buffers {
                target.copy_(source);
            }
        });
    }
}

/// Matching (target, source) tensors by name: trainable weights first, then buffers.
fn tensor_pairs(target: &nn::VarStore, source: &nn::VarStore) -> TensorPairs {
    let source = source.variables();
    let mut pairs: Vec<(String, Tensor, Tensor)> = target
        .variables()
        .into_iter()
        .map(|(name, t)| {
            let s = source[&name].shallow_clone();
            (name, t, s)
        })
        .collect();
    pairs.sort_by(|a, b| a.0.cmp(&b.0));
    let (weights, buffers): (Vec<_>, Vec<_>) = pairs.into_iter().partition(|(_, _, s)| s.requires_grad());
    let strip = |v: Vec<(String, Tensor, Tensor)>| v.into_iter().map(|(_, t, s)| (t, s)).collect();
    (strip(weights), strip(buffers))
}

type TensorPairs = (Vec<(Tensor, Tensor)>, Vec<(Tensor, Tensor)>);

/// Training progress saved with a checkpoint.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DdpgProgress {
    /// Episodes completed.
    pub episodes: usize,
    /// Environment steps observed.
    pub steps: u64,
    /// Gradient updates done.
    pub updates: u64,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    agent: String,
    config: DdpgConfig,
    observation_bounds: Bounds,
    action_bounds: Bounds,
    progress: DdpgProgress,
    rng: RngState,
    has_replay: bool,
}

const FILES: [&str; 4] = [
    "actor.safetensors",
    "critic.safetensors",
    "actor_target.safetensors",
    "critic_target.safetensors",
];

/// The DDPG agent.
pub struct Ddpg {
    config: DdpgConfig,
    observation_bounds: Bounds,
    action_bounds: Bounds,
    device: Device,
    actor: Networks,
    critic: Networks,
    actor_opt: nn::Optimizer,
    critic_opt: nn::Optimizer,
    replay: ReplayBuffer,
    noise: OrnsteinUhlenbeck,
    rng: ChaCha8Rng,
    progress: DdpgProgress,
    batch: Batch,
    scratch_obs: Vec<f32>,
    scratch_next: Vec<f32>,
    scratch_action: Vec<f32>,
    timings: UpdateTimings,
    /// Whether `save` also writes the replay buffer (large, but makes a resume exact).
    pub save_replay: bool,
}

impl std::fmt::Debug for Ddpg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ddpg")
            .field("config", &self.config)
            .field("progress", &self.progress)
            .finish_non_exhaustive()
    }
}

impl Ddpg {
    /// A fresh agent for an environment with the given observation and action bounds.
    pub fn new(
        config: DdpgConfig,
        observation_bounds: Bounds,
        action_bounds: Bounds,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if !observation_bounds.is_valid() || !action_bounds.is_valid() {
            return Err(AgentError::InvalidConfig(
                "every lower bound must be below its upper bound".into(),
            ));
        }
        let device = config.device.resolve()?;
        tch::set_num_threads(config.num_threads);
        let (o, a) = (observation_bounds.dim(), action_bounds.dim());
        let (actor, critic) = {
            let _init = super::TORCH_INIT.lock().unwrap_or_else(|e| e.into_inner());
            tch::manual_seed(config.seed as i64);
            (
                Networks::new(device, o, a, &config, true)?,
                Networks::new(device, o + a, 1, &config, false)?,
            )
        };
        let actor_opt = nn::Adam::default().build(&actor.vs, config.actor_lr)?;
        let critic_opt = nn::Adam::default().build(&critic.vs, config.critic_lr)?;
        let mut noise = OrnsteinUhlenbeck::new(a, config.noise.theta, config.noise.sigma_at(0));
        noise.reset();
        Ok(Self {
            replay: ReplayBuffer::new(config.replay_capacity, o, a),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            config,
            observation_bounds,
            action_bounds,
            device,
            actor,
            critic,
            actor_opt,
            critic_opt,
            noise,
            progress: DdpgProgress::default(),
            batch: Batch::default(),
            scratch_obs: vec![0.0; o],
            scratch_next: vec![0.0; o],
            scratch_action: vec![0.0; a],
            timings: UpdateTimings::default(),
            save_replay: false,
        })
    }

    /// Builds an agent from a checkpoint directory written by [`Agent::save`].
    pub fn from_checkpoint(dir: &Path) -> Result<Self, AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, "ddpg")?;
        let mut agent = Self::new(header.config, header.observation_bounds, header.action_bounds)?;
        agent.load(dir)?;
        Ok(agent)
    }

    /// The configuration in use.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }

    /// Training progress counters.
    pub fn progress(&self) -> &DdpgProgress {
        &self.progress
    }

    /// The critic's value Q(s, a) of an observation and action in physical units.
    pub fn q_value(&self, observation: &[f32], action: &[f32]) -> f64 {
        let mut o = vec![0.0; observation.len()];
        let mut a = vec![0.0; action.len()];
        self.observation_bounds.normalize_into(observation, &mut o);
        self.action_bounds.normalize_into(action, &mut a);
        let x = Tensor::cat(&[self.row(&o), self.row(&a)], 1);
        tch::no_grad(|| self.critic.net.forward_t(&x, false).double_value(&[0, 0]))
    }

    /// The actor that [`Agent::act`] uses without exploration, copied out of libtorch.
    pub fn frozen_actor(&self) -> Result<super::frozen::FrozenActor, AgentError> {
        let vs = if self.config.deploy_target_actor {
            &self.actor.target_vs
        } else {
            &self.actor.vs
        };
        Ok(super::frozen::FrozenActor {
            network: super::frozen::FrozenMlp::from_var_store(
                vs,
                self.observation_bounds.dim(),
                &self.config.hidden,
                self.action_bounds.dim(),
                self.config.batch_norm,
                self.config.activation,
                true,
            )?,
            observation_bounds: self.observation_bounds.clone(),
            action_bounds: self.action_bounds.clone(),
        })
    }

    fn row(&self, values: &[f32]) -> Tensor {
        Tensor::from_slice(values)
            .view([1, values.len() as i64])
            .to_device(self.device)
    }

    fn matrix(&self, values: &[f32], rows: usize) -> Tensor {
        Tensor::from_slice(values)
            .view([rows as i64, (values.len() / rows) as i64])
            .to_device(self.device)
    }

    fn update(&mut self) {
        let t0 = Instant::now();
        let n = self.config.batch_size;
        self.replay.sample_into(&mut self.rng, n, &mut self.batch);
        let obs = self.matrix(&self.batch.observations, n);
        let actions = self.matrix(&self.batch.actions, n);
        let rewards = self.matrix(&self.batch.rewards, n);
        let next_obs = self.matrix(&self.batch.next_observations, n);
        let not_terminal = 1.0 - self.matrix(&self.batch.terminals, n);
        let t1 = Instant::now();

        let target_q = tch::no_grad(|| {
            let next_actions = self.actor.target.forward_t(&next_obs, false);
            let next_q = self
                .critic
                .target
                .forward_t(&Tensor::cat(&[&next_obs, &next_actions], 1), false);
            rewards * self.config.reward_scale + next_q * not_terminal * self.config.gamma
        });
        let q = self
            .critic
            .net
            .forward_t(&Tensor::cat(&[&obs, &actions], 1), true);
        let critic_loss = q.mse_loss(&target_q, tch::Reduction::Mean);
        self.critic_opt.backward_step(&critic_loss);
        let t2 = Instant::now();

        // The actor's loss needs gradients through the critic's activations, not into its
        // weights: freezing them for this pass skips the weight-gradient matrix products.
        self.critic.set_trainable(false);
        let policy_actions = self.actor.net.forward_t(&obs, true);
        let actor_loss = -self
            .critic
            .net
            .forward_t(&Tensor::cat(&[&obs, &policy_actions], 1), false)
            .mean(Kind::Float);
        self.actor_opt.backward_step(&actor_loss);
        self.critic.set_trainable(true);
        let t3 = Instant::now();

        self.actor.soft_update(self.config.tau);
        self.critic.soft_update(self.config.tau);
        let t4 = Instant::now();

        self.progress.updates += 1;
        self.timings.updates += 1;
        self.timings.replay_sample += t1 - t0;
        self.timings.critic_update += t2 - t1;
        self.timings.actor_update += t3 - t2;
        self.timings.target_update += t4 - t3;
    }
}

impl Agent for Ddpg {
    fn name(&self) -> &'static str {
        "ddpg"
    }

    fn act(&mut self, observation: &[f32], explore: bool) -> Vec<f32> {
        let a = self.action_bounds.dim();
        if explore && (self.progress.steps as usize) < self.config.learning_starts {
            let u: Vec<f32> = (0..a).map(|_| self.rng.random_range(-1.0f32..=1.0)).collect();
            return self.action_bounds.denormalize(&u);
        }
        self.observation_bounds
            .normalize_into(observation, &mut self.scratch_obs);
        let x = self.row(&self.scratch_obs);
        let y = tch::no_grad(|| {
            if !explore && self.config.deploy_target_actor {
                self.actor.target.forward_t(&x, false)
            } else {
                self.actor.net.forward_t(&x, false)
            }
        });
        let mut u = vec![0.0f32; a];
        y.view([-1]).to_device(Device::Cpu).copy_data(&mut u, a);
        if explore {
            let noise = self.noise.sample(&mut self.rng);
            for (ui, ni) in u.iter_mut().zip(noise) {
                *ui = (*ui + *ni as f32).clamp(-1.0, 1.0);
            }
        }
        self.action_bounds.denormalize(&u)
    }

    fn observe(&mut self, t: Transition<'_>) {
        self.observation_bounds
            .normalize_into(t.observation, &mut self.scratch_obs);
        self.observation_bounds
            .normalize_into(t.next_observation, &mut self.scratch_next);
        self.action_bounds
            .normalize_into(t.action, &mut self.scratch_action);
        for u in &mut self.scratch_action {
            *u = u.clamp(-1.0, 1.0);
        }
        self.replay.push(
            &self.scratch_obs,
            &self.scratch_action,
            t.reward,
            &self.scratch_next,
            t.terminal,
        );
        self.progress.steps += 1;
    }

    fn train(&mut self) {
        if (self.progress.steps as usize) < self.config.learning_starts.max(self.config.batch_size) {
            return;
        }
        for _ in 0..self.config.updates_per_step {
            self.update();
        }
    }

    fn end_episode(&mut self) {
        self.progress.episodes += 1;
        self.noise.reset();
        self.noise
            .set_sigma(self.config.noise.sigma_at(self.progress.episodes));
    }

    fn episodes_done(&self) -> usize {
        self.progress.episodes
    }

    fn exploration(&self) -> f64 {
        self.noise.sigma()
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        let header = Header {
            agent: "ddpg".into(),
            config: self.config.clone(),
            observation_bounds: self.observation_bounds.clone(),
            action_bounds: self.action_bounds.clone(),
            progress: self.progress.clone(),
            rng: RngState::capture(&self.rng),
            has_replay: self.save_replay,
        };
        super::write_checkpoint_json(dir, &header)?;
        let stores = [
            &self.actor.vs,
            &self.critic.vs,
            &self.actor.target_vs,
            &self.critic.target_vs,
        ];
        for (file, vs) in FILES.iter().zip(stores) {
            vs.save(dir.join(file))?;
        }
        if self.save_replay {
            self.replay.save(&dir.join("replay.bin"))?;
        }
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        let header: Header = super::read_checkpoint_json(dir)?;
        super::expect_kind(dir, &header.agent, "ddpg")?;
        let path = dir.join(super::CHECKPOINT_FILE);
        if header.observation_bounds != self.observation_bounds || header.action_bounds != self.action_bounds
        {
            return Err(AgentError::CorruptCheckpoint {
                path,
                reason: "observation or action bounds differ from this agent's".into(),
            });
        }
        if header.config.hidden != self.config.hidden || header.config.batch_norm != self.config.batch_norm {
            return Err(AgentError::CorruptCheckpoint {
                path,
                reason: "network shape differs from this agent's".into(),
            });
        }
        let stores = [
            &mut self.actor.vs,
            &mut self.critic.vs,
            &mut self.actor.target_vs,
            &mut self.critic.target_vs,
        ];
        for (file, vs) in FILES.iter().zip(stores) {
            let path = dir.join(file);
            if !path.exists() {
                return Err(AgentError::CorruptCheckpoint {
                    path,
                    reason: "file missing".into(),
                });
            }
            vs.load(&path).map_err(|e| AgentError::CorruptCheckpoint {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        }
        self.rng = header
            .rng
            .restore()
            .ok_or_else(|| AgentError::CorruptCheckpoint {
                path: path.clone(),
                reason: "bad rng state".into(),
            })?;
        if header.has_replay {
            self.replay = ReplayBuffer::load(
                &dir.join("replay.bin"),
                self.observation_bounds.dim(),
                self.action_bounds.dim(),
            )?;
        }
        self.progress = header.progress;
        self.noise.reset();
        self.noise
            .set_sigma(self.config.noise.sigma_at(self.progress.episodes));
        Ok(())
    }

    fn timings(&self) -> UpdateTimings {
        self.timings
    }

    fn freeze(&self) -> Option<Box<dyn super::frozen::GreedyPolicy>> {
        self.frozen_actor()
            .ok()
            .map(|a| Box::new(a) as Box<dyn super::frozen::GreedyPolicy>)
    }
}
