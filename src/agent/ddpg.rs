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
use tch::nn::{self, Module, ModuleT};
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

/// A network and its target copy. The trainable weights of each are one flat tensor
/// ([`FlatWeights`]); the target's batch-norm statistics are the network's own tensors, since
/// statistics describe the activations, not learned weights, and the target never normalizes with
/// stale ones.
struct Networks {
    vs: nn::VarStore,
    target_vs: nn::VarStore,
    net: Mlp,
    target: Mlp,
    weights: FlatWeights,
    target_weights: FlatWeights,
    adam: FlatAdam,
}

impl Networks {
    fn new(
        device: Device,
        input: usize,
        output: usize,
        config: &DdpgConfig,
        squash: bool,
        lr: f64,
    ) -> Result<Self, AgentError> {
        let vs = nn::VarStore::new(device);
        let mut target_vs = nn::VarStore::new(device);
        let net = Mlp::new(&vs.root(), input, output, config, squash);
        let target = Mlp::new(&target_vs.root(), input, output, config, squash);
        target_vs.copy(&vs)?;
        let source = vs.variables();
        let mut names: Vec<&String> = source.keys().collect();
        names.sort();
        let mut targets = target_vs.variables();
        let (mut weights, mut target_weights) = (Vec::new(), Vec::new());
        for name in names {
            let (s, mut t) = (
                source[name].shallow_clone(),
                targets.remove(name).expect("same layout"),
            );
            if s.requires_grad() {
                weights.push(s);
                target_weights.push(t);
            } else {
                t.set_data(&s);
            }
        }
        let weights = FlatWeights::new(weights, device);
        let target_weights = FlatWeights::new(target_weights, device);
        let adam = FlatAdam::new(lr, &weights.flat);
        Ok(Self {
            vs,
            target_vs,
            net,
            target,
            weights,
            target_weights,
            adam,
        })
    }

    /// One Adam step down the gradient of `loss` with respect to this network's weights.
    fn descend(&mut self, loss: &Tensor) {
        let grad = self.weights.gradient(loss);
        self.adam.step(&mut self.weights.flat, &grad);
    }

    /// θ′ ← τθ + (1 − τ)θ′ over every trainable weight at once.
    fn soft_update(&mut self, tau: f64) {
        tch::no_grad(|| {
            let _ = self.target_weights.flat.lerp_(&self.weights.flat, tau);
        });
    }
}

/// A network's trainable weights laid end to end in one tensor: each variable of the var store
/// aliases a slice of it, so Adam and the soft update are a few whole-vector operations instead of
/// a few per weight tensor (the updates of these small networks are bound by operator count).
struct FlatWeights {
    /// Every trainable weight, end to end.
    flat: Tensor,
    /// The variables, in the order of `flat`.
    variables: Vec<Tensor>,
}

impl FlatWeights {
    /// Moves `variables` into one new tensor and points each at its slice.
    fn new(mut variables: Vec<Tensor>, device: Device) -> Self {
        let total: i64 = variables.iter().map(|v| v.numel() as i64).sum();
        let flat = Tensor::zeros([total], (Kind::Float, device));
        tch::no_grad(|| {
            let mut offset = 0;
            for variable in &mut variables {
                let n = variable.numel() as i64;
                let mut slot = flat.narrow(0, offset, n).view(variable.size().as_slice());
                slot.copy_(variable);
                variable.set_data(&slot);
                offset += n;
            }
        });
        Self { flat, variables }
    }

    /// The gradient of `loss` with respect to every weight, end to end. Only these weights are
    /// differentiated: the other networks the loss passes through get no weight gradients.
    fn gradient(&self, loss: &Tensor) -> Tensor {
        let grads = Tensor::run_backward(&[loss], &self.variables, false, false);
        let flat: Vec<Tensor> = grads.iter().map(|g| g.view([-1])).collect();
        Tensor::cat(&flat, 0)
    }
}

/// Adam (Kingma & Ba 2015) on a flat weight vector, with PyTorch's defaults (β₁ 0.9, β₂ 0.999,
/// ε 1e-8, no weight decay) and its update rule, so it follows `torch.optim.Adam` step for step.
struct FlatAdam {
    lr: f64,
    exp_avg: Tensor,
    exp_avg_sq: Tensor,
    steps: i64,
}

