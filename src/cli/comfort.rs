//! `setpoint comfort`: PMV, and the comfort network's training, evaluation and prediction.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use crate::comfort::baselines::BaselineConfig;
use crate::comfort::bayes_net::{
    feature, feature_rows, Activation, BayesNetConfig, CurvePoint, ExtraInput, Provenance, TrainingData,
    KNOWN_EXTRA_INPUTS, RH_OUT_INPUT_NAME, T_OUT_INPUT_NAME,
};
use crate::comfort::dataset::{self, Dataset, SplitKind};
use crate::comfort::evaluate::{
    check_monotonicity, evaluate_folds, evaluate_model, evaluate_split, EvaluateError, Evaluation,
    EvaluationSetup,
};
use crate::comfort::monotonicity::Monotonicity;
use crate::comfort::pmv::{pmv_ppd, RangePolicy};
use crate::comfort::{BayesNet, ComfortInputs, ComfortModel, ControlComfortConfig, InvalidInput};

/// Arguments of `setpoint comfort`.
#[derive(Debug, Args)]
pub struct ComfortArgs {
    /// What to compute.
    #[command(subcommand)]
    pub command: ComfortCommand,
}

/// Subcommands of `setpoint comfort`.
#[derive(Debug, Subcommand)]
pub enum ComfortCommand {
    /// Compute ISO 7730:2005 PMV and PPD.
    Pmv(PmvArgs),
    /// Train the comfort network on every row of a data file and save it.
    Train(TrainArgs),
    /// Compare the network with the baselines and PMV on a split, or score a saved network.
    Evaluate(EvaluateArgs),
    /// Predict the thermal sensation with a saved network.
    Predict(PredictArgs),
}

/// The network's settings on the command line.
#[derive(Debug, Args)]
pub struct NetworkArgs {
    /// Hidden layer sizes, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "10,10")]
    pub hidden: Vec<usize>,
    /// Transfer function of the hidden layers.
    #[arg(long, value_enum, default_value_t = ActivationArg::Tansig)]
    pub activation: ActivationArg,
    /// Add ISO 7730 PMV, computed from the six inputs, as a seventh input.
    #[arg(long)]
    pub pmv_input: bool,
    /// Train the paper's unconstrained network instead of the monotone one (non-decreasing in
    /// ta, tr, rh, met, clo and PMV, non-increasing in vel, by sign-constrained weights).
    #[arg(long)]
    pub unconstrained: bool,
    /// Add a linear term from the inputs to the output beside the hidden layers (in the
    /// monotone network each of its weights signed as its input's direction).
    #[arg(long)]
    pub linear_skip: bool,
    /// Inputs that get hidden units of their own (comma-separated names, e.g. `vel,met`): with
    /// one hidden layer, unit j sees the j-th of them (cyclically) alone, so that with
    /// `--linear-skip` the prediction is a plane plus one function of each.
    #[arg(long, value_delimiter = ',')]
    pub additive_inputs: Vec<String>,
    /// Add the outdoor air temperature (the data's `t_out` column) as an input; the network
    /// then needs it for every prediction.
    #[arg(long)]
    pub t_out_input: bool,
    /// Add the outdoor relative humidity (the data's `rh_out` column) as an input, after the
    /// outdoor temperature when both are given; the network then needs it for every prediction.
    #[arg(long)]
    pub rh_out_input: bool,
    /// Upper bound on Levenberg-Marquardt iterations.
    #[arg(long, default_value_t = BayesNetConfig::default().max_iterations)]
    pub max_iterations: usize,
    /// Networks in the committee, each from its own initial weights (seeds SEED, SEED+1, …);
    /// the prediction is their mean.
    #[arg(long, default_value_t = BayesNetConfig::default().committee_size)]
    pub committee: usize,
}

/// The hidden layers' transfer function.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ActivationArg {
    /// Hyperbolic tangent.
    Tansig,
    /// Logistic function.
    Logistic,
}

