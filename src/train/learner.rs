//! The learners that can be trained on the building problem, and the typed configuration a fresh
//! one is built from.

use std::path::Path;

use anyhow::Context;

use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::dqn::{Dqn, DqnConfig};
use crate::agent::grid::ActionGrid;
use crate::agent::tabular::{Tabular, TabularConfig, TabularRule};
use crate::agent::{Agent, AgentError, DeviceConfig};
use crate::env::building::BuildingProblem;
use crate::env::Environment;

/// The learners `setpoint train`, the service's jobs and the experiments know.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LearnerKind {
    /// Deep deterministic policy gradient (continuous set-points).
    Ddpg,
    /// Deep Q-network on the set-point grid.
    Dqn,
    /// Tabular Q-learning.
    Qlearning,
    /// Tabular SARSA.
    Sarsa,
}

impl LearnerKind {
    /// Every learner, in the order the docs list them.
    pub const ALL: [LearnerKind; 4] = [Self::Ddpg, Self::Dqn, Self::Qlearning, Self::Sarsa];

    /// The learner's stable name, as checkpoints and the API write it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ddpg => "ddpg",
            Self::Dqn => "dqn",
            Self::Qlearning => "qlearning",
            Self::Sarsa => "sarsa",
        }
    }

    /// The learner of a stable name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the learner keeps a table over a binned observation, whose size grows with the
    /// power of its dimensions (Q-learning, SARSA), rather than a network.
    pub fn is_tabular(self) -> bool {
        matches!(self, Self::Qlearning | Self::Sarsa)
    }
}

/// The hyper-parameters of a fresh learner, typed by kind.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentConfig {
    /// DDPG's.
    Ddpg(DdpgConfig),
    /// DQN's.
    Dqn(DqnConfig),
    /// Tabular Q-learning or SARSA (the rule is part of the config).
    Tabular(TabularConfig),
}

impl AgentConfig {
    /// The defaults of a learner on the building problem.
    pub fn defaults(kind: LearnerKind) -> Self {
        match kind {
            LearnerKind::Ddpg => Self::Ddpg(DdpgConfig::default()),
            LearnerKind::Dqn => Self::Dqn(DqnConfig::default()),
            LearnerKind::Qlearning => Self::Tabular(TabularConfig::building(TabularRule::QLearning)),
            LearnerKind::Sarsa => Self::Tabular(TabularConfig::building(TabularRule::Sarsa)),
        }
    }

    /// A learner's hyper-parameters from a JSON file: an object whose fields, at any depth
    /// (`{"noise": {"sigma_end": 0.05}}`), replace the learner's defaults; the fields left out keep
    /// them, and a field the learner does not have is an error that names it.
    pub fn from_json_file(kind: LearnerKind, path: &Path) -> anyhow::Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("while reading {}", path.display()))?;
        let parse = || format!("while parsing {}", path.display());
        let file: serde_json::Value = serde_json::from_str(&text).with_context(parse)?;
        anyhow::ensure!(
            file.is_object(),
            "while parsing {}: the hyper-parameters are a JSON object of fields, not {file}",
            path.display()
        );
        let mut merged = match Self::defaults(kind) {
            Self::Ddpg(c) => serde_json::to_value(c),
            Self::Dqn(c) => serde_json::to_value(c),
            Self::Tabular(c) => serde_json::to_value(c),
        }
        .expect("a learner's defaults serialize");
        overlay(&mut merged, file);
        Ok(match kind {
            LearnerKind::Ddpg => Self::Ddpg(serde_path_to_error::deserialize(merged).with_context(parse)?),
            LearnerKind::Dqn => Self::Dqn(serde_path_to_error::deserialize(merged).with_context(parse)?),
            LearnerKind::Qlearning | LearnerKind::Sarsa => {
                let mut c: TabularConfig = serde_path_to_error::deserialize(merged).with_context(parse)?;
                c.rule = tabular_rule(kind);
                Self::Tabular(c)
            }
        })
    }

    /// The defaults, or the file's values when a file is given.
    pub fn load(kind: LearnerKind, path: Option<&Path>) -> anyhow::Result<Self> {
        match path {
            Some(path) => Self::from_json_file(kind, path),
            None => Ok(Self::defaults(kind)),
        }
    }

    /// The same hyper-parameters with a run's seed, device and libtorch threads (the tabular
    /// learners have no device).
    pub fn for_run(mut self, seed: u64, device: DeviceConfig, threads: i32) -> Self {
        match &mut self {
            Self::Ddpg(c) => {
                c.seed = seed;
                c.device = device;
                c.num_threads = threads;
            }
            Self::Dqn(c) => {
                c.seed = seed;
                c.device = device;
                c.num_threads = threads;
            }
            Self::Tabular(c) => c.seed = seed,
        }
        self
    }

    /// Checks that [`build`](Self::build) can make this learner for `problem`, without building
    /// it: its values, and for the tabular learners the size of the table the problem's
    /// observation needs.
    pub fn check(&self, problem: &BuildingProblem) -> Result<(), AgentError> {
        match self {
            Self::Tabular(c) => c
                .check(&problem.observation_bounds(), action_grid(problem).len())
                .map(drop),
            Self::Ddpg(c) => c.validate(),
            Self::Dqn(c) => c.validate(),
        }
    }

    /// Builds a fresh learner for a problem: DDPG acts on the problem's continuous action
    /// bounds, the others on the paper's set-point grid (with the HVAC switch's two positions
    /// when the problem has an off action).
    pub fn build(&self, problem: &BuildingProblem) -> Result<Box<dyn Agent>, AgentError> {
        let obs = problem.observation_bounds();
        Ok(match self {
            Self::Ddpg(c) => Box::new(Ddpg::new(c.clone(), obs, problem.action_bounds())?),
            Self::Dqn(c) => Box::new(Dqn::new(c.clone(), obs, action_grid(problem))?),
            Self::Tabular(c) => Box::new(Tabular::new(c.clone(), obs, action_grid(problem))?),
        })
    }
}

