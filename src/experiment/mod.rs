//! The paper's evaluation, regenerated: each experiment trains and evaluates what it needs, and
//! writes its data (CSV), its figures (PNG) and a markdown section into its own directory;
//! [`report`] puts the sections together with the paper's claims side by side.
//!
//! 1. [`comfort`]: the comfort network against the baselines and PMV, on both splits.
//! 2. [`control::convergence`]: DDPG's episode reward over training.
//! 3. [`control::threshold`]: the comfort threshold D against comfort and cooling load.
//! 4. [`control::weight`]: the energy weight β against comfort and cooling load over time.
//! 5. [`control::methods`]: DDPG against Q-learning, SARSA, DQN, the fixed rule and the oracle.
//! 6. [`baselines`]: every controller against the rule baselines a building engineer would use and
//!    the tight oracle, on the realistic problem (comfort in occupied slots), under every judge.
//! 7. [`transfer`]: DDPG trained on the RC model (on its own and from the mpc's demonstrations),
//!    in EnergyPlus as trained and fine-tuned there, in its own climate and two others.

pub mod baselines;
pub mod comfort;
pub mod control;
pub mod report;
pub mod transfer;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::agent::selection::SelectionConfig;
use crate::comfort::ComfortModel;

/// The experiments, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ExperimentName {
    /// The comfort network against the baselines and PMV.
    Comfort,
    /// DDPG's training curve.
    Convergence,
    /// The comfort threshold D.
    Threshold,
    /// The energy weight β.
    Weight,
    /// DDPG against the other controllers.
    Methods,
    /// Every controller against the rule baselines and the tight oracle, on the realistic problem.
    Baselines,
    /// DDPG trained on the RC model, evaluated and fine-tuned in EnergyPlus.
    Transfer,
}

impl ExperimentName {
    /// Every experiment, in report order.
    pub const ALL: [ExperimentName; 7] = [
        ExperimentName::Comfort,
        ExperimentName::Convergence,
        ExperimentName::Threshold,
        ExperimentName::Weight,
        ExperimentName::Methods,
        ExperimentName::Baselines,
        ExperimentName::Transfer,
    ];

    /// Whether it runs the realistic problem (and so depends on `--realistic-train-hours`,
    /// `--comfort-weight` and `--humidity-weight`).
    pub fn runs_the_realistic_problem(self) -> bool {
        matches!(self, ExperimentName::Baselines | ExperimentName::Transfer)
    }

    /// The name on the command line and of the output directory.
    pub fn as_str(self) -> &'static str {
        match self {
            ExperimentName::Comfort => "comfort",
            ExperimentName::Convergence => "convergence",
            ExperimentName::Threshold => "threshold",
            ExperimentName::Weight => "weight",
            ExperimentName::Methods => "methods",
            ExperimentName::Baselines => "baselines",
            ExperimentName::Transfer => "transfer",
        }
    }
}

/// How large the experiments run: the paper's scale, or a quick one for CI that keeps every step
/// and checks the trends only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    /// `full` or `quick`.
    pub name: String,
    /// Simulated training hours per agent on the paper's problem.
    pub train_hours: f64,
    /// Simulated training hours per agent on the realistic problem (the baselines and transfer
    /// experiments), whose optimal start and night switch-off are learnt over more days.
    #[serde(default = "paper_train_hours")]
    pub realistic_train_hours: f64,
    /// Simulated fine-tuning hours of the transfer experiment in EnergyPlus; half the realistic
    /// training hours when `None`.
    #[serde(default)]
    pub tune_hours: Option<f64>,
    /// What that fine-tuning does with the demonstrations of the learner taught from the mpc's
    /// (`ddpgfd`); absent from the records of runs before the setting existed, which dropped
    /// them.
    #[serde(default)]
    pub tune_demonstrations: crate::train::demonstrations::InTuning,
    /// Simulated test hours per evaluation (whole test days).
    pub test_hours: f64,
    /// Training seeds of the methods comparison.
    pub seeds: Vec<u64>,
    /// Training seeds of each point of the threshold and weight sweeps.
    pub sweep_seeds: Vec<u64>,
    /// Exploration noise of DDPG falls over this many episodes (the paper: 300).
    pub noise_decay_episodes: usize,
    /// Comfort records used (a seeded random subset), all when `None`.
    pub comfort_rows: Option<usize>,
    /// Networks in the comfort committee.
    pub comfort_committee: usize,
    /// Training rows of the SVR and GP baselines, trees of the forest.
    pub comfort_baseline_rows: (usize, usize, usize),
    /// Oracle receding horizon (slots), CEM population and iterations (the mpc's too).
    pub oracle: (usize, usize, usize),
    /// Futures of drawn occupants each plan of the mpc (the planner that knows only the
    /// occupancy schedule) is scored over.
    #[serde(default = "default_mpc_futures")]
    pub mpc_futures: usize,
    /// Policy selection on validation (training) days, for every learner.
    #[serde(default)]
    pub selection: SelectionConfig,
}

