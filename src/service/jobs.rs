//! Background training jobs of the service (`POST /training`): an agent trained on the simulator
//! in a blocking thread, one job at a time, with progress, cancellation and a checkpoint when the
//! service shuts down.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::agent::selection::{PolicySelector, SelectionConfig};
use crate::cli::train::{
    comfort_model, new_learner, train_on_building, LearnerKind, ProblemArgs, ProblemRecord, PROBLEM_FILE,
};
use crate::sim::bridge::now_ms;

/// What to train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRequest {
    /// `ddpg`, `dqn`, `qlearning` or `sarsa`.
    pub agent: String,
    /// Simulated training hours.
    pub hours: f64,
    /// Weight of electricity in the reward, per kWh.
    pub beta: f64,
    /// Comfort threshold D.
    pub threshold: f64,
    /// Seed.
    pub seed: u64,
    /// Comfort model of the reward (`pmv`, `bayesian_net`).
    pub comfort: String,
}

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Waiting for the job before it.
    Queued,
    /// Training.
    Running,
    /// Finished; the policy is saved.
    Succeeded,
    /// Stopped by an error.
    Failed,
    /// Stopped on request or at shutdown; a checkpoint is saved.
    Cancelled,
}

/// A job's status, as `GET /training/{id}` shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobStatus {
    /// Identifier.
    pub id: u64,
    /// State.
    pub state: JobState,
    /// What was asked.
    pub request: JobRequest,
    /// Episodes completed.
    pub episode: usize,
    /// Slots trained.
    pub slots: u64,
    /// Slots to train in all.
    pub total_slots: u64,
    /// Return of the last episode.
    pub last_return: Option<f64>,
    /// Moving average of the last 20 returns.
    pub moving_avg_return: Option<f64>,
    /// Best moving average so far.
    pub best_moving_avg_return: Option<f64>,
    /// When the job was submitted, ms since the Unix epoch.
    pub created_at_ms: i64,
    /// When training started.
    pub started_at_ms: Option<i64>,
    /// When it ended.
    pub finished_at_ms: Option<i64>,
    /// Why it failed.
    pub error: Option<String>,
    /// Where the policy is (or will be) saved; its directory name is the policy's name.
    pub policy_dir: String,
}

struct Job {
    status: Mutex<JobStatus>,
    cancel: AtomicBool,
}

/// Every job of this process.
pub struct Jobs {
    jobs: Mutex<BTreeMap<u64, Arc<Job>>>,
    dir: PathBuf,
    /// One training at a time: libtorch already uses the cores.
    gate: Arc<tokio::sync::Semaphore>,
}

impl Jobs {
    /// Jobs writing their policies under `dir`.
    pub fn new(dir: PathBuf) -> Self {
        Self {
            jobs: Mutex::new(BTreeMap::new()),
            dir,
            gate: Arc::new(tokio::sync::Semaphore::new(1)),
        }
    }

    /// Every job, oldest first.
    pub fn list(&self) -> Vec<JobStatus> {
        let jobs = self.jobs.lock().expect("never poisoned");
        jobs.values()
            .map(|j| j.status.lock().expect("never poisoned").clone())
            .collect()
    }

    /// One job.
    pub fn get(&self, id: u64) -> Option<JobStatus> {
        let jobs = self.jobs.lock().expect("never poisoned");
        jobs.get(&id)
            .map(|j| j.status.lock().expect("never poisoned").clone())
    }

    /// Asks a job to stop; `false` when there is no such job.
    pub fn cancel(&self, id: u64) -> bool {
        let jobs = self.jobs.lock().expect("never poisoned");
        jobs.get(&id)
            .map(|j| j.cancel.store(true, Ordering::SeqCst))
            .is_some()
    }

    /// Asks every job to stop (shutdown); running ones save a checkpoint.
    pub fn cancel_all(&self) {
        for job in self.jobs.lock().expect("never poisoned").values() {
            job.cancel.store(true, Ordering::SeqCst);
        }
    }

    /// Whether any job is queued or running.
    pub fn any_active(&self) -> bool {
        self.list()
            .iter()
            .any(|s| matches!(s.state, JobState::Queued | JobState::Running))
    }

