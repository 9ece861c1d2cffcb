//! `setpoint-sim`: the building simulator process.
//!
//! `run` steps zones in lockstep with a controller over the SQL bridge, `simulate` runs a fixed
//! set-point rule in-process (with the RC model or EnergyPlus), `bench` measures them.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::{Parser, Subcommand};
use setpoint_sim::bridge::{self, redact};
use setpoint_sim::energyplus::{
    self as eplus, EnergyPlusBuilding, EnergyPlusConfig, EnergyPlusEngine, EnergyPlusError,
};
use setpoint_sim::engine::{self, Engine, EngineError};
use setpoint_sim::env::SLOTS_PER_YEAR;
use setpoint_sim::run::{self, LockstepGroup, RunConfig};
use setpoint_sim::{bench, data_path, lifecycle, BuildingConfig, Environment, SetPoint, Weather};

/// The building thermal simulator.
#[derive(Debug, Parser)]
#[command(name = "setpoint-sim", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Step zones in lockstep with a controller through the bridge database.
    Run(RunArgs),
    /// Run the building in-process with a fixed set-point rule and print its totals.
    Simulate(SimulateArgs),
    /// Measure simulation speed and bridge throughput; prints one JSON object.
    Bench(BenchArgs),
    /// Fit the RC building to an EnergyPlus model and write it as a building TOML; prints the
    /// ASHRAE Guideline 14 statistics as one JSON object.
    Calibrate(CalibrateArgs),
}

#[derive(Debug, clap::Args)]
struct CalibrateArgs {
    /// The EnergyPlus input file (IDF) to fit; the paper's lab when absent.
    #[arg(long)]
    idf: Option<PathBuf>,
    /// The zone to fit (the only one with a thermostat when absent).
    #[arg(long)]
    zone: Option<String>,
    /// Weather file (EPW) for both engines; the Singapore IWEC year of the data directory when
    /// absent.
    #[arg(long)]
    weather: Option<PathBuf>,
    /// The building TOML to start from (its geometry, gains and plant are kept); the paper's
    /// laboratory when absent.
    #[arg(long)]
    building: Option<PathBuf>,
    /// Where to write the calibrated building TOML.
    #[arg(long)]
    out: PathBuf,
    /// First day of the excitation (0 is 1 January).
    #[arg(long, default_value_t = 7)]
    start_day: u64,
    /// Days simulated before the fitting period and not compared.
    #[arg(long, default_value_t = 2)]
    warmup_days: u64,
    /// Days fitted.
    #[arg(long, default_value_t = 21)]
    fit_days: u64,
    /// Days validated, after the fitting days.
    #[arg(long, default_value_t = 14)]
    validation_days: u64,
    /// Seed of the set-point excitation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// RC simulations the fit may use.
    #[arg(long, default_value_t = 800)]
    max_evaluations: usize,
    /// Folder for EnergyPlus's own files; a temporary one when absent.
    #[arg(long)]
    eplus_out: Option<PathBuf>,
    /// Also write the per-slot series of both engines (commands, loads, air and mean radiant
    /// temperatures, humidity) to this CSV file.
    #[arg(long)]
    series: Option<PathBuf>,
    /// The set-points of the building's normal operation, `T/RH`: EnergyPlus also runs the
    /// calibration days held at them, and the fit matches that run's cooling energy.
    #[arg(long, default_value = "24/60", value_parser = parse_setpoint)]
    operation: SetPoint,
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
    fn building(&self) -> anyhow::Result<BuildingConfig> {
        Ok(match &self.building {
            Some(path) => BuildingConfig::from_file(path)?,
            None => BuildingConfig::paper_lab(),
        })
    }

