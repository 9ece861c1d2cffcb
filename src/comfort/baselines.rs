//! The data-driven models the comfort network is compared with: linear regression, support
//! vector regression, Gaussian process regression and a random forest, all from maintained
//! crates (smartcore for the first, second and fourth, friedrich for the Gaussian process).
//!
//! SVR and the Gaussian process scale quadratically or worse with the number of training rows,
//! so they are fitted on a seeded random subset of the training rows whose size the
//! configuration states; every method is scored on the full test set.

use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use smartcore::ensemble::random_forest_regressor::{RandomForestRegressor, RandomForestRegressorParameters};
use smartcore::linalg::basic::matrix::DenseMatrix;
use smartcore::linear::linear_regression::{LinearRegression, LinearRegressionParameters};
use smartcore::svm::svr::{SVRParameters, SVR};
use smartcore::svm::Kernels;

/// Trees per independently grown part of the random forest.
const TREES_PER_PART: usize = 25;

/// A baseline method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// Ordinary least squares.
    Linear,
    /// ε-support vector regression with a Gaussian (RBF) kernel.
    Svr,
    /// Gaussian process regression with a Gaussian kernel whose length scale and amplitude are
    /// fitted by maximum likelihood.
    Gpr,
    /// Random forest of regression trees.
    Ensemble,
}

impl Baseline {
    /// Every baseline, in report order.
    pub const ALL: [Baseline; 4] = [Baseline::Linear, Baseline::Svr, Baseline::Gpr, Baseline::Ensemble];

    /// The method name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Baseline::Linear => "linear",
            Baseline::Svr => "svr",
            Baseline::Gpr => "gpr",
            Baseline::Ensemble => "ensemble",
        }
    }
}

/// Settings of the baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaselineConfig {
    /// Training rows SVR is fitted on (a seeded random subset when there are more).
    pub svr_max_train_rows: usize,
    /// SVR's regularization constant C.
    pub svr_c: f64,
    /// SVR's insensitive-tube half width ε, in sensation units.
    pub svr_epsilon: f64,
    /// RBF kernel coefficient γ on standardized inputs; `None` uses 1 / number of inputs.
    pub svr_gamma: Option<f64>,
    /// Training rows the Gaussian process is fitted on (a seeded random subset when more).
    pub gpr_max_train_rows: usize,
    /// Trees in the random forest.
    pub forest_n_trees: usize,
    /// Minimum rows in a leaf of the forest's trees.
    pub forest_min_samples_leaf: usize,
    /// Inputs drawn as split candidates at each node; `None` uses all of them, as for
    /// regression forests usually.
    pub forest_max_features: Option<usize>,
    /// Seed of the subsets and the forest.
    pub seed: u64,
}

impl Default for BaselineConfig {
    fn default() -> Self {
        Self {
            svr_max_train_rows: 3000,
            svr_c: 1.0,
            svr_epsilon: 0.1,
            svr_gamma: None,
            gpr_max_train_rows: 600,
            forest_n_trees: 100,
            forest_min_samples_leaf: 1,
            forest_max_features: None,
            seed: 0,
        }
    }
}

/// Why a baseline could not be fitted.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// The fitting crate reported a failure.
    #[error("{method} failed: {message}")]
    Fit {
        /// The method.
        method: &'static str,
        /// The crate's message.
        message: String,
    },
    /// Fewer rows than the method needs.
    #[error("{method} needs training rows, got none")]
    NoData {
        /// The method.
        method: &'static str,
    },
}

/// Standardization learnt from training rows, because SVR's and the GP's kernels measure
/// distances and the inputs have very different scales.
struct Scaler {
    means: Vec<f64>,
    stds: Vec<f64>,
}

