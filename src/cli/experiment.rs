//! `setpoint experiment NAME|all --out DIR [--quick]`: regenerates the paper's evaluation (see
//! [`crate::experiment`]).

use std::path::PathBuf;

use anyhow::{bail, Context};

use crate::env::building::{PAPER_COMFORT_WEIGHT, REALISTIC_HUMIDITY_WEIGHT};
use crate::experiment::{self, report, ExperimentName, Scale, Settings};

/// What the experiments in an output directory ran with, for `setpoint experiment report`.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    scale: Scale,
    weather: Option<PathBuf>,
    seed: u64,
    comfort: String,
    #[serde(default = "paper_comfort_weight")]
    comfort_weight: f64,
    /// Absent from the records of runs before the weight was a setting, which ran at 1.
    #[serde(default = "humidity_weight_before_it_was_recorded")]
    humidity_weight: f64,
    /// Absent from the records of runs before the feature existed, which ran without it.
    #[serde(default)]
    radiant_feature: bool,
}

fn paper_comfort_weight() -> f64 {
    PAPER_COMFORT_WEIGHT
}

fn humidity_weight_before_it_was_recorded() -> f64 {
    1.0
}

impl RunRecord {
    /// The record at `path`, `None` when there is none.
    fn read(path: &std::path::Path) -> anyhow::Result<Option<Self>> {
        match std::fs::read_to_string(path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .with_context(|| format!("while reading {}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("while reading {}", path.display())),
        }
    }

    fn write(&self, path: &std::path::Path) -> anyhow::Result<()> {
        std::fs::write(path, serde_json::to_string_pretty(self)?)
            .with_context(|| format!("while writing {}", path.display()))
    }

    /// `settings` as this run had them.
    fn apply(self, settings: &mut Settings) -> anyhow::Result<()> {
        settings.scale = self.scale;
        settings.weather = self.weather.map(|w| {
            let path = crate::sim::data_path::resolve(&w);
            path.canonicalize().unwrap_or(path)
        });
        settings.seed = self.seed;
        settings.comfort = crate::comfort::by_name(&self.comfort)?;
        settings.comfort_weight = self.comfort_weight;
        settings.humidity_weight = self.humidity_weight;
        settings.radiant_feature = self.radiant_feature;
        Ok(())
    }
}

/// The run record of an output directory (the last run, which the report's header describes)
/// and of each experiment directory (the run that wrote that section).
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
    /// What the transfer experiment's fine-tuning does with the demonstrations of the learner
    /// taught from the mpc's (`ddpgfd`): `drop` them (it learns EnergyPlus's transitions alone)
    /// or `keep` them in every mini-batch, as `setpoint train --tune-demonstrations` does.
    #[arg(long, value_enum, default_value = "drop")]
    pub tune_demonstrations: crate::train::demonstrations::InTuning,
    /// Training hours of every learner on the realistic problem of the baselines and transfer
    /// experiments (default: the scale's, 30,000 at full scale; the paper's table keeps its own).
    #[arg(long, value_parser = positive_hours)]
    pub realistic_train_hours: Option<f64>,
    /// Weight λ_C of the comfort violation in the realistic problem of the baselines and transfer
    /// experiments (the paper's problem keeps the paper's 1).
    #[arg(long, default_value_t = PAPER_COMFORT_WEIGHT, value_parser = non_negative_weight)]
    pub comfort_weight: f64,
    /// Weight λ_H of the humidity-limit violation in the realistic problem of the baselines and
    /// transfer experiments (the paper's problem has no humidity term).
    #[arg(long, default_value_t = REALISTIC_HUMIDITY_WEIGHT, value_parser = non_negative_weight)]
    pub humidity_weight: f64,
    /// Let the network learners of the realistic problem observe the mean radiant temperature as
    /// well: DDPG and DQN in the baselines experiment, DDPG in the transfer experiment. The
    /// tabular learners keep the other features, as their tables cannot take another dimension.
    #[arg(long)]
    pub radiant_feature: bool,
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
                scale.tune_demonstrations = self.tune_demonstrations;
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
            humidity_weight: self.humidity_weight,
            radiant_feature: self.radiant_feature,
        })
    }

    /// Runs the experiments and prints where their results went.
    pub fn run(self) -> anyhow::Result<()> {
        let settings = self.settings()?;
        let mut sections = Vec::new();
        let mut findings = Vec::new();
        if self.name == "report" {
            // The report describes the scale, weather and seed the experiments ran with: each
            // section its own run's (`<name>/run.json`), the header the last run's.
            let mut settings = settings;
            if let Some(run) = RunRecord::read(&settings.out.join(RUN_FILE))? {
                run.apply(&mut settings)?;
            }
            for name in ExperimentName::ALL {
                if let Some((mut section, found)) = experiment::load(&settings.out, name)? {
                    let dir = settings.out.join(name.as_str());
                    let mut own = settings.clone();
                    if let Some(run) = RunRecord::read(&dir.join(RUN_FILE))? {
                        run.apply(&mut own)?;
                    }
                    section.command = experiment::command_line(&own, Some(name));
                    section.seed = own.seed;
                    section.weather = own.weather_label();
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
            humidity_weight: self.humidity_weight,
            radiant_feature: self.radiant_feature,
        };
        record.write(&settings.out.join(RUN_FILE))?;
        for name in &names {
            eprintln!(
                "experiment {}: running at the {} scale…",
                name.as_str(),
                settings.scale.name
            );
            let (section, found) = experiment::run(&settings, *name)
                .with_context(|| format!("experiment {} failed", name.as_str()))?;
            record.write(&settings.out.join(name.as_str()).join(RUN_FILE))?;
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
    fn keeping_the_demonstrations_in_fine_tuning_reaches_the_scale_and_the_transfer_command() {
        use crate::train::demonstrations::InTuning;
        let plain = Cli::try_parse_from(["x", "transfer", "--synthetic-weather"]).unwrap();
        let settings = plain.args.settings().unwrap();
        assert_eq!(settings.scale.tune_demonstrations, InTuning::Drop);
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Transfer));
        assert!(!command.contains("--tune-demonstrations"), "{command}");
        let keep = [
            "x",
            "transfer",
            "--synthetic-weather",
            "--tune-demonstrations",
            "keep",
        ];
        let settings = Cli::try_parse_from(keep).unwrap().args.settings().unwrap();
        assert_eq!(settings.scale.tune_demonstrations, InTuning::Keep);
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Transfer));
        assert!(command.ends_with(" --tune-demonstrations keep"), "{command}");
        // It is the transfer experiment's alone.
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Baselines));
        assert!(!command.contains("--tune-demonstrations"), "{command}");
        // A run recorded before the setting dropped them.
        let mut recorded = serde_json::to_value(Scale::full()).unwrap();
        recorded.as_object_mut().unwrap().remove("tune_demonstrations");
        let scale: Scale = serde_json::from_value(recorded).unwrap();
        assert_eq!(scale.tune_demonstrations, InTuning::Drop);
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

    #[test]
    fn the_humidity_weight_reaches_the_realistic_problem_the_text_and_the_command_only_when_not_the_default()
    {
        let cli =
            Cli::try_parse_from(["x", "baselines", "--synthetic-weather", "--humidity-weight", "3"]).unwrap();
        let settings = cli.args.settings().unwrap();
        assert_eq!(settings.humidity_weight, 3.0);
        let spec = crate::experiment::control::realistic_spec(&settings, 0);
        assert_eq!(spec.problem.humidity_weight, 3.0);
        assert_eq!(spec.problem.comfort_weight, PAPER_COMFORT_WEIGHT);
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Baselines));
        assert!(command.ends_with(" --humidity-weight 3"), "{command}");
        let clause = crate::experiment::weights_clause(&settings);
        assert!(clause.contains("λ_H = 3"), "{clause}");
        let plain = Cli::try_parse_from(["x", "baselines", "--synthetic-weather"]).unwrap();
        let settings = plain.args.settings().unwrap();
        assert_eq!(settings.humidity_weight, REALISTIC_HUMIDITY_WEIGHT);
        assert_eq!(
            crate::experiment::control::realistic_spec(&settings, 0)
                .problem
                .humidity_weight,
            REALISTIC_HUMIDITY_WEIGHT
        );
        let command = crate::experiment::command_line(&settings, None);
        assert!(!command.contains("--humidity-weight"), "{command}");
        assert_eq!(crate::experiment::weights_clause(&settings), "");
        assert_refused(
            "--humidity-weight",
            &["-1", "NaN", "inf", "heavy"],
            "non-negative",
        );
    }

    #[test]
    fn the_radiant_feature_reaches_the_learners_the_text_and_the_command_only_when_asked_for() {
        let cli =
            Cli::try_parse_from(["x", "baselines", "--synthetic-weather", "--radiant-feature"]).unwrap();
        let settings = cli.args.settings().unwrap();
        let spec = crate::experiment::control::realistic_spec(&settings, 0);
        assert!(spec.problem.features.radiant_temperature);
        assert!(spec.problem.features.hour_of_day && spec.problem.features.workday);
        // The networks take it; a tabular learner's table could not.
        use crate::experiment::baselines::observes_radiant;
        use crate::train::LearnerKind;
        let observing: Vec<bool> = LearnerKind::ALL
            .iter()
            .map(|&k| observes_radiant(&settings, k))
            .collect();
        assert_eq!(observing, [true, true, false, false]);
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Baselines));
        assert!(command.ends_with(" --radiant-feature"), "{command}");
        let clause = crate::experiment::weights_clause(&settings);
        assert!(clause.contains("mean radiant temperature"), "{clause}");
        // The paper's experiments do not observe it, and say nothing of it.
        let command = crate::experiment::command_line(&settings, Some(ExperimentName::Convergence));
        assert!(!command.contains("--radiant-feature"), "{command}");
        let plain = Cli::try_parse_from(["x", "baselines", "--synthetic-weather"]).unwrap();
        let settings = plain.args.settings().unwrap();
        let spec = crate::experiment::control::realistic_spec(&settings, 0);
        assert!(!spec.problem.features.radiant_temperature);
        assert!(!LearnerKind::ALL.iter().any(|&k| observes_radiant(&settings, k)));
        let command = crate::experiment::command_line(&settings, None);
        assert!(!command.contains("--radiant-feature"), "{command}");
    }

    /// Writes a section of `name` with findings `findings` (JSON) into `out`, run with `record`.
    fn fake_section(
        out: &std::path::Path,
        name: ExperimentName,
        findings: serde_json::Value,
        record: &RunRecord,
    ) {
        let dir = out.join(name.as_str());
        std::fs::create_dir_all(&dir).unwrap();
        let section = crate::experiment::Section {
            name,
            title: name.as_str().into(),
            command: "stale".into(),
            seconds: 1.0,
            seed: 99,
            weather: "stale".into(),
            markdown: "body".into(),
        };
        std::fs::write(dir.join("section.json"), serde_json::to_string(&section).unwrap()).unwrap();
        std::fs::write(dir.join("findings.json"), findings.to_string()).unwrap();
        record.write(&dir.join(RUN_FILE)).unwrap();
    }

    #[test]
    fn the_report_names_each_section_with_the_command_of_its_own_run() {
        let out = tempfile::tempdir().unwrap();
        let record = |hours: f64, humidity_weight: f64, seed: u64| RunRecord {
            scale: Scale {
                realistic_train_hours: hours,
                ..Scale::full()
            },
            weather: None,
            seed,
            comfort: "pmv".into(),
            comfort_weight: PAPER_COMFORT_WEIGHT,
            humidity_weight,
            radiant_feature: false,
        };
        let convergence = serde_json::json!({"experiment": "convergence", "episodes": 10,
            "early_return": -5.0, "final_moving_average": -4.0, "settling_episode": 5, "train_seconds": 1.0});
        let transfer = serde_json::json!({"experiment": "transfer", "skipped": "no EnergyPlus",
            "rows": [], "kept_share": null, "calibration": null});
        // The transfer ran first, at a humidity weight of 1; the convergence run after it, with
        // other settings, which the output directory's record now holds.
        fake_section(
            out.path(),
            ExperimentName::Transfer,
            transfer,
            &record(30_000.0, 1.0, 0),
        );
        fake_section(
            out.path(),
            ExperimentName::Convergence,
            convergence,
            &record(90_000.0, 10.0, 3),
        );
        record(90_000.0, 10.0, 3)
            .write(&out.path().join(RUN_FILE))
            .unwrap();
        let cli = Cli::try_parse_from(["x", "report", "--out", out.path().to_str().unwrap()]).unwrap();
        cli.args.run().unwrap();
        let section = |name: ExperimentName| -> crate::experiment::Section {
            let text = std::fs::read_to_string(out.path().join(name.as_str()).join("section.json")).unwrap();
            serde_json::from_str(&text).unwrap()
        };
        let transfer = section(ExperimentName::Transfer);
        assert!(
            transfer.command.ends_with(" --humidity-weight 1"),
            "{}",
            transfer.command
        );
        assert!(
            !transfer.command.contains("--realistic-train-hours"),
            "{}",
            transfer.command
        );
        assert!(!transfer.command.contains("--seed"), "{}", transfer.command);
        assert_eq!(transfer.seed, 0);
        // The paper's experiments do not run the realistic problem: its options stay out.
        let convergence = section(ExperimentName::Convergence);
        assert!(
            convergence.command.ends_with(" --seed 3"),
            "{}",
            convergence.command
        );
        assert_eq!(convergence.seed, 3);
        let report = std::fs::read_to_string(out.path().join("REPORT.md")).unwrap();
        assert!(report.contains(&convergence.command) && report.contains(&transfer.command));
    }

    #[test]
    fn a_run_recorded_before_the_humidity_weight_and_the_radiant_feature_ran_at_one_without_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(RUN_FILE);
        let mut record = serde_json::to_value(RunRecord {
            scale: Scale::full(),
            weather: None,
            seed: 0,
            comfort: "pmv".into(),
            comfort_weight: PAPER_COMFORT_WEIGHT,
            humidity_weight: REALISTIC_HUMIDITY_WEIGHT,
            radiant_feature: true,
        })
        .unwrap();
        record.as_object_mut().unwrap().remove("humidity_weight");
        record.as_object_mut().unwrap().remove("radiant_feature");
        std::fs::write(&path, record.to_string()).unwrap();
        let run = RunRecord::read(&path).unwrap().unwrap();
        assert_eq!(run.humidity_weight, 1.0);
        assert!(!run.radiant_feature);
        assert!(RunRecord::read(&dir.path().join("absent.json"))
            .unwrap()
            .is_none());
        std::fs::write(&path, "{").unwrap();
        let error = RunRecord::read(&path).unwrap_err();
        assert!(format!("{error:#}").contains(RUN_FILE), "{error:#}");
    }
}
