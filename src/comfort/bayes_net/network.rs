//! One network: its transfer function, its weights' layout in a flat vector, the seeded initial
//! weights, the forward pass with the backward pass that gives the output's gradient with
//! respect to every weight (one row of the Jacobian), the optional linear skip from the inputs to
//! the output, and the sign-constrained parametrization of a monotone network.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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

/// Number of weights and biases of a network with these layer sizes, with one weight per input
/// more when it has a linear skip from the inputs to the output (stored after the output bias).
pub fn n_weights(layer_sizes: &[usize], linear_skip: bool) -> usize {
    let layers: usize = layer_sizes.windows(2).map(|pair| pair[1] * (pair[0] + 1)).sum();
    layers + if linear_skip { layer_sizes[0] } else { 0 }
}

/// Glorot-uniform weights and zero biases, from a seeded generator; the skip's weights, drawn
/// last, are Glorot-uniform as from the inputs to the one output.
pub(super) fn initial_weights(layer_sizes: &[usize], linear_skip: bool, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut weights = Vec::with_capacity(n_weights(layer_sizes, linear_skip));
    for pair in layer_sizes.windows(2) {
        let (n_in, n_out) = (pair[0], pair[1]);
        let limit = (6.0 / (n_in + n_out) as f64).sqrt();
        weights.extend((0..n_in * n_out).map(|_| rng.random_range(-limit..limit)));
        weights.extend(std::iter::repeat_n(0.0, n_out));
    }
    if linear_skip {
        let n_in = layer_sizes[0];
        let limit = (6.0 / (n_in + 1) as f64).sqrt();
        weights.extend((0..n_in).map(|_| rng.random_range(-limit..limit)));
    }
    weights
}

/// The sign a weight is held to in a monotone network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum WeightSign {
    /// Any value (biases, and the first-layer weights of an input left free).
    Free,
    /// w ≥ 0, parametrized as w = θ².
    NonNegative,
    /// w ≤ 0, parametrized as w = −θ².
    NonPositive,
    /// w = 0: a connection the network does not have (an additive network's first layer).
    Zero,
}

impl WeightSign {
    fn weight(self, theta: f64) -> f64 {
        match self {
            WeightSign::Free => theta,
            WeightSign::NonNegative => theta * theta,
            WeightSign::NonPositive => -theta * theta,
            WeightSign::Zero => 0.0,
        }
    }

    /// dw/dθ.
    fn derivative(self, theta: f64) -> f64 {
        match self {
            WeightSign::Free => 1.0,
            WeightSign::NonNegative => 2.0 * theta,
            WeightSign::NonPositive => -2.0 * theta,
            WeightSign::Zero => 0.0,
        }
    }

    /// A parameter θ that gives the weight `w`, or the weight of `w`'s size with the right sign.
    fn parameter(self, w: f64) -> f64 {
        match self {
            WeightSign::Free => w,
            WeightSign::Zero => 0.0,
            _ => w.abs().sqrt(),
        }
    }

    fn admits(self, w: f64) -> bool {
        match self {
            WeightSign::Free => true,
            WeightSign::NonNegative => w >= 0.0,
            WeightSign::NonPositive => w <= 0.0,
            WeightSign::Zero => w == 0.0,
        }
    }
}

/// How the trained parameters θ give the network's weights w: the identity for an
/// unconstrained network; for a monotone one, w = ±θ² on every weight held to a sign, so that
/// Levenberg-Marquardt still works on an unconstrained θ (the chain rule adds dw/dθ = ±2θ to
/// the Jacobian) and E_W = Σθ² is Σ|w| over the constrained weights.
///
/// A monotone network holds the first-layer weights of input i to the sign of the input's
/// direction (`directions[i]`: +1 non-decreasing, −1 non-increasing, 0 free), every weight of
/// the later layers, the output layer's included, to be non-negative, and the linear skip's
/// weight of input i to the sign of direction i. With monotone hidden activations the output's
/// derivative along input i is then a sum of terms of the sign of direction i, at every input
/// (Daniels and Velikova 2010).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Parametrization {
    signs: Vec<WeightSign>,
}

impl Parametrization {
    /// Every weight free (θ = w), but for the connections an additive network lacks.
    pub(super) fn free(layer_sizes: &[usize], linear_skip: bool, additive: &[usize]) -> Parametrization {
        Parametrization::with_signs(layer_sizes, linear_skip, additive, |_| WeightSign::Free)
    }

    /// The monotone network's signs; `directions` has one entry per input.
    pub(super) fn monotone(
        layer_sizes: &[usize],
        linear_skip: bool,
        additive: &[usize],
        directions: &[i8],
    ) -> Parametrization {
        debug_assert_eq!(directions.len(), layer_sizes[0]);
        let direction = |input: Option<usize>| match input.map(|i| directions.get(i).copied().unwrap_or(0)) {
            Some(0) => WeightSign::Free,
            Some(d) if d < 0 => WeightSign::NonPositive,
            _ => WeightSign::NonNegative,
        };
        Parametrization::with_signs(layer_sizes, linear_skip, additive, direction)
    }

