//! Experiment 1: the Bayesian-regularized comfort network against linear regression, SVR, the
//! Gaussian process, the forest and PMV, trained and scored on the random and the
//! building-grouped split of the RP-884 records.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::{Findings, Settings};
use crate::comfort::baselines::BaselineConfig;
use crate::comfort::bayes_net::BayesNetConfig;
use crate::comfort::dataset::{self, Dataset, SplitKind};
use crate::comfort::evaluate::{evaluate_split, EvaluationReport, EvaluationSetup};

/// The paper's test MSE per method (Gao, Li & Wen 2019, table 2).
pub const PAPER_MSE: [(&str, f64); 5] = [
    ("bayesian_net", 1.1583),
    ("linear", 1.3555),
    ("svr", 1.4026),
    ("gpr", 2.1486),
    ("ensemble", 1.4374),
];

/// What the comfort experiment measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ComfortFindings {
    /// Why it did not run, when it did not (no data).
    pub skipped: Option<String>,
    /// Records used.
    pub n_records: usize,
    /// One report per split.
    pub splits: Vec<EvaluationReport>,
}

impl ComfortFindings {
    /// Test MSE of `method` on `split`.
    pub fn mse(&self, split: &str, method: &str) -> Option<f64> {
        self.splits
            .iter()
            .find(|r| r.split == split)?
            .methods
            .iter()
            .find(|m| m.method == method)
            .map(|m| m.mse)
    }
}

/// Runs the experiment into `dir`.
pub fn run(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let title = "Comfort prediction: the network against the baselines and PMV".to_owned();
    let Some(path) = settings.comfort_data.clone() else {
        let reason = "the RP-884 records were not found ($SETPOINT_DATA_DIR or ./data, \
                      ashrae-db2/rp884_measurements.csv.gz); see `setpoint data fetch`"
            .to_owned();
        tracing::warn!("skipping the comfort experiment: {reason}");
        let markdown = format!("Skipped: {reason}.\n");
        return Ok((
            title,
            markdown,
            Findings::Comfort(ComfortFindings {
                skipped: Some(reason),
                n_records: 0,
                splits: Vec::new(),
            }),
        ));
    };
    let mut data = dataset::load(&path).with_context(|| format!("while loading {}", path.display()))?;
    subsample(&mut data, settings.scale.comfort_rows, settings.seed);
    let scale = &settings.scale;
    // The paper's table: its unconstrained network (`bayesian_net_paper`).
    let net_config = BayesNetConfig {
        seed: settings.seed,
        committee_size: scale.comfort_committee,
        ..BayesNetConfig::paper()
    };
    let (svr_rows, gpr_rows, trees) = scale.comfort_baseline_rows;
    let baselines = BaselineConfig {
        svr_max_train_rows: svr_rows,
        gpr_max_train_rows: gpr_rows,
        forest_n_trees: trees,
        seed: settings.seed,
        ..BaselineConfig::default()
    };
    let mut csv = String::from("split,method,mse,mae,r2,accuracy,seconds,paper_mse\n");
    let mut reports = Vec::new();
    let mut markdown = format!(
        "{} records of {} ({}), seed {}; the network is a committee of {} 6-10-10-1 networks \
         (sigmoid hidden layers), trained by Levenberg-Marquardt with Bayesian regularization.\n\n",
        data.records.len(),
        path.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        if scale.comfort_rows.is_some() {
            "a seeded random subset"
        } else {
            "every usable row"
        },
        settings.seed,
        scale.comfort_committee,
    );
    for kind in [SplitKind::Random, SplitKind::Building] {
        let split = kind.as_str();
        tracing::info!(split, "comfort: training the network and fitting the baselines");
        let setup = EvaluationSetup {
            dataset: &data,
            kind,
            seed: settings.seed,
            net_config: &net_config,
            baseline_config: &baselines,
        };
        let evaluation = evaluate_split(&setup, &mut |_| {})
            .with_context(|| format!("while evaluating the {split} split"))?;
        let plots = dir.join(split);
        crate::comfort::plots::write_plots(&evaluation, &plots)
            .with_context(|| format!("while drawing into {}", plots.display()))?;
        let report = evaluation.report;
        let _ = writeln!(
            markdown,
            "### {split} split ({} training rows, {} test rows)\n",
            report.n_train, report.n_test
        );
        markdown
            .push_str("| method | test MSE | MAE | R² | accuracy | paper MSE |\n|---|---|---|---|---|---|\n");
        for m in &report.methods {
            let paper = paper_mse(&m.method);
            let _ = writeln!(
                csv,
                "{split},{},{:.6},{:.6},{:.6},{:.6},{:.3},{}",
                m.method,
                m.mse,
                m.mae,
                m.r2,
                m.accuracy,
                m.seconds,
                paper.map_or_else(String::new, |p| p.to_string())
            );
            let _ = writeln!(
                markdown,
                "| {} | {:.4} | {:.4} | {:.3} | {:.3} | {} |",
                m.method,
                m.mse,
                m.mae,
                m.r2,
                m.accuracy,
                paper.map_or_else(|| "—".to_owned(), |p| format!("{p:.4}"))
            );
        }
        let _ = writeln!(
            markdown,
            "\nNetwork: γ = {:.1} effective parameters of {}, α = {:.3e}, β = {:.3}, {} iterations, {:.1} s.\n",
            report.network.gamma,
            report.network.n_weights,
            report.network.alpha,
            report.network.beta,
            report.network.iterations,
            report.network.train_seconds
        );
        for (file, caption) in [
            ("mse_by_method.png", "test MSE by method"),
            (
                "error_distribution.png",
                "the network's error distribution, train and test",
            ),
            ("training_curve.png", "the network's training curve"),
        ] {
            let _ = writeln!(markdown, "![{split} split: {caption}](comfort/{split}/{file})\n");
        }
        reports.push(report);
    }
    std::fs::write(dir.join("comfort_mse.csv"), csv)?;
    markdown.push_str("Data: [`comfort/comfort_mse.csv`](comfort/comfort_mse.csv).\n");
    Ok((
        title,
        markdown,
        Findings::Comfort(ComfortFindings {
            skipped: None,
            n_records: data.records.len(),
            splits: reports,
        }),
    ))
}

fn paper_mse(method: &str) -> Option<f64> {
    PAPER_MSE.iter().find(|(m, _)| *m == method).map(|(_, v)| *v)
}

/// Keeps a seeded random subset of `rows` records (in file order), or all of them.
fn subsample(data: &mut Dataset, rows: Option<usize>, seed: u64) {
    let Some(rows) = rows else { return };
    if rows >= data.records.len() {
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut keep: Vec<usize> = (0..data.records.len()).collect();
    keep.shuffle(&mut rng);
    keep.truncate(rows);
    keep.sort_unstable();
    let records = std::mem::take(&mut data.records);
    let mut keep = keep.into_iter().peekable();
    data.records = records
        .into_iter()
        .enumerate()
        .filter_map(|(i, r)| {
            (keep.peek() == Some(&i)).then(|| {
                keep.next();
                r
            })
        })
        .collect();
}
