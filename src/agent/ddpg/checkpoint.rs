//! DDPG checkpoints: a JSON header (configuration, bounds, progress, random state) beside the
//! safetensors of the four networks, the two Adam states and, optionally, the replay buffer.
//! Checkpoints written before the optimizer state was saved load with fresh Adam moments.

use super::{Ddpg, DdpgConfig, DdpgProgress};
use crate::agent::replay::ReplayBuffer;
use crate::agent::{self, Agent, AgentError, RngState};
use crate::env::Bounds;
use std::path::Path;
use tch::Tensor;

/// The JSON part of a checkpoint.
#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    agent: String,
    config: DdpgConfig,
    observation_bounds: Bounds,
    action_bounds: Bounds,
    progress: DdpgProgress,
    rng: RngState,
    has_replay: bool,
    /// Whether `demonstrations.bin` holds the demonstrations (always written when the agent
    /// has some, since a resumed run needs them to learn as it did).
    #[serde(default)]
    has_demonstrations: bool,
}

/// The file of the demonstrations.
const DEMONSTRATIONS_FILE: &str = "demonstrations.bin";

/// The weights of the actor, the critic and their targets.
const FILES: [&str; 4] = [
    "actor.safetensors",
    "critic.safetensors",
    "actor_target.safetensors",
    "critic_target.safetensors",
];

/// The Adam moments of the actor and the critic.
const ADAM_FILES: [&str; 2] = ["actor_adam.safetensors", "critic_adam.safetensors"];

impl Ddpg {
    /// Builds an agent from a checkpoint directory written by [`Agent::save`].
    pub fn from_checkpoint(dir: &Path) -> Result<Self, AgentError> {
        let header: Header = agent::read_checkpoint_json(dir)?;
        agent::expect_kind(dir, &header.agent, "ddpg")?;
        let mut agent = Self::new(header.config, header.observation_bounds, header.action_bounds)?;
        agent.load(dir)?;
        Ok(agent)
    }

    /// Writes the checkpoint of [`Agent::save`] into `dir`.
    pub(super) fn write_checkpoint(&self, dir: &Path) -> Result<(), AgentError> {
        let header = Header {
            agent: "ddpg".into(),
            config: self.config.clone(),
            observation_bounds: self.observation_bounds.clone(),
            action_bounds: self.action_bounds.clone(),
            progress: self.progress.clone(),
            rng: RngState::capture(&self.rng),
            has_replay: self.save_replay,
            has_demonstrations: self.demonstrations.is_some(),
        };
        agent::write_checkpoint_json(dir, &header)?;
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
        if let Some(demonstrations) = &self.demonstrations {
            demonstrations.save(&dir.join(DEMONSTRATIONS_FILE))?;
        }
        Ok(())
    }

    /// Reads the checkpoint of [`Agent::load`] from `dir` into this agent, whose bounds and
    /// network shape must match it.
    pub(super) fn read_checkpoint(&mut self, dir: &Path) -> Result<(), AgentError> {
        let header: Header = agent::read_checkpoint_json(dir)?;
        agent::expect_kind(dir, &header.agent, "ddpg")?;
        let path = dir.join(agent::CHECKPOINT_FILE);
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
        self.demonstrations = header
            .has_demonstrations
            .then(|| {
                ReplayBuffer::load(
                    &dir.join(DEMONSTRATIONS_FILE),
                    self.observation_bounds.dim(),
                    self.action_bounds.dim(),
                )
            })
            .transpose()?;
        self.progress = header.progress;
        self.noise.reset();
        self.noise
            .set_sigma(self.config.noise.sigma_schedule().at(self.progress.episodes));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{assert_aliased, feed, small_agent};
    use super::*;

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
    fn a_loaded_agent_continues_the_checkpoints_draws_until_reseeded() {
        // Past its random warm-up, before updates can drive the actor to a bound.
        let mut agent = small_agent(3);
        feed(&mut agent, 9);
        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        let explore = |agent: &mut Ddpg| {
            (0..4)
                .flat_map(|_| agent.act(&[0.1, -0.2, 0.3], true))
                .collect::<Vec<f32>>()
        };
        let loaded = || Ddpg::from_checkpoint(dir.path()).unwrap();
        let continued = explore(&mut loaded());
        assert_eq!(continued, explore(&mut loaded()));
        let reseeded = |seed| {
            let mut agent = loaded();
            agent.reseed(seed);
            explore(&mut agent)
        };
        assert_ne!(reseeded(8), continued);
        assert_ne!(reseeded(8), reseeded(9));
        assert_eq!(reseeded(8), reseeded(8));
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