/// The paper's training length, hours per agent (and of run files written before the realistic
/// problem had a length of its own).
const PAPER_TRAIN_HOURS: f64 = 10_000.0;

fn paper_train_hours() -> f64 {
    PAPER_TRAIN_HOURS
}

fn default_mpc_futures() -> usize {
    Scale::full().mpc_futures
}

impl Scale {
    /// The paper's scale: 10,000 training hours, 5,000 test hours, three seeds.
    pub fn full() -> Self {
        Self {
            name: "full".into(),
            train_hours: PAPER_TRAIN_HOURS,
            realistic_train_hours: 30_000.0,
            tune_hours: None,
            tune_demonstrations: Default::default(),
            test_hours: 5_000.0,
            seeds: vec![0, 1, 2],
            sweep_seeds: vec![0],
            noise_decay_episodes: 300,
            comfort_rows: None,
            comfort_committee: crate::comfort::bayes_net::DEFAULT_COMMITTEE_SIZE,
            comfort_baseline_rows: (3000, 600, 100),
            oracle: (6, 64, 16),
            mpc_futures: 8,
            selection: SelectionConfig::on(),
        }
    }

    /// A few minutes in all, for CI: shorter training, ten test days, one seed.
    pub fn quick() -> Self {
        Self {
            name: "quick".into(),
            train_hours: 1_500.0,
            realistic_train_hours: 1_500.0,
            tune_hours: None,
            tune_demonstrations: Default::default(),
            test_hours: 240.0,
            seeds: vec![0],
            sweep_seeds: vec![0],
            noise_decay_episodes: 40,
            comfort_rows: Some(4000),
            comfort_committee: 1,
            comfort_baseline_rows: (600, 300, 20),
            oracle: (6, 32, 6),
            mpc_futures: 2,
            selection: SelectionConfig {
                every_episodes: 5,
                from_episode: 20,
                days: 12,
            },
        }
    }
}

/// What every experiment shares.
#[derive(Clone)]
pub struct Settings {
    /// Output directory; each experiment writes into `out/<name>/`.
    pub out: PathBuf,
    /// The scale.
    pub scale: Scale,
    /// EnergyPlus weather file; the synthetic Singapore year when `None`.
    pub weather: Option<PathBuf>,
    /// The RP-884 comfort records; the comfort experiment is skipped (saying so) when `None`.
    pub comfort_data: Option<PathBuf>,
    /// The comfort model Φ of the control experiments.
    pub comfort: Arc<dyn ComfortModel>,
    /// Seed of the evaluation problem and of the first training run.
    pub seed: u64,
    /// Weight λ_C of the comfort violation in the realistic problem (the baselines and transfer
    /// experiments); the paper's problem keeps the paper's weight.
    pub comfort_weight: f64,
    /// Weight λ_H of the humidity-limit violation in the realistic problem (the baselines and
    /// transfer experiments); the paper's problem has no humidity term.
    pub humidity_weight: f64,
    /// Whether the network learners of the realistic problem (DDPG, DQN) observe the mean radiant
    /// temperature ([`Features::radiant_temperature`](crate::env::building::Features::radiant_temperature));
    /// the tabular learners' tables cannot take another dimension.
    pub radiant_feature: bool,
}