    fn environment(&self) -> anyhow::Result<Environment> {
        let building = self.building()?;
        let weather = match &self.weather {
            Some(path) => Weather::from_epw_file(path)?,
            None => Weather::synthetic(self.seed),
        };
        Environment::new(&building, weather, self.seed).context("while building the zone model")
    }
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Bridge database: mysql://user:pass@host/db or sqlite://file.db.
    #[arg(long, env = "SETPOINT_DATABASE_URL", default_value = "sqlite://setpoint.db")]
    database_url: String,
    #[command(flatten)]
    source: SourceArgs,
    /// The building engine; `energyplus` steps every conditioned zone of `--idf` (each zone with
    /// a thermostat becomes a bridge zone; `--zone NAME` steps that one alone) in one simulation,
    /// with the building TOML's plant.
    #[arg(long, value_enum, default_value_t = EngineKind::Rc)]
    engine: EngineKind,
    #[command(flatten)]
    energyplus: EnergyPlusArgs,
    /// Zones stepped in lockstep: copies of the building TOML's zone (1 when absent), or with
    /// `--engine energyplus` the input file's conditioned zones, whose number it must then match.
    #[arg(long)]
    zones: Option<usize>,
    /// Prefix of the zone ids (ids are the prefix and a number from 001).
    #[arg(long, default_value = "zone-")]
    zone_prefix: String,
    /// Simulated hours.
    #[arg(long, default_value_t = 168)]
    hours: u64,
    /// First simulated hour of the weather year.
    #[arg(long, default_value_t = 0)]
    start_hour: u64,
    /// Pace at this many times real time (as fast as possible when absent).
    #[arg(long)]
    speed: Option<f64>,
    /// Seconds to wait for a slot's set-points before holding the previous ones.
    #[arg(long, default_value_t = 10.0)]
    setpoint_timeout_s: f64,
    /// Print the outcome as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The building engine of `run`, `simulate` and `bench`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum EngineKind {
    /// The RC network of the building TOML.
    Rc,
    /// EnergyPlus, in-process through its API, on an IDF (`--idf`).
    Energyplus,
}

/// The EnergyPlus model: the input file and what to do with it.
#[derive(Debug, clap::Args)]
struct EnergyPlusArgs {
    /// EnergyPlus input file (IDF) of `--engine energyplus`; the paper's lab when absent. Each zone
    /// to control needs a ZoneControl:Thermostat with a dual set-point and a ZoneControl:Humidistat
    /// with a dehumidifying schedule of its own; the file needs Timestep 2.
    #[arg(long)]
    idf: Option<PathBuf>,
    /// The zone to control. When absent, `run` and `bench` control every zone with a thermostat,
    /// `simulate` and `calibrate` the only one.
    #[arg(long)]
    zone: Option<String>,
    /// Folder for EnergyPlus's own files (eplusout.err, ...); a temporary one when absent.
    #[arg(long)]
    eplus_out: Option<PathBuf>,
}

impl EnergyPlusArgs {
    /// The input file: `--idf`, or the embedded paper lab IDF written into `scratch`.
    fn idf(&self, scratch: &std::path::Path) -> anyhow::Result<PathBuf> {
        match &self.idf {
            Some(idf) => Ok(idf.clone()),
            None => eplus::write_paper_lab_idf(scratch).context("while writing the paper lab IDF"),
        }
    }

    /// The model `idf` on `weather` (the Singapore IWEC year of the data directory when absent),
    /// with the plant of `building`.
    fn config(
        &self,
        idf: PathBuf,
        weather: Option<&PathBuf>,
        building: &BuildingConfig,
    ) -> anyhow::Result<EnergyPlusConfig> {
        let weather = match weather.cloned().or_else(data_path::singapore_epw) {
            Some(weather) => weather,
            None => anyhow::bail!(EnergyPlusError::Input {
                path: PathBuf::from("--weather"),
                message: "EnergyPlus needs a weather file: pass --weather FILE.epw".into(),
            }),
        };
        Ok(EnergyPlusConfig {
            idf,
            weather,
            zone: self.zone.clone(),
            plant: building.hvac.clone(),
            out_dir: self.eplus_out.clone(),
        })
    }

