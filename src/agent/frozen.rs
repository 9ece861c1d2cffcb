//! Frozen policies for serving: a trained network's weights copied out of libtorch into plain
//! matrices, so that inference is a few small matrix products with no lock, no allocation in the
//! framework and no dispatch overhead. Batch normalization, in its evaluation form, is folded into
//! the preceding linear layer:
//!
//! `γ·(Wx + b − μ)/√(σ² + ε) + β  =  (s ⊙ W)x + s ⊙ (b − μ) + β`, with `s = γ/√(σ² + ε)`.
//!
//! The layer names and the activation come from [`super::network`], which the trained networks are
//! built with. The result is checked against libtorch's own forward pass in the tests.

use nalgebra::{DMatrix, DVector};

use super::network::{self, Activation};
use super::AgentError;
use crate::env::Bounds;

/// A deterministic policy that can be shared across threads and called concurrently.
pub trait GreedyPolicy: Send + Sync {
    /// Actions (physical units) for a batch of observations (physical units), in order.
    fn act_batch(&self, observations: &[Vec<f32>]) -> Vec<Vec<f32>>;
}

/// One affine layer `y = Wx + b`.
#[derive(Debug, Clone)]
struct Dense {
    weight: DMatrix<f32>,
    bias: DVector<f32>,
}

/// A feed-forward network: affine layers with an activation between them and an optional tanh
/// on the output.
#[derive(Debug, Clone)]
pub struct FrozenMlp {
    hidden: Vec<Dense>,
    out: Dense,
    activation: Activation,
    squash: bool,
}

/// The tensors of one layer, as named in a tch `VarStore`.
fn tensor(vars: &std::collections::HashMap<String, tch::Tensor>, name: &str) -> Result<Vec<f32>, AgentError> {
    let t = vars
        .get(name)
        .ok_or_else(|| AgentError::InvalidConfig(format!("the network has no tensor {name}")))?;
    let t = t
        .to_device(tch::Device::Cpu)
        .to_kind(tch::Kind::Float)
        .contiguous();
    Vec::<f32>::try_from(t.view([-1])).map_err(|e| AgentError::InvalidConfig(format!("tensor {name}: {e}")))
}

fn dense(
    vars: &std::collections::HashMap<String, tch::Tensor>,
    prefix: &str,
    rows: usize,
    cols: usize,
) -> Result<Dense, AgentError> {
    let w = tensor(vars, &format!("{prefix}.weight"))?;
    let b = tensor(vars, &format!("{prefix}.bias"))?;
    if w.len() != rows * cols || b.len() != rows {
        return Err(AgentError::InvalidConfig(format!(
            "layer {prefix} is not {rows}×{cols}"
        )));
    }
    Ok(Dense {
        // libtorch stores a linear layer's weight row-major as [out, in].
        weight: DMatrix::from_row_slice(rows, cols, &w),
        bias: DVector::from_vec(b),
    })
}

impl FrozenMlp {
    /// Copies a network out of a `VarStore` laid out as [`super::network`] names the layers:
    /// `fc{k}` (hidden), `bn{k}` (batch normalization, when `batch_norm`) and `out`, with the
    /// given widths.
    pub fn from_var_store(
        vs: &tch::nn::VarStore,
        input: usize,
        hidden: &[usize],
        output: usize,
        batch_norm: bool,
        activation: Activation,
        squash: bool,
    ) -> Result<Self, AgentError> {
        /// tch's default batch-normalization ε.
        const BN_EPS: f32 = 1e-5;
        let vars = vs.variables();
        let mut layers = Vec::with_capacity(hidden.len());
        let mut width = input;
        for (k, &h) in hidden.iter().enumerate() {
            let mut layer = dense(&vars, &network::hidden_layer(k), h, width)?;
            if batch_norm {
                let bn = network::batch_norm(k);
                let gamma = tensor(&vars, &format!("{bn}.weight"))?;
                let beta = tensor(&vars, &format!("{bn}.bias"))?;
                let mean = tensor(&vars, &format!("{bn}.running_mean"))?;
                let var = tensor(&vars, &format!("{bn}.running_var"))?;
                if [gamma.len(), beta.len(), mean.len(), var.len()] != [h; 4] {
                    return Err(AgentError::InvalidConfig(format!(
                        "batch norm {bn} is not of width {h}"
                    )));
                }
                for j in 0..h {
                    let s = gamma[j] / (var[j] + BN_EPS).sqrt();
                    layer.weight.row_mut(j).scale_mut(s);
                    layer.bias[j] = s * (layer.bias[j] - mean[j]) + beta[j];
                }
            }
            layers.push(layer);
            width = h;
        }
        Ok(Self {
            hidden: layers,
            out: dense(&vars, network::OUTPUT_LAYER, output, width)?,
            activation,
            squash,
        })
    }

