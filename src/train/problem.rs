//! The building problem a policy is trained on, as it is saved beside the policy: the problem
//! definition, the weather, the seed and the comfort model's name. [`ProblemSpec::build`] turns
//! it into the environment the agents step.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;

use crate::comfort::ComfortModel;
use crate::env::building::{BuildingProblem, BuildingProblemConfig};
use crate::sim::{BuildingConfig, Weather};

/// What defines a training or evaluation problem; `problem.json` of every policy directory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ProblemSpec {
    /// The problem definition.
    pub problem: BuildingProblemConfig,
    /// Weather file, or `None` for the synthetic year of `seed`.
    pub weather: Option<PathBuf>,
    /// Seed of the weather (synthetic), occupancy, agent and episode draws.
    pub seed: u64,
    /// Comfort model name ([`crate::comfort::by_name`]).
    pub comfort: String,
}

impl ProblemSpec {
    /// The paper's problem (four state features, default bounds and comfort slots) with the
    /// synthetic year of `seed`.
    pub fn paper(seed: u64, comfort: &str) -> Self {
        Self {
            problem: BuildingProblemConfig::default(),
            weather: None,
            seed,
            comfort: comfort.to_owned(),
        }
    }

    /// Builds the problem with the comfort model named in the spec.
    pub fn build_named(&self) -> anyhow::Result<BuildingProblem> {
        self.build(crate::comfort::by_name(&self.comfort)?)
    }

    /// Builds the problem with a given comfort model: validates the definition, reads the
    /// weather, builds the paper's lab on it.
    pub fn build(&self, comfort: Arc<dyn ComfortModel>) -> anyhow::Result<BuildingProblem> {
        self.problem.validate()?;
        let weather = match &self.weather {
            Some(path) => Weather::from_epw_file(path)
                .with_context(|| format!("while reading the weather file {}", path.display()))?,
            None => Weather::synthetic(self.seed),
        };
        let building = BuildingConfig::paper_lab();
        let sim = crate::sim::Environment::new(&building, weather, self.seed)
            .context("while building the simulator")?;
        Ok(BuildingProblem::new(
            sim,
            comfort,
            self.problem.clone(),
            self.seed,
        )?)
    }
}
