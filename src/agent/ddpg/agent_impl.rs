//! DDPG behind the [`Agent`] seam: acting (uniformly random before `learning_starts`, then the
//! actor plus Ornstein-Uhlenbeck noise when exploring), storing normalized transitions, training,
//! the per-episode noise schedule, checkpoints, freezing and policy snapshots.

use super::Ddpg;
use crate::agent::frozen::GreedyPolicy;
use crate::agent::replay::ReplayBuffer;
use crate::agent::{self, Agent, AgentError, PolicySnapshot, Transition, UpdateTimings};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use tch::{Device, Tensor};

impl Ddpg {
    /// Writes a transition's observations and action, normalized (the action clamped to
    /// [−1, 1]), into the scratch rows.
    fn normalize_transition(&mut self, t: &Transition<'_>) {
        self.observation_bounds
            .normalize_into(t.observation, &mut self.scratch_obs);
        self.observation_bounds
            .normalize_into(t.next_observation, &mut self.scratch_next);
        self.action_bounds
            .normalize_into(t.action, &mut self.scratch_action);
        for u in &mut self.scratch_action {
            *u = u.clamp(-1.0, 1.0);
        }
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
        self.normalize_transition(&t);
        self.replay.push(
            &self.scratch_obs,
            &self.scratch_action,
            t.reward,
            &self.scratch_next,
            t.terminal,
        );
        self.progress.steps += 1;
    }

    fn observe_demonstration(&mut self, t: Transition<'_>) -> Result<(), AgentError> {
        let (o, a) = (self.observation_bounds.dim(), self.action_bounds.dim());
        if t.observation.len() != o || t.next_observation.len() != o || t.action.len() != a {
            return Err(AgentError::InvalidConfig(format!(
                "a demonstration of {} observations and {} actions, the agent has {o} and {a}",
                t.observation.len(),
                t.action.len()
            )));
        }
        self.normalize_transition(&t);
        let capacity = self.config.demonstrations.capacity;
        self.demonstrations
            .get_or_insert_with(|| ReplayBuffer::new(capacity, o, a))
            .push(
                &self.scratch_obs,
                &self.scratch_action,
                t.reward,
                &self.scratch_next,
                t.terminal,
            );
        Ok(())
    }

    fn forget_transitions(&mut self) {
        self.replay.clear();
    }

    fn forget_demonstrations(&mut self) {
        self.demonstrations = None;
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.noise.reset();
    }

    fn train(&mut self) {
        let demonstrated = self.demonstrations.as_ref().map_or(0, ReplayBuffer::len);
        if self.replay.len() + demonstrated < self.config.learning_starts.max(self.config.batch_size) {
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
            .set_sigma(self.config.noise.sigma_schedule().at(self.progress.episodes));
    }

    fn episodes_done(&self) -> usize {
        self.progress.episodes
    }

    fn exploration(&self) -> f64 {
        self.noise.sigma()
    }

    fn save(&self, dir: &Path) -> Result<(), AgentError> {
        self.write_checkpoint(dir)
    }

    fn load(&mut self, dir: &Path) -> Result<(), AgentError> {
        self.read_checkpoint(dir)
    }

    fn timings(&self) -> UpdateTimings {
        self.timings
    }

    fn freeze(&self) -> Option<Box<dyn GreedyPolicy>> {
        self.frozen_actor()
            .ok()
            .map(|a| Box::new(a) as Box<dyn GreedyPolicy>)
    }

    fn policy_snapshot(&self) -> Option<PolicySnapshot> {
        Some(PolicySnapshot::new(agent::copy_variables(self.acting_store())))
    }

    fn restore_policy(&mut self, snapshot: PolicySnapshot) {
        if let Some(copies) = snapshot.into_inner::<Vec<(String, Tensor)>>() {
            agent::restore_variables(self.acting_store(), &copies);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{assert_aliased, feed, small_agent};
    use super::*;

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
    fn after_forgetting_its_transitions_the_agent_waits_for_a_new_batch() {
        let mut agent = small_agent(8);
        feed(&mut agent, 30);
        let updates = agent.timings().updates;
        assert!(updates > 0);
        agent.forget_transitions();
        // Seven new transitions are fewer than a mini-batch of 8: no update, policy unchanged.
        let probe = [0.2f32, -0.1, 0.4];
        let before = agent.act(&probe, false);
        feed(&mut agent, 7);
        assert_eq!(agent.timings().updates, updates);
        assert_eq!(agent.act(&probe, false), before);
        feed(&mut agent, 1);
        assert!(agent.timings().updates > updates);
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
}