    /// The signs of every weight in storage order: `sign_of(Some(i))` for a weight from input i
    /// (first layer and skip), `sign_of(None)` for a weight between hidden layers or to the
    /// output; biases free. With `additive` inputs (indices), unit j of the first hidden layer
    /// sees input `additive[j mod additive.len()]` alone, so that a one-layer network is the
    /// skip's plane plus a sum of one function per such input; empty, every unit sees every input.
    fn with_signs(
        layer_sizes: &[usize],
        linear_skip: bool,
        additive: &[usize],
        sign_of: impl Fn(Option<usize>) -> WeightSign,
    ) -> Parametrization {
        let mut signs = Vec::with_capacity(n_weights(layer_sizes, linear_skip));
        for (layer, pair) in layer_sizes.windows(2).enumerate() {
            let (n_in, n_out) = (pair[0], pair[1]);
            for unit in 0..n_out {
                for input in 0..n_in {
                    signs.push(match layer {
                        0 if !additive.is_empty() && input != additive[unit % additive.len()] => {
                            WeightSign::Zero
                        }
                        0 => sign_of(Some(input)),
                        _ => sign_of(None),
                    });
                }
            }
            signs.extend(std::iter::repeat_n(WeightSign::Free, n_out));
        }
        if linear_skip {
            signs.extend((0..layer_sizes[0]).map(|input| sign_of(Some(input))));
        }
        Parametrization { signs }
    }

    /// Parameters that training moves (those not pinned at zero).
    pub(super) fn n_trained(&self) -> usize {
        self.signs.iter().filter(|s| **s != WeightSign::Zero).count()
    }

    /// The weights of the parameters θ.
    pub(super) fn weights(&self, theta: &[f64]) -> Vec<f64> {
        self.signs.iter().zip(theta).map(|(s, t)| s.weight(*t)).collect()
    }

    /// dw/dθ for each parameter.
    pub(super) fn derivatives(&self, theta: &[f64]) -> Vec<f64> {
        self.signs
            .iter()
            .zip(theta)
            .map(|(s, t)| s.derivative(*t))
            .collect()
    }

    /// Parameters θ whose weights have the sizes of `weights` and the signs this
    /// parametrization requires (the initial weights of a monotone network).
    pub(super) fn parameters(&self, weights: &[f64]) -> Vec<f64> {
        self.signs
            .iter()
            .zip(weights)
            .map(|(s, w)| s.parameter(*w))
            .collect()
    }

    /// The index of the first weight whose sign this parametrization cannot give.
    pub(super) fn first_violation(&self, weights: &[f64]) -> Option<usize> {
        self.signs.iter().zip(weights).position(|(s, w)| !s.admits(*w))
    }
}

/// The network's structure and a forward/backward pass over a flat weight vector.
pub(super) struct Network<'a> {
    /// Layer sizes from the inputs to the single output.
    pub(super) layer_sizes: &'a [usize],
    /// Transfer function of the hidden layers.
    pub(super) activation: Activation,
    /// A linear term from the (standardized) inputs to the output beside the hidden layers.
    pub(super) linear_skip: bool,
}

/// Per-thread buffers of the passes, reused across rows.
pub(super) struct Scratch {
    activations: Vec<Vec<f64>>,
    deltas: Vec<Vec<f64>>,
}