    /// The one-zone engine of [`Self::config`]; `scratch` holds the embedded paper lab IDF when no
    /// `--idf` is given.
    fn engine(
        &self,
        weather: Option<&PathBuf>,
        building: &BuildingConfig,
        scratch: &std::path::Path,
    ) -> anyhow::Result<EnergyPlusEngine> {
        let config = self.config(self.idf(scratch)?, weather, building)?;
        Ok(EnergyPlusEngine::new(config)?)
    }

    /// Every zone to control of [`Self::config`] in one simulation.
    fn building(
        &self,
        weather: Option<&PathBuf>,
        building: &BuildingConfig,
        scratch: &std::path::Path,
    ) -> anyhow::Result<EnergyPlusBuilding> {
        let config = self.config(self.idf(scratch)?, weather, building)?;
        Ok(EnergyPlusBuilding::new(config)?)
    }
}

#[derive(Debug, clap::Args)]
struct SimulateArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// The building engine.
    #[arg(long, value_enum, default_value_t = EngineKind::Rc)]
    engine: EngineKind,
    #[command(flatten)]
    energyplus: EnergyPlusArgs,
    /// Also write the per-slot time series to this CSV file (the bridge's zone_state columns).
    #[arg(long)]
    csv: Option<PathBuf>,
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
    /// A set-back rule: --t-set/--rh-set in the building's scheduled hours (its occupancy profile
    /// above 0), and outside them `T/RH` (e.g. `30/80`) or `off`.
    #[arg(long, value_parser = parse_setback, conflicts_with = "hvac_off")]
    setback: Option<Setback>,
    /// Print one JSON object instead of an indented one.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct BenchArgs {
    /// `energyplus`: measure EnergyPlus lockstep against the RC model on the same year instead of
    /// the database benchmarks.
    #[arg(long, value_enum, default_value_t = EngineKind::Rc)]
    engine: EngineKind,
    #[command(flatten)]
    energyplus: EnergyPlusArgs,
    /// Weather file of `--engine energyplus` (the Singapore IWEC year of the data directory when
    /// absent).
    #[arg(long)]
    weather: Option<PathBuf>,
    /// Databases to measure (repeatable); a fresh database is created on each server and dropped
    /// afterwards. Default: the local MariaDB `test` server and a temporary SQLite file.
    #[arg(long = "database-url")]
    database_urls: Vec<String>,
    /// Slots of in-process simulation.
    #[arg(long, default_value_t = 2_000_000)]
    sim_slots: u64,
    /// Lockstep slots with one zone.
    #[arg(long, default_value_t = 1000)]
    slots_1_zone: u64,
    /// Lockstep slots with 100 zones.
    #[arg(long, default_value_t = 200)]
    slots_100_zones: u64,
    /// Print one JSON object (the only output format; accepted for symmetry with other commands).
    #[arg(long)]
    json: bool,
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,sqlx=warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    match real_main() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            // A model, file or installation to fix is bad input (status 2), like a bad flag.
            let bad_input = error
                .chain()
                .any(|e| e.is::<EnergyPlusError>() || e.is::<EngineError>());
            std::process::ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}

