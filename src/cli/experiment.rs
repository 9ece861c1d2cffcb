//! `setpoint experiment NAME|all --out DIR [--quick]`: regenerates the paper's evaluation (see
//! [`crate::experiment`]).

use std::path::PathBuf;

use anyhow::{bail, Context};

use crate::env::building::PAPER_COMFORT_WEIGHT;
use crate::experiment::{self, report, ExperimentName, Scale, Settings};

/// What the experiments in an output directory ran with, for `setpoint experiment report`.
#[derive(serde::Serialize, serde::Deserialize)]
struct RunRecord {
    scale: Scale,
    weather: Option<PathBuf>,
    seed: u64,
    comfort: String,
    #[serde(default = "paper_comfort_weight")]
    comfort_weight: f64,
}

fn paper_comfort_weight() -> f64 {
    PAPER_COMFORT_WEIGHT
}

const RUN_FILE: &str = "run.json";

/// Options of `setpoint experiment`.
#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    /// comfort, convergence, threshold, weight, methods, baselines, transfer, all (which also writes
    /// REPORT.md), or report (REPORT.md from the experiments already in --out).
    pub name: String,
    /// Output directory (one sub-directory per experiment).
    #[arg(long, default_value = "experiments")]
    pub out: PathBuf,
    /// The quick scale CI runs: shorter training, ten test days, one seed.
    #[arg(long)]
    pub quick: bool,
    /// EnergyPlus weather file (default: the Singapore IWEC file from the data directory).
    #[arg(long, conflicts_with = "synthetic_weather")]
    pub weather: Option<PathBuf>,
    /// Use the synthetic Singapore year even when the IWEC file is present.
    #[arg(long)]
    pub synthetic_weather: bool,
    /// RP-884 records for the comfort experiment (default: from the data directory).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Comfort model Φ of the control experiments: bayesian_net, pmv, or a model file.
    #[arg(long, default_value = "bayesian_net")]
    pub comfort: String,
    /// Seed of the evaluation problem and of the first training run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fine-tuning hours of the transfer experiment in EnergyPlus (default: half its RC training
    /// hours).
    #[arg(long, value_parser = positive_hours)]
    pub tune_hours: Option<f64>,
    /// Training hours of every learner on the realistic problem of the baselines and transfer
    /// experiments (default: the scale's, 30,000 at full scale; the paper's table keeps its own).
    #[arg(long, value_parser = positive_hours)]
    pub realistic_train_hours: Option<f64>,
    /// Weight λ_C of the comfort violation in the realistic problem of the baselines and transfer
    /// experiments (the paper's problem keeps the paper's 1).
    #[arg(long, default_value_t = PAPER_COMFORT_WEIGHT, value_parser = non_negative_weight)]
    pub comfort_weight: f64,
    /// Exit with status 1 when a trend check fails.
    #[arg(long)]
    pub check: bool,
}

/// A positive, finite number of hours.
fn positive_hours(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(hours) if hours.is_finite() && hours > 0.0 => Ok(hours),
        _ => Err(format!("{text:?} is not a positive number of hours")),
    }
}

/// A non-negative, finite weight.
fn non_negative_weight(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(weight) if weight.is_finite() && weight >= 0.0 => Ok(weight),
        _ => Err(format!("{text:?} is not a non-negative number")),
    }
}

impl ExperimentArgs {
    /// The names to run, in report order.
    fn names(&self) -> anyhow::Result<Vec<ExperimentName>> {
        if self.name == "all" {
            return Ok(ExperimentName::ALL.to_vec());
        }
        match <ExperimentName as clap::ValueEnum>::from_str(&self.name, true) {
            Ok(name) => Ok(vec![name]),
            Err(_) => bail!(
                "unknown experiment {:?}: use comfort, convergence, threshold, weight, methods, baselines, transfer, all or report",
                self.name
            ),
        }
    }

