//! One DDPG gradient step: a mini-batch from the replay buffer (and the demonstrations, when the
//! agent holds some), the critic's regression on the targets' bootstrap, the actor's ascent of
//! the critic (with the Q-filtered behaviour cloning of the demonstrated rows), and the Polyak
//! averaging of both targets, each phase timed.

use super::Ddpg;
use std::time::Instant;
use tch::{Kind, Tensor};

impl Ddpg {
    /// One update of the critic, the actor and both targets from a sampled mini-batch.
    pub(super) fn update(&mut self) {
        let t0 = Instant::now();
        let n = self.config.batch_size;
        let demonstrated = self.demonstrated_rows(n);
        self.replay
            .sample_into(&mut self.rng, n - demonstrated, &mut self.batch);
        if let Some(demonstrations) = &self.demonstrations {
            demonstrations.sample_append(&mut self.rng, demonstrated, &mut self.batch);
        }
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
        let policy_q = self
            .critic
            .net
            .forward_t(&Tensor::cat(&[&obs, &policy_actions], 1), false);
        let mut actor_loss = -policy_q.mean(Kind::Float);
        if demonstrated > 0 {
            // The last rows are the demonstrations: the actor is pulled towards the demonstrated
            // action where the critic values it above the actor's own (the Q-filter).
            let (start, rows) = ((n - demonstrated) as i64, demonstrated as i64);
            let demo_obs = obs.narrow(0, start, rows);
            let demo_actions = actions.narrow(0, start, rows);
            let better = tch::no_grad(|| {
                let demo_q = self
                    .critic
                    .net
                    .forward_t(&Tensor::cat(&[&demo_obs, &demo_actions], 1), false);
                demo_q
                    .gt_tensor(&policy_q.narrow(0, start, rows))
                    .to_kind(Kind::Float)
            });
            let distance = (policy_actions.narrow(0, start, rows) - &demo_actions)
                .square()
                .sum_dim_intlist(1, true, Kind::Float);
            actor_loss += (distance * better).mean(Kind::Float) * self.config.demonstrations.bc_weight;
        }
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

    /// Rows of an `n`-row mini-batch drawn from the demonstrations: none without them, all of
    /// them while the experience holds less than a mini-batch, else the configured share.
    pub(super) fn demonstrated_rows(&self, n: usize) -> usize {
        match &self.demonstrations {
            Some(d) if !d.is_empty() => {
                if self.replay.len() < n {
                    n
                } else {
                    ((n as f64) * self.config.demonstrations.share).round() as usize
                }
            }
            _ => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{feed, small_agent};
    use super::super::{Ddpg, DdpgConfig, DemonstrationConfig};
    use crate::agent::{Agent, Transition};
    use crate::env::Bounds;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Hands `n` demonstrations of the action `a` (reward −(a − 1)²) to the agent.
    fn demonstrate(agent: &mut Ddpg, n: usize, a: f32, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..n {
            let obs: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let next: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            agent
                .observe_demonstration(Transition {
                    observation: &obs,
                    action: &[a],
                    reward: -(a - 1.0).powi(2),
                    next_observation: &next,
                    terminal: false,
                    episode_end: false,
                })
                .unwrap();
        }
    }

    #[test]
    fn demonstrations_fill_the_batch_until_experience_does_then_take_their_share() {
        let mut agent = small_agent(1);
        assert_eq!(agent.demonstrated_rows(8), 0);
        demonstrate(&mut agent, 8, 1.5, 0);
        assert_eq!(agent.demonstrated_rows(8), 8);
        // Demonstrations alone train: eight of them and an empty replay make a mini-batch.
        agent.train();
        assert_eq!(agent.progress().updates, 1);
        assert_eq!(agent.progress().steps, 0, "demonstrations are not steps");
        feed(&mut agent, 8);
        assert_eq!(agent.demonstrated_rows(8), 2, "a quarter of 8");
        let error = agent
            .observe_demonstration(Transition {
                observation: &[0.0; 2],
                action: &[0.0],
                reward: 0.0,
                next_observation: &[0.0; 2],
                terminal: false,
                episode_end: false,
            })
            .unwrap_err();
        assert!(error.to_string().contains("2 observations"), "{error}");
    }

    /// With the reward −(a − 1)², demonstrations of 1 and random experience, the cloning term
    /// brings the actor to the demonstrated action sooner than the critic's gradient alone.
    #[test]
    fn the_actor_is_pulled_towards_a_demonstrated_action_the_critic_prefers() {
        let distance = |bc_weight: f64| {
            let config = DdpgConfig {
                hidden: vec![32, 32],
                batch_size: 32,
                learning_starts: 32,
                tau: 0.05,
                gamma: 0.0,
                seed: 3,
                demonstrations: DemonstrationConfig {
                    bc_weight,
                    share: 0.5,
                    ..DemonstrationConfig::default()
                },
                ..DdpgConfig::default()
            };
            let bounds = Bounds::new(vec![-1.0; 3], vec![1.0; 3]);
            let mut agent = Ddpg::new(config, bounds, Bounds::new(vec![-2.0], vec![2.0])).unwrap();
            demonstrate(&mut agent, 200, 1.0, 4);
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            for _ in 0..1000 {
                let obs: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
                let a = rng.random_range(-2.0f32..2.0);
                agent.observe(Transition {
                    observation: &obs,
                    action: &[a],
                    reward: -(a - 1.0).powi(2),
                    next_observation: &obs,
                    terminal: false,
                    episode_end: false,
                });
                agent.train();
            }
            let probes: Vec<Vec<f32>> = (0..20)
                .map(|_| (0..3).map(|_| rng.random_range(-1.0..1.0)).collect())
                .collect();
            let actions = agent.act_greedy_batch(&probes);
            actions.iter().map(|a| (a[0] - 1.0).abs()).sum::<f32>() / 20.0
        };
        let (cloned, critic_only) = (distance(1.0), distance(0.0));
        // Measured: 0.56 against 0.82 after 1,000 updates (both reach about 0.1 after 3,000).
        assert!(
            cloned + 0.1 < critic_only,
            "with cloning {cloned}, without {critic_only}"
        );
    }

    #[test]
    fn demonstrations_are_saved_with_the_checkpoint_and_outlive_the_replay_until_dropped() {
        let mut agent = small_agent(2);
        demonstrate(&mut agent, 5, 1.0, 1);
        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        assert!(dir.path().join("demonstrations.bin").is_file());
        let mut loaded = small_agent(9);
        loaded.load(dir.path()).unwrap();
        assert_eq!(loaded.demonstrations.as_ref().map(|d| d.len()), Some(5));
        // Emptying the replay keeps them: with no experience they fill the whole mini-batch.
        loaded.forget_transitions();
        assert_eq!(loaded.demonstrated_rows(8), 8);
        loaded.forget_demonstrations();
        assert_eq!(loaded.demonstrated_rows(8), 0);
        assert!(loaded.demonstrations.is_none());
        // Without demonstrations nothing is written, and a load leaves none.
        let plain = small_agent(3);
        let dir = tempfile::tempdir().unwrap();
        plain.save(dir.path()).unwrap();
        assert!(!dir.path().join("demonstrations.bin").exists());
        agent.load(dir.path()).unwrap();
        assert!(agent.demonstrations.is_none());
    }
}