fn real_main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(args) => {
            let setpoint = (!args.hvac_off).then_some(SetPoint {
                t_set_c: args.t_set,
                rh_set_pct: args.rh_set,
            });
            anyhow::ensure!(args.hours > 0, "--hours must be at least 1");
            let scratch = tempfile::tempdir().context("while creating a temporary directory")?;
            let mut engine: Box<dyn Engine> = match args.engine {
                EngineKind::Rc => Box::new(args.source.environment()?),
                EngineKind::Energyplus => Box::new(args.energyplus.engine(
                    args.source.weather.as_ref(),
                    &args.source.building()?,
                    scratch.path(),
                )?),
            };
            let mut csv = match &args.csv {
                Some(path) => {
                    let file = std::fs::File::create(path)
                        .with_context(|| format!("while creating {}", path.display()))?;
                    let mut out = std::io::BufWriter::new(file);
                    writeln!(out, "{}", engine::CSV_HEADER)?;
                    Some(out)
                }
                None => None,
            };
            let mut csv_error = None;
            let building = args.source.building()?;
            let setback = args.setback;
            let summary = engine::run_commands(
                engine.as_mut(),
                args.start_hour * 2,
                args.hours * 2,
                |slot| match setback {
                    Some(Setback(outside)) if !engine::scheduled(&building, slot) => outside,
                    _ => setpoint,
                },
                |start, report| {
                    if let Some(out) = csv.as_mut() {
                        if let Err(e) = engine::write_csv_row(out, start, report) {
                            csv_error.get_or_insert(e);
                        }
                    }
                },
            )
            .with_context(|| format!("while simulating with the {} engine", engine.name()))?;
            if let Some(mut out) = csv {
                if let Some(e) = csv_error {
                    return Err(e).context("while writing the CSV file");
                }
                out.flush().context("while writing the CSV file")?;
            }
            if args.json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            }
            Ok(())
        }
        Command::Run(args) => runtime()?.block_on(run_command(args)),
        Command::Bench(args) if args.engine == EngineKind::Energyplus => {
            println!("{}", serde_json::to_string(&bench_energyplus(&args)?)?);
            Ok(())
        }
        Command::Bench(args) => runtime()?.block_on(bench_command(args)),
        Command::Calibrate(args) => calibrate_command(&args),
    }
}

fn calibrate_command(args: &CalibrateArgs) -> anyhow::Result<()> {
    let base = match &args.building {
        Some(path) => BuildingConfig::from_file(path)?,
        None => BuildingConfig::paper_lab(),
    };
    let scratch = tempfile::tempdir().context("while creating a temporary directory")?;
    let energyplus = EnergyPlusArgs {
        idf: args.idf.clone(),
        zone: args.zone.clone(),
        eplus_out: args.eplus_out.clone(),
    };
    let mut eplus = energyplus.engine(args.weather.as_ref(), &base, scratch.path())?;
    let base = setpoint_sim::calibrate::with_coil_of(&base, eplus.cooling_supply_air_c());
    let weather_path = args
        .weather
        .clone()
        .or_else(data_path::singapore_epw)
        .context("while finding the weather file")?;
    let weather = Weather::from_epw_file(&weather_path)?;
    let periods = setpoint_sim::calibrate::Periods {
        start_day: args.start_day,
        warmup_days: args.warmup_days,
        fit_days: args.fit_days,
        validation_days: args.validation_days,
        operation: args.operation,
    };
    let calibration = setpoint_sim::calibrate::calibrate(
        &mut eplus,
        &base,
        &weather,
        &periods,
        args.seed,
        args.max_evaluations,
    )
    .context("while calibrating")?;
    drop(eplus);
    if let Some(path) = &args.series {
        let file =
            std::fs::File::create(path).with_context(|| format!("while creating {}", path.display()))?;
        let mut out = std::io::BufWriter::new(file);
        calibration
            .write_csv(&mut out)
            .and_then(|()| out.flush())
            .with_context(|| format!("while writing {}", path.display()))?;
    }
    let (building, report) = (&calibration.building, &calibration.report);
    let idf_name = args
        .idf
        .as_ref()
        .and_then(|p| p.file_name())
        .map_or("paper_lab.idf".to_owned(), |n| n.to_string_lossy().into_owned());
    let text = setpoint_sim::calibrate::to_toml(building, report, &idf_name)
        .context("while writing the calibrated building as TOML")?;
    std::fs::write(&args.out, text).with_context(|| format!("while writing {}", args.out.display()))?;
    tracing::info!(
        out = %args.out.display(),
        goals_met = report.goals_met,
        "wrote the calibrated building"
    );
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("while starting the async runtime")
}