    /// The settings these options describe.
    pub fn settings(&self) -> anyhow::Result<Settings> {
        let weather = if self.synthetic_weather {
            None
        } else {
            match &self.weather {
                Some(path) if !path.is_file() => bail!("--weather {}: no such file", path.display()),
                Some(path) => Some(path.clone()),
                None => crate::sim::data_path::singapore_epw(),
            }
            .map(|p| p.canonicalize().unwrap_or(p))
        };
        let comfort_data = match &self.data {
            Some(path) if !path.is_file() => bail!("--data {}: no such file", path.display()),
            Some(path) => Some(path.clone()),
            None => crate::comfort::dataset::rp884_measurements_path(),
        }
        .map(|p| p.canonicalize().unwrap_or(p));
        Ok(Settings {
            out: self.out.clone(),
            scale: {
                let mut scale = if self.quick { Scale::quick() } else { Scale::full() };
                scale.tune_hours = self.tune_hours;
                if let Some(hours) = self.realistic_train_hours {
                    scale.realistic_train_hours = hours;
                }
                scale
            },
            weather,
            comfort_data,
            comfort: crate::comfort::by_name(&self.comfort)?,
            seed: self.seed,
            comfort_weight: self.comfort_weight,
        })
    }

    /// Runs the experiments and prints where their results went.
    pub fn run(self) -> anyhow::Result<()> {
        let settings = self.settings()?;
        let mut sections = Vec::new();
        let mut findings = Vec::new();
        if self.name == "report" {
            // The report describes the scale, weather and seed the experiments ran with.
            let mut settings = settings;
            let recorded = settings.out.join(RUN_FILE);
            if let Ok(text) = std::fs::read_to_string(&recorded) {
                let run: RunRecord = serde_json::from_str(&text)
                    .with_context(|| format!("while reading {}", recorded.display()))?;
                settings.scale = run.scale;
                settings.weather = run.weather.map(|w| {
                    let path = crate::sim::data_path::resolve(&w);
                    path.canonicalize().unwrap_or(path)
                });
                settings.seed = run.seed;
                settings.comfort = crate::comfort::by_name(&run.comfort)?;
                settings.comfort_weight = run.comfort_weight;
            }
            for name in ExperimentName::ALL {
                if let Some((mut section, found)) = experiment::load(&settings.out, name)? {
                    section.command = experiment::command_line(&settings, Some(name));
                    section.seed = settings.seed;
                    section.weather = settings.weather_label();
                    let dir = settings.out.join(name.as_str());
                    std::fs::write(dir.join("section.md"), report::section_markdown(&section))?;
                    std::fs::write(dir.join("section.json"), serde_json::to_string_pretty(&section)?)?;
                    sections.push(section);
                    findings.push(found);
                }
            }
            if sections.is_empty() {
                bail!(
                    "{} holds no experiment results to report on",
                    settings.out.display()
                );
            }
            return self.finish(&settings, &sections, &findings);
        }
        let names = self.names()?;
        std::fs::create_dir_all(&settings.out)
            .with_context(|| format!("while creating {}", settings.out.display()))?;
        let record = RunRecord {
            scale: settings.scale.clone(),
            weather: settings.weather.as_deref().map(crate::sim::data_path::portable),
            seed: settings.seed,
            comfort: self.comfort.clone(),
            comfort_weight: self.comfort_weight,
        };
        std::fs::write(
            settings.out.join(RUN_FILE),
            serde_json::to_string_pretty(&record)?,
        )?;
        for name in &names {
            eprintln!(
                "experiment {}: running at the {} scale…",
                name.as_str(),
                settings.scale.name
            );
            let (section, found) = experiment::run(&settings, *name)
                .with_context(|| format!("experiment {} failed", name.as_str()))?;
            eprintln!(
                "experiment {}: done in {:.0} s → {}",
                name.as_str(),
                section.seconds,
                settings.out.join(name.as_str()).join("section.md").display()
            );
            sections.push(section);
            findings.push(found);
        }
        if self.name == "all" {
            return self.finish(&settings, &sections, &findings);
        }
        self.check_trends(&findings)
    }

    fn finish(
        &self,
        settings: &Settings,
        sections: &[experiment::Section],
        findings: &[experiment::Findings],
    ) -> anyhow::Result<()> {
        let path = settings.out.join("REPORT.md");
        std::fs::write(&path, report::report_markdown(settings, sections, findings))
            .with_context(|| format!("while writing {}", path.display()))?;
        std::fs::write(
            settings.out.join("findings.json"),
            serde_json::to_string_pretty(&findings)?,
        )?;
        println!("{}", path.display());
        self.check_trends(findings)
    }