impl Settings {
    /// The directory of one experiment, created.
    pub fn dir(&self, name: ExperimentName) -> anyhow::Result<PathBuf> {
        let dir = self.out.join(name.as_str());
        std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
        Ok(dir)
    }

    /// The weather the control experiments run on, as the report names it.
    pub fn weather_label(&self) -> String {
        match &self.weather {
            Some(path) => path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
            None => format!("synthetic Singapore year (seed {})", self.seed),
        }
    }
}

/// The markdown section an experiment wrote, with what it measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Section {
    /// The experiment.
    pub name: ExperimentName,
    /// Heading.
    pub title: String,
    /// The command that regenerates it.
    pub command: String,
    /// Wall time, s.
    pub seconds: f64,
    /// Seed of the evaluation problem and of the first training run.
    #[serde(default)]
    pub seed: u64,
    /// The weather the control experiments ran on.
    #[serde(default)]
    pub weather: String,
    /// Markdown body; figure and file links are relative to the output directory.
    pub markdown: String,
}

/// What an experiment measured, for the claims table and the trend checks.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "experiment", rename_all = "snake_case")]
pub enum Findings {
    /// The comfort experiment.
    Comfort(comfort::ComfortFindings),
    /// The convergence experiment.
    Convergence(control::ConvergenceFindings),
    /// The threshold sweep.
    Threshold(control::SweepFindings),
    /// The weight sweep.
    Weight(control::SweepFindings),
    /// The methods comparison.
    Methods(control::MethodsFindings),
    /// The baselines on the realistic problem.
    Baselines(baselines::BaselinesFindings),
    /// The transfer to EnergyPlus.
    Transfer(transfer::TransferFindings),
}

/// Runs one experiment and writes `section.md` and `findings.json` beside its data.
pub fn run(settings: &Settings, name: ExperimentName) -> anyhow::Result<(Section, Findings)> {
    let started = std::time::Instant::now();
    let dir = settings.dir(name)?;
    let (title, markdown, findings) = match name {
        ExperimentName::Comfort => comfort::run(settings, &dir)?,
        ExperimentName::Convergence => control::convergence(settings, &dir)?,
        ExperimentName::Threshold => control::threshold(settings, &dir)?,
        ExperimentName::Weight => control::weight(settings, &dir)?,
        ExperimentName::Methods => control::methods(settings, &dir)?,
        ExperimentName::Baselines => baselines::baselines(settings, &dir)?,
        ExperimentName::Transfer => transfer::transfer(settings, &dir)?,
    };
    let section = Section {
        name,
        title,
        command: command_line(settings, Some(name)),
        seconds: started.elapsed().as_secs_f64(),
        seed: settings.seed,
        weather: settings.weather_label(),
        markdown,
    };
    write(&dir.join("section.md"), &report::section_markdown(&section))?;
    write(
        &dir.join("section.json"),
        &serde_json::to_string_pretty(&section)?,
    )?;
    write(
        &dir.join("findings.json"),
        &serde_json::to_string_pretty(&findings)?,
    )?;
    Ok((section, findings))
}

/// Reads back the section and findings an earlier [`run`] wrote into `out/<name>/`, if any.
pub fn load(out: &Path, name: ExperimentName) -> anyhow::Result<Option<(Section, Findings)>> {
    let dir = out.join(name.as_str());
    let (section, findings) = (dir.join("section.json"), dir.join("findings.json"));
    if !section.is_file() || !findings.is_file() {
        return Ok(None);
    }
    let read = |path: &Path| {
        std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))
    };
    let parse_error =
        |path: &Path, e: serde_json::Error| anyhow::anyhow!("{} is not valid: {e}", path.display());
    Ok(Some((
        serde_json::from_str(&read(&section)?).map_err(|e| parse_error(&section, e))?,
        serde_json::from_str(&read(&findings)?).map_err(|e| parse_error(&findings, e))?,
    )))
}

