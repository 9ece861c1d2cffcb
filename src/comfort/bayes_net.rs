//! The comfort network: a feed-forward network with two sigmoid hidden layers and a linear
//! output, trained with Bayesian regularization.
//!
//! The training follows D. J. C. MacKay, "Bayesian interpolation" (Neural Computation, 1992) as
//! F. D. Foresee and M. T. Hagan, "Gauss-Newton approximation to Bayesian learning" (ICNN 1997)
//! apply it to networks: minimize F = β·E_D + α·E_W, where E_D is the sum of squared errors and
//! E_W the sum of squared weights, with Levenberg-Marquardt steps on the Gauss-Newton Hessian
//! JᵀJ, and after each step re-estimate the effective number of parameters
//! γ = N_w − 2α·tr((∇²F)⁻¹) and the hyper-parameters α = γ / (2·E_W), β = (N − γ) / (2·E_D).
//! Gao, Li and Wen (2019) use such a network as the thermal-comfort model of their controller.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::pmv::{pmv_ppd, RangePolicy};
use super::{ComfortInputs, ComfortModel};

/// Version of the model file format this code writes and reads.
pub const FORMAT_VERSION: u32 = 2;
/// The older single-network format, still read (as a committee of one).
pub const FORMAT_VERSION_SINGLE: u32 = 1;
/// The six inputs, in the order the network sees them.
pub const BASE_INPUT_NAMES: [&str; 6] = ["ta", "tr", "rh", "vel", "met", "clo"];
/// The optional input ISO 7730 PMV, computed from the six.
pub const PMV_INPUT_NAME: &str = "pmv";
/// The optional input outdoor air temperature ([`ComfortInputs::t_out_c`]).
pub const T_OUT_INPUT_NAME: &str = "t_out";
/// The optional input outdoor relative humidity ([`ComfortInputs::rh_out_pct`]).
pub const RH_OUT_INPUT_NAME: &str = "rh_out";
/// An input beyond the six that a saved network may take and a record may lack.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExtraInput {
    /// The input's name in a model file, which is also its data column and request field.
    pub name: &'static str,
    /// What it is, for messages.
    pub what: &'static str,
    /// Its unit, for messages.
    pub unit: &'static str,
}

/// The extra inputs a saved network may take: [`feature`] supplies them from [`ComfortInputs`].
pub const KNOWN_EXTRA_INPUTS: [ExtraInput; 2] = [
    ExtraInput {
        name: T_OUT_INPUT_NAME,
        what: "outdoor air temperature",
        unit: "°C",
    },
    ExtraInput {
        name: RH_OUT_INPUT_NAME,
        what: "outdoor relative humidity",
        unit: "%",
    },
];
/// Members of the committee by default (chosen by measurement, see `docs/comfort.md`).
pub const DEFAULT_COMMITTEE_SIZE: usize = 5;
/// Rows per block when the Jacobian is accumulated into JᵀJ.
const BLOCK_ROWS: usize = 256;
/// The rows are cut into this many chunks, each summed by one task and the chunk sums added in
/// order, so the result does not depend on how many threads run.
const N_CHUNKS: usize = 8;

/// The hidden layers' transfer function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// Hyperbolic tangent sigmoid, MATLAB's `tansig`.
    #[default]
    Tansig,
    /// Logistic sigmoid, MATLAB's `logsig`.
    Logistic,
}

impl Activation {
    fn apply(self, z: f64) -> f64 {
        match self {
            Activation::Tansig => z.tanh(),
            Activation::Logistic => 1.0 / (1.0 + (-z).exp()),
        }
    }

    /// The derivative expressed through the activation's output, which the backward pass has.
    fn derivative_from_output(self, a: f64) -> f64 {
        match self {
            Activation::Tansig => 1.0 - a * a,
            Activation::Logistic => a * (1.0 - a),
        }
    }
}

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
    /// [`KNOWN_EXTRA_INPUTS`]; training accepts any name, with rows the caller builds.
    pub extra_inputs: Vec<String>,
}

impl Default for BayesNetConfig {
    fn default() -> Self {
        Self {
            hidden_sizes: vec![10, 10],
            activation: Activation::Tansig,
            pmv_input: false,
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
}

/// Why a network could not be trained, loaded or used.
#[derive(Debug, thiserror::Error)]
pub enum BayesNetError {
    /// The configuration cannot describe a network.
    #[error("invalid network configuration: {0}")]
    InvalidConfig(String),
    /// The training data cannot be used.
    #[error("invalid training data: {0}")]
    InvalidData(String),
    /// The model file could not be read or written.
    #[error("model file {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The model file is not JSON of the expected shape.
    #[error("model file {path} is not a comfort network: {source}")]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// The model file parses but its contents are inconsistent.
    #[error("model file is invalid: {0}")]
    InvalidModel(String),
}

/// One iteration of the training curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Iteration, from 1.
    pub iteration: usize,
    /// Mean squared error on the training rows after the iteration's step.
    pub train_mse: f64,
    /// Mean squared error on the monitoring rows, when some were given (they never steer the
    /// training).
    pub monitor_mse: Option<f64>,
    /// Sum of squared weights E_W.
    pub sum_squared_weights: f64,
    /// The objective β·E_D + α·E_W after the step, under the hyper-parameters the step was
    /// taken with (before their re-estimation).
    pub objective: f64,
    /// Effective number of parameters γ.
    pub gamma: f64,
    /// Weight-prior hyper-parameter α.
    pub alpha: f64,
    /// Noise hyper-parameter β.
    pub beta: f64,
    /// Levenberg-Marquardt damping μ after the step.
    pub mu: f64,
}

/// Why training stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The iteration limit was reached.
    MaxIterations,
    /// The objective stopped changing.
    Converged,
    /// μ grew past its limit: no step lowers F any more.
    MuMax,
}

/// What the training found, beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingReport {
    /// Training rows.
    pub n_train: usize,
    /// Number of weights and biases N_w.
    pub n_weights: usize,
    /// Final effective number of parameters γ.
    pub gamma: f64,
    /// Final α.
    pub alpha: f64,
    /// Final β.
    pub beta: f64,
    /// Mean squared error on the training rows.
    pub train_mse: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Why training stopped.
    pub stop_reason: StopReason,
    /// Wall-clock training time, s (informative: it depends on the machine).
    pub duration_s: f64,
    /// The per-iteration curve.
    pub curve: Vec<CurvePoint>,
}