impl NetworkArgs {
    fn config(&self, seed: u64) -> BayesNetConfig {
        BayesNetConfig {
            hidden_sizes: self.hidden.clone(),
            activation: match self.activation {
                ActivationArg::Tansig => Activation::Tansig,
                ActivationArg::Logistic => Activation::Logistic,
            },
            pmv_input: self.pmv_input,
            monotone: !self.unconstrained,
            linear_skip: self.linear_skip,
            additive_inputs: self.additive_inputs.clone(),
            max_iterations: self.max_iterations,
            seed,
            committee_size: self.committee,
            extra_inputs: [
                (self.t_out_input, T_OUT_INPUT_NAME),
                (self.rh_out_input, RH_OUT_INPUT_NAME),
            ]
            .into_iter()
            .filter(|(wanted, _)| *wanted)
            .map(|(_, name)| name.to_owned())
            .collect(),
            ..BayesNetConfig::default()
        }
    }
}

/// Arguments of `setpoint comfort train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Measurement table (CSV, plain or gzipped).
    #[arg(long)]
    pub data: PathBuf,
    /// Seed of the weight initialisation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the model file.
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary (the file, the training figures, the monotonicity check) instead of
    /// the file's path.
    #[arg(long)]
    pub json: bool,
    /// Network settings.
    #[command(flatten)]
    pub network: NetworkArgs,
}

/// How `evaluate` splits the rows.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SplitArg {
    /// 80/20 random split of the rows.
    Random,
    /// 20 % of the buildings held out.
    Building,
}

/// Arguments of `setpoint comfort evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Measurement table (CSV, plain or gzipped).
    #[arg(long)]
    pub data: PathBuf,
    /// Score this network (and PMV) on every row instead of training on a split:
    /// bayesian_net, bayesian_net_paper or a model file (.json).
    #[arg(long, conflicts_with = "split")]
    pub model: Option<String>,
    /// How to split the rows into training and test sets.
    #[arg(long, value_enum)]
    pub split: Option<SplitArg>,
    /// Seed of the split, the network and the baselines.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Cross-validate instead: deal the records (random) or buildings (building) into this many
    /// folds, train every method once per fold on the others, and pool the folds' scores.
    #[arg(long, conflicts_with = "model")]
    pub folds: Option<usize>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the figures (PNG) into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Training rows SVR is fitted on (a seeded subset).
    #[arg(long, default_value_t = BaselineConfig::default().svr_max_train_rows)]
    pub svr_rows: usize,
    /// Training rows the Gaussian process is fitted on (a seeded subset).
    #[arg(long, default_value_t = BaselineConfig::default().gpr_max_train_rows)]
    pub gpr_rows: usize,
    /// Trees in the random forest.
    #[arg(long, default_value_t = BaselineConfig::default().forest_n_trees)]
    pub forest_trees: usize,
    /// Network settings.
    #[command(flatten)]
    pub network: NetworkArgs,
}

/// Arguments of `setpoint comfort predict`. Inputs left out take the controller's defaults.
#[derive(Debug, Args)]
pub struct PredictArgs {
    /// The network: bayesian_net, bayesian_net_paper or a model file (.json).
    #[arg(long)]
    pub model: String,
    /// Air temperature, °C.
    #[arg(long, allow_negative_numbers = true)]
    pub ta: f64,
    /// Relative humidity, %.
    #[arg(long)]
    pub rh: f64,
    /// Mean radiant temperature, °C; the air temperature when left out.
    #[arg(long, allow_negative_numbers = true)]
    pub tr: Option<f64>,
    /// Relative air speed, m/s.
    #[arg(long, default_value_t = ControlComfortConfig::default().vel_m_s)]
    pub vel: f64,
    /// Metabolic rate, met.
    #[arg(long, default_value_t = ControlComfortConfig::default().met)]
    pub met: f64,
    /// Clothing insulation, clo.
    #[arg(long, default_value_t = ControlComfortConfig::default().clo)]
    pub clo: f64,
    /// Outdoor air temperature, °C; required by a network that takes it.
    #[arg(long, allow_negative_numbers = true)]
    pub t_out: Option<f64>,
    /// Outdoor relative humidity, %; required by a network that takes it.
    #[arg(long)]
    pub rh_out: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `setpoint comfort pmv`.
#[derive(Debug, Args)]
pub struct PmvArgs {
    /// Air temperature, °C.
    #[arg(long, allow_negative_numbers = true)]
    pub ta: f64,
    /// Mean radiant temperature, °C.
    #[arg(long, allow_negative_numbers = true)]
    pub tr: f64,
    /// Relative humidity, %.
    #[arg(long)]
    pub rh: f64,
    /// Relative air speed, m/s.
    #[arg(long)]
    pub vel: f64,
    /// Metabolic rate, met.
    #[arg(long)]
    pub met: f64,
    /// Clothing insulation, clo.
    #[arg(long)]
    pub clo: f64,
    /// Compute even when an input lies outside the ISO 7730:2005 ranges.
    #[arg(long)]
    pub allow_out_of_range: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

impl ComfortArgs {
    /// Runs the subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            ComfortCommand::Pmv(args) => run_pmv(&args),
            ComfortCommand::Train(args) => run_train(&args),
            ComfortCommand::Evaluate(args) => run_evaluate(&args),
            ComfortCommand::Predict(args) => run_predict(&args),
        }
    }
}

