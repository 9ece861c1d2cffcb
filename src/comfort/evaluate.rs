//! Scoring comfort models against voted thermal sensations: the comparison of the comfort network
//! with the baselines and PMV on one split, and the scoring of a saved network on other data.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::baselines::{fit_predict, Baseline, BaselineConfig, BaselineError};
use super::bayes_net::{
    feature_rows, BayesNet, BayesNetConfig, BayesNetError, CurvePoint, Provenance, TrainingData,
};
use super::dataset::{folds, n_units, split, ComfortRecord, Dataset, Split, SplitKind};
use super::monotonicity::{self, Grid, Monotonicity};
use super::pmv::{pmv_ppd, RangePolicy};

/// The four scores of one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodScore {
    /// The method's name.
    pub method: String,
    /// Mean squared error.
    pub mse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Share of predictions that, rounded to the nearest scale point, equal the vote rounded
    /// the same way (some votes were cast on continuous scales).
    pub accuracy: f64,
    /// Seconds spent fitting and predicting (informative: it depends on the machine).
    pub seconds: f64,
}

/// What the network's training found, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkSummary {
    /// Layer sizes, inputs to output.
    pub layer_sizes: Vec<usize>,
    /// Input names.
    pub input_names: Vec<String>,
    /// Effective number of parameters γ (the committee members' mean).
    pub gamma: f64,
    /// Weight-prior hyper-parameter α (members' mean).
    pub alpha: f64,
    /// Noise hyper-parameter β (members' mean).
    pub beta: f64,
    /// Number of weights of one member.
    pub n_weights: usize,
    /// Levenberg-Marquardt iterations (the most any committee member ran).
    pub iterations: usize,
    /// Networks in the committee.
    #[serde(default = "one")]
    pub committee_size: usize,
    /// Whether the network is monotone by construction (`BayesNetConfig::monotone`).
    #[serde(default)]
    pub monotone: bool,
    /// Training time, s.
    pub train_seconds: f64,
}

fn one() -> usize {
    1
}

/// The report `setpoint comfort evaluate` prints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationReport {
    /// `random`, `building`, or `model` when a saved network is scored on a whole file.
    pub split: String,
    /// Training rows.
    pub n_train: usize,
    /// Rows scored.
    pub n_test: usize,
    /// One entry per method.
    pub methods: Vec<MethodScore>,
    /// The split's seed (absent for a saved model).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub seed: Option<u64>,
    /// Rows where PMV's iteration failed and which PMV's scores leave out.
    #[serde(default)]
    pub n_pmv_failed: usize,
    /// Input values the rows lacked (a record without an outdoor temperature, for a network
    /// that takes it), filled with the training rows' mean, on the training and scored rows.
    #[serde(default)]
    pub n_filled_inputs: usize,
    /// The network's training summary.
    pub network: NetworkSummary,
    /// The network's monotonicity check on the grid of [`monotonicity`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monotonicity: Option<Monotonicity>,
}

/// The monotonicity check of a network, on the grid of its inputs.
pub fn check_monotonicity(net: &BayesNet) -> Monotonicity {
    monotonicity::check(net, &Grid::for_inputs(&net.input_names))
}

/// Everything an evaluation produced, for reports and plots.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// The printed report.
    pub report: EvaluationReport,
    /// Network residuals (prediction − vote) on the training rows, empty for a saved model.
    pub train_residuals: Vec<f64>,
    /// Network residuals on the scored rows.
    pub test_residuals: Vec<f64>,
    /// The network's training curve.
    pub curve: Vec<CurvePoint>,
    /// The trained network (for a split evaluation) or the scored one.
    pub network: BayesNet,
}