/// The `setpoint experiment` command line that reproduces a run.
pub fn command_line(settings: &Settings, name: Option<ExperimentName>) -> String {
    let mut cmd = format!(
        "setpoint experiment {} --out {}",
        name.map_or("all", ExperimentName::as_str),
        settings.out.display()
    );
    if settings.scale.name == "quick" {
        cmd.push_str(" --quick");
    }
    let default_weather = crate::sim::data_path::singapore_epw().map(|p| p.canonicalize().unwrap_or(p));
    match &settings.weather {
        // The Singapore IWEC file from the data directory is the default.
        Some(w) if Some(w) == default_weather.as_ref() => {}
        Some(w) => cmd.push_str(&format!(" --weather {}", w.display())),
        None => cmd.push_str(" --synthetic-weather"),
    }
    if settings.seed != 0 {
        cmd.push_str(&format!(" --seed {}", settings.seed));
    }
    // The options of the realistic problem, where the experiment runs it: they do not change
    // the paper's experiments, so their commands leave them out.
    if !name.is_none_or(ExperimentName::runs_the_realistic_problem) {
        return cmd;
    }
    match settings.scale.tune_hours {
        Some(hours) if name.is_none_or(|n| n == ExperimentName::Transfer) => {
            cmd.push_str(&format!(" --tune-hours {hours}"));
        }
        _ => {}
    }
    if settings.scale.tune_demonstrations != Default::default()
        && name.is_none_or(|n| n == ExperimentName::Transfer)
    {
        let value = clap::ValueEnum::to_possible_value(&settings.scale.tune_demonstrations);
        let choice = value.as_ref().map_or("", |v| v.get_name());
        cmd.push_str(&format!(" --tune-demonstrations {choice}"));
    }
    let default_scale = if settings.scale.name == "quick" {
        Scale::quick()
    } else {
        Scale::full()
    };
    if settings.scale.realistic_train_hours != default_scale.realistic_train_hours {
        cmd.push_str(&format!(
            " --realistic-train-hours {}",
            settings.scale.realistic_train_hours
        ));
    }
    if settings.comfort_weight != crate::env::building::PAPER_COMFORT_WEIGHT {
        cmd.push_str(&format!(" --comfort-weight {}", settings.comfort_weight));
    }
    if settings.humidity_weight != crate::env::building::REALISTIC_HUMIDITY_WEIGHT {
        cmd.push_str(&format!(" --humidity-weight {}", settings.humidity_weight));
    }
    if settings.radiant_feature {
        cmd.push_str(" --radiant-feature");
    }
    cmd
}

/// How a section names a comfort weight other than the paper's (nothing for the paper's).
pub(crate) fn comfort_weight_clause(settings: &Settings) -> String {
    if settings.comfort_weight == crate::env::building::PAPER_COMFORT_WEIGHT {
        String::new()
    } else {
        format!(
            ", comfort weight λ_C = {} (the paper's: {})",
            settings.comfort_weight,
            crate::env::building::PAPER_COMFORT_WEIGHT
        )
    }
}

/// How a section names realistic-problem settings other than the defaults: the comfort weight's
/// clause, then a humidity weight other than [`REALISTIC_HUMIDITY_WEIGHT`](crate::env::building::REALISTIC_HUMIDITY_WEIGHT),
/// then the radiant-temperature feature when the learners observe it.
pub(crate) fn weights_clause(settings: &Settings) -> String {
    let mut clause = comfort_weight_clause(settings);
    if settings.humidity_weight != crate::env::building::REALISTIC_HUMIDITY_WEIGHT {
        clause.push_str(&format!(
            ", humidity weight λ_H = {} (the default: {})",
            settings.humidity_weight,
            crate::env::building::REALISTIC_HUMIDITY_WEIGHT
        ));
    }
    if settings.radiant_feature {
        clause.push_str(", the mean radiant temperature observed by the network learners");
    }
    clause
}

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
}

/// Least-squares slope of `y` against `x` (0 for fewer than two distinct x).
pub fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    if points.len() < 2 {
        return 0.0;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes() {
        assert!((slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]) - 2.0).abs() < 1e-12);
        assert!(slope(&[(0.0, 5.0), (1.0, 4.0), (2.0, 1.0)]) < 0.0);
        assert_eq!(slope(&[(1.0, 2.0)]), 0.0);
        assert_eq!(slope(&[(1.0, 2.0), (1.0, 3.0)]), 0.0);
    }
}