fn run_pmv(args: &PmvArgs) -> anyhow::Result<()> {
    let inputs = ComfortInputs::indoors(args.ta, args.tr, args.rh, args.vel, args.met, args.clo);
    let policy = if args.allow_out_of_range {
        RangePolicy::AllowOutOfRange
    } else {
        RangePolicy::Enforce
    };
    let result = pmv_ppd(&inputs, policy).context("while computing PMV")?;
    if args.json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        println!("PMV {:.2}  PPD {:.1} %", result.pmv, result.ppd);
    }
    Ok(())
}

/// The `predict` option that gives an extra input: its name with dashes.
fn flag(input: &ExtraInput) -> String {
    input.name.replace('_', "-")
}

/// Loads a data file for a network with these inputs: one that takes the outdoor temperature
/// or humidity needs a file with values of them.
fn load_data(path: &std::path::Path, input_names: &[String]) -> anyhow::Result<Dataset> {
    let data = dataset::load(path).with_context(|| format!("while loading {}", path.display()))?;
    eprintln!(
        "{}: {} rows kept of {} ({} skipped for a missing value)",
        path.display(),
        data.records.len(),
        data.n_rows_read,
        data.n_rows_skipped_missing
    );
    for input in KNOWN_EXTRA_INPUTS
        .iter()
        .filter(|input| input_names.iter().any(|name| name == input.name))
    {
        let known = data
            .records
            .iter()
            .filter(|r| !feature(&r.inputs, input.name).is_nan())
            .count();
        if known == 0 {
            return Err(InvalidInput {
                input: "data".to_owned(),
                reason: format!(
                    "{}: the network takes the {}, but no kept row has a value in a `{}` column",
                    path.display(),
                    input.what,
                    input.name
                ),
            }
            .into());
        }
        eprintln!(
            "{}: {known} of the kept rows have an {}; the others take the training mean",
            path.display(),
            input.what
        );
    }
    Ok(data)
}