impl FlatAdam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    fn new(lr: f64, weights: &Tensor) -> Self {
        Self {
            lr,
            exp_avg: weights.zeros_like(),
            exp_avg_sq: weights.zeros_like(),
            steps: 0,
        }
    }

    /// One step of `weights` along `grad`.
    fn step(&mut self, weights: &mut Tensor, grad: &Tensor) {
        self.steps += 1;
        let t = self.steps as i32;
        let bias1 = 1.0 - Self::BETA1.powi(t);
        let bias2 = 1.0 - Self::BETA2.powi(t);
        let step_size = self.lr / bias1;
        tch::no_grad(|| {
            let _ = self.exp_avg.lerp_(grad, 1.0 - Self::BETA1);
            let _ = self.exp_avg_sq.lerp_(&(grad * grad), 1.0 - Self::BETA2);
            // weights −= step_size · m / (√v / √bias2 + ε), as one addcdiv with the sign and step
            // size folded into the denominator.
            let mut denom = self.exp_avg_sq.sqrt();
            let _ = denom.g_div_scalar_(bias2.sqrt());
            let _ = denom.g_add_scalar_(Self::EPS);
            let _ = denom.g_mul_scalar_(-1.0 / step_size);
            let _ = weights.addcdiv_(&self.exp_avg, &denom);
        });
    }

    /// The moments and step count, for a checkpoint.
    fn state(&self) -> [(&'static str, Tensor); 3] {
        [
            ("exp_avg", self.exp_avg.shallow_clone()),
            ("exp_avg_sq", self.exp_avg_sq.shallow_clone()),
            ("steps", Tensor::from_slice(&[self.steps])),
        ]
    }

    /// Restores [`FlatAdam::state`]; `Err` names what does not fit.
    fn restore(&mut self, tensors: &[(String, Tensor)]) -> Result<(), String> {
        let get = |name: &str| {
            tensors
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t)
                .ok_or_else(|| format!("no tensor {name}"))
        };
        let (m, v, steps) = (get("exp_avg")?, get("exp_avg_sq")?, get("steps")?);
        if m.size() != self.exp_avg.size() || v.size() != self.exp_avg_sq.size() {
            return Err(format!(
                "optimizer moments of {:?} values, the network has {:?}",
                m.size(),
                self.exp_avg.size()
            ));
        }
        tch::no_grad(|| {
            self.exp_avg.copy_(m);
            self.exp_avg_sq.copy_(v);
        });
        self.steps = steps.int64_value(&[0]);
        Ok(())
    }
}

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

/// The Adam moments of the actor and the critic.
const ADAM_FILES: [&str; 2] = ["actor_adam.safetensors", "critic_adam.safetensors"];

