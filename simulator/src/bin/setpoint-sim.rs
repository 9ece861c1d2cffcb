//! `setpoint-sim`: the building simulator process.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use setpoint_sim::{simulate, BuildingConfig, Environment, SetPoint, Weather};

/// The building thermal simulator.
#[derive(Debug, Parser)]
#[command(name = "setpoint-sim", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the building in-process with a fixed set-point rule and print its totals.
    Simulate(SimulateArgs),
}

/// Where the building and the weather come from.
#[derive(Debug, clap::Args)]
struct SourceArgs {
    /// EnergyPlus weather file; the built-in synthetic Singapore year when absent.
    #[arg(long, env = "SETPOINT_WEATHER")]
    weather: Option<PathBuf>,
    /// Seed of the synthetic weather and of the occupancy.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Building description (TOML); the paper's laboratory when absent.
    #[arg(long, env = "SETPOINT_BUILDING")]
    building: Option<PathBuf>,
}

impl SourceArgs {
    fn load(&self) -> anyhow::Result<(BuildingConfig, Weather)> {
        let building = match &self.building {
            Some(path) => BuildingConfig::from_file(path)?,
            None => BuildingConfig::paper_lab(),
        };
        let weather = match &self.weather {
            Some(path) => Weather::from_epw_file(path)?,
            None => Weather::synthetic(self.seed),
        };
        Ok((building, weather))
    }
}

#[derive(Debug, clap::Args)]
struct SimulateArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// Simulated hours.
    #[arg(long, default_value_t = 8760)]
    hours: u64,
    /// First simulated hour of the year.
    #[arg(long, default_value_t = 0)]
    start_hour: u64,
    /// Temperature set-point, °C.
    #[arg(long, default_value_t = 24.0)]
    t_set: f64,
    /// Relative-humidity set-point, %.
    #[arg(long, default_value_t = 60.0)]
    rh_set: f64,
    /// Let the building float with the HVAC off.
    #[arg(long)]
    hvac_off: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(args) => {
            let (building, weather) = args.source.load()?;
            let mut env =
                Environment::new(&building, weather, args.source.seed).context("while building the zone")?;
            let setpoint = (!args.hvac_off).then_some(SetPoint {
                t_set_c: args.t_set,
                rh_set_pct: args.rh_set,
            });
            let summary = simulate::run_fixed(&mut env, args.start_hour * 2, args.hours * 2, setpoint);
            if args.json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            }
        }
    }
    Ok(())
}