/// A trained network, as the model file stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BayesNet {
    /// Model file format version, [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Input names in order: the six of [`BASE_INPUT_NAMES`], then optionally `pmv`.
    pub input_names: Vec<String>,
    /// Means used to standardize each input.
    pub input_means: Vec<f64>,
    /// Standard deviations used to standardize each input.
    pub input_stds: Vec<f64>,
    /// Layer sizes from the inputs to the single output.
    pub layer_sizes: Vec<usize>,
    /// Transfer function of the hidden layers.
    pub activation: Activation,
    /// The committee's networks, in seed order; the prediction is the mean of their outputs.
    pub members: Vec<Member>,
    /// The configuration the network was trained with.
    pub config: BayesNetConfig,
    /// The committee's training: γ, α and β are the members' means, `train_mse` is the
    /// committee's, `iterations` the most any member ran, `duration_s` the whole training's
    /// wall-clock time and `curve` the first member's curve.
    pub training: TrainingReport,
    /// Provenance: the data the network learnt from.
    pub provenance: Provenance,
    /// Scores measured when the file was written, by name (for example `train_mse`).
    #[serde(default)]
    pub metrics: std::collections::BTreeMap<String, f64>,
}

/// One network of the committee.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Member {
    /// Seed of this network's initial weights.
    pub seed: u64,
    /// All weights: per layer, the weight matrix row by row (one row per unit), then the biases.
    pub weights: Vec<f64>,
    /// This network's training run.
    pub training: TrainingReport,
}

/// The single-network model file of format version 1, read as a committee of one.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct SingleNetFile {
    format_version: u32,
    input_names: Vec<String>,
    input_means: Vec<f64>,
    input_stds: Vec<f64>,
    layer_sizes: Vec<usize>,
    activation: Activation,
    weights: Vec<f64>,
    config: BayesNetConfig,
    training: TrainingReport,
    provenance: Provenance,
    #[serde(default)]
    metrics: std::collections::BTreeMap<String, f64>,
}

impl From<SingleNetFile> for BayesNet {
    fn from(file: SingleNetFile) -> Self {
        let config = BayesNetConfig {
            committee_size: 1,
            ..file.config
        };
        BayesNet {
            format_version: FORMAT_VERSION,
            input_names: file.input_names,
            input_means: file.input_means,
            input_stds: file.input_stds,
            layer_sizes: file.layer_sizes,
            activation: file.activation,
            members: vec![Member {
                seed: config.seed,
                weights: file.weights,
                training: file.training.clone(),
            }],
            config,
            training: file.training,
            provenance: file.provenance,
            metrics: file.metrics,
        }
    }
}

/// Where a model's training data came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// The data file's name as given.
    pub data_file: String,
    /// SHA-256 of the data file's bytes.
    pub data_sha256: String,
    /// The command or description that produced the model.
    pub command: String,
}

/// Number of weights and biases of a network with these layer sizes.
pub fn n_weights(layer_sizes: &[usize]) -> usize {
    layer_sizes.windows(2).map(|pair| pair[1] * (pair[0] + 1)).sum()
}

/// The value of one named input for an observation: one of [`BASE_INPUT_NAMES`], PMV (computed
/// outside the standard's ranges too) or the outdoor temperature; NaN where the observation has
/// no value for it (no outdoor temperature, a PMV that cannot be computed, an unknown name).
pub fn feature(inputs: &ComfortInputs, name: &str) -> f64 {
    match name {
        "ta" => inputs.ta_c,
        "tr" => inputs.tr_c,
        "rh" => inputs.rh_pct,
        "vel" => inputs.vel_m_s,
        "met" => inputs.met,
        "clo" => inputs.clo,
        PMV_INPUT_NAME => pmv_ppd(inputs, RangePolicy::AllowOutOfRange).map_or(f64::NAN, |r| r.pmv),
        T_OUT_INPUT_NAME => inputs.t_out_c.unwrap_or(f64::NAN),
        RH_OUT_INPUT_NAME => inputs.rh_out_pct.unwrap_or(f64::NAN),
        _ => f64::NAN,
    }
}

/// The feature vector a network with these input names sees for one observation.
pub fn features(inputs: &ComfortInputs, names: &[String]) -> Vec<f64> {
    names.iter().map(|name| feature(inputs, name)).collect()
}

/// Feature rows for many observations, with the values they lack filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureRows {
    /// One row per observation, in the order of the input names.
    pub rows: Vec<Vec<f64>>,
    /// The value each input took where an observation had none.
    pub fill: Vec<f64>,
    /// Values filled in, over all rows and inputs.
    pub n_filled: usize,
}

/// Builds the feature rows of `observations`. A value an observation lacks (see [`feature`])
/// takes `fill` for its input, or without `fill` the mean of the rows that have it (training
/// rows: the mean is then also that input's standardization mean, which a saved network keeps as
/// `input_means`). An input no row has is filled with 0.
pub fn feature_rows<'a>(
    observations: impl IntoIterator<Item = &'a ComfortInputs>,
    names: &[String],
    fill: Option<&[f64]>,
) -> FeatureRows {
    let mut rows: Vec<Vec<f64>> = observations
        .into_iter()
        .map(|inputs| features(inputs, names))
        .collect();
    let fill: Vec<f64> = match fill {
        Some(fill) => fill.to_vec(),
        None => (0..names.len())
            .map(|j| {
                let (sum, count) = rows
                    .iter()
                    .map(|row| row[j])
                    .filter(|v| v.is_finite())
                    .fold((0.0, 0usize), |(sum, count), v| (sum + v, count + 1));
                if count == 0 {
                    0.0
                } else {
                    sum / count as f64
                }
            })
            .collect(),
    };
    let mut n_filled = 0;
    for row in &mut rows {
        for (value, fill) in row.iter_mut().zip(&fill) {
            if !value.is_finite() {
                *value = *fill;
                n_filled += 1;
            }
        }
    }
    FeatureRows { rows, fill, n_filled }
}

