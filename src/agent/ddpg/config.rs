//! The hyper-parameters of DDPG ([`DdpgConfig`]): network shape, optimizer, replay, exploration
//! noise and device, with the paper's building defaults, a Pendulum preset and validation. The
//! configuration is saved beside the weights of each checkpoint.

use crate::agent::network::Activation;
use crate::agent::noise::NoiseConfig;
use crate::agent::{AgentError, DeviceConfig};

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
    /// Learning from demonstrations; in force only once the agent holds some.
    pub demonstrations: DemonstrationConfig,
    /// Seed of the network initialization, replay sampling and noise.
    pub seed: u64,
    /// Where the networks run.
    pub device: DeviceConfig,
    /// libtorch intra-op threads (1 is fastest for these small networks on CPU).
    pub num_threads: i32,
}

/// How DDPG learns from demonstrations, as DDPGfD does (Vecerik et al. 2017, "Leveraging
/// Demonstrations for Deep Reinforcement Learning on Robotics Problems with Sparse Rewards",
/// arXiv:1707.08817; the behaviour-cloning term with its Q-filter from Nair et al. 2018,
/// "Overcoming Exploration in Reinforcement Learning with Demonstrations", arXiv:1709.10089):
/// the demonstrated transitions are kept in a buffer of their own that experience never
/// overwrites, every mini-batch draws a share of its rows from it, and on those rows the actor
/// is also pulled towards the demonstrated action wherever the critic values that action above
/// the actor's own.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DemonstrationConfig {
    /// Share of each mini-batch drawn from the demonstrations, once the experience fills a
    /// mini-batch (before that, every row is a demonstration).
    pub share: f64,
    /// Weight of the behaviour-cloning term (squared distance in normalized action units) beside
    /// the actor's −Q.
    pub bc_weight: f64,
    /// Demonstrated transitions kept; the oldest is overwritten beyond it.
    pub capacity: usize,
}

impl Default for DemonstrationConfig {
    fn default() -> Self {
        Self {
            share: 0.25,
            bc_weight: 1.0,
            capacity: 20_000,
        }
    }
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
            demonstrations: DemonstrationConfig::default(),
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
        if self.hidden.len() > crate::agent::MAX_HIDDEN_LAYERS
            || self.hidden.iter().any(|&w| w > crate::agent::MAX_HIDDEN_WIDTH)
        {
            return bad("ddpg.hidden must list at most 16 layers of at most 16384 units");
        }
        if self.replay_capacity > crate::agent::MAX_REPLAY_CAPACITY {
            return bad("ddpg.replay_capacity must be at most 10000000");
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
        let demos = &self.demonstrations;
        if !(0.0..=1.0).contains(&demos.share) || !(0.0..f64::INFINITY).contains(&demos.bc_weight) {
            return bad("ddpg.demonstrations.share must lie in [0, 1] and bc_weight be non-negative");
        }
        if demos.capacity == 0 || demos.capacity > crate::agent::MAX_REPLAY_CAPACITY {
            return bad("ddpg.demonstrations.capacity must be between 1 and 10000000");
        }
        if self.num_threads < 1 {
            return bad("ddpg.num_threads must be at least 1");
        }
        Ok(())
    }
}