    /// Number of inputs.
    pub fn input_dim(&self) -> usize {
        self.hidden.first().unwrap_or(&self.out).weight.ncols()
    }

    /// The network's outputs for one input.
    pub fn forward_one(&self, x: &[f32]) -> DVector<f32> {
        // Matrix-vector products: no packing of the weights, unlike a matrix product.
        let mut h = DVector::from_column_slice(x);
        for layer in &self.hidden {
            h = &layer.weight * &h + &layer.bias;
            match self.activation {
                Activation::Tanh => h.apply(|v| *v = fast_tanh(*v)),
                Activation::Relu => h.apply(|v| *v = v.max(0.0)),
            }
        }
        let mut y = &self.out.weight * &h + &self.out.bias;
        if self.squash {
            y.apply(|v| *v = fast_tanh(*v));
        }
        y
    }

    /// The network's outputs for a batch given as columns (`input × batch`), as columns.
    pub fn forward(&self, x: &DMatrix<f32>) -> DMatrix<f32> {
        if x.ncols() == 1 {
            let y = self.forward_one(x.as_slice());
            return DMatrix::from_column_slice(y.len(), 1, y.as_slice());
        }
        let affine = |layer: &Dense, h: &DMatrix<f32>| {
            let mut y = &layer.weight * h;
            for mut column in y.column_iter_mut() {
                column += &layer.bias;
            }
            y
        };
        let mut h = x.clone();
        for layer in &self.hidden {
            h = affine(layer, &h);
            match self.activation {
                Activation::Tanh => h.apply(|v| *v = fast_tanh(*v)),
                Activation::Relu => h.apply(|v| *v = v.max(0.0)),
            }
        }
        let mut y = affine(&self.out, &h);
        if self.squash {
            y.apply(|v| *v = fast_tanh(*v));
        }
        y
    }
}

/// tanh as a 13/6 rational approximation on [−7.9, 7.9] (saturated beyond), within a few ulp of
/// the exact value and several times faster than libm's `tanhf`; the coefficients are the
/// minimax fit that Eigen uses for its float tanh.
#[allow(clippy::excessive_precision)] // the coefficients as published
pub fn fast_tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const A: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_671_5e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let p = x * (A[0] + x2 * (A[1] + x2 * (A[2] + x2 * (A[3] + x2 * (A[4] + x2 * (A[5] + x2 * A[6]))))));
    let q = B[0] + x2 * (B[1] + x2 * (B[2] + x2 * B[3]));
    p / q
}

/// A frozen DDPG actor: observation scaling, the actor network, action scaling.
#[derive(Debug, Clone)]
pub struct FrozenActor {
    /// The actor network (outputs in [−1, 1]).
    pub network: FrozenMlp,
    /// Bounds the observations are scaled from.
    pub observation_bounds: Bounds,
    /// Bounds the actions are scaled to.
    pub action_bounds: Bounds,
}