/// The network's structure and a forward/backward pass over a flat weight vector.
struct Network<'a> {
    layer_sizes: &'a [usize],
    activation: Activation,
}

/// Per-thread buffers of the passes, reused across rows.
struct Scratch {
    activations: Vec<Vec<f64>>,
    deltas: Vec<Vec<f64>>,
}

impl Network<'_> {
    fn scratch(&self) -> Scratch {
        Scratch {
            activations: self.layer_sizes.iter().map(|&n| vec![0.0; n]).collect(),
            deltas: self.layer_sizes.iter().map(|&n| vec![0.0; n]).collect(),
        }
    }

    /// Output for one standardized row; the activations stay in `scratch` for `backward`.
    fn forward(&self, weights: &[f64], row: &[f64], scratch: &mut Scratch) -> f64 {
        scratch.activations[0].copy_from_slice(row);
        let n_layers = self.layer_sizes.len();
        let mut offset = 0;
        for layer in 1..n_layers {
            let (n_in, n_out) = (self.layer_sizes[layer - 1], self.layer_sizes[layer]);
            let (before, after) = scratch.activations.split_at_mut(layer);
            let input = &before[layer - 1];
            let output = &mut after[0];
            let matrix = &weights[offset..offset + n_in * n_out];
            let biases = &weights[offset + n_in * n_out..offset + (n_in + 1) * n_out];
            for (unit, out) in output.iter_mut().enumerate() {
                let w_row = &matrix[unit * n_in..(unit + 1) * n_in];
                let z = biases[unit] + w_row.iter().zip(input).map(|(w, a)| w * a).sum::<f64>();
                *out = if layer + 1 == n_layers {
                    z
                } else {
                    self.activation.apply(z)
                };
            }
            offset += (n_in + 1) * n_out;
        }
        scratch.activations[n_layers - 1][0]
    }

    /// Gradient of the output with respect to every weight, after `forward` on the same row.
    fn backward(&self, weights: &[f64], scratch: &mut Scratch, gradient: &mut [f64]) {
        let n_layers = self.layer_sizes.len();
        scratch.deltas[n_layers - 1][0] = 1.0;
        let mut end = weights.len();
        for layer in (1..n_layers).rev() {
            let (n_in, n_out) = (self.layer_sizes[layer - 1], self.layer_sizes[layer]);
            let start = end - (n_in + 1) * n_out;
            let bias_start = start + n_in * n_out;
            let (deltas_before, deltas_after) = scratch.deltas.split_at_mut(layer);
            let delta = &deltas_after[0];
            let input = &scratch.activations[layer - 1];
            for unit in 0..n_out {
                let g_row = &mut gradient[start + unit * n_in..start + (unit + 1) * n_in];
                for (g, a) in g_row.iter_mut().zip(input) {
                    *g = delta[unit] * a;
                }
                gradient[bias_start + unit] = delta[unit];
            }
            if layer > 1 {
                let previous = &mut deltas_before[layer - 1];
                for (j, d) in previous.iter_mut().enumerate() {
                    let back: f64 = (0..n_out)
                        .map(|unit| weights[start + unit * n_in + j] * delta[unit])
                        .sum();
                    *d = back * self.activation.derivative_from_output(input[j]);
                }
            }
            end = start;
        }
    }
}

/// Sums over all rows at one weight vector: JᵀJ, Jᵀr and the sum of squared residuals.
struct Normal {
    jtj: DMatrix<f64>,
    jtr: DVector<f64>,
    sse: f64,
}

fn chunk_ranges(n_rows: usize) -> Vec<std::ops::Range<usize>> {
    let chunk = n_rows.div_ceil(N_CHUNKS).max(1);
    (0..n_rows)
        .step_by(chunk)
        .map(|start| start..(start + chunk).min(n_rows))
        .collect()
}

fn sum_squared_errors(net: &Network, weights: &[f64], x: &[f64], y: &[f64]) -> f64 {
    let d = net.layer_sizes[0];
    let partial: Vec<f64> = chunk_ranges(y.len())
        .into_par_iter()
        .map(|range| {
            let mut scratch = net.scratch();
            range
                .map(|i| {
                    let residual = net.forward(weights, &x[i * d..(i + 1) * d], &mut scratch) - y[i];
                    residual * residual
                })
                .sum::<f64>()
        })
        .collect();
    partial.iter().sum()
}

fn normal_equations(net: &Network, weights: &[f64], x: &[f64], y: &[f64]) -> Normal {
    let d = net.layer_sizes[0];
    let nw = weights.len();
    let partial: Vec<Normal> = chunk_ranges(y.len())
        .into_par_iter()
        .map(|range| {
            let mut scratch = net.scratch();
            let mut normal = Normal {
                jtj: DMatrix::zeros(nw, nw),
                jtr: DVector::zeros(nw),
                sse: 0.0,
            };
            // Each column of `block` is one row's gradient, so JᵀJ grows by block·blockᵀ, a
            // matrix product that runs at the speed of the blocked kernel.
            let mut block = DMatrix::<f64>::zeros(nw, BLOCK_ROWS);
            let mut residuals = DVector::<f64>::zeros(BLOCK_ROWS);
            let mut start = range.start;
            while start < range.end {
                let n = BLOCK_ROWS.min(range.end - start);
                for k in 0..n {
                    let i = start + k;
                    let out = net.forward(weights, &x[i * d..(i + 1) * d], &mut scratch);
                    let residual = out - y[i];
                    residuals[k] = residual;
                    normal.sse += residual * residual;
                    net.backward(weights, &mut scratch, block.column_mut(k).as_mut_slice());
                }
                let used = block.columns(0, n);
                normal.jtj.gemm(1.0, &used, &used.transpose(), 1.0);
                normal.jtr.gemv(1.0, &used, &residuals.rows(0, n), 1.0);
                start += n;
            }
            normal
        })
        .collect();
    let mut total = Normal {
        jtj: DMatrix::zeros(nw, nw),
        jtr: DVector::zeros(nw),
        sse: 0.0,
    };
    for part in partial {
        total.jtj += part.jtj;
        total.jtr += part.jtr;
        total.sse += part.sse;
    }
    total
}