    /// Checks a request and queues it; training starts when the jobs before it are done.
    pub fn submit(
        &self,
        request: JobRequest,
        metrics: Arc<crate::service::metrics::Metrics>,
    ) -> Result<JobStatus, JobError> {
        let kind = learner_kind(&request.agent)?;
        if !(request.hours.is_finite() && (1.0..=100_000.0).contains(&request.hours)) {
            return Err(JobError::Invalid {
                field: "hours",
                reason: format!("{} is outside 1..100000", request.hours),
            });
        }
        let problem = problem_args(&request);
        problem
            .problem_config(None)
            .validate()
            .map_err(|e| JobError::Invalid {
                field: "beta",
                reason: e.to_string(),
            })?;
        comfort_model(&request.comfort).map_err(|e| JobError::Invalid {
            field: "comfort",
            reason: e.to_string(),
        })?;
        let mut jobs = self.jobs.lock().expect("never poisoned");
        let id = jobs.keys().next_back().map_or(1, |k| k + 1);
        let dir = self.dir.join(format!("job-{id}-{}", request.agent));
        let status = JobStatus {
            id,
            state: JobState::Queued,
            total_slots: (request.hours * 2.0).round() as u64,
            request,
            episode: 0,
            slots: 0,
            last_return: None,
            moving_avg_return: None,
            best_moving_avg_return: None,
            created_at_ms: now_ms(),
            started_at_ms: None,
            finished_at_ms: None,
            error: None,
            policy_dir: dir.display().to_string(),
        };
        let job = Arc::new(Job {
            status: Mutex::new(status.clone()),
            cancel: AtomicBool::new(false),
        });
        jobs.insert(id, Arc::clone(&job));
        let gate = Arc::clone(&self.gate);
        tokio::spawn(async move {
            let Ok(_permit) = gate.acquire_owned().await else {
                return;
            };
            metrics.training_running.inc();
            let worker = Arc::clone(&job);
            let worker_metrics = Arc::clone(&metrics);
            let result =
                tokio::task::spawn_blocking(move || train(&worker, kind, &dir, &worker_metrics)).await;
            metrics.training_running.dec();
            let mut status = job.status.lock().expect("never poisoned");
            status.finished_at_ms = Some(now_ms());
            match result {
                Ok(Ok(cancelled)) => {
                    status.state = if cancelled {
                        JobState::Cancelled
                    } else {
                        JobState::Succeeded
                    }
                }
                Ok(Err(e)) => {
                    status.state = JobState::Failed;
                    status.error = Some(format!("{e:#}"));
                    tracing::error!(job = status.id, error = %format!("{e:#}"), "training job failed");
                }
                Err(e) => {
                    status.state = JobState::Failed;
                    status.error = Some(format!("the training thread stopped: {e}"));
                }
            }
        });
        Ok(status)
    }
}

/// Why a job was refused.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// A field of the request is invalid.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

fn learner_kind(name: &str) -> Result<LearnerKind, JobError> {
    match name {
        "ddpg" => Ok(LearnerKind::Ddpg),
        "dqn" => Ok(LearnerKind::Dqn),
        "qlearning" => Ok(LearnerKind::Qlearning),
        "sarsa" => Ok(LearnerKind::Sarsa),
        other => Err(JobError::Invalid {
            field: "agent",
            reason: format!("unknown agent {other:?}; use ddpg, dqn, qlearning or sarsa"),
        }),
    }
}

fn problem_args(request: &JobRequest) -> ProblemArgs {
    ProblemArgs::paper(
        None,
        request.seed,
        Some(request.beta),
        Some(request.threshold),
        &request.comfort,
    )
}

/// Trains episode by episode so that a cancellation is seen within one episode; returns whether
/// the job was cancelled (its checkpoint saved either way).
fn train(
    job: &Job,
    kind: LearnerKind,
    dir: &std::path::Path,
    metrics: &crate::service::metrics::Metrics,
) -> anyhow::Result<bool> {
    let request = job.status.lock().expect("never poisoned").request.clone();
    {
        let mut status = job.status.lock().expect("never poisoned");
        status.state = JobState::Running;
        status.started_at_ms = Some(now_ms());
    }
    let args = problem_args(&request);
    let config = args.problem_config(None);
    let comfort = comfort_model(&request.comfort)?;
    let mut problem = args.build(config.clone(), comfort)?;
    let mut agent = new_learner(
        kind,
        &problem,
        None,
        request.seed,
        crate::agent::DeviceConfig::Cpu,
        1,
    )?;
    std::fs::create_dir_all(dir).with_context(|| format!("while creating {}", dir.display()))?;
    let record = ProblemRecord {
        problem: config,
        weather: None,
        seed: request.seed,
        comfort: request.comfort.clone(),
    };
    std::fs::write(dir.join(PROBLEM_FILE), serde_json::to_string_pretty(&record)?)?;
    let total = (request.hours * 2.0).round() as u64;
    let episode_slots = problem.config().episode_slots as u64;
    let mut done = 0;
    let mut timings = crate::agent::LoopTimings::default();
    let mut cancelled = false;
    let mut recent = std::collections::VecDeque::with_capacity(20);
    let mut selector = PolicySelector::new(SelectionConfig::on(), &problem);
    while done < total {
        if job.cancel.load(Ordering::SeqCst) {
            cancelled = true;
            break;
        }
        let target = (done + episode_slots).min(total);
        train_on_building(
            &mut problem,
            agent.as_mut(),
            target,
            done,
            &mut timings,
            Some(&mut selector),
            |r| {
                let mut status = job.status.lock().expect("never poisoned");
                status.episode = r.episode;
                status.slots = r.slots;
                status.last_return = Some(r.episode_return);
                if recent.len() == 20 {
                    recent.pop_front();
                }
                recent.push_back(r.episode_return);
                let moving = recent.iter().sum::<f64>() / recent.len() as f64;
                status.moving_avg_return = Some(moving);
                let best = status
                    .best_moving_avg_return
                    .map_or(moving, |b: f64| b.max(moving));
                status.best_moving_avg_return = Some(best);
                metrics.training_episodes.set(r.episode as i64);
            },
        );
        done = target;
    }
    // A cancelled job keeps its last policy, so that training can resume from where it stopped.
    if !cancelled {
        selector.finish(agent.as_mut());
    }
    agent
        .save(dir)
        .with_context(|| format!("while saving the policy into {}", dir.display()))?;
    Ok(cancelled)
}