/// A progress bar over the Levenberg-Marquardt iterations; hidden when stderr is not a terminal.
fn progress(max_iterations: usize) -> ProgressBar {
    let bar = ProgressBar::new(max_iterations as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix}{elapsed_precise} [{bar:30}] {pos}/{len} LM iterations {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

fn update(bar: &ProgressBar, point: &CurvePoint) {
    bar.set_position(point.iteration as u64);
    bar.set_message(format!("mse {:.4} γ {:.1}", point.train_mse, point.gamma));
}

fn run_train(args: &TrainArgs) -> anyhow::Result<()> {
    let config = args.network.config(args.seed);
    let data = load_data(&args.data, &config.input_names())?;
    let rows = feature_rows(
        data.records.iter().map(|r| &r.inputs),
        &config.input_names(),
        None,
    )
    .rows;
    let targets: Vec<f64> = data.records.iter().map(|record| record.sensation).collect();
    let provenance = Provenance {
        data_file: args
            .data
            .file_name()
            .map(|name| name.to_string_lossy().into_owned())
            .unwrap_or_default(),
        data_sha256: data.file_sha256.clone(),
        command: std::env::args().skip(1).collect::<Vec<_>>().join(" "),
    };
    let bar = progress(config.max_iterations);
    let mut net = BayesNet::train(
        &config,
        &TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: None,
        },
        provenance,
        &mut |point| update(&bar, point),
    )
    .context("while training the comfort network")?;
    bar.finish_and_clear();
    let monotonicity = check_monotonicity(&net);
    net.metrics
        .insert("monotonicity_checked".to_owned(), monotonicity.checked as f64);
    net.metrics.insert(
        "monotonicity_violations".to_owned(),
        monotonicity.violations as f64,
    );
    net.save(&args.out)
        .with_context(|| format!("while saving {}", args.out.display()))?;
    let t = &net.training;
    eprintln!(
        "trained on {} rows in {:.1} s ({} iterations, stopped: {:?}): train MSE {:.4}, γ {:.2} of {} weights, α {:.4e}, β {:.4}",
        t.n_train, t.duration_s, t.iterations, t.stop_reason, t.train_mse, t.gamma, t.n_weights, t.alpha, t.beta
    );
    eprintln!("{}", monotonicity_line(&monotonicity));
    if args.json {
        let summary = serde_json::json!({
            "out": args.out,
            "monotone": net.config.monotone,
            "n_train": t.n_train,
            "train_mse": t.train_mse,
            "iterations": t.iterations,
            "gamma": t.gamma,
            "train_seconds": t.duration_s,
            "monotonicity": monotonicity,
        });
        println!("{summary}");
    } else {
        println!("{}", args.out.display());
    }
    Ok(())
}

/// One line on the monotonicity check, for the text output.
fn monotonicity_line(m: &Monotonicity) -> String {
    let worst = m.worst.as_ref().map_or_else(String::new, |w| {
        format!(
            "; worst: raising {} from {} to {} moves the sensation by {:+.3}",
            w.input,
            w.at.named()
                .iter()
                .find(|(name, _)| *name == w.input)
                .map_or(f64::NAN, |(_, v)| *v),
            w.to,
            w.change
        )
    });
    format!(
        "monotonicity: {} violations in {} neighbouring grid pairs{worst}",
        m.violations, m.checked
    )
}

fn run_evaluate(args: &EvaluateArgs) -> anyhow::Result<()> {
    let evaluation: Evaluation = match &args.model {
        Some(name) => {
            let (_, net) = crate::comfort::network_by_name(name)?;
            let data = load_data(&args.data, &net.input_names)?;
            evaluate_model(net, &data)
        }
        None => {
            let (kind, config, baselines) = split_settings(args);
            let data = load_data(&args.data, &config.input_names())?;
            let setup = EvaluationSetup {
                dataset: &data,
                kind,
                seed: args.seed,
                net_config: &config,
                baseline_config: &baselines,
            };
            if let Some(k) = args.folds {
                return run_cross_validation(args, &setup, k);
            }
            let bar = progress(config.max_iterations);
            let evaluation =
                evaluate_split(&setup, &mut |point| update(&bar, point)).context("while evaluating")?;
            bar.finish_and_clear();
            evaluation
        }
    };
    if let Some(dir) = &args.plots {
        let written = crate::comfort::plots::write_plots(&evaluation, dir)
            .with_context(|| format!("while drawing the figures into {}", dir.display()))?;
        for path in written {
            eprintln!("wrote {}", path.display());
        }
    }
    let report = &evaluation.report;
    if args.json {
        println!("{}", serde_json::to_string(report)?);
    } else {
        println!(
            "split {}: {} training rows, {} test rows",
            report.split, report.n_train, report.n_test
        );
        println!(
            "{:<14}{:>8}{:>8}{:>8}{:>10}{:>10}",
            "method", "mse", "mae", "r2", "accuracy", "seconds"
        );
        for m in &report.methods {
            println!(
                "{:<14}{:>8.4}{:>8.4}{:>8.4}{:>10.4}{:>10.1}",
                m.method, m.mse, m.mae, m.r2, m.accuracy, m.seconds
            );
        }
        let n = &report.network;
        println!(
            "network {:?}, committee of {}{}: mean γ {:.2} of {} weights, α {:.4e}, β {:.4}, {} iterations, {:.1} s",
            n.layer_sizes,
            n.committee_size,
            if n.monotone { ", monotone" } else { ", unconstrained" },
            n.gamma,
            n.n_weights,
            n.alpha,
            n.beta,
            n.iterations,
            n.train_seconds
        );
        if let Some(m) = &report.monotonicity {
            println!("{}", monotonicity_line(m));
        }
    }
    Ok(())
}

/// The split, network and baseline settings of an evaluation that trains.
fn split_settings(args: &EvaluateArgs) -> (SplitKind, BayesNetConfig, BaselineConfig) {
    let kind = match args.split.unwrap_or(SplitArg::Random) {
        SplitArg::Random => SplitKind::Random,
        SplitArg::Building => SplitKind::Building,
    };
    let baselines = BaselineConfig {
        svr_max_train_rows: args.svr_rows,
        gpr_max_train_rows: args.gpr_rows,
        forest_n_trees: args.forest_trees,
        seed: args.seed,
        ..BaselineConfig::default()
    };
    (kind, args.network.config(args.seed), baselines)
}

/// `setpoint comfort evaluate --folds K`.
fn run_cross_validation(args: &EvaluateArgs, setup: &EvaluationSetup, k: usize) -> anyhow::Result<()> {
    let bar = progress(setup.net_config.max_iterations);
    let mut current = usize::MAX;
    let report = evaluate_folds(setup, k, &mut |fold, point| {
        if fold != current {
            current = fold;
            bar.reset();
            bar.set_prefix(format!("fold {}/{k} ", fold + 1));
        }
        update(&bar, point)
    })
    .map_err(|error| match error {
        // A fold count that cannot be dealt is the caller's input (exit status 2).
        EvaluateError::Folds { .. } => anyhow::Error::new(InvalidInput {
            input: "folds".to_owned(),
            reason: error.to_string(),
        }),
        other => anyhow::Error::new(other).context("while cross-validating"),
    })?;
    bar.finish_and_clear();
    if let Some(dir) = &args.plots {
        let path = crate::comfort::plots::write_fold_plot(&report, dir)
            .with_context(|| format!("while drawing the figure into {}", dir.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    println!(
        "{} split, {k} folds: {} rows, each scored once",
        report.split, report.n_rows
    );
    let fold_headers: String = (1..=k)
        .map(|fold| format!("{:>8}", format!("fold {fold}")))
        .collect();
    println!(
        "{:<14}{:>8}{:>8}{:>8}{:>10}{:>9}{fold_headers}{:>6}",
        "method", "mse", "mae", "r2", "accuracy", "mse sd", "best"
    );
    for m in &report.methods {
        let folds: String = m.fold_mse.iter().map(|mse| format!("{mse:>8.4}")).collect();
        println!(
            "{:<14}{:>8.4}{:>8.4}{:>8.4}{:>10.4}{:>9.4}{folds}{:>6}",
            m.pooled.method,
            m.pooled.mse,
            m.pooled.mae,
            m.pooled.r2,
            m.pooled.accuracy,
            m.mse_std,
            m.folds_best
        );
    }
    if let Some(m) = &report.monotonicity {
        println!("{} (the folds' networks together)", monotonicity_line(m));
    }
    Ok(())
}

fn run_predict(args: &PredictArgs) -> anyhow::Result<()> {
    let inputs = ComfortInputs {
        ta_c: args.ta,
        tr_c: args.tr.unwrap_or(args.ta),
        rh_pct: args.rh,
        vel_m_s: args.vel,
        met: args.met,
        clo: args.clo,
        t_out_c: args.t_out,
        rh_out_pct: args.rh_out,
    };
    let outdoor = [
        ("t-out", args.t_out.unwrap_or(0.0)),
        ("rh-out", args.rh_out.unwrap_or(0.0)),
    ];
    for (input, value) in inputs.named().into_iter().chain(outdoor) {
        if !value.is_finite() {
            return Err(InvalidInput {
                input: input.to_owned(),
                reason: format!("{value} is not a finite number"),
            }
            .into());
        }
    }
    let (name, net) = crate::comfort::network_by_name(&args.model)?;
    if let Some(input) = net.missing_input(&inputs) {
        return Err(InvalidInput {
            input: flag(input),
            reason: format!(
                "{} takes the {} as an input; give it with --{}",
                args.model,
                input.what,
                flag(input)
            ),
        }
        .into());
    }
    let sensation = net.sensation(&inputs);
    let support = net.support_check(&inputs);
    let in_support = support.as_ref().map(|s| s.in_support);
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "model": name,
                "sensation": sensation,
                "in_support": in_support,
                "support": support,
                "inputs": inputs,
            })
        );
    } else {
        let note = match &support {
            Some(s) if !s.in_support => " (outside the training support: an extrapolation)",
            Some(_) => "",
            None => " (the model file records no training support)",
        };
        println!("predicted thermal sensation {sensation:.2}{note}");
    }
    Ok(())
}