/// Mean and standard deviation of each column of a row-major matrix.
fn column_stats(x: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let n = (x.len() / d) as f64;
    let mut means = vec![0.0; d];
    for row in x.chunks(d) {
        for (m, v) in means.iter_mut().zip(row) {
            *m += v / n;
        }
    }
    let mut stds = vec![0.0; d];
    for row in x.chunks(d) {
        for ((s, v), m) in stds.iter_mut().zip(row).zip(&means) {
            *s += (v - m) * (v - m) / n;
        }
    }
    // A constant column carries no information; a unit scale keeps it harmless.
    let stds = stds
        .into_iter()
        .map(|v| if v > 1e-12 { v.sqrt() } else { 1.0 })
        .collect();
    (means, stds)
}

fn standardize(rows: &[Vec<f64>], means: &[f64], stds: &[f64]) -> Vec<f64> {
    rows.iter()
        .flat_map(|row| row.iter().zip(means).zip(stds).map(|((v, m), s)| (v - m) / s))
        .collect()
}

/// Rows to train on and, optionally, rows to watch (never to steer) during training.
pub struct TrainingData<'a> {
    /// Feature rows in the order of the configuration's input names.
    pub rows: &'a [Vec<f64>],
    /// Targets (voted sensations).
    pub targets: &'a [f64],
    /// Optional monitoring rows and targets, scored after every iteration for the curve.
    pub monitor: Option<(&'a [Vec<f64>], &'a [f64])>,
}

impl BayesNet {
    /// Trains a network. `on_iteration` sees every curve point as it is made (for a progress bar).
    pub fn train(
        config: &BayesNetConfig,
        data: &TrainingData,
        provenance: Provenance,
        on_iteration: &mut dyn FnMut(&CurvePoint),
    ) -> Result<BayesNet, BayesNetError> {
        let started = Instant::now();
        let input_names = config.input_names();
        let d = input_names.len();
        if config.hidden_sizes.is_empty() || config.hidden_sizes.contains(&0) {
            return Err(BayesNetError::InvalidConfig(format!(
                "hidden_sizes must be non-empty and positive, got {:?}",
                config.hidden_sizes
            )));
        }
        if !(config.mu_decrease > 0.0 && config.mu_decrease < 1.0 && config.mu_increase > 1.0) {
            return Err(BayesNetError::InvalidConfig(
                "mu_decrease must lie in (0, 1) and mu_increase above 1".to_owned(),
            ));
        }
        let n = data.targets.len();
        if data.rows.len() != n {
            return Err(BayesNetError::InvalidData(format!(
                "{} rows but {n} targets",
                data.rows.len()
            )));
        }
        let mut layer_sizes = vec![d];
        layer_sizes.extend(&config.hidden_sizes);
        layer_sizes.push(1);
        let nw = n_weights(&layer_sizes);
        if n <= nw {
            return Err(BayesNetError::InvalidData(format!(
                "{n} training rows are too few for {nw} weights"
            )));
        }
        for (i, row) in data.rows.iter().enumerate() {
            if row.len() != d || row.iter().any(|v| !v.is_finite()) || !data.targets[i].is_finite() {
                return Err(BayesNetError::InvalidData(format!(
                    "row {i} does not have {d} finite inputs and a finite target"
                )));
            }
        }

        let flat: Vec<f64> = data.rows.iter().flatten().copied().collect();
        let (input_means, input_stds) = column_stats(&flat, d);
        let x = standardize(data.rows, &input_means, &input_stds);
        let y = data.targets;
        let monitor = data
            .monitor
            .map(|(rows, targets)| (standardize(rows, &input_means, &input_stds), targets));

        if config.committee_size == 0 {
            return Err(BayesNetError::InvalidConfig(
                "committee_size must be at least 1".to_owned(),
            ));
        }
        let net = Network {
            layer_sizes: &layer_sizes,
            activation: config.activation,
        };
        let monitor = monitor
            .as_ref()
            .map(|(rows, targets)| (rows.as_slice(), *targets));
        // The members train in parallel; the first one's curve points reach `on_iteration` live
        // through a channel, since the callback cannot leave this thread.
        let (sender, receiver) = std::sync::mpsc::channel::<CurvePoint>();
        let members: Vec<Member> = std::thread::scope(|scope| {
            let (net, x) = (&net, &x);
            let worker = scope.spawn(move || {
                (0..config.committee_size)
                    .into_par_iter()
                    .map(|i| {
                        let seed = config.seed.wrapping_add(i as u64);
                        let sender = (i == 0).then(|| sender.clone());
                        let mut report = |point: &CurvePoint| {
                            if let Some(sender) = &sender {
                                let _ = sender.send(*point);
                            }
                        };
                        let watched = if i == 0 { monitor } else { None };
                        train_member(net, config, seed, x, y, watched, &mut report)
                    })
                    .collect()
            });
            for point in receiver {
                on_iteration(&point);
            }
            worker.join().expect("a committee member's training panicked")
        });
        let committee_sse = sum_squared_errors_committee(&net, &members, &x, y);
        let k = members.len() as f64;
        let mean = |f: fn(&TrainingReport) -> f64| members.iter().map(|m| f(&m.training)).sum::<f64>() / k;
        let stop_reason = members
            .iter()
            .map(|m| m.training.stop_reason)
            .find(|reason| *reason != StopReason::Converged)
            .unwrap_or(StopReason::Converged);
        let training = TrainingReport {
            n_train: n,
            n_weights: nw,
            gamma: mean(|t| t.gamma),
            alpha: mean(|t| t.alpha),
            beta: mean(|t| t.beta),
            train_mse: committee_sse / n as f64,
            iterations: members.iter().map(|m| m.training.iterations).max().unwrap_or(0),
            stop_reason,
            duration_s: started.elapsed().as_secs_f64(),
            curve: members[0].training.curve.clone(),
        };
        let mut metrics = std::collections::BTreeMap::new();
        metrics.insert("train_mse".to_owned(), training.train_mse);
        Ok(BayesNet {
            format_version: FORMAT_VERSION,
            input_names,
            input_means,
            input_stds,
            layer_sizes,
            activation: config.activation,
            members,
            config: config.clone(),
            training,
            provenance,
            metrics,
        })
    }

