//! Data and helpers the network's unit tests share: a noisy smooth function of six inputs, a small
//! configuration, an office observation, and training and saving shortcuts.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{BayesNet, BayesNetConfig, Provenance, TrainingData};
use crate::comfort::ComfortInputs;

/// `n` rows of six inputs uniform on ±1 and targets sin(2·x₀) + x₁·x₂ with uniform noise ±0.1.
pub(super) fn toy_data(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    let mut targets = Vec::new();
    for _ in 0..n {
        let row: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        let noise: f64 = rng.random_range(-0.1..0.1);
        targets.push((2.0 * row[0]).sin() + row[1] * row[2] + noise);
        rows.push(row);
    }
    (rows, targets)
}

/// A single unconstrained network of 6 and 4 hidden units, at most 60 iterations (the toy
/// function is not monotone).
pub(super) fn small_config() -> BayesNetConfig {
    BayesNetConfig {
        hidden_sizes: vec![6, 4],
        max_iterations: 60,
        committee_size: 1,
        ..BayesNetConfig::paper()
    }
}

/// Trains on `rows` and `targets` with no monitoring rows.
pub(super) fn train_on(config: &BayesNetConfig, rows: &[Vec<f64>], targets: &[f64]) -> BayesNet {
    BayesNet::train(
        config,
        &TrainingData::new(rows, targets),
        Provenance::default(),
        &mut |_| {},
    )
    .unwrap()
}

/// A network trained for three iterations on 200 toy rows.
pub(super) fn trained() -> BayesNet {
    let (rows, targets) = toy_data(200, 3);
    let config = BayesNetConfig {
        max_iterations: 3,
        ..small_config()
    };
    train_on(&config, &rows, &targets)
}

/// Saves `net` into a temporary directory and loads it back.
pub(super) fn save_and_load(net: &BayesNet) -> BayesNet {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.json");
    net.save(&path).unwrap();
    BayesNet::load(&path).unwrap()
}

/// An office observation with the outdoor temperature `t_out_c` and, with it, an outdoor
/// humidity of 100 − 2·`t_out_c` %.
pub(super) fn office(t_out_c: Option<f64>) -> ComfortInputs {
    ComfortInputs {
        rh_out_pct: t_out_c.map(|t| 100.0 - 2.0 * t),
        ..office_indoors(t_out_c)
    }
}

/// The office observation with the outdoor temperature `t_out_c` and no outdoor humidity.
pub(super) fn office_indoors(t_out_c: Option<f64>) -> ComfortInputs {
    ComfortInputs {
        t_out_c,
        ..ComfortInputs::indoors(24.0, 25.0, 55.0, 0.1, 1.1, 0.5)
    }
}
