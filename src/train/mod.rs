//! Training: the one place that turns a problem specification and an agent configuration into a
//! trained policy directory. The CLI (`setpoint train`), the service's training jobs and the
//! experiments all go through it, so a policy trained anywhere looks the same on disk.
//!
//! * [`problem`]: [`ProblemSpec`], the building problem as written to `problem.json`, and how
//!   it is built into a [`crate::env::building::BuildingProblem`].
//! * [`learner`]: [`LearnerKind`] and the typed [`AgentConfig`] a fresh learner is built from.
//! * [`trainer`]: the resumable [`Trainer`] loop, with one moving average and one timing path;
//!   [`curve`]: the training curve it writes.
//! * [`demonstrations`]: the mpc's transitions on the training days, for DDPG to start from.
//! * [`evaluation`]: the trained policy against the fixed rule on test days (`evaluation.json`).
//! * [`policy_dir`]: [`PolicyDir`], the only code that reads or writes a policy directory, and
//!   [`policy_dir::Provenance`], what it records about how its policy was trained.

pub mod curve;
pub mod demonstrations;
pub mod evaluation;
pub mod learner;
pub mod policy_dir;
pub mod problem;
pub mod trainer;

pub use curve::EpisodeRecord;
pub use learner::{AgentConfig, LearnerKind};
pub use policy_dir::PolicyDir;
pub use problem::ProblemSpec;
pub use trainer::{Trainer, TrainingProblem};