    /// Prediction for one feature row in the order of `input_names` (not standardized).
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        let standardized: Vec<f64> = row
            .iter()
            .zip(&self.input_means)
            .zip(&self.input_stds)
            .map(|((v, m), s)| (v - m) / s)
            .collect();
        let net = Network {
            layer_sizes: &self.layer_sizes,
            activation: self.activation,
        };
        let mut scratch = net.scratch();
        self.members
            .iter()
            .map(|member| net.forward(&member.weights, &standardized, &mut scratch))
            .sum::<f64>()
            / self.members.len() as f64
    }

    /// Each member's prediction for one feature row (the committee's spread).
    pub fn member_predictions(&self, row: &[f64]) -> Vec<f64> {
        let standardized: Vec<f64> = row
            .iter()
            .zip(&self.input_means)
            .zip(&self.input_stds)
            .map(|((v, m), s)| (v - m) / s)
            .collect();
        let net = Network {
            layer_sizes: &self.layer_sizes,
            activation: self.activation,
        };
        let mut scratch = net.scratch();
        self.members
            .iter()
            .map(|member| net.forward(&member.weights, &standardized, &mut scratch))
            .collect()
    }

    /// Whether the network takes the named input (for example [`T_OUT_INPUT_NAME`]).
    pub fn takes_input(&self, name: &str) -> bool {
        self.input_names.iter().any(|input| input == name)
    }

    /// The first of [`KNOWN_EXTRA_INPUTS`] that the network takes and the observation lacks.
    pub fn missing_input(&self, inputs: &ComfortInputs) -> Option<&'static ExtraInput> {
        KNOWN_EXTRA_INPUTS
            .iter()
            .find(|input| self.takes_input(input.name) && feature(inputs, input.name).is_nan())
    }

    /// Checks that the file's parts fit together, so a loaded network can always be evaluated.
    pub fn validate(&self) -> Result<(), BayesNetError> {
        let invalid = |message: String| Err(BayesNetError::InvalidModel(message));
        if self.format_version != FORMAT_VERSION {
            return invalid(format!(
                "format_version {} is not the supported {FORMAT_VERSION} \
                 ({FORMAT_VERSION_SINGLE}, the single-network format, is read when loading)",
                self.format_version
            ));
        }
        let expected = self.config.input_names();
        if self.input_names != expected {
            return invalid(format!(
                "input_names {:?} do not match the configuration's {:?}",
                self.input_names, expected
            ));
        }
        if let Some(unknown) = self
            .config
            .extra_inputs
            .iter()
            .find(|name| !KNOWN_EXTRA_INPUTS.iter().any(|known| known.name == name.as_str()))
        {
            let known: Vec<_> = KNOWN_EXTRA_INPUTS.iter().map(|known| known.name).collect();
            return invalid(format!(
                "extra input {unknown:?} is not one this build can supply (known: {})",
                known.join(", ")
            ));
        }
        let d = self.input_names.len();
        if self.input_means.len() != d || self.input_stds.len() != d {
            return invalid(format!("{d} inputs need {d} means and {d} standard deviations"));
        }
        let mut sizes = vec![d];
        sizes.extend(&self.config.hidden_sizes);
        sizes.push(1);
        if self.layer_sizes != sizes {
            return invalid(format!(
                "layer_sizes {:?} do not match the inputs and configuration ({sizes:?})",
                self.layer_sizes
            ));
        }
        if self.members.is_empty() || self.members.len() != self.config.committee_size {
            return invalid(format!(
                "{} committee members stored, the configuration's committee_size is {}",
                self.members.len(),
                self.config.committee_size
            ));
        }
        let expected_weights = n_weights(&self.layer_sizes);
        for (i, member) in self.members.iter().enumerate() {
            if member.weights.len() != expected_weights {
                return invalid(format!(
                    "member {i}: {} weights stored, layer sizes {:?} need {expected_weights}",
                    member.weights.len(),
                    self.layer_sizes
                ));
            }
        }
        if self
            .members
            .iter()
            .flat_map(|member| &member.weights)
            .chain(&self.input_means)
            .any(|v| !v.is_finite())
        {
            return invalid("a weight or mean is not a finite number".to_owned());
        }
        if self.input_stds.iter().any(|s| !s.is_finite() || *s <= 0.0) {
            return invalid("a standard deviation is not a positive finite number".to_owned());
        }
        if self.activation != self.config.activation {
            return invalid("activation differs from the configuration's".to_owned());
        }
        Ok(())
    }

    /// Parses and validates a model from JSON text.
    pub fn from_json(text: &str, path: &std::path::Path) -> Result<BayesNet, BayesNetError> {
        // serde_json reads NaN as an error already; validate catches the rest.
        let parse = |source| BayesNetError::Parse {
            path: path.to_owned(),
            source,
        };
        let value: serde_json::Value = serde_json::from_str(text).map_err(parse)?;
        let version = value.get("format_version").and_then(serde_json::Value::as_u64);
        let net: BayesNet = match version {
            Some(v) if v == u64::from(FORMAT_VERSION_SINGLE) => {
                serde_json::from_value::<SingleNetFile>(value)
                    .map_err(parse)?
                    .into()
            }
            Some(v) if v == u64::from(FORMAT_VERSION) => serde_json::from_value(value).map_err(parse)?,
            Some(v) => {
                return Err(BayesNetError::InvalidModel(format!(
                    "format_version {v} is not supported: this build reads \
                     {FORMAT_VERSION_SINGLE} (a single network) and {FORMAT_VERSION} (a committee)"
                )))
            }
            None => {
                return Err(BayesNetError::InvalidModel(
                    "format_version is missing or not a non-negative integer".to_owned(),
                ))
            }
        };
        net.validate()?;
        Ok(net)
    }

    /// Loads and validates a model file.
    pub fn load(path: &std::path::Path) -> Result<BayesNet, BayesNetError> {
        let text = std::fs::read_to_string(path).map_err(|source| BayesNetError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_json(&text, path)
    }

    /// Writes the model file as pretty JSON, through a temporary file renamed into place.
    pub fn save(&self, path: &std::path::Path) -> Result<(), BayesNetError> {
        let io = |source| BayesNetError::Io {
            path: path.to_owned(),
            source,
        };
        let text = serde_json::to_string_pretty(self).map_err(|source| BayesNetError::Parse {
            path: path.to_owned(),
            source,
        })?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut temp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
        std::io::Write::write_all(&mut temp, text.as_bytes()).map_err(io)?;
        std::io::Write::write_all(&mut temp, b"\n").map_err(io)?;
        make_readable(temp.as_file()).map_err(io)?;
        temp.persist(path).map_err(|error| io(error.error))?;
        Ok(())
    }
}

