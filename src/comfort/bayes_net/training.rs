//! One network's training: Levenberg-Marquardt steps on the Gauss-Newton Hessian JᵀJ of
//! F = β·E_D + α·E_W, with the evidence re-estimation of γ, α and β after every step (Foresee and
//! Hagan 1997), and the per-iteration curve and report it leaves. The steps are taken in the
//! parameters θ of a [`Parametrization`] (the weights themselves for an unconstrained network),
//! and E_W is Σθ².
//!
//! The sums over the rows (JᵀJ, Jᵀr, squared errors) run in parallel over a fixed number of
//! chunks added in order, so the result does not depend on how many threads run.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::committee::Member;
use super::config::BayesNetConfig;
use super::network::{initial_weights, Network, Parametrization};

/// Rows per block when the Jacobian is accumulated into JᵀJ.
const BLOCK_ROWS: usize = 256;
/// The rows are cut into this many chunks, each summed by one task and the chunk sums added in
/// order, so the result does not depend on how many threads run.
const N_CHUNKS: usize = 8;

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
    /// E_W: the sum of squared parameters θ, which are the weights of an unconstrained network.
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

/// Sums over all rows at one weight vector: JᵀJ, Jᵀr and the sum of squared residuals.
struct Normal {
    jtj: DMatrix<f64>,
    jtr: DVector<f64>,
    sse: f64,
}

impl Normal {
    fn zeros(n_weights: usize) -> Normal {
        Normal {
            jtj: DMatrix::zeros(n_weights, n_weights),
            jtr: DVector::zeros(n_weights),
            sse: 0.0,
        }
    }
}

fn chunk_ranges(n_rows: usize) -> Vec<std::ops::Range<usize>> {
    let chunk = n_rows.div_ceil(N_CHUNKS).max(1);
    (0..n_rows)
        .step_by(chunk)
        .map(|start| start..(start + chunk).min(n_rows))
        .collect()
}

fn sum_squared_errors(net: &Network, weights: &[f64], x: &[f64], y: &[f64]) -> f64 {
    let d = net.n_inputs();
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

/// JᵀJ, Jᵀr and the squared errors at the parameters `theta`, with J the Jacobian with respect
/// to θ (the weights' gradient times dw/dθ).
fn normal_equations(
    net: &Network,
    parametrization: &Parametrization,
    theta: &[f64],
    x: &[f64],
    y: &[f64],
) -> Normal {
    let d = net.n_inputs();
    let nw = theta.len();
    let weights = parametrization.weights(theta);
    let weights = weights.as_slice();
    let chain = parametrization.derivatives(theta);
    let partial: Vec<Normal> = chunk_ranges(y.len())
        .into_par_iter()
        .map(|range| {
            let mut scratch = net.scratch();
            let mut normal = Normal::zeros(nw);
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
                    let mut column = block.column_mut(k);
                    let column = column.as_mut_slice();
                    net.backward(weights, &mut scratch, column);
                    for (g, c) in column.iter_mut().zip(&chain) {
                        *g *= c;
                    }
                }
                let used = block.columns(0, n);
                normal.jtj.gemm(1.0, &used, &used.transpose(), 1.0);
                normal.jtr.gemv(1.0, &used, &residuals.rows(0, n), 1.0);
                start += n;
            }
            normal
        })
        .collect();
    let mut total = Normal::zeros(nw);
    for part in partial {
        total.jtj += part.jtj;
        total.jtr += part.jtr;
        total.sse += part.sse;
    }
    total
}

/// Trains one network of the committee from the initial weights of `seed` on standardized rows,
/// in the parameters of `parametrization`.
#[allow(clippy::too_many_arguments)]
pub(super) fn train_member(
    net: &Network,
    parametrization: &Parametrization,
    config: &BayesNetConfig,
    seed: u64,
    x: &[f64],
    y: &[f64],
    monitor: Option<(&[f64], &[f64])>,
    on_iteration: &mut dyn FnMut(&CurvePoint),
) -> Member {
    let started = Instant::now();
    let n = y.len();
    let nw = net.n_weights();
    let mut theta = parametrization.parameters(&initial_weights(net.layer_sizes, net.linear_skip, seed));

    // Foresee and Hagan start from α = 0, β = 1, so the first step is plain least squares.
    let mut alpha = 0.0;
    let mut beta = 1.0;
    let trained = parametrization.n_trained() as f64;
    let mut gamma = trained;
    let mut mu = config.mu_initial;
    let mut normal = normal_equations(net, parametrization, &theta, x, y);
    let mut e_w = sum_of_squares(&theta);
    let mut curve = Vec::new();
    let mut stop_reason = StopReason::MaxIterations;
    let identity = DMatrix::<f64>::identity(nw, nw);

    'iterations: for iteration in 1..=config.max_iterations {
        let objective = beta * normal.sse + alpha * e_w;
        let t = DVector::from_column_slice(&theta);
        let gradient = beta * &normal.jtr + alpha * &t;
        let gauss_newton = beta * &normal.jtj;
        // Raise μ until a step lowers F (Levenberg-Marquardt); the accepted step then lowers μ.
        let (new_theta, new_sse, new_e_w) = loop {
            let system = &gauss_newton + (alpha + mu) * &identity;
            if let Some(cholesky) = system.cholesky() {
                let step = cholesky.solve(&(-&gradient));
                let candidate: Vec<f64> = (&t + step).iter().copied().collect();
                let sse = sum_squared_errors(net, &parametrization.weights(&candidate), x, y);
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
        theta = new_theta;
        e_w = new_e_w;
        normal = normal_equations(net, parametrization, &theta, x, y);
        debug_assert!((normal.sse - new_sse).abs() <= 1e-6 * new_sse.max(1.0));

        // Re-estimate the hyper-parameters from the Gauss-Newton Hessian at the new parameters,
        // with H = ∇²F / 2 = β·JᵀJ + α·I, so that 2α·tr((∇²F)⁻¹) = α·tr(H⁻¹).
        if iteration > 1 || alpha > 0.0 {
            let hessian = beta * &normal.jtj + alpha * &identity;
            if let Some(inverse) = hessian.cholesky().map(|c| c.inverse()) {
                // A weight pinned at zero adds 1 − α/α = 0 to γ: only the trained ones count.
                gamma = nw as f64 - alpha * inverse.trace();
            }
        }
        gamma = gamma.clamp(1.0, trained);
        alpha = gamma / (2.0 * e_w.max(1e-12));
        beta = ((n as f64 - gamma) / (2.0 * normal.sse.max(1e-12))).max(1e-12);

        let point = CurvePoint {
            iteration,
            train_mse: normal.sse / n as f64,
            monitor_mse: monitor.map(|(mx, my)| {
                sum_squared_errors(net, &parametrization.weights(&theta), mx, my) / my.len().max(1) as f64
            }),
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
        weights: parametrization.weights(&theta),
        training,
    }
}

fn sum_of_squares(values: &[f64]) -> f64 {
    values.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    use crate::comfort::bayes_net::testing::{small_config, toy_data, train_on};

    #[test]
    fn training_fits_a_smooth_function_and_reports_hyperparameters() {
        let (rows, targets) = toy_data(600, 1);
        let net = train_on(&small_config(), &rows, &targets);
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
}
