//! The actor and critic networks: an MLP ([`Mlp`]) with optional batch normalization after each
//! hidden linear layer, laid out as [`crate::agent::network`] names the layers, and a network with
//! its target copy ([`Networks`]) whose trainable weights are flat vectors stepped by Adam and
//! Polyak-averaged into the target.

use super::config::DdpgConfig;
use super::flat::{FlatAdam, FlatWeights};
use crate::agent::network::{self, Activation};
use crate::agent::AgentError;
use tch::nn::{self, Module, ModuleT};
use tch::{Device, Tensor};

/// An MLP with optional batch normalization after each hidden layer.
#[derive(Debug)]
pub(super) struct Mlp {
    layers: Vec<nn::Linear>,
    norms: Vec<nn::BatchNorm>,
    out: nn::Linear,
    activation: Activation,
    squash: bool,
}

impl Mlp {
    /// An MLP from `input` to `output` through `config.hidden`, with tanh on the output when
    /// `squash`.
    pub(super) fn new(
        path: &nn::Path,
        input: usize,
        output: usize,
        config: &DdpgConfig,
        squash: bool,
    ) -> Self {
        let mut layers = Vec::new();
        let mut norms = Vec::new();
        let mut width = input as i64;
        for (k, &h) in config.hidden.iter().enumerate() {
            layers.push(nn::linear(
                path / network::hidden_layer(k),
                width,
                h as i64,
                Default::default(),
            ));
            if config.batch_norm {
                norms.push(nn::batch_norm1d(
                    path / network::batch_norm(k),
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
        let out = nn::linear(path / network::OUTPUT_LAYER, width, output as i64, out_config);
        Self {
            layers,
            norms,
            out,
            activation: config.activation,
            squash,
        }
    }

    /// The outputs for a batch of rows; `train` normalizes with (and updates) the batch statistics.
    pub(super) fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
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
pub(super) struct Networks {
    pub(super) vs: nn::VarStore,
    pub(super) target_vs: nn::VarStore,
    pub(super) net: Mlp,
    pub(super) target: Mlp,
    pub(super) weights: FlatWeights,
    pub(super) target_weights: FlatWeights,
    pub(super) adam: FlatAdam,
}

impl Networks {
    /// A network and its target, equal at the start, with a fresh Adam of learning rate `lr`.
    pub(super) fn new(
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
    pub(super) fn descend(&mut self, loss: &Tensor) {
        let grad = self.weights.gradient(loss);
        self.adam.step(&mut self.weights.flat, &grad);
    }

    /// θ′ ← τθ + (1 − τ)θ′ over every trainable weight at once.
    pub(super) fn soft_update(&mut self, tau: f64) {
        tch::no_grad(|| {
            let _ = self.target_weights.flat.lerp_(&self.weights.flat, tau);
        });
    }
}