/// The DDPG agent.
pub struct Ddpg {
    config: DdpgConfig,
    observation_bounds: Bounds,
    action_bounds: Bounds,
    device: Device,
    actor: Networks,
    critic: Networks,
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
                Networks::new(device, o, a, &config, true, config.actor_lr)?,
                Networks::new(device, o + a, 1, &config, false, config.critic_lr)?,
            )
        };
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

    /// The var store of the actor that acts greedily (the target actor with
    /// `deploy_target_actor`).
    fn acting_store(&self) -> &nn::VarStore {
        if self.config.deploy_target_actor {
            &self.actor.target_vs
        } else {
            &self.actor.vs
        }
    }

    /// The actor that acts greedily (the target actor with `deploy_target_actor`).
    fn acting_actor(&self) -> &Mlp {
        if self.config.deploy_target_actor {
            &self.actor.target
        } else {
            &self.actor.net
        }
    }

    /// The actor that [`Agent::act`] uses without exploration, copied out of libtorch.
    pub fn frozen_actor(&self) -> Result<super::frozen::FrozenActor, AgentError> {
        let vs = self.acting_store();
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
        self.critic.descend(&critic_loss);
        let t2 = Instant::now();

        // The actor's gradient passes through the critic's activations but asks for none of its
        // weights, so the critic's weight-gradient products are skipped.
        let policy_actions = self.actor.net.forward_t(&obs, true);
        let actor_loss = -self
            .critic
            .net
            .forward_t(&Tensor::cat(&[&obs, &policy_actions], 1), false)
            .mean(Kind::Float);
        self.actor.descend(&actor_loss);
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
        let actor = if explore {
            &self.actor.net
        } else {
            self.acting_actor()
        };
        let y = tch::no_grad(|| actor.forward_t(&x, false));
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

    fn act_greedy_batch(&mut self, observations: &[Vec<f32>]) -> Vec<Vec<f32>> {
        let (o, a) = (self.observation_bounds.dim(), self.action_bounds.dim());
        if observations.is_empty() {
            return Vec::new();
        }
        let mut x = vec![0.0f32; observations.len() * o];
        for (row, observation) in x.chunks_mut(o).zip(observations) {
            self.observation_bounds.normalize_into(observation, row);
        }
        let x = self.matrix(&x, observations.len());
        let y = tch::no_grad(|| self.acting_actor().forward_t(&x, false));
        let n = observations.len() * a;
        let mut u = vec![0.0f32; n];
        y.view([-1]).to_device(Device::Cpu).copy_data(&mut u, n);
        u.chunks(a)
            .map(|row| self.action_bounds.denormalize(row))
            .collect()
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
        for (file, networks) in ADAM_FILES.iter().zip([&self.actor, &self.critic]) {
            Tensor::write_safetensors(&networks.adam.state(), dir.join(file))?;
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
        // Checkpoints from before the optimizer state was saved resume with fresh moments.
        for (file, networks) in ADAM_FILES.iter().zip([&mut self.actor, &mut self.critic]) {
            let path = dir.join(file);
            if path.exists() {
                let corrupt = |reason: String| AgentError::CorruptCheckpoint {
                    path: path.clone(),
                    reason,
                };
                let tensors = Tensor::read_safetensors(&path).map_err(|e| corrupt(e.to_string()))?;
                networks.adam.restore(&tensors).map_err(corrupt)?;
            }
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

    fn policy_snapshot(&self) -> Option<super::PolicySnapshot> {
        Some(super::PolicySnapshot::new(super::copy_variables(
            self.acting_store(),
        )))
    }

    fn restore_policy(&mut self, snapshot: super::PolicySnapshot) {
        if let Some(copies) = snapshot.into_inner::<Vec<(String, Tensor)>>() {
            super::restore_variables(self.acting_store(), &copies);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::OptimizerConfig;

    /// Every variable, flattened and end to end: what the flat tensor must hold.
    fn concatenated(weights: &FlatWeights) -> Tensor {
        let parts: Vec<Tensor> = weights.variables.iter().map(|v| v.detach().view([-1])).collect();
        Tensor::cat(&parts, 0)
    }

    #[test]
    fn flat_adam_follows_libtorch_adam() {
        let x = Tensor::from_slice(&[0.5f32, -1.0, 2.0, 0.25, 1.5, -0.75]).view([2, 3]);
        let make = || {
            let vs = nn::VarStore::new(Device::Cpu);
            let w = vs.root().var_copy(
                "w",
                &Tensor::from_slice(&[0.1f32, -0.2, 0.3, 0.4, -0.5, 0.6]).view([3, 2]),
            );
            let b = vs.root().var_copy("b", &Tensor::from_slice(&[0.05f32, -0.05]));
            (vs, w, b)
        };
        let loss = |w: &Tensor, b: &Tensor| (x.matmul(w) + b).pow_tensor_scalar(2).sum(Kind::Float);
        let (reference_vs, w1, b1) = make();
        let mut reference = nn::Adam::default().build(&reference_vs, 1e-2).unwrap();
        let (_vs, w2, b2) = make();
        let mut weights = FlatWeights::new(vec![w2.shallow_clone(), b2.shallow_clone()], Device::Cpu);
        let mut adam = FlatAdam::new(1e-2, &weights.flat);
        for _ in 0..50 {
            reference.backward_step(&loss(&w1, &b1));
            let grad = weights.gradient(&loss(&w2, &b2));
            adam.step(&mut weights.flat, &grad);
        }
        let diff = |a: &Tensor, b: &Tensor| (a - b).abs().max().double_value(&[]);
        assert!(diff(&w1, &w2) < 1e-6, "w: {}", diff(&w1, &w2));
        assert!(diff(&b1, &b2) < 1e-6, "b: {}", diff(&b1, &b2));
        // The variables are views of the flat tensor, so they moved with it.
        assert!(diff(&concatenated(&weights), &weights.flat) == 0.0);
    }

    fn small_agent(seed: u64) -> Ddpg {
        let config = DdpgConfig {
            hidden: vec![16, 16],
            batch_size: 8,
            learning_starts: 8,
            tau: 0.1,
            seed,
            ..DdpgConfig::default()
        };
        let bounds = Bounds::new(vec![-1.0; 3], vec![1.0; 3]);
        Ddpg::new(config, bounds, Bounds::new(vec![-2.0], vec![2.0])).unwrap()
    }

    fn feed(agent: &mut Ddpg, steps: usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..steps {
            let obs: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let next: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let action = agent.act(&obs, true);
            agent.observe(Transition {
                observation: &obs,
                action: &action,
                reward: -obs[0].abs(),
                next_observation: &next,
                terminal: false,
                episode_end: false,
            });
            agent.train();
        }
    }

    fn assert_aliased(agent: &Ddpg) {
        for networks in [&agent.actor, &agent.critic] {
            for weights in [&networks.weights, &networks.target_weights] {
                let gap = (concatenated(weights) - &weights.flat)
                    .abs()
                    .max()
                    .double_value(&[]);
                assert_eq!(gap, 0.0, "a variable no longer aliases the flat weights");
            }
        }
    }

    #[test]
    fn a_restored_snapshot_acts_as_the_policy_it_copied() {
        let mut agent = small_agent(5);
        feed(&mut agent, 30);
        let probes: Vec<Vec<f32>> = (0..5).map(|i| vec![0.4 * i as f32 - 0.8, 0.1, -0.3]).collect();
        let before: Vec<Vec<f32>> = probes.iter().map(|o| agent.act(o, false)).collect();
        let snapshot = agent.policy_snapshot().unwrap();
        feed(&mut agent, 30);
        let moved: Vec<Vec<f32>> = probes.iter().map(|o| agent.act(o, false)).collect();
        assert_ne!(before, moved, "training moved the policy");
        agent.restore_policy(snapshot);
        let after: Vec<Vec<f32>> = probes.iter().map(|o| agent.act(o, false)).collect();
        assert_eq!(before, after);
        // Restoring writes into the flat weights, so training continues from the restored actor.
        assert_aliased(&agent);
        feed(&mut agent, 5);
        assert_aliased(&agent);
    }

    #[test]
    fn batched_greedy_actions_match_one_by_one() {
        let mut agent = small_agent(6);
        feed(&mut agent, 30);
        let probes: Vec<Vec<f32>> = (0..7).map(|i| vec![0.3 * i as f32 - 1.0, -0.2, 0.5]).collect();
        let batched = agent.act_greedy_batch(&probes);
        assert_eq!(batched.len(), probes.len());
        for (o, b) in probes.iter().zip(&batched) {
            let single = agent.act(o, false);
            assert!((single[0] - b[0]).abs() < 1e-5, "{single:?} against {b:?}");
        }
        assert!(agent.act_greedy_batch(&[]).is_empty());
    }

    #[test]
    fn weights_stay_one_flat_tensor_through_updates_and_checkpoints() {
        let mut agent = small_agent(3);
        let before = agent.actor.weights.flat.copy();
        let target_before = agent.critic.target_weights.flat.copy();
        feed(&mut agent, 40);
        assert!(agent.progress().updates > 0);
        assert_aliased(&agent);
        assert!(
            agent
                .actor
                .weights
                .flat
                .not_equal_tensor(&before)
                .any()
                .int64_value(&[])
                == 1
        );
        assert!(
            agent
                .critic
                .target_weights
                .flat
                .not_equal_tensor(&target_before)
                .any()
                .int64_value(&[])
                == 1
        );

        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        let mut loaded = small_agent(4);
        loaded.load(dir.path()).unwrap();
        assert_aliased(&loaded);
        for (a, b) in [(&agent.actor, &loaded.actor), (&agent.critic, &loaded.critic)] {
            assert!(a.weights.flat.equal(&b.weights.flat));
            assert!(a.target_weights.flat.equal(&b.target_weights.flat));
            assert!(a.adam.exp_avg_sq.equal(&b.adam.exp_avg_sq));
            assert_eq!(a.adam.steps, b.adam.steps);
        }
        // Loaded weights train: the flat tensor the optimizer moves is the one the network uses.
        feed(&mut loaded, 5);
        assert_aliased(&loaded);
    }

    #[test]
    fn a_corrupt_optimizer_state_is_a_clear_error() {
        let agent = small_agent(5);
        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        std::fs::write(dir.path().join("critic_adam.safetensors"), b"garbage").unwrap();
        let error = Ddpg::from_checkpoint(dir.path()).unwrap_err();
        assert!(error.to_string().contains("critic_adam.safetensors"), "{error}");
    }
}