/// Why an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    /// The network failed.
    #[error(transparent)]
    Network(#[from] BayesNetError),
    /// A baseline failed.
    #[error(transparent)]
    Baseline(#[from] BaselineError),
    /// The split left one side empty.
    #[error("the {0} split leaves no training or no test rows")]
    EmptySplit(&'static str),
    /// The folds asked for cannot be made.
    #[error("cannot deal {units} {what} into {folds} folds: give between 2 and {units} folds")]
    Folds {
        /// Folds asked for.
        folds: usize,
        /// Records (random) or buildings (building) to deal out.
        units: usize,
        /// What the units are.
        what: &'static str,
    },
}

/// Mean squared error, mean absolute error, R² and rounded accuracy of predictions.
pub fn score(method: &str, predicted: &[f64], actual: &[f64], seconds: f64) -> MethodScore {
    let n = actual.len().max(1) as f64;
    let mean = actual.iter().sum::<f64>() / n;
    let sse: f64 = predicted.iter().zip(actual).map(|(p, a)| (p - a).powi(2)).sum();
    let sst: f64 = actual.iter().map(|a| (a - mean).powi(2)).sum();
    let sae: f64 = predicted.iter().zip(actual).map(|(p, a)| (p - a).abs()).sum();
    let hits = predicted
        .iter()
        .zip(actual)
        .filter(|(p, a)| p.round() == a.round())
        .count();
    MethodScore {
        method: method.to_owned(),
        mse: sse / n,
        mae: sae / n,
        r2: if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN },
        accuracy: hits as f64 / n,
        seconds,
    }
}

/// A method's predictions and the votes they are scored against.
struct Predictions {
    method: String,
    predicted: Vec<f64>,
    actual: Vec<f64>,
    seconds: f64,
}

impl Predictions {
    fn score(&self) -> MethodScore {
        score(&self.method, &self.predicted, &self.actual, self.seconds)
    }
}

/// PMV, computed outside the standard's ranges too, on the records; rows where the formula
/// fails are left out and counted.
fn pmv_predictions(records: &[&ComfortRecord]) -> (Predictions, usize) {
    let started = Instant::now();
    let mut predicted = Vec::with_capacity(records.len());
    let mut actual = Vec::with_capacity(records.len());
    for record in records {
        if let Ok(result) = pmv_ppd(&record.inputs, RangePolicy::AllowOutOfRange) {
            predicted.push(result.pmv);
            actual.push(record.sensation);
        }
    }
    let failed = records.len() - predicted.len();
    let seconds = started.elapsed().as_secs_f64();
    let method = "pmv".to_owned();
    (
        Predictions {
            method,
            predicted,
            actual,
            seconds,
        },
        failed,
    )
}

fn summary(net: &BayesNet) -> NetworkSummary {
    NetworkSummary {
        layer_sizes: net.layer_sizes.clone(),
        input_names: net.input_names.clone(),
        gamma: net.training.gamma,
        alpha: net.training.alpha,
        beta: net.training.beta,
        n_weights: net.training.n_weights,
        iterations: net.training.iterations,
        committee_size: net.members.len(),
        monotone: net.config.monotone,
        train_seconds: net.training.duration_s,
    }
}

fn residuals(net: &BayesNet, rows: &[Vec<f64>], targets: &[f64]) -> Vec<f64> {
    rows.iter()
        .zip(targets)
        .map(|(row, y)| net.predict_row(row) - y)
        .collect()
}

/// What an evaluation trains and scores on: the data, how it is split, and the settings of the
/// network and the baselines.
#[derive(Debug, Clone, Copy)]
pub struct EvaluationSetup<'a> {
    /// The records.
    pub dataset: &'a Dataset,
    /// Random rows or whole buildings.
    pub kind: SplitKind,
    /// Seed of the split (or folds) and of the baselines; the network has its own.
    pub seed: u64,
    /// The network's settings.
    pub net_config: &'a BayesNetConfig,
    /// The baselines' settings (their seed is replaced by `seed`).
    pub baseline_config: &'a BaselineConfig,
}

/// Trains the network and fits the baselines on one split, then scores all methods and PMV on
/// the split's test rows. The baselines see the same inputs as the network.
pub fn evaluate_split(
    setup: &EvaluationSetup,
    on_iteration: &mut dyn FnMut(&CurvePoint),
) -> Result<Evaluation, EvaluateError> {
    let (kind, seed) = (setup.kind, setup.seed);
    let indices = split(&setup.dataset.records, kind, seed);
    let command = format!("evaluate --split {} --seed {seed}", kind.as_str());
    evaluate_on(setup, &indices, command, on_iteration).map(|(evaluation, _)| evaluation)
}

