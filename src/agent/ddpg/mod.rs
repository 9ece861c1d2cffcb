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
//!
//! This file holds the learner [`Ddpg`], its construction and its inference helpers; beside it are
//! `config` (the hyper-parameters, [`DdpgConfig`]), `networks` (the MLPs and their target copies),
//! `flat` (flat weight vectors and their Adam), `update` (one gradient step), `agent_impl` (the
//! [`Agent`](crate::agent::Agent) implementation) and `checkpoint` (saving and loading).

mod agent_impl;
mod checkpoint;
mod config;
mod flat;
mod networks;
#[cfg(test)]
mod test_support;
mod update;

pub use crate::agent::network::Activation;
pub use config::{DdpgConfig, DemonstrationConfig};

use crate::agent::frozen::{FrozenActor, FrozenMlp};
use crate::agent::noise::OrnsteinUhlenbeck;
use crate::agent::replay::{Batch, ReplayBuffer};
use crate::agent::{AgentError, UpdateTimings, TORCH_INIT};
use crate::env::Bounds;
use networks::{Mlp, Networks};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::nn;
use tch::{Device, Tensor};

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

/// The DDPG agent.
pub struct Ddpg {
    config: DdpgConfig,
    observation_bounds: Bounds,
    action_bounds: Bounds,
    device: Device,
    actor: Networks,
    critic: Networks,
    replay: ReplayBuffer,
    /// Demonstrated transitions ([`DemonstrationConfig`]), once the agent was given some.
    demonstrations: Option<ReplayBuffer>,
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
            let _init = TORCH_INIT.lock().unwrap_or_else(|e| e.into_inner());
            tch::manual_seed(config.seed as i64);
            (
                Networks::new(device, o, a, &config, true, config.actor_lr)?,
                Networks::new(device, o + a, 1, &config, false, config.critic_lr)?,
            )
        };
        let mut noise = OrnsteinUhlenbeck::new(a, config.noise.theta, config.noise.sigma_schedule().at(0));
        noise.reset();
        Ok(Self {
            replay: ReplayBuffer::new(config.replay_capacity, o, a),
            demonstrations: None,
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

    /// The actor that [`Agent::act`](crate::agent::Agent::act) uses without exploration, copied out of libtorch.
    pub fn frozen_actor(&self) -> Result<FrozenActor, AgentError> {
        let vs = self.acting_store();
        Ok(FrozenActor {
            network: FrozenMlp::from_var_store(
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
}