/// Trains one network of the committee from the initial weights of `seed` on standardized rows.
fn train_member(
    net: &Network,
    config: &BayesNetConfig,
    seed: u64,
    x: &[f64],
    y: &[f64],
    monitor: Option<(&[f64], &[f64])>,
    on_iteration: &mut dyn FnMut(&CurvePoint),
) -> Member {
    let started = Instant::now();
    let n = y.len();
    let nw = n_weights(net.layer_sizes);
    let mut weights = initial_weights(net.layer_sizes, seed);

    // Foresee and Hagan start from α = 0, β = 1, so the first step is plain least squares.
    let mut alpha = 0.0;
    let mut beta = 1.0;
    let mut gamma = nw as f64;
    let mut mu = config.mu_initial;
    let mut normal = normal_equations(net, &weights, x, y);
    let mut e_w = sum_of_squares(&weights);
    let mut curve = Vec::new();
    let mut stop_reason = StopReason::MaxIterations;
    let identity = DMatrix::<f64>::identity(nw, nw);

    'iterations: for iteration in 1..=config.max_iterations {
        let objective = beta * normal.sse + alpha * e_w;
        let w = DVector::from_column_slice(&weights);
        let gradient = beta * &normal.jtr + alpha * &w;
        let gauss_newton = beta * &normal.jtj;
        // Raise μ until a step lowers F (Levenberg-Marquardt); the accepted step then lowers μ.
        let (new_weights, new_sse, new_e_w) = loop {
            let system = &gauss_newton + (alpha + mu) * &identity;
            if let Some(cholesky) = system.cholesky() {
                let step = cholesky.solve(&(-&gradient));
                let candidate: Vec<f64> = (&w + step).iter().copied().collect();
                let sse = sum_squared_errors(net, &candidate, x, y);
                let candidate_e_w = sum_of_squares(&candidate);
                if sse.is_finite() && beta * sse + alpha * candidate_e_w < objective {
                    mu = (mu * config.mu_decrease).max(1e-20);
                    break (candidate, sse, candidate_e_w);
                }
            }
            mu *= config.mu_increase;
            if mu > config.mu_max {
                stop_reason = StopReason::MuMax;
                break 'iterations;
            }
        };
        let step_objective = beta * new_sse + alpha * new_e_w;
        weights = new_weights;
        e_w = new_e_w;
        normal = normal_equations(net, &weights, x, y);
        debug_assert!((normal.sse - new_sse).abs() <= 1e-6 * new_sse.max(1.0));

        // Re-estimate the hyper-parameters from the Gauss-Newton Hessian at the new weights,
        // with H = ∇²F / 2 = β·JᵀJ + α·I, so that 2α·tr((∇²F)⁻¹) = α·tr(H⁻¹).
        if iteration > 1 || alpha > 0.0 {
            let hessian = beta * &normal.jtj + alpha * &identity;
            if let Some(inverse) = hessian.cholesky().map(|c| c.inverse()) {
                gamma = nw as f64 - alpha * inverse.trace();
            }
        }
        gamma = gamma.clamp(1.0, nw as f64);
        alpha = gamma / (2.0 * e_w.max(1e-12));
        beta = ((n as f64 - gamma) / (2.0 * normal.sse.max(1e-12))).max(1e-12);

        let point = CurvePoint {
            iteration,
            train_mse: normal.sse / n as f64,
            monitor_mse: monitor
                .map(|(mx, my)| sum_squared_errors(net, &weights, mx, my) / my.len().max(1) as f64),
            sum_squared_weights: e_w,
            objective: step_objective,
            gamma,
            alpha,
            beta,
            mu,
        };
        on_iteration(&point);
        curve.push(point);
        // At re-estimated hyper-parameters F is always N/2, so convergence is judged on what
        // moves: the training error and the effective number of parameters.
        if curve.len() > config.patience {
            let then = &curve[curve.len() - 1 - config.patience];
            let relative_mse = (then.train_mse - point.train_mse).abs() / then.train_mse.max(1e-12);
            if relative_mse < config.relative_tolerance && (then.gamma - point.gamma).abs() < 0.5 {
                stop_reason = StopReason::Converged;
                break;
            }
        }
    }

    let training = TrainingReport {
        n_train: n,
        n_weights: nw,
        gamma,
        alpha,
        beta,
        train_mse: normal.sse / n as f64,
        iterations: curve.len(),
        stop_reason,
        duration_s: started.elapsed().as_secs_f64(),
        curve,
    };
    Member {
        seed,
        weights,
        training,
    }
}

/// Sum of squared errors of the committee's mean prediction on standardized rows.
fn sum_squared_errors_committee(net: &Network, members: &[Member], x: &[f64], y: &[f64]) -> f64 {
    let d = net.layer_sizes[0];
    let mut scratch = net.scratch();
    x.chunks(d)
        .zip(y)
        .map(|(row, target)| {
            let mean = members
                .iter()
                .map(|m| net.forward(&m.weights, row, &mut scratch))
                .sum::<f64>()
                / members.len() as f64;
            (mean - target).powi(2)
        })
        .sum()
}

/// Temporary files are created private; a model file is meant to be shared.
fn make_readable(file: &std::fs::File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    #[cfg(not(unix))]
    let _ = file;
    Ok(())
}

fn sum_of_squares(values: &[f64]) -> f64 {
    values.iter().map(|v| v * v).sum()
}