    fn check_trends(&self, findings: &[experiment::Findings]) -> anyhow::Result<()> {
        let checks = report::trend_checks(findings);
        for c in &checks {
            eprintln!(
                "{} {}: {}",
                if c.holds { "holds " } else { "FAILS " },
                c.trend,
                c.measured
            );
        }
        if self.check && checks.iter().any(|c| !c.holds) {
            bail!("a trend check failed (see above)");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: ExperimentArgs,
    }

    #[test]
    fn the_fine_tuning_hours_reach_the_scale_and_the_command_that_reproduces_the_run() {
        let cli =
            Cli::try_parse_from(["x", "transfer", "--synthetic-weather", "--tune-hours", "30000"]).unwrap();
        let settings = cli.args.settings().unwrap();
        assert_eq!(settings.scale.tune_hours, Some(30_000.0));
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Transfer));
        assert!(command.ends_with(" --tune-hours 30000"), "{command}");
        let plain = Cli::try_parse_from(["x", "transfer", "--synthetic-weather"]).unwrap();
        assert_eq!(plain.args.settings().unwrap().scale.tune_hours, None);
    }

    #[test]
    fn the_realistic_training_hours_reach_the_scale_and_the_command_only_when_not_the_default() {
        let cli = Cli::try_parse_from([
            "x",
            "baselines",
            "--synthetic-weather",
            "--realistic-train-hours",
            "90000",
        ])
        .unwrap();
        let settings = cli.args.settings().unwrap();
        assert_eq!(settings.scale.realistic_train_hours, 90_000.0);
        assert_eq!(settings.scale.train_hours, Scale::full().train_hours);
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Baselines));
        assert!(command.ends_with(" --realistic-train-hours 90000"), "{command}");
        let default = Cli::try_parse_from([
            "x",
            "baselines",
            "--synthetic-weather",
            "--realistic-train-hours",
            "30000",
        ])
        .unwrap();
        let settings = default.args.settings().unwrap();
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Baselines));
        assert!(!command.contains("--realistic-train-hours"), "{command}");
        assert_refused("--realistic-train-hours", &["0", "-5", "many"], "hours");
    }

    /// Asserts that each bad value of `flag` is refused with a message naming the flag and `what`.
    fn assert_refused(flag: &str, bad_values: &[&str], what: &str) {
        for bad in bad_values {
            let error = Cli::try_parse_from(["x", "transfer", &format!("{flag}={bad}")])
                .err()
                .unwrap()
                .to_string();
            assert!(error.contains(flag) && error.contains(what), "{bad}: {error}");
        }
    }

    #[test]
    fn fine_tuning_hours_that_are_not_positive_are_named() {
        assert_refused("--tune-hours", &["0", "-5", "NaN", "inf", "many"], "positive");
    }

    #[test]
    fn the_comfort_weight_reaches_the_realistic_problem_and_the_command_that_reproduces_the_run() {
        let cli =
            Cli::try_parse_from(["x", "transfer", "--synthetic-weather", "--comfort-weight", "3"]).unwrap();
        let settings = cli.args.settings().unwrap();
        assert_eq!(settings.comfort_weight, 3.0);
        let spec = crate::experiment::control::realistic_spec(&settings, 0);
        assert_eq!(spec.problem.comfort_weight, 3.0);
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Transfer));
        assert!(command.ends_with(" --comfort-weight 3"), "{command}");
        let plain = Cli::try_parse_from(["x", "transfer", "--synthetic-weather"]).unwrap();
        let settings = plain.args.settings().unwrap();
        assert_eq!(settings.comfort_weight, PAPER_COMFORT_WEIGHT);
        let command = crate::experiment::command_line(&settings, None);
        assert!(!command.contains("--comfort-weight"), "{command}");
    }

    #[test]
    fn comfort_weights_that_are_negative_or_not_numbers_are_named() {
        assert_refused("--comfort-weight", &["-1", "NaN", "inf", "heavy"], "non-negative");
    }
}
