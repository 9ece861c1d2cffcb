//! The `setpoint` command line: one file per subcommand, dispatched from [`Command`].

pub mod bench;
pub mod bench_service;
pub mod bench_soak;
pub mod engine;
pub mod evaluate;
pub mod experiment;
pub mod train;

use clap::{Parser, Subcommand};

pub mod comfort;
pub mod data;
pub mod demo;
pub mod serve;

/// Energy-efficient thermal-comfort control for buildings with deep reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "setpoint", version, about)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Every subcommand of `setpoint`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the version and the build's capabilities.
    Version,
    /// Thermal comfort: PMV, and the comfort network's training, evaluation and prediction.
    Comfort(comfort::ComfortArgs),
    /// Data sets: download the public comfort database.
    Data(data::DataArgs),
    /// Benchmarks: the learners against Stable-Baselines3, the HTTP API, the bridge loop.
    Bench(bench::BenchArgs),
    /// Train an agent on the building decision problem.
    Train(train::TrainArgs),
    /// Evaluate a controller on the test days.
    Evaluate(evaluate::EvaluateArgs),
    /// Run the controller service: REST API, bridge loop and training jobs.
    Serve(serve::ServeArgs),
    /// Regenerate the paper's evaluation: CSV, figures and REPORT.md.
    Experiment(experiment::ExperimentArgs),
    /// The whole system on SQLite: train, serve, simulate a week, compare with the fixed rule.
    Demo(demo::DemoArgs),
}

/// Whether an error, anywhere in its chain of causes, is input that failed validation or an
/// EnergyPlus model that cannot run as asked (a missing control, a severe error, a failed run);
/// the binary exits with status 2 for those, as clap does for bad usage and `setpoint-sim` for
/// EnergyPlus.
pub fn is_invalid_input(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<crate::comfort::pmv::PmvError>()
            .is_some_and(crate::comfort::pmv::PmvError::is_invalid_input)
            || cause.downcast_ref::<crate::comfort::InvalidInput>().is_some()
            || cause.is::<crate::sim::energyplus::EnergyPlusError>()
    })
}

impl Cli {
    /// Runs the parsed command.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Version => {
                println!("setpoint {}", env!("CARGO_PKG_VERSION"));
                Ok(())
            }
            Command::Comfort(args) => args.run(),
            Command::Data(args) => args.run(),
            Command::Bench(args) => match args.target {
                bench::BenchTarget::Ddpg(args) => args.run(),
                bench::BenchTarget::Http(args) => args.run(),
                bench::BenchTarget::Bridge(args) => args.run(),
                bench::BenchTarget::Soak(args) => args.run(),
            },
            Command::Train(args) => args.run(),
            Command::Evaluate(args) => args.run(),
            Command::Serve(args) => args.run(),
            Command::Demo(args) => args.run(),
            Command::Experiment(args) => args.run(),
        }
    }
}
