//! Helpers of the DDPG unit tests: a small agent, a feed of random transitions, and the check that
//! every variable still aliases its network's flat weight vector.

use super::flat::FlatWeights;
use super::{Ddpg, DdpgConfig};
use crate::agent::{Agent, Transition};
use crate::env::Bounds;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::Tensor;

/// Every variable, flattened and end to end: what the flat tensor must hold.
pub(super) fn concatenated(weights: &FlatWeights) -> Tensor {
    let parts: Vec<Tensor> = weights.variables.iter().map(|v| v.detach().view([-1])).collect();
    Tensor::cat(&parts, 0)
}

/// A small agent (2×16, batch 8) on three observations and one action, learning after 8 steps.
pub(super) fn small_agent(seed: u64) -> Ddpg {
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

/// Acts, observes and trains on `steps` random transitions (the same ones for every agent).
pub(super) fn feed(agent: &mut Ddpg, steps: usize) {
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

/// Panics unless every variable of every network is still a view of its flat weights.
pub(super) fn assert_aliased(agent: &Ddpg) {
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