/// Glorot-uniform weights and zero biases, from a seeded generator.
fn initial_weights(layer_sizes: &[usize], seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut weights = Vec::with_capacity(n_weights(layer_sizes));
    for pair in layer_sizes.windows(2) {
        let (n_in, n_out) = (pair[0], pair[1]);
        let limit = (6.0 / (n_in + n_out) as f64).sqrt();
        weights.extend((0..n_in * n_out).map(|_| rng.random_range(-limit..limit)));
        weights.extend(std::iter::repeat_n(0.0, n_out));
    }
    weights
}

impl ComfortModel for BayesNet {
    fn name(&self) -> &str {
        "bayesian_net"
    }

    fn sensation(&self, inputs: &ComfortInputs) -> f64 {
        self.predict_row(&features(inputs, &self.input_names))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy_data(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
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

    fn small_config() -> BayesNetConfig {
        BayesNetConfig {
            hidden_sizes: vec![6, 4],
            max_iterations: 60,
            committee_size: 1,
            ..BayesNetConfig::default()
        }
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        for activation in [Activation::Tansig, Activation::Logistic] {
            let sizes = [3, 4, 3, 1];
            let net = Network {
                layer_sizes: &sizes,
                activation,
            };
            let weights = initial_weights(&sizes, 7)
                .iter()
                .enumerate()
                .map(|(i, w)| w + 0.01 * i as f64)
                .collect::<Vec<_>>();
            let row = [0.3, -0.7, 1.1];
            let mut scratch = net.scratch();
            net.forward(&weights, &row, &mut scratch);
            let mut gradient = vec![0.0; weights.len()];
            net.backward(&weights, &mut scratch, &mut gradient);
            for k in 0..weights.len() {
                let mut plus = weights.clone();
                plus[k] += 1e-6;
                let mut minus = weights.clone();
                minus[k] -= 1e-6;
                let numeric =
                    (net.forward(&plus, &row, &mut scratch) - net.forward(&minus, &row, &mut scratch)) / 2e-6;
                assert!(
                    (numeric - gradient[k]).abs() < 1e-6,
                    "{activation:?} weight {k}: {numeric} vs {}",
                    gradient[k]
                );
            }
        }
    }

    #[test]
    fn training_fits_a_smooth_function_and_reports_hyperparameters() {
        let (rows, targets) = toy_data(600, 1);
        let data = TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: None,
        };
        let net = BayesNet::train(&small_config(), &data, Provenance::default(), &mut |_| {}).unwrap();
        let report = &net.training;
        // The noise is uniform on ±0.1, variance 0.0033; a good fit gets close to it.
        assert!(report.train_mse < 0.01, "train mse {}", report.train_mse);
        assert!(report.gamma > 1.0 && report.gamma < report.n_weights as f64);
        assert!(report.alpha > 0.0 && report.beta > 0.0);
        // β estimates the inverse noise variance, 1 / 0.0033 ≈ 300.
        assert!(report.beta > 50.0 && report.beta < 1000.0, "beta {}", report.beta);
        assert!(!report.curve.is_empty());
        net.validate().unwrap();
    }

    #[test]
    fn training_is_deterministic_for_a_seed() {
        let (rows, targets) = toy_data(300, 2);
        let data = TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: None,
        };
        let config = BayesNetConfig {
            max_iterations: 10,
            committee_size: 3,
            ..small_config()
        };
        let a = BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap();
        let b = BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap();
        let weights =
            |net: &BayesNet| -> Vec<Vec<f64>> { net.members.iter().map(|m| m.weights.clone()).collect() };
        // Everything but the wall-clock durations is reproduced.
        assert_eq!(weights(&a), weights(&b));
        assert_eq!(a.training.curve, b.training.curve);
        let other = BayesNet::train(
            &BayesNetConfig { seed: 1, ..config },
            &data,
            Provenance::default(),
            &mut |_| {},
        )
        .unwrap();
        assert_ne!(a.members[0].weights, other.members[0].weights);
        // Member i starts from seed + i, so seed 1's first member is seed 0's second.
        assert_eq!(a.members[1].weights, other.members[0].weights);
    }

    #[test]
    fn committee_predicts_the_mean_of_its_members() {
        let (rows, targets) = toy_data(300, 4);
        let data = TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: Some((&rows[..50], &targets[..50])),
        };
        let config = BayesNetConfig {
            max_iterations: 8,
            committee_size: 3,
            ..small_config()
        };
        let mut points = 0;
        let committee = BayesNet::train(&config, &data, Provenance::default(), &mut |_| points += 1).unwrap();
        assert_eq!(committee.members.len(), 3);
        assert_eq!(points, committee.members[0].training.curve.len());
        assert!(committee.training.curve.iter().all(|p| p.monitor_mse.is_some()));
        let single = BayesNet::train(
            &BayesNetConfig {
                committee_size: 1,
                ..config.clone()
            },
            &data,
            Provenance::default(),
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(single.members[0].weights, committee.members[0].weights);
        let row = &rows[7];
        let each = committee.member_predictions(row);
        let mean = each.iter().sum::<f64>() / 3.0;
        assert!((committee.predict_row(row) - mean).abs() < 1e-12);
        assert!(each[0] != each[1]);
        let mse = rows
            .iter()
            .zip(&targets)
            .map(|(r, y)| (committee.predict_row(r) - y).powi(2))
            .sum::<f64>()
            / rows.len() as f64;
        assert!((committee.training.train_mse - mse).abs() < 1e-9);
    }

    #[test]
    fn single_network_files_load_as_a_committee_of_one() {
        let net = trained();
        let mut value = serde_json::to_value(&net).unwrap();
        value["format_version"] = FORMAT_VERSION_SINGLE.into();
        let weights = value["members"][0]["weights"].clone();
        let object = value.as_object_mut().unwrap();
        object.remove("members");
        object.insert("weights".to_owned(), weights);
        object["config"].as_object_mut().unwrap().remove("committee_size");
        let path = std::path::Path::new("old.json");
        let loaded = BayesNet::from_json(&value.to_string(), path).unwrap();
        assert_eq!(loaded.format_version, FORMAT_VERSION);
        assert_eq!(loaded.config.committee_size, 1);
        assert_eq!(loaded.members.len(), 1);
        assert_eq!(loaded.members[0].weights, net.members[0].weights);
        let row = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        assert_eq!(loaded.predict_row(&row), net.predict_row(&row));
    }