async fn run_command(args: RunArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.zones != Some(0), "--zones must be at least 1");
    anyhow::ensure!(args.hours >= 1, "--hours must be at least 1");
    if let Some(speed) = args.speed {
        anyhow::ensure!(
            speed.is_finite() && speed > 0.0,
            "--speed must be a positive number, got {speed}"
        );
    }
    anyhow::ensure!(
        args.setpoint_timeout_s.is_finite() && args.setpoint_timeout_s > 0.0,
        "--setpoint-timeout-s must be a positive number of seconds"
    );
    let scratch = tempfile::tempdir().context("while creating a temporary directory")?;
    let zones = match args.engine {
        EngineKind::Rc => Zones::Rc(Box::new(args.source.environment()?)),
        EngineKind::Energyplus => {
            let idf = args.energyplus.idf(scratch.path())?;
            check_energyplus_zones(&idf, args.energyplus.zone.as_deref(), args.zones)?;
            let config =
                args.energyplus
                    .config(idf, args.source.weather.as_ref(), &args.source.building()?)?;
            Zones::EnergyPlus(Box::new(run::EnergyPlusZones::new(EnergyPlusBuilding::new(
                config,
            )?)))
        }
    };
    tracing::info!(url = %redact(&args.database_url), "connecting to the bridge database");
    let db = bridge::connect_with_retry(&args.database_url)
        .await
        .with_context(|| format!("while connecting to {}", redact(&args.database_url)))?;
    let config = RunConfig {
        zones: match &zones {
            Zones::Rc(_) => args.zones.unwrap_or(1),
            Zones::EnergyPlus(group) => group.n_zones(),
        },
        zone_prefix: args.zone_prefix,
        start_slot: args.start_hour * 2,
        slots: args.hours * 2,
        speed: args.speed,
        setpoint_timeout: Duration::from_secs_f64(args.setpoint_timeout_s),
        seed: args.source.seed,
        ..RunConfig::default()
    };
    tracing::info!(zones = config.zones, slots = config.slots, "simulating");
    let lockstep = async {
        match zones {
            Zones::Rc(template) => run::run(&db, &template, &config)
                .await
                .map_err(run::RunError::from),
            Zones::EnergyPlus(group) => run::run_group(&db, *group, &config).await,
        }
    };
    let outcome = tokio::select! {
        outcome = lockstep => outcome.context("while running the lockstep loop")?,
        _ = lifecycle::shutdown_signal() => {
            tracing::info!("stopping: every committed slot is kept and a restart resumes after it");
            db.close().await;
            return Ok(());
        }
    };
    db.close().await;
    if args.json {
        println!("{}", serde_json::to_string(&outcome)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&outcome)?);
    }
    Ok(())
}

/// The command outside the scheduled hours of `simulate --setback`: a set-point, or off.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Setback(Option<SetPoint>);

fn parse_setback(text: &str) -> Result<Setback, String> {
    if text == "off" {
        return Ok(Setback(None));
    }
    parse_setpoint(text)
        .map(|sp| Setback(Some(sp)))
        .map_err(|_| format!("expected T/RH (e.g. 30/80) or off, got {text:?}"))
}