impl Scaler {
    fn fit(rows: &[Vec<f64>]) -> Scaler {
        let d = rows[0].len();
        let n = rows.len() as f64;
        let means: Vec<f64> = (0..d)
            .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n)
            .collect();
        let stds = (0..d)
            .map(|j| {
                let var = rows.iter().map(|r| (r[j] - means[j]).powi(2)).sum::<f64>() / n;
                if var > 1e-12 {
                    var.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        Scaler { means, stds }
    }

    fn apply(&self, rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
        rows.iter()
            .map(|row| {
                row.iter()
                    .zip(&self.means)
                    .zip(&self.stds)
                    .map(|((v, m), s)| (v - m) / s)
                    .collect()
            })
            .collect()
    }
}

fn subset(rows: &[Vec<f64>], targets: &[f64], max_rows: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    if rows.len() <= max_rows {
        return (rows.to_vec(), targets.to_vec());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut chosen = sample(&mut rng, rows.len(), max_rows).into_vec();
    chosen.sort_unstable();
    (
        chosen.iter().map(|&i| rows[i].clone()).collect(),
        chosen.iter().map(|&i| targets[i]).collect(),
    )
}

fn matrix(method: &'static str, rows: &[Vec<f64>]) -> Result<DenseMatrix<f64>, BaselineError> {
    DenseMatrix::from_2d_vec(&rows.to_vec()).map_err(|error| BaselineError::Fit {
        method,
        message: error.to_string(),
    })
}

fn failed(method: &'static str) -> impl Fn(smartcore::error::Failed) -> BaselineError {
    move |error| BaselineError::Fit {
        method,
        message: error.to_string(),
    }
}

/// Fits `method` on the training rows and predicts the test rows.
pub fn fit_predict(
    method: Baseline,
    config: &BaselineConfig,
    train_rows: &[Vec<f64>],
    train_targets: &[f64],
    test_rows: &[Vec<f64>],
) -> Result<Vec<f64>, BaselineError> {
    let name = method.name();
    if train_rows.is_empty() {
        return Err(BaselineError::NoData { method: name });
    }
    if test_rows.is_empty() {
        return Ok(Vec::new());
    }
    let scaler = Scaler::fit(train_rows);
    match method {
        Baseline::Linear => {
            let x = matrix(name, train_rows)?;
            let y = train_targets.to_vec();
            let model =
                LinearRegression::fit(&x, &y, LinearRegressionParameters::default()).map_err(failed(name))?;
            model.predict(&matrix(name, test_rows)?).map_err(failed(name))
        }
        Baseline::Svr => {
            let (rows, targets) = subset(train_rows, train_targets, config.svr_max_train_rows, config.seed);
            let x = matrix(name, &scaler.apply(&rows))?;
            let gamma = config.svr_gamma.unwrap_or(1.0 / train_rows[0].len() as f64);
            let parameters = SVRParameters::default()
                .with_c(config.svr_c)
                .with_eps(config.svr_epsilon)
                .with_kernel(Kernels::rbf().with_gamma(gamma));
            let model = SVR::fit(&x, &targets, &parameters).map_err(failed(name))?;
            let test = matrix(name, &scaler.apply(test_rows))?;
            model.predict(&test).map_err(failed(name))
        }
        Baseline::Gpr => {
            let (rows, targets) = subset(train_rows, train_targets, config.gpr_max_train_rows, config.seed);
            let rows = scaler.apply(&rows);
            // A constant prior at the training mean, a Gaussian kernel, and noise on the scale of
            // the votes' spread; the kernel's parameters are fitted to the data's likelihood.
            let mean = targets.iter().sum::<f64>() / targets.len() as f64;
            let gp = friedrich::gaussian_process::GaussianProcess::builder(rows, targets)
                .set_prior(friedrich::prior::ConstantPrior::new(mean))
                .set_kernel(friedrich::kernel::Gaussian::default())
                .set_noise(1.0)
                .set_fit_parameters(50, 1e-4)
                .fit_kernel()
                .train();
            Ok(gp.predict(&scaler.apply(test_rows)))
        }
        Baseline::Ensemble => {
            let x = matrix(name, train_rows)?;
            let test = matrix(name, test_rows)?;
            let y = train_targets.to_vec();
            let d = train_rows[0].len();
            // The forest is grown as several smaller forests with their own seeds, in parallel;
            // averaging them tree-weighted is averaging all their trees, i.e. one larger forest.
            let n_trees = config.forest_n_trees.max(1);
            let n_parts = n_trees.div_ceil(TREES_PER_PART);
            let parts: Vec<(usize, Vec<f64>)> = (0..n_parts)
                .into_par_iter()
                .map(|part| {
                    let part_trees = TREES_PER_PART.min(n_trees - part * TREES_PER_PART);
                    let parameters = RandomForestRegressorParameters::default()
                        .with_n_trees(part_trees)
                        .with_min_samples_leaf(config.forest_min_samples_leaf.max(1))
                        .with_m(config.forest_max_features.unwrap_or(d).clamp(1, d))
                        .with_seed(config.seed.wrapping_mul(1_000_003).wrapping_add(part as u64));
                    let model = RandomForestRegressor::fit(&x, &y, parameters).map_err(failed(name))?;
                    Ok((part_trees, model.predict(&test).map_err(failed(name))?))
                })
                .collect::<Result<_, BaselineError>>()?;
            let mut predicted = vec![0.0; test_rows.len()];
            for (part_trees, part_predicted) in parts {
                let weight = part_trees as f64 / n_trees as f64;
                for (p, q) in predicted.iter_mut().zip(part_predicted) {
                    *p += weight * q;
                }
            }
            Ok(predicted)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn toy(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|_| vec![rng.random_range(15.0..30.0), rng.random_range(30.0..70.0)])
            .collect();
        let targets = rows
            .iter()
            .map(|r| 0.3 * (r[0] - 23.0) + 0.01 * (r[1] - 50.0))
            .collect();
        (rows, targets)
    }

    #[test]
    fn every_baseline_learns_a_linear_trend() {
        let (train, train_y) = toy(300, 1);
        let (test, test_y) = toy(100, 2);
        let config = BaselineConfig {
            forest_n_trees: 20,
            svr_max_train_rows: 200,
            gpr_max_train_rows: 150,
            ..Default::default()
        };
        let variance = {
            let mean = test_y.iter().sum::<f64>() / test_y.len() as f64;
            test_y.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / test_y.len() as f64
        };
        for method in Baseline::ALL {
            let predicted = fit_predict(method, &config, &train, &train_y, &test).unwrap();
            assert_eq!(predicted.len(), test.len());
            let mse = predicted
                .iter()
                .zip(&test_y)
                .map(|(p, y)| (p - y).powi(2))
                .sum::<f64>()
                / test_y.len() as f64;
            assert!(
                mse < 0.2 * variance,
                "{}: mse {mse}, variance {variance}",
                method.name()
            );
        }
    }

    #[test]
    fn subset_is_seeded_and_bounded() {
        let (rows, targets) = toy(50, 3);
        let (a, _) = subset(&rows, &targets, 10, 4);
        let (b, _) = subset(&rows, &targets, 10, 4);
        assert_eq!(a.len(), 10);
        assert_eq!(a, b);
        assert_eq!(subset(&rows, &targets, 100, 4).0.len(), 50);
    }
}
