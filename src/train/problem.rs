//! The building problem a policy is trained on, as it is saved beside the policy: the problem
//! definition, the building, the weather, the seed and the comfort model's name.
//! [`ProblemSpec::build`] turns it into the environment the agents step.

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
    /// The RC building (a building TOML, e.g. one `setpoint-sim calibrate` wrote), held whole
    /// so that the policy directory needs no other file; the paper's lab when `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub building: Option<BuildingConfig>,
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
            building: None,
        }
    }

    /// The building the problem simulates: [`ProblemSpec::building`], or the paper's lab.
    pub fn building_config(&self) -> BuildingConfig {
        self.building.clone().unwrap_or_else(BuildingConfig::paper_lab)
    }

    /// Builds the problem with the comfort model named in the spec.
    pub fn build_named(&self) -> anyhow::Result<BuildingProblem> {
        self.build(crate::comfort::by_name(&self.comfort)?)
    }

    /// Builds the problem with a given comfort model: validates the definition, reads the
    /// weather, builds the building on it.
    pub fn build(&self, comfort: Arc<dyn ComfortModel>) -> anyhow::Result<BuildingProblem> {
        self.problem.validate()?;
        let weather = match &self.weather {
            Some(path) => Weather::from_epw_file(path)
                .with_context(|| format!("while reading the weather file {}", path.display()))?,
            None => Weather::synthetic(self.seed),
        };
        let building = self.building_config();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_keeps_its_building_through_problem_json() {
        let mut building = BuildingConfig::paper_lab();
        building.name = "calibrated lab".into();
        building.infiltration.air_changes_per_h *= 1.5;
        let spec = ProblemSpec {
            building: Some(building.clone()),
            ..ProblemSpec::paper(3, "pmv")
        };
        let json = serde_json::to_string(&spec).unwrap();
        let back: ProblemSpec = serde_json::from_str(&json).unwrap();
        assert_eq!(back, spec);
        assert_eq!(back.building_config(), building);
        assert_ne!(back.building_config(), BuildingConfig::paper_lab());
    }

    #[test]
    fn a_problem_json_without_a_building_is_the_paper_lab() {
        let mut json = serde_json::to_value(ProblemSpec::paper(0, "pmv")).unwrap();
        assert!(json.get("building").is_none(), "the paper lab is not written out");
        json.as_object_mut().unwrap().remove("building");
        let spec: ProblemSpec = serde_json::from_value(json).unwrap();
        assert_eq!(spec.building_config(), BuildingConfig::paper_lab());
    }
}
