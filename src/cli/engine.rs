//! The building engine of `evaluate` and `train`: the RC model of the building TOML, or
//! EnergyPlus on an input file ([`crate::env::energyplus`]).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;

use crate::comfort::ComfortModel;
use crate::env::energyplus::EnergyPlusProblem;
use crate::sim::energyplus::{self as eplus, EnergyPlusConfig, EnergyPlusEngine, EnergyPlusError};
use crate::train::ProblemSpec;

/// Which engine simulates the building.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum EngineKind {
    /// The RC network of the building TOML.
    #[default]
    Rc,
    /// EnergyPlus, in-process through its API, on an input file (`--idf`).
    Energyplus,
}

/// Options that choose the engine.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct EngineArgs {
    /// The building engine. With `energyplus` the zone's physics comes from EnergyPlus (the
    /// weather is --weather, the Singapore IWEC year of the data directory when absent); the
    /// reward, the observation and the metrics are the RC problem's.
    #[arg(long, value_enum, default_value_t = EngineKind::Rc)]
    pub engine: EngineKind,
    /// EnergyPlus input file of `--engine energyplus`; the paper's lab when absent. It needs a
    /// ZoneControl:Thermostat with a dual set-point, a ZoneControl:Humidistat and Timestep 2.
    #[arg(long)]
    pub idf: Option<PathBuf>,
    /// The zone of the input file to control (the only one with a thermostat when absent).
    #[arg(long)]
    pub zone: Option<String>,
    /// Folder for EnergyPlus's own files (eplusout.err, ...); a temporary one when absent.
    #[arg(long)]
    pub eplus_out: Option<PathBuf>,
}

/// An EnergyPlus problem and the folder that holds its input file while it runs.
pub struct EnergyPlusSetup {
    /// The problem.
    pub problem: EnergyPlusProblem,
    /// The specification the problem was built from (its weather the file EnergyPlus runs on).
    pub spec: ProblemSpec,
    /// Holds the embedded paper lab IDF when no `--idf` was given: keep it until the problem is
    /// dropped.
    pub scratch: tempfile::TempDir,
}

impl EngineArgs {
    /// Whether EnergyPlus was asked for.
    pub fn is_energyplus(&self) -> bool {
        self.engine == EngineKind::Energyplus
    }

    /// The EnergyPlus problem of `spec`: its weather file (the Singapore IWEC year of the data
    /// directory when `spec` has none) for both EnergyPlus and the RC problem that defines the
    /// scoring, the plant of the spec's building, and the input file of `--idf`.
    pub fn energyplus_problem(
        &self,
        spec: &ProblemSpec,
        comfort: Arc<dyn ComfortModel>,
    ) -> anyhow::Result<EnergyPlusSetup> {
        let mut spec = spec.clone();
        let weather = match spec.weather.clone().or_else(crate::sim::data_path::singapore_epw) {
            Some(weather) => weather,
            None => anyhow::bail!(EnergyPlusError::Input {
                path: PathBuf::from("--weather"),
                message: "EnergyPlus needs a weather file: pass --weather FILE.epw".into(),
            }),
        };
        spec.weather = Some(weather.clone());
        let definition = spec.build(comfort)?;
        let scratch = tempfile::tempdir().context("while creating a temporary directory")?;
        let idf = match &self.idf {
            Some(idf) => idf.clone(),
            None => eplus::write_paper_lab_idf(scratch.path()).context("while writing the paper lab IDF")?,
        };
        let engine = EnergyPlusEngine::new(EnergyPlusConfig {
            idf,
            weather,
            zone: self.zone.clone(),
            plant: spec.building_config().hvac,
            out_dir: self.eplus_out.clone(),
        })?;
        Ok(EnergyPlusSetup {
            problem: EnergyPlusProblem::new(definition, engine),
            spec,
            scratch,
        })
    }
}