impl Network<'_> {
    /// Inputs per row.
    pub(super) fn n_inputs(&self) -> usize {
        self.layer_sizes[0]
    }

    /// Weights and biases, the skip's included.
    pub(super) fn n_weights(&self) -> usize {
        n_weights(self.layer_sizes, self.linear_skip)
    }

    pub(super) fn scratch(&self) -> Scratch {
        Scratch {
            activations: self.layer_sizes.iter().map(|&n| vec![0.0; n]).collect(),
            deltas: self.layer_sizes.iter().map(|&n| vec![0.0; n]).collect(),
        }
    }

    /// Output for one standardized row; the activations stay in `scratch` for `backward`.
    pub(super) fn forward(&self, weights: &[f64], row: &[f64], scratch: &mut Scratch) -> f64 {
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
        if self.linear_skip {
            let skip = &weights[offset..offset + self.n_inputs()];
            scratch.activations[n_layers - 1][0] += skip.iter().zip(row).map(|(w, x)| w * x).sum::<f64>();
        }
        scratch.activations[n_layers - 1][0]
    }

    /// Gradient of the output with respect to every weight, after `forward` on the same row.
    pub(super) fn backward(&self, weights: &[f64], scratch: &mut Scratch, gradient: &mut [f64]) {
        let n_layers = self.layer_sizes.len();
        scratch.deltas[n_layers - 1][0] = 1.0;
        let mut end = n_weights(self.layer_sizes, false);
        if self.linear_skip {
            gradient[end..end + self.n_inputs()].copy_from_slice(&scratch.activations[0]);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_monotone_parametrization_gives_signed_weights_and_their_derivatives() {
        let sizes = [3, 2, 2, 1];
        let p = Parametrization::monotone(&sizes, true, &[], &[1, -1, 0]);
        let theta: Vec<f64> = (0..n_weights(&sizes, true))
            .map(|i| 0.3 - 0.05 * i as f64)
            .collect();
        let w = p.weights(&theta);
        assert_eq!(p.first_violation(&w), None);
        // First layer, unit 0: inputs +, −, free; then unit 1; then the two biases.
        assert!(w[0] >= 0.0 && w[1] <= 0.0 && (w[2] - theta[2]).abs() < 1e-15);
        assert!(w[3] >= 0.0 && w[4] <= 0.0);
        assert_eq!((w[6], w[7]), (theta[6], theta[7]), "biases are free");
        // Later layers: non-negative weights, free biases.
        assert!(w[8..12].iter().all(|v| *v >= 0.0));
        assert_eq!((w[12], w[13]), (theta[12], theta[13]), "biases are free");
        assert!(w[14] >= 0.0 && w[15] >= 0.0);
        assert_eq!(w[16], theta[16], "the output bias is free");
        // The skip: inputs +, −, free.
        assert!(w[17] >= 0.0 && w[18] <= 0.0 && w[19] == theta[19]);
        assert_eq!(w.len(), 20);
        let back = p.weights(&p.parameters(&w));
        for (a, b) in back.iter().zip(&w) {
            assert!((a - b).abs() < 1e-12);
        }
        let d = p.derivatives(&theta);
        for k in 0..theta.len() {
            let mut plus = theta.clone();
            plus[k] += 1e-7;
            let numeric = (p.weights(&plus)[k] - w[k]) / 1e-7;
            assert!((numeric - d[k]).abs() < 1e-5, "parameter {k}");
        }
        let mut bad = w.clone();
        bad[1] = 0.2;
        assert_eq!(p.first_violation(&bad), Some(1));
        assert_eq!(
            Parametrization::free(&sizes, true, &[]).first_violation(&bad),
            None
        );
    }

    #[test]
    fn an_additive_parametrization_gives_each_first_layer_unit_one_input() {
        // Three inputs, four units, additive in inputs 2 and 0: units 0 and 2 see input 2,
        // units 1 and 3 input 0; input 1 enters through the skip alone.
        let sizes = [3, 4, 1];
        let additive = [2, 0];
        for p in [
            Parametrization::monotone(&sizes, true, &additive, &[1, -1, 0]),
            Parametrization::free(&sizes, true, &additive),
        ] {
            let theta = vec![0.5; n_weights(&sizes, true)];
            let w = p.weights(&theta);
            let d = p.derivatives(&theta);
            for unit in 0..4 {
                for input in 0..3 {
                    let k = unit * 3 + input;
                    let connected = input == additive[unit % 2];
                    assert_eq!(w[k] != 0.0, connected, "unit {unit} input {input}");
                    assert_eq!(d[k] != 0.0, connected, "unit {unit} input {input}");
                }
            }
            // Biases, the output layer and the skip stay connected.
            assert!(w[12..].iter().all(|v| *v != 0.0));
            assert_eq!(p.n_trained(), n_weights(&sizes, true) - 8);
            assert_eq!(
                p.parameters(&w)[0],
                0.0,
                "a missing connection's parameter is zero"
            );
            let mut bad = w.clone();
            bad[0] = 0.1;
            assert_eq!(
                p.first_violation(&bad),
                Some(0),
                "a missing connection must be zero"
            );
        }
        // The monotone one keeps its signs on the connections it has: input 0 up, the free
        // input 2 as θ.
        let p = Parametrization::monotone(&sizes, false, &additive, &[1, -1, 0]);
        let w = p.weights(&vec![0.5; n_weights(&sizes, false)]);
        assert!(w[2] == 0.5 && w[3] > 0.0);
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        for (activation, linear_skip) in [
            (Activation::Tansig, false),
            (Activation::Logistic, false),
            (Activation::Tansig, true),
        ] {
            let sizes = [3, 4, 3, 1];
            let net = Network {
                layer_sizes: &sizes,
                activation,
                linear_skip,
            };
            let weights = initial_weights(&sizes, linear_skip, 7)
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
                    "{activation:?} (skip {linear_skip}) weight {k}: {numeric} vs {}",
                    gradient[k]
                );
            }
        }
    }
}