    fn trained() -> BayesNet {
        let (rows, targets) = toy_data(200, 3);
        let data = TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: None,
        };
        let config = BayesNetConfig {
            max_iterations: 3,
            ..small_config()
        };
        BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap()
    }

    #[test]
    fn model_file_round_trips() {
        let net = trained();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.json");
        net.save(&path).unwrap();
        let loaded = BayesNet::load(&path).unwrap();
        assert_eq!(loaded, net);
        let row = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        assert_eq!(loaded.predict_row(&row), net.predict_row(&row));
    }

    #[test]
    fn mismatched_model_files_are_refused() {
        let net = trained();
        let path = std::path::Path::new("model.json");
        let mut value = serde_json::to_value(&net).unwrap();
        let check = |value: &serde_json::Value, needle: &str| {
            let error = BayesNet::from_json(&value.to_string(), path).unwrap_err();
            assert!(error.to_string().contains(needle), "{error} lacks {needle}");
        };
        value["format_version"] = 99.into();
        check(&value, "format_version 99");
        value["format_version"] = FORMAT_VERSION.into();
        value["input_names"][0] = "t_air".into();
        check(&value, "input_names");
        value["input_names"][0] = "ta".into();
        value["config"]["committee_size"] = 2.into();
        check(&value, "committee members stored");
        value["config"]["committee_size"] = 1.into();
        value["members"][0]["weights"].as_array_mut().unwrap().pop();
        check(&value, "weights stored");
        let text = serde_json::to_string(&net)
            .unwrap()
            .replacen("\"weights\":[", "\"weights\":[NaN,", 1);
        assert!(matches!(
            BayesNet::from_json(&text, path),
            Err(BayesNetError::Parse { .. })
        ));
        assert!(matches!(
            BayesNet::from_json("{", path),
            Err(BayesNetError::Parse { .. })
        ));
    }

    fn office(t_out_c: Option<f64>) -> ComfortInputs {
        ComfortInputs {
            rh_out_pct: t_out_c.map(|t| 100.0 - 2.0 * t),
            ..office_indoors(t_out_c)
        }
    }

    fn office_indoors(t_out_c: Option<f64>) -> ComfortInputs {
        ComfortInputs {
            ta_c: 24.0,
            tr_c: 25.0,
            rh_pct: 55.0,
            vel_m_s: 0.1,
            met: 1.1,
            clo: 0.5,
            t_out_c,
            rh_out_pct: None,
        }
    }

    #[test]
    fn features_follow_the_input_names_and_missing_values_are_filled() {
        let config = BayesNetConfig {
            pmv_input: true,
            extra_inputs: vec![T_OUT_INPUT_NAME.to_owned(), RH_OUT_INPUT_NAME.to_owned()],
            ..BayesNetConfig::default()
        };
        let names = config.input_names();
        assert_eq!(
            names,
            ["ta", "tr", "rh", "vel", "met", "clo", "pmv", "t_out", "rh_out"]
        );
        let row = features(&office(Some(31.0)), &names);
        assert_eq!(&row[..6], &[24.0, 25.0, 55.0, 0.1, 1.1, 0.5]);
        assert!(
            row[6].is_finite() && row[6] > -3.0 && row[6] < 3.0,
            "pmv {}",
            row[6]
        );
        assert_eq!((row[7], row[8]), (31.0, 38.0));
        assert!(features(&office(None), &names)[7..].iter().all(|v| v.is_nan()));
        assert!(features(&office_indoors(Some(31.0)), &names)[8].is_nan());

        let observations = [office(Some(30.0)), office(None), office(Some(26.0))];
        let train = feature_rows(&observations, &names, None);
        assert_eq!(train.n_filled, 2);
        assert_eq!(
            train.rows[1][7..],
            [28.0, 44.0],
            "the mean of the rows that have it"
        );
        assert_eq!(train.fill[7..], [28.0, 44.0]);
        let test = feature_rows(&[office(None)], &names, Some(&train.fill));
        assert_eq!((&test.rows[0][7..], test.n_filled), (&[28.0, 44.0][..], 2));
    }

    #[test]
    fn a_network_can_take_the_outdoor_temperature() {
        let (mut rows, targets) = toy_data(200, 4);
        for (row, y) in rows.iter_mut().zip(&targets) {
            row.push(10.0 * y + 20.0);
        }
        let config = BayesNetConfig {
            max_iterations: 5,
            extra_inputs: vec![T_OUT_INPUT_NAME.to_owned()],
            ..small_config()
        };
        let data = TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: None,
        };
        let net = BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap();
        assert_eq!(net.layer_sizes[0], 7);
        assert!(net.takes_input(T_OUT_INPUT_NAME) && !net.takes_input(PMV_INPUT_NAME));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.json");
        net.save(&path).unwrap();
        let loaded = BayesNet::load(&path).unwrap();
        assert_eq!(loaded, net);
        let (hot, mild) = (
            loaded.sensation(&office(Some(35.0))),
            loaded.sensation(&office(Some(15.0))),
        );
        assert!(hot.is_finite() && mild.is_finite() && hot != mild, "{hot} {mild}");
        assert!(
            loaded.sensation(&office(None)).is_nan(),
            "no outdoor temperature, no answer"
        );
        assert_eq!(
            loaded.missing_input(&office(None)).map(|i| i.name),
            Some(T_OUT_INPUT_NAME)
        );
        assert_eq!(
            loaded.missing_input(&office_indoors(Some(30.0))),
            None,
            "rh_out is not taken"
        );

        let mut value = serde_json::to_value(&net).unwrap();
        value["config"]["extra_inputs"][0] = "wind".into();
        value["input_names"][6] = "wind".into();
        let error = BayesNet::from_json(&value.to_string(), &path).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("\"wind\" is not one this build can supply"),
            "{error}"
        );
    }
}
