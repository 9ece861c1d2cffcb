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
//! | `evaluation.json` | [`PolicyEvaluation`]: the policy against the fixed rule on test days | at the end |
//!
//! [`PolicyDir::provenance`] reads back what these files say about how the policy was trained.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::curve::{read_curve, CurveWriter, EpisodeRecord, CURVE_FILE};
use super::evaluation::PolicyEvaluation;
use super::problem::ProblemSpec;
use crate::agent::selection::{PolicySelector, SelectionConfig, SelectionPoint};
use crate::agent::{Agent, AgentError, CHECKPOINT_FILE};

/// File name of the [`ProblemSpec`] in a policy directory.
pub const PROBLEM_FILE: &str = "problem.json";
/// File name of the policy-selection record.
pub const SELECTION_FILE: &str = "selection.json";
/// File name of the evaluation against the fixed rule.
pub const EVALUATION_FILE: &str = "evaluation.json";

/// The policy-selection record (`selection.json`) as [`PolicyDir::write_selection`] writes it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SelectionRecord {
    /// The selection's settings.
    pub config: SelectionConfig,
    /// The validation days (training days).
    pub validation_days: Vec<u64>,
    /// Every check, in order.
    pub checks: Vec<SelectionPoint>,
    /// The check whose policy was deployed; `None` when no check was made.
    pub chosen: Option<SelectionPoint>,
}

/// What a policy directory records about how its policy was trained; each part is `None` when
/// its file is absent (a policy trained before the file existed, or stopped before the end).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Provenance {
    /// The agent kind of the checkpoint (`ddpg`, `dqn`, `qlearning`, `sarsa`).
    pub agent: Option<String>,
    /// The problem it was trained on.
    pub problem: Option<ProblemSpec>,
    /// Episodes trained, from the training curve's last line.
    pub episodes: Option<usize>,
    /// Slots trained, from the training curve's last line.
    pub trained_slots: Option<u64>,
    /// The policy selection.
    pub selection: Option<SelectionRecord>,
    /// The policy against the fixed rule on test days.
    pub evaluation: Option<PolicyEvaluation>,
}

impl Provenance {
    /// Simulated hours trained (a slot is half an hour).
    pub fn training_hours(&self) -> Option<f64> {
        self.trained_slots.map(|s| s as f64 / 2.0)
    }
}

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

    /// The policy-selection record when the directory has one; an error naming the file when it
    /// is malformed.
    pub fn read_selection(&self) -> anyhow::Result<Option<SelectionRecord>> {
        read_json_if_present(&self.path.join(SELECTION_FILE))
    }

    /// The training curve, one record per episode; empty when the directory has none.
    pub fn read_curve(&self) -> anyhow::Result<Vec<EpisodeRecord>> {
        let path = self.path.join(CURVE_FILE);
        if path.exists() {
            read_curve(&path)
        } else {
            Ok(Vec::new())
        }
    }

    /// Writes the evaluation against the fixed rule.
    pub fn write_evaluation(&self, evaluation: &PolicyEvaluation) -> anyhow::Result<()> {
        let path = self.path.join(EVALUATION_FILE);
        let text = serde_json::to_string_pretty(evaluation).context("while encoding the evaluation")?;
        std::fs::write(&path, text).with_context(|| format!("while writing {}", path.display()))
    }

    /// The evaluation against the fixed rule when the directory has one.
    pub fn read_evaluation(&self) -> anyhow::Result<Option<PolicyEvaluation>> {
        read_json_if_present(&self.path.join(EVALUATION_FILE))
    }

    /// What the directory records about how its policy was trained. A file that is present but
    /// malformed is an error naming it.
    pub fn provenance(&self) -> anyhow::Result<Provenance> {
        let last = self.read_curve()?.last().copied();
        Ok(Provenance {
            agent: self.trained_kind(),
            problem: self.read_problem_if_present()?,
            episodes: last.map(|r| r.episode),
            trained_slots: last.map(|r| r.slots),
            selection: self.read_selection()?,
            evaluation: self.read_evaluation()?,
        })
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

/// A JSON file decoded, `None` when absent.
fn read_json_if_present<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<Option<T>> {
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("while reading {}", path.display()))?;
    serde_json::from_str(&text)
        .map(Some)
        .with_context(|| format!("while parsing {}", path.display()))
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

    #[test]
    fn the_provenance_reads_back_what_training_wrote_and_names_a_bad_file() {
        let dir = tempfile::tempdir().unwrap();
        let policy = PolicyDir::new(dir.path());
        assert_eq!(policy.provenance().unwrap().training_hours(), None, "nothing yet");
        policy.write_problem(&ProblemSpec::paper(7, "pmv")).unwrap();
        let mut curve = policy.curve_writer(false).unwrap();
        for episode in 1..=3 {
            let record = EpisodeRecord {
                episode,
                slots: 48 * episode as u64,
                episode_return: -1.5 * episode as f64,
                ..EpisodeRecord::default()
            };
            curve.append(&record).unwrap();
        }
        let record = SelectionRecord {
            config: SelectionConfig::on(),
            validation_days: vec![0, 5],
            checks: vec![SelectionPoint {
                episode: 2,
                mean_return: -0.25,
            }],
            chosen: Some(SelectionPoint {
                episode: 2,
                mean_return: -0.25,
            }),
        };
        let text = serde_json::to_string(&record).unwrap();
        std::fs::write(dir.path().join(SELECTION_FILE), text).unwrap();
        let p = policy.provenance().unwrap();
        assert_eq!(p.problem.as_ref().map(|s| s.seed), Some(7));
        assert_eq!(
            (p.episodes, p.trained_slots, p.training_hours()),
            (Some(3), Some(144), Some(72.0))
        );
        assert_eq!(p.selection, Some(record));
        assert_eq!(policy.read_curve().unwrap()[2].episode_return, -4.5);
        assert_eq!(p.evaluation, None);
        std::fs::write(dir.path().join(EVALUATION_FILE), "{").unwrap();
        let err = policy.provenance().unwrap_err();
        assert!(format!("{err:#}").contains(EVALUATION_FILE), "{err:#}");
    }
}
