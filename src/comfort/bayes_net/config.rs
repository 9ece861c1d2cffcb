//! How a network is built and trained: [`BayesNetConfig`], which the model file keeps.

use serde::{Deserialize, Serialize};

use super::inputs::{BASE_INPUT_NAMES, PMV_INPUT_NAME};
use super::network::Activation;

/// Members of the committee by default (chosen by measurement, see `docs/comfort.md`).
pub const DEFAULT_COMMITTEE_SIZE: usize = 5;

/// How a network is built and trained; saved in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BayesNetConfig {
    /// Sizes of the hidden layers.
    pub hidden_sizes: Vec<usize>,
    /// Transfer function of the hidden layers.
    pub activation: Activation,
    /// Add ISO 7730 PMV (computed from the six inputs) as a seventh input.
    pub pmv_input: bool,
    /// Hold the prediction monotone in the inputs with a physical direction (see
    /// [`input_direction`](super::input_direction)) by sign-constrained weights. Files written
    /// before this setting existed are unconstrained networks, so a file without it reads as
    /// `false`; a new configuration is monotone.
    #[serde(default = "unconstrained")]
    pub monotone: bool,
    /// Add a linear term from the inputs to the output beside the hidden layers (in a monotone
    /// network each of its weights held to its input's direction), so that the hidden layers
    /// fit only what a plane leaves. Files written before this setting existed have none.
    #[serde(default)]
    pub linear_skip: bool,
    /// Inputs, by name, that each get their own hidden units: unit j of the (single) hidden
    /// layer sees `additive_inputs[j mod len]` alone, so that with the linear skip the
    /// prediction is a plane plus one function of each such input (a generalized additive
    /// model), with no interaction between inputs. Empty (the default, and files written before
    /// this setting existed): every hidden unit sees every input.
    #[serde(default)]
    pub additive_inputs: Vec<String>,
    /// Upper bound on Levenberg-Marquardt iterations.
    pub max_iterations: usize,
    /// Stop when the training error changes by less than this fraction, and γ by less than half
    /// a parameter, over `patience` iterations.
    pub relative_tolerance: f64,
    /// Iterations over which `relative_tolerance` is judged.
    pub patience: usize,
    /// Initial Levenberg-Marquardt damping μ.
    pub mu_initial: f64,
    /// Factor applied to μ after a step that lowers F.
    pub mu_decrease: f64,
    /// Factor applied to μ after a step that does not.
    pub mu_increase: f64,
    /// Training stops when μ exceeds this.
    pub mu_max: f64,
    /// Seed of the weight initialisation; committee member `i` is initialised with `seed + i`.
    pub seed: u64,
    /// Networks in the committee (MacKay 1992): each trained from its own initial weights, the
    /// prediction is their mean.
    pub committee_size: usize,
    /// Inputs after the six (and PMV), in order, by name. A saved network may take only
    /// [`KNOWN_EXTRA_INPUTS`](super::KNOWN_EXTRA_INPUTS); training accepts any name, with rows the caller builds.
    pub extra_inputs: Vec<String>,
}

fn unconstrained() -> bool {
    false
}

impl Default for BayesNetConfig {
    fn default() -> Self {
        Self {
            hidden_sizes: vec![10, 10],
            activation: Activation::Tansig,
            pmv_input: false,
            monotone: true,
            linear_skip: false,
            additive_inputs: Vec::new(),
            max_iterations: 200,
            relative_tolerance: 1e-4,
            patience: 10,
            mu_initial: 0.005,
            mu_decrease: 0.1,
            mu_increase: 10.0,
            mu_max: 1e10,
            seed: 0,
            committee_size: DEFAULT_COMMITTEE_SIZE,
            extra_inputs: Vec::new(),
        }
    }
}

impl BayesNetConfig {
    /// The input names a network with this configuration takes.
    pub fn input_names(&self) -> Vec<String> {
        let mut names: Vec<String> = BASE_INPUT_NAMES.iter().map(|name| name.to_string()).collect();
        if self.pmv_input {
            names.push(PMV_INPUT_NAME.to_owned());
        }
        names.extend(self.extra_inputs.iter().cloned());
        names
    }

    /// The unconstrained network of Gao, Li and Wen (2019), whose figures the paper reports.
    pub fn paper() -> BayesNetConfig {
        BayesNetConfig {
            monotone: false,
            ..BayesNetConfig::default()
        }
    }

    /// Layer sizes from `n_inputs` inputs through the hidden layers to the single output.
    pub(super) fn layer_sizes(&self, n_inputs: usize) -> Vec<usize> {
        let mut sizes = vec![n_inputs];
        sizes.extend(&self.hidden_sizes);
        sizes.push(1);
        sizes
    }
}