/// A set-point pair written `T/RH` (e.g. `24/60`).
fn parse_setpoint(text: &str) -> Result<SetPoint, String> {
    let parsed = text
        .split_once('/')
        .and_then(|(t, rh)| Some((t.trim().parse::<f64>().ok()?, rh.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((t_set_c, rh_set_pct)) if t_set_c.is_finite() && rh_set_pct.is_finite() => {
            Ok(SetPoint { t_set_c, rh_set_pct })
        }
        _ => Err(format!("expected T/RH (e.g. 24/60), got {text:?}")),
    }
}

/// The zones of `run`.
enum Zones {
    /// RC zones cloned from this one.
    Rc(Box<Environment>),
    /// The zones of one EnergyPlus simulation.
    EnergyPlus(Box<run::EnergyPlusZones>),
}

/// `run --engine energyplus` steps the zones that `--zone` picks in `idf`; `--zones`, when given,
/// must be their number. Checked on the input file alone, before EnergyPlus is looked for.
fn check_energyplus_zones(
    idf: &std::path::Path,
    zone: Option<&str>,
    zones: Option<usize>,
) -> anyhow::Result<()> {
    let controls =
        eplus::idf::zones_to_control_of_file(idf, zone).map_err(|message| EnergyPlusError::Input {
            path: idf.to_path_buf(),
            message,
        })?;
    match zones {
        Some(n) if n != controls.len() => {
            let names: Vec<&str> = controls.iter().map(|c| c.zone.as_str()).collect();
            anyhow::bail!(EnergyPlusError::Input {
                path: PathBuf::from("--zones"),
                message: format!(
                    "--engine energyplus steps the conditioned zones of the input file, {} here ({}), not {n}: \
                     leave --zones out or pass --zones {}; --zone NAME steps one zone alone",
                    controls.len(),
                    names.join(", "),
                    controls.len()
                ),
            })
        }
        _ => Ok(()),
    }
}

/// `bench --engine energyplus`: every controlled zone of the model against the paper lab's RC
/// model on the same weather ([`bench::energyplus_speed`]).
fn bench_energyplus(args: &BenchArgs) -> anyhow::Result<bench::EnergyPlusBench> {
    let scratch = tempfile::tempdir().context("while creating a temporary directory")?;
    let building = BuildingConfig::paper_lab();
    let eplus = args
        .energyplus
        .building(args.weather.as_ref(), &building, scratch.path())?;
    let weather = match args.weather.clone().or_else(data_path::singapore_epw) {
        Some(path) => Weather::from_epw_file(&path)?,
        None => Weather::synthetic(0),
    };
    let rc = Environment::new(&building, weather, 0)?;
    Ok(bench::energyplus_speed(eplus, &rc)?)
}

async fn bench_command(args: BenchArgs) -> anyhow::Result<()> {
    let template = Environment::new(&BuildingConfig::paper_lab(), Weather::synthetic(0), 0)?;
    let sim_slots = args.sim_slots.max(SLOTS_PER_YEAR / 10);
    let sim_zone_slots_per_s = bench::sim_speed(&template, sim_slots);
    let tmp = tempfile::tempdir().context("while creating a temporary directory")?;
    let urls = if args.database_urls.is_empty() {
        vec![
            "mysql://root@127.0.0.1:3306/test".to_owned(),
            "sqlite://".to_owned(),
        ]
    } else {
        args.database_urls
    };
    let mut db_reports = Vec::new();
    for url in urls {
        for (zones, slots) in [(1, args.slots_1_zone), (100, args.slots_100_zones)] {
            let fresh = match bridge::Backend::from_url(&url)? {
                bridge::Backend::MySql => bridge::with_database_name(
                    &url,
                    &format!("setpoint_bench_{}_{zones}", std::process::id()),
                ),
                bridge::Backend::Sqlite => {
                    format!(
                        "sqlite://{}",
                        tmp.path().join(format!("bench-{zones}.db")).display()
                    )
                }
            };
            bridge::create_database(&fresh)
                .await
                .with_context(|| format!("while creating {}", redact(&fresh)))?;
            let db = bridge::Database::connect(&fresh)
                .await
                .with_context(|| format!("while connecting to {}", redact(&fresh)))?;
            let report = bench::db_throughput(&db, &template, zones, slots).await;
            db.close().await;
            bridge::drop_database(&fresh).await?;
            let report = report.with_context(|| format!("while measuring {}", redact(&fresh)))?;
            tracing::info!(backend = %report.backend, zones, slots_per_s = report.slots_per_s, "measured");
            db_reports.push(report);
        }
    }
    let report = bench::BenchReport {
        sim_zone_slots_per_s,
        sim_ns_per_zone_slot: 1e9 / sim_zone_slots_per_s,
        db: db_reports,
    };
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