/// Trains and scores every method on the split's rows; also returns each method's predictions.
fn evaluate_on(
    setup: &EvaluationSetup,
    indices: &Split,
    command: String,
    on_iteration: &mut dyn FnMut(&CurvePoint),
) -> Result<(Evaluation, Vec<Predictions>), EvaluateError> {
    let EvaluationSetup {
        dataset,
        kind,
        seed,
        net_config,
        baseline_config,
    } = *setup;
    if indices.train.is_empty() || indices.test.is_empty() {
        return Err(EvaluateError::EmptySplit(kind.as_str()));
    }
    let names = net_config.input_names();
    let inputs = |idx: &[usize]| {
        idx.iter()
            .map(|&i| &dataset.records[i].inputs)
            .collect::<Vec<_>>()
    };
    let targets = |idx: &[usize]| {
        idx.iter()
            .map(|&i| dataset.records[i].sensation)
            .collect::<Vec<_>>()
    };
    let train = feature_rows(inputs(&indices.train), &names, None);
    let test = feature_rows(inputs(&indices.test), &names, Some(&train.fill));
    let n_filled_inputs = train.n_filled + test.n_filled;
    let (train_rows, train_y) = (train.rows, targets(&indices.train));
    let (test_rows, test_y) = (test.rows, targets(&indices.test));

    let provenance = Provenance {
        data_file: String::new(),
        data_sha256: dataset.file_sha256.clone(),
        command,
    };
    let data = TrainingData {
        rows: &train_rows,
        targets: &train_y,
        monitor: Some((&test_rows, &test_y)),
    };
    let net = BayesNet::train(net_config, &data, provenance, on_iteration)?;
    let started = Instant::now();
    let test_residuals = residuals(&net, &test_rows, &test_y);
    let mut predictions = vec![Predictions {
        method: "bayesian_net".to_owned(),
        predicted: test_residuals.iter().zip(&test_y).map(|(r, y)| r + y).collect(),
        actual: test_y.clone(),
        seconds: net.training.duration_s + started.elapsed().as_secs_f64(),
    }];

    let baseline_config = BaselineConfig {
        seed,
        ..baseline_config.clone()
    };
    for method in Baseline::ALL {
        let started = Instant::now();
        let predicted = fit_predict(method, &baseline_config, &train_rows, &train_y, &test_rows)?;
        predictions.push(Predictions {
            method: method.name().to_owned(),
            predicted,
            actual: test_y.clone(),
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    let test_records: Vec<&ComfortRecord> = indices.test.iter().map(|&i| &dataset.records[i]).collect();
    let (pmv, n_pmv_failed) = pmv_predictions(&test_records);
    predictions.push(pmv);

    let evaluation = Evaluation {
        report: EvaluationReport {
            split: kind.as_str().to_owned(),
            n_train: train_rows.len(),
            n_test: test_rows.len(),
            methods: predictions.iter().map(Predictions::score).collect(),
            seed: Some(seed),
            n_pmv_failed,
            n_filled_inputs,
            network: summary(&net),
            monotonicity: Some(check_monotonicity(&net)),
        },
        train_residuals: residuals(&net, &train_rows, &train_y),
        test_residuals,
        curve: net.training.curve.clone(),
        network: net,
    };
    Ok((evaluation, predictions))
}

/// A method's scores over the folds of a cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoldedScore {
    /// The scores of all folds' predictions together, every record scored once (`seconds`: the
    /// folds' sum).
    #[serde(flatten)]
    pub pooled: MethodScore,
    /// The test MSE of each fold.
    pub fold_mse: Vec<f64>,
    /// Sample standard deviation of the folds' MSE.
    pub mse_std: f64,
    /// Folds on which this method's MSE was the lowest of all methods.
    pub folds_best: usize,
}

/// The report of `setpoint comfort evaluate --folds K`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossValidationReport {
    /// `random` (records dealt out) or `building` (buildings dealt out).
    pub split: String,
    /// Number of folds.
    pub folds: usize,
    /// The seed of the folds, the network and the baselines.
    pub seed: u64,
    /// Records scored, each once.
    pub n_rows: usize,
    /// One entry per method, in the order of a single split's report.
    pub methods: Vec<FoldedScore>,
    /// The folds' networks' monotonicity checks together.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monotonicity: Option<Monotonicity>,
    /// Each fold's own report, fold 1 first.
    pub fold_reports: Vec<EvaluationReport>,
}

/// K-fold cross-validation: every method is trained on K − 1 folds and scored on the last, once
/// per fold (see [`folds`]), and the scores are pooled over all records. `on_iteration` gets
/// the fold's index with each training step of its network.
pub fn evaluate_folds(
    setup: &EvaluationSetup,
    k: usize,
    on_iteration: &mut dyn FnMut(usize, &CurvePoint),
) -> Result<CrossValidationReport, EvaluateError> {
    let EvaluationSetup {
        dataset, kind, seed, ..
    } = *setup;
    let splits = folds(&dataset.records, kind, k, seed).ok_or(EvaluateError::Folds {
        folds: k,
        units: n_units(&dataset.records, kind),
        what: kind.unit_name(),
    })?;
    let mut fold_reports = Vec::with_capacity(k);
    let mut pooled: Vec<Predictions> = Vec::new();
    for (fold, indices) in splits.iter().enumerate() {
        let command = format!(
            "evaluate --split {} --folds {k} --seed {seed} (fold {})",
            kind.as_str(),
            fold + 1
        );
        let (evaluation, predictions) =
            evaluate_on(setup, indices, command, &mut |point| on_iteration(fold, point))?;
        fold_reports.push(evaluation.report);
        if pooled.is_empty() {
            pooled = predictions;
        } else {
            for (all, more) in pooled.iter_mut().zip(predictions) {
                all.predicted.extend(more.predicted);
                all.actual.extend(more.actual);
                all.seconds += more.seconds;
            }
        }
    }
    let fold_mse = |method: usize| -> Vec<f64> {
        fold_reports
            .iter()
            .map(|report| report.methods[method].mse)
            .collect()
    };
    let best = |fold: &EvaluationReport| {
        (0..fold.methods.len())
            .min_by(|&a, &b| fold.methods[a].mse.total_cmp(&fold.methods[b].mse))
            .unwrap_or(0)
    };
    let methods = pooled
        .iter()
        .enumerate()
        .map(|(method, predictions)| {
            let fold_mse = fold_mse(method);
            FoldedScore {
                pooled: predictions.score(),
                mse_std: sample_std(&fold_mse),
                folds_best: fold_reports.iter().filter(|fold| best(fold) == method).count(),
                fold_mse,
            }
        })
        .collect();
    Ok(CrossValidationReport {
        split: kind.as_str().to_owned(),
        folds: k,
        seed,
        n_rows: fold_reports.iter().map(|report| report.n_test).sum(),
        methods,
        monotonicity: Monotonicity::combine(
            fold_reports
                .iter()
                .filter_map(|report| report.monotonicity.clone()),
        ),
        fold_reports,
    })
}

/// Sample standard deviation (n − 1 in the denominator); 0 for fewer than two values.
fn sample_std(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Scores a saved network, and PMV, on every record of a data set.
pub fn evaluate_model(net: BayesNet, dataset: &Dataset) -> Evaluation {
    let started = Instant::now();
    // A value a record lacks takes the input's standardization mean: the training rows' mean.
    let filled = feature_rows(
        dataset.records.iter().map(|record| &record.inputs),
        &net.input_names,
        Some(&net.input_means),
    );
    let (rows, n_filled_inputs) = (filled.rows, filled.n_filled);
    let targets: Vec<f64> = dataset.records.iter().map(|record| record.sensation).collect();
    let test_residuals = residuals(&net, &rows, &targets);
    let predicted: Vec<f64> = test_residuals.iter().zip(&targets).map(|(r, y)| r + y).collect();
    let net_score = score(
        "bayesian_net",
        &predicted,
        &targets,
        started.elapsed().as_secs_f64(),
    );
    let records: Vec<&ComfortRecord> = dataset.records.iter().collect();
    let (pmv, n_pmv_failed) = pmv_predictions(&records);
    Evaluation {
        report: EvaluationReport {
            split: "model".to_owned(),
            n_train: net.training.n_train,
            n_test: rows.len(),
            methods: vec![net_score, pmv.score()],
            seed: None,
            n_pmv_failed,
            n_filled_inputs,
            network: summary(&net),
            monotonicity: Some(check_monotonicity(&net)),
        },
        train_residuals: Vec::new(),
        test_residuals,
        curve: net.training.curve.clone(),
        network: net,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scores_match_hand_computation() {
        let s = score("m", &[0.4, -1.2, 2.0], &[0.0, -1.0, 3.0], 0.0);
        assert!((s.mse - (0.16 + 0.04 + 1.0) / 3.0).abs() < 1e-12);
        assert!((s.mae - (0.4 + 0.2 + 1.0) / 3.0).abs() < 1e-12);
        assert!((s.accuracy - 2.0 / 3.0).abs() < 1e-12);
        let mean: f64 = 2.0 / 3.0;
        let sst = [0.0f64, -1.0, 3.0]
            .iter()
            .map(|a| (a - mean).powi(2))
            .sum::<f64>();
        assert!((s.r2 - (1.0 - 1.2 / sst)).abs() < 1e-12);
    }

    #[test]
    fn sample_std_uses_n_minus_one() {
        assert_eq!(sample_std(&[1.0]), 0.0);
        assert!((sample_std(&[1.0, 2.0, 3.0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn perfect_predictions_score_perfectly() {
        let s = score("m", &[1.0, 2.0], &[1.0, 2.0], 0.0);
        assert_eq!((s.mse, s.mae, s.r2, s.accuracy), (0.0, 0.0, 1.0, 1.0));
    }
}
