//! One DDPG gradient step: a mini-batch from the replay buffer, the critic's regression on the
//! targets' bootstrap, the actor's ascent of the critic, and the Polyak averaging of both targets,
//! each phase timed.

use super::Ddpg;
use std::time::Instant;
use tch::{Kind, Tensor};

impl Ddpg {
    /// One update of the critic, the actor and both targets from a sampled mini-batch.
    pub(super) fn update(&mut self) {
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
