//! The policy directory: what a trained policy is on disk, and the only code that writes or
//! reads one. `setpoint train`, the service's training jobs and the experiments write the same
//! files; `setpoint evaluate`, `setpoint serve` and `GET /policies` read them.
//!
//! | file | what | written |
//! |---|---|---|
//! | `problem.json` | [`ProblemSpec`]: the problem the policy was trained on | at the start |
//! | `training_curve.csv` | one [`EpisodeRecord`] a line | every episode |
//! | `selection.json` | the policy-selection checks and the chosen one | at the end, with selection on |
//! | `agent.json` (+ the agent's weights) | the checkpoint with its hyper-parameters | at the end or on stop |

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::curve::{CurveWriter, CURVE_FILE};
use super::problem::ProblemSpec;
use crate::agent::selection::PolicySelector;
use crate::agent::{Agent, AgentError, CHECKPOINT_FILE};

/// File name of the [`ProblemSpec`] in a policy directory.
pub const PROBLEM_FILE: &str = "problem.json";
/// File name of the policy-selection record.
pub const SELECTION_FILE: &str = "selection.json";

/// A directory holding (or about to hold) a trained policy.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyDir {
    path: PathBuf,
}

impl PolicyDir {
    /// The directory at `path` (nothing is read or written yet).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self { path: path.into() }
    }

    /// Its path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its directory name, which names the policy (`fallback` when it has none).
    pub fn name_or(&self, fallback: &str) -> String {
        self.path
            .file_name()
            .map_or_else(|| fallback.to_owned(), |n| n.to_string_lossy().into_owned())
    }

    /// The agent kind of the trained policy it holds: `None` unless it has both a problem and a
    /// readable checkpoint.
    pub fn trained_kind(&self) -> Option<String> {
        if !self.path.join(PROBLEM_FILE).is_file() {
            return None;
        }
        crate::agent::checkpoint_kind(&self.path).ok()
    }

    /// Creates the directory (and its parents).
    pub fn create(&self) -> anyhow::Result<()> {
        std::fs::create_dir_all(&self.path).with_context(|| format!("while creating {}", self.path.display()))
    }

    /// Writes the problem the policy is trained on.
    pub fn write_problem(&self, spec: &ProblemSpec) -> anyhow::Result<()> {
        let path = self.path.join(PROBLEM_FILE);
        let text = serde_json::to_string_pretty(spec).context("while encoding the problem")?;
        std::fs::write(&path, text).with_context(|| format!("while writing {}", path.display()))
    }

    /// The problem the policy was trained on; an error naming the file when it is absent or
    /// malformed.
    pub fn read_problem(&self) -> anyhow::Result<ProblemSpec> {
        let path = self.path.join(PROBLEM_FILE);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "{} is not a trained policy: cannot read {}",
                self.path.display(),
                path.display()
            )
        })?;
        serde_json::from_str(&text).with_context(|| format!("while parsing {}", path.display()))
    }

    /// The problem when the directory has one.
    pub fn read_problem_if_present(&self) -> anyhow::Result<Option<ProblemSpec>> {
        if self.path.join(PROBLEM_FILE).exists() {
            self.read_problem().map(Some)
        } else {
            Ok(None)
        }
    }

    /// Opens the training curve: a new file with its header, or (`append`) the existing one.
    pub fn curve_writer(&self, append: bool) -> anyhow::Result<CurveWriter> {
        CurveWriter::open(&self.path.join(CURVE_FILE), append)
    }

    /// Writes what a finished selector did: its settings, the validation days, every check and
    /// the chosen one.
    pub fn write_selection(&self, selector: &PolicySelector) -> anyhow::Result<()> {
        let path = self.path.join(SELECTION_FILE);
        let record = serde_json::json!({
            "config": selector.config(),
            "validation_days": selector.days(),
            "checks": selector.checks(),
            "chosen": selector.best(),
        });
        let text = serde_json::to_string_pretty(&record).context("while encoding the selection")?;
        std::fs::write(&path, text).with_context(|| format!("while writing {}", path.display()))
    }

    /// Writes the agent's checkpoint.
    pub fn save_agent(&self, agent: &dyn Agent) -> anyhow::Result<()> {
        agent
            .save(&self.path)
            .with_context(|| format!("while saving the policy into {}", self.path.display()))
    }

    /// Loads whichever agent the checkpoint holds.
    pub fn load_agent(&self) -> Result<Box<dyn Agent>, AgentError> {
        crate::agent::load_agent(&self.path)
    }

    /// The policy's version: the first 12 hex digits of the checkpoint header's SHA-256.
    pub fn version(&self) -> String {
        use sha2::Digest;
        let checkpoint = std::fs::read(self.path.join(CHECKPOINT_FILE)).unwrap_or_default();
        hex::encode(&sha2::Sha256::digest(&checkpoint)[..6])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::curve::{EpisodeRecord, CURVE_HEADER};

    #[test]
    fn the_curve_has_one_header_when_appended_to() {
        let dir = tempfile::tempdir().unwrap();
        let policy = PolicyDir::new(dir.path());
        let record = EpisodeRecord {
            episode: 1,
            slots: 48,
            ..EpisodeRecord::default()
        };
        policy.curve_writer(false).unwrap().append(&record).unwrap();
        policy.curve_writer(true).unwrap().append(&record).unwrap();
        let text = std::fs::read_to_string(dir.path().join(CURVE_FILE)).unwrap();
        assert_eq!(text.lines().filter(|l| *l == CURVE_HEADER).count(), 1, "{text}");
        assert_eq!(text.lines().count(), 3);
    }

    #[test]
    fn a_directory_without_a_problem_is_not_a_policy_and_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let policy = PolicyDir::new(dir.path());
        assert_eq!(policy.trained_kind(), None);
        assert_eq!(policy.read_problem_if_present().unwrap(), None);
        let err = policy.read_problem().unwrap_err();
        assert!(format!("{err:#}").contains("is not a trained policy"), "{err:#}");
        policy.write_problem(&ProblemSpec::paper(3, "pmv")).unwrap();
        assert_eq!(policy.read_problem().unwrap(), ProblemSpec::paper(3, "pmv"));
    }
}