/// The set-point grid of the discrete learners on `problem`: the paper's, with the HVAC switch's
/// two positions when the problem has an off action.
fn action_grid(problem: &BuildingProblem) -> ActionGrid {
    ActionGrid::paper_for(problem.config().hvac_off_action)
}

fn tabular_rule(kind: LearnerKind) -> TabularRule {
    if kind == LearnerKind::Sarsa {
        TabularRule::Sarsa
    } else {
        TabularRule::QLearning
    }
}

/// Writes `over` onto `base`: objects field by field at every depth, any other value whole.
fn overlay(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(base), serde_json::Value::Object(over)) => {
            for (key, value) in over {
                match base.get_mut(&key) {
                    Some(slot) => overlay(slot, value),
                    None => {
                        base.insert(key, value);
                    }
                }
            }
        }
        (slot, value) => *slot = value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for kind in LearnerKind::ALL {
            assert_eq!(LearnerKind::from_name(kind.name()), Some(kind));
            let table = matches!(AgentConfig::defaults(kind), AgentConfig::Tabular(_));
            assert_eq!(kind.is_tabular(), table, "{}", kind.name());
        }
        assert_eq!(LearnerKind::from_name("fixed"), None);
    }

    #[test]
    fn a_file_sets_the_tabular_rule_of_the_kind_asked_for() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tabular.json");
        let written = TabularConfig::building(TabularRule::QLearning);
        std::fs::write(&path, serde_json::to_string(&written).unwrap()).unwrap();
        let AgentConfig::Tabular(c) = AgentConfig::from_json_file(LearnerKind::Sarsa, &path).unwrap() else {
            panic!("tabular kind gives a tabular config");
        };
        assert_eq!(c.rule, TabularRule::Sarsa);
        let err =
            AgentConfig::from_json_file(LearnerKind::Ddpg, &dir.path().join("missing.json")).unwrap_err();
        assert!(format!("{err:#}").contains("missing.json"), "{err:#}");
    }

    #[test]
    fn a_file_overrides_any_subset_at_any_depth_and_names_a_field_that_does_not_exist() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("agent.json");
        let load = |kind, text: &str| {
            std::fs::write(&path, text).unwrap();
            AgentConfig::from_json_file(kind, &path)
        };
        let AgentConfig::Ddpg(c) = load(
            LearnerKind::Ddpg,
            r#"{"gamma": 0.9, "noise": {"sigma_end": 0.05}, "demonstrations": {"share": 0.5}}"#,
        )
        .unwrap() else {
            panic!("DDPG gives a DDPG config");
        };
        let defaults = DdpgConfig::default();
        assert_eq!(
            (c.gamma, c.noise.sigma_end, c.demonstrations.share),
            (0.9, 0.05, 0.5)
        );
        assert_eq!(c.noise.sigma_start, defaults.noise.sigma_start);
        assert_eq!(c.noise.decay_episodes, defaults.noise.decay_episodes);
        assert_eq!(c.demonstrations.capacity, defaults.demonstrations.capacity);
        assert_eq!((c.tau, &c.hidden), (defaults.tau, &defaults.hidden));

        let AgentConfig::Tabular(c) = load(LearnerKind::Qlearning, r#"{"alpha": 0.2}"#).unwrap() else {
            panic!("tabular kind gives a tabular config");
        };
        let defaults = TabularConfig::building(TabularRule::QLearning);
        assert_eq!((c.alpha, c.bins_per_dim), (0.2, defaults.bins_per_dim));
        let AgentConfig::Dqn(c) = load(LearnerKind::Dqn, r#"{"lr": 0.0005}"#).unwrap() else {
            panic!("DQN gives a DQN config");
        };
        assert_eq!((c.lr, c.gamma), (0.0005, DqnConfig::default().gamma));

        for (kind, text, named) in [
            (
                LearnerKind::Ddpg,
                r#"{"noise": {"sigma_ned": 0.05}}"#,
                "sigma_ned",
            ),
            (LearnerKind::Ddpg, r#"{"gama": 0.9}"#, "gama"),
            (LearnerKind::Sarsa, r#"{"epsilon": 0.1}"#, "epsilon"),
            (LearnerKind::Ddpg, r#"{"noise": 0.1}"#, "noise"),
            (LearnerKind::Ddpg, "[0.9]", "JSON object"),
        ] {
            let error = format!("{:#}", load(kind, text).unwrap_err());
            assert!(
                error.contains(named) && error.contains("agent.json"),
                "{text}: {error}"
            );
        }
    }
}