impl GreedyPolicy for FrozenActor {
    fn act_batch(&self, observations: &[Vec<f32>]) -> Vec<Vec<f32>> {
        let dim = self.observation_bounds.dim();
        if let [obs] = observations {
            let mut x = vec![0.0f32; dim];
            self.observation_bounds.normalize_into(obs, &mut x);
            let y = self.network.forward_one(&x);
            return vec![self.action_bounds.denormalize(y.as_slice())];
        }
        let mut flat = vec![0.0f32; dim * observations.len()];
        for (column, obs) in flat.chunks_mut(dim).zip(observations) {
            self.observation_bounds.normalize_into(obs, column);
        }
        // Column-major: one observation per column.
        let y = self
            .network
            .forward(&DMatrix::from_vec(dim, observations.len(), flat));
        y.as_slice()
            .chunks(y.nrows())
            .map(|u| self.action_bounds.denormalize(u))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::ddpg::{Ddpg, DdpgConfig};
    use crate::agent::{Agent, Transition};
    use rand::{Rng, SeedableRng};

    fn bounds() -> (Bounds, Bounds) {
        (
            Bounds::new(vec![15.0, 20.0, 20.0, 40.0], vec![35.0, 100.0, 40.0, 100.0]),
            Bounds::new(vec![18.0, 40.0], vec![30.0, 80.0]),
        )
    }

    /// An agent whose weights and batch-norm statistics have moved away from their initial values.
    fn trained(config: DdpgConfig) -> Ddpg {
        let (obs_bounds, act_bounds) = bounds();
        let mut agent = Ddpg::new(config, obs_bounds, act_bounds).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut obs = [25.0f32, 60.0, 30.0, 80.0];
        for _ in 0..400 {
            let next = [
                rng.random_range(15.0..35.0),
                rng.random_range(20.0..100.0),
                rng.random_range(20.0..40.0),
                rng.random_range(40.0..100.0),
            ];
            let action = agent.act(&obs, true);
            agent.observe(Transition {
                observation: &obs,
                action: &action,
                reward: -(next[0] - 24.0f32).abs(),
                next_observation: &next,
                terminal: false,
                episode_end: false,
            });
            agent.train();
            obs = next;
        }
        agent
    }

    fn assert_matches_libtorch(mut agent: Ddpg) {
        let frozen = agent.frozen_actor().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let observations: Vec<Vec<f32>> = (0..32)
            .map(|_| {
                vec![
                    rng.random_range(10.0..40.0),
                    rng.random_range(10.0..100.0),
                    rng.random_range(15.0..45.0),
                    rng.random_range(30.0..100.0),
                ]
            })
            .collect();
        let batch = frozen.act_batch(&observations);
        for (single, batched) in frozen.act_batch(&observations[..1])[0].iter().zip(&batch[0]) {
            assert!(
                (single - batched).abs() < 1e-4,
                "single {single} vs batched {batched}"
            );
        }
        let mut spread = 0.0f32;
        for (obs, fast) in observations.iter().zip(&batch) {
            let reference = agent.act(obs, false);
            for (a, b) in reference.iter().zip(fast) {
                assert!(
                    (a - b).abs() < 1e-3,
                    "libtorch {reference:?} vs frozen {fast:?} for {obs:?}"
                );
            }
            spread += (fast[0] - batch[0][0]).abs();
        }
        assert!(
            spread > 0.1,
            "the test network must not be constant (spread {spread})"
        );
    }

    #[test]
    fn frozen_actor_with_batch_norm_matches_libtorch() {
        assert_matches_libtorch(trained(DdpgConfig {
            final_layer_init: None,
            ..DdpgConfig::default()
        }));
    }

    #[test]
    fn frozen_target_actor_without_batch_norm_matches_libtorch() {
        assert_matches_libtorch(trained(DdpgConfig {
            final_layer_init: None,
            batch_norm: false,
            deploy_target_actor: true,
            tau: 0.2,
            ..DdpgConfig::pendulum()
        }));
    }

    #[test]
    fn fast_tanh_matches_tanh() {
        let mut worst = 0.0f32;
        for i in -20_000..=20_000 {
            let x = i as f32 * 1e-3;
            worst = worst.max((fast_tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 2e-6, "worst error {worst}");
        assert_eq!(fast_tanh(100.0), fast_tanh(8.0));
        assert!(fast_tanh(f32::INFINITY) <= 1.0 && fast_tanh(f32::NEG_INFINITY) >= -1.0);
    }

    #[test]
    fn a_missing_tensor_is_an_error() {
        let vs = tch::nn::VarStore::new(tch::Device::Cpu);
        let err = FrozenMlp::from_var_store(&vs, 4, &[8], 2, false, Activation::Tanh, true).unwrap_err();
        assert!(err.to_string().contains("fc0.weight"), "{err}");
    }
}
