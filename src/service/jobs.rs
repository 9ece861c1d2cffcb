//! Background training jobs of the service (`POST /training`): an agent trained on the simulator
//! in a blocking thread, one job at a time, with progress, cancellation and a checkpoint when the
//! service shuts down. Each job keeps its whole reward curve (one point per episode, read back
//! evenly downsampled by [`Jobs::curve`]) and publishes its state changes and each episode to the
//! live events.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use super::events::{Events, ServiceEvent};
use crate::agent::selection::SelectionConfig;
use crate::agent::DeviceConfig;
use crate::sim::bridge::now_ms;
use crate::sim::env::slots_in_hours;
use crate::train::{AgentConfig, LearnerKind, PolicyDir, ProblemSpec, Trainer};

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
    /// Every episode so far, oldest first.
    curve: Mutex<Vec<CurvePoint>>,
}

/// One episode of a job's reward curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Episodes completed (1-based).
    pub episode: usize,
    /// Slots trained at its end.
    pub slots: u64,
    /// Its return.
    pub episode_return: f64,
    /// Moving average of the last 20 returns.
    pub moving_avg_return: f64,
}

/// Most points of a reward curve as [`Jobs::curve`] returns it.
pub const MAX_CURVE_POINTS: usize = 500;

/// A job's reward curve, downsampled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RewardCurve {
    /// Episodes completed, every one of which the job keeps.
    pub episodes: usize,
    /// Episodes sampled evenly from them (the first and the last always), at most
    /// [`MAX_CURVE_POINTS`]: every episode while there are no more.
    pub points: Vec<CurvePoint>,
}

/// `n` evenly spread indices of `0..len` (`n ≤ len`), the first and the last among them.
fn even_indices(len: usize, n: usize) -> impl Iterator<Item = usize> {
    (0..n).map(move |k| {
        if n <= 1 {
            len.saturating_sub(1)
        } else {
            ((k as f64) * (len - 1) as f64 / (n - 1) as f64).round() as usize
        }
    })
}

/// The name of a state on the wire (`running`).
fn state_name(state: JobState) -> String {
    serde_json::to_value(state)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

/// Largest energy weight β a job accepts, per kWh: beyond it the electricity term swamps the
/// comfort term entirely (the paper uses 0.05), and huge values overflow the return.
pub const MAX_BETA: f64 = 10.0;

/// Largest comfort threshold D a job accepts: the whole seven-point sensation scale.
pub const MAX_THRESHOLD: f64 = 3.0;

/// The jobs of this process, at most `max_kept` of them.
pub struct Jobs {
    jobs: Mutex<BTreeMap<u64, Arc<Job>>>,
    next_id: AtomicU64,
    max_kept: usize,
    dir: PathBuf,
    /// One training at a time: libtorch already uses the cores.
    gate: Arc<tokio::sync::Semaphore>,
    /// Where state changes and progress are published.
    events: Arc<Events>,
}

impl Jobs {
    /// Jobs writing their policies under `dir`, keeping at most 100.
    pub fn new(dir: PathBuf) -> Self {
        Self::with_limit(dir, 100)
    }

    /// Jobs writing their policies under `dir`, keeping at most `max_kept` (at least one).
    pub fn with_limit(dir: PathBuf, max_kept: usize) -> Self {
        Self {
            jobs: Mutex::new(BTreeMap::new()),
            next_id: AtomicU64::new(1),
            max_kept: max_kept.max(1),
            dir,
            gate: Arc::new(tokio::sync::Semaphore::new(1)),
            events: Arc::new(Events::new()),
        }
    }

    /// The same jobs, publishing their state changes and progress to `events`.
    pub fn publishing_to(mut self, events: Arc<Events>) -> Self {
        self.events = events;
        self
    }

    /// A job's reward curve, at most `max_points` points (at least 2) evenly sampled from its
    /// episodes; `None` when there is no such job.
    pub fn curve(&self, id: u64, max_points: usize) -> Option<RewardCurve> {
        let job = self.jobs.lock().expect("never poisoned").get(&id).cloned()?;
        let curve = job.curve.lock().expect("never poisoned");
        let n = curve.len().min(max_points.max(2));
        Some(RewardCurve {
            episodes: curve.len(),
            points: even_indices(curve.len(), n).map(|i| curve[i]).collect(),
        })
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
        for (field, value, max) in [
            ("beta", request.beta, MAX_BETA),
            ("threshold", request.threshold, MAX_THRESHOLD),
        ] {
            if !(value.is_finite() && (0.0..=max).contains(&value)) {
                return Err(JobError::Invalid {
                    field,
                    reason: format!("{} is outside 0..{max}", short_number(value)),
                });
            }
        }
        problem_spec(&request)
            .problem
            .validate()
            .map_err(|e| JobError::Invalid {
                field: "body",
                reason: e.to_string(),
            })?;
        crate::comfort::by_name(&request.comfort).map_err(|e| JobError::Invalid {
            field: "comfort",
            reason: e.to_string(),
        })?;
        let mut jobs = self.jobs.lock().expect("never poisoned");
        while jobs.len() >= self.max_kept {
            // Forget the oldest finished job; its policy stays on disk.
            let finished = jobs.iter().find_map(|(id, job)| {
                let state = job.status.lock().expect("never poisoned").state;
                (!matches!(state, JobState::Queued | JobState::Running)).then_some(*id)
            });
            match finished {
                Some(id) => {
                    jobs.remove(&id);
                }
                None => return Err(JobError::Full { kept: self.max_kept }),
            }
        }
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let dir = self.dir.join(format!("job-{id}-{}", request.agent));
        let status = JobStatus {
            id,
            state: JobState::Queued,
            total_slots: slots_in_hours(request.hours),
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
            curve: Mutex::new(Vec::new()),
        });
        jobs.insert(id, Arc::clone(&job));
        let gate = Arc::clone(&self.gate);
        let events = Arc::clone(&self.events);
        tokio::spawn(async move {
            let Ok(_permit) = gate.acquire_owned().await else {
                return;
            };
            metrics.training_running.inc();
            let worker = Arc::clone(&job);
            let worker_metrics = Arc::clone(&metrics);
            let worker_events = Arc::clone(&events);
            let result = tokio::task::spawn_blocking(move || {
                train(&worker, kind, &dir, &worker_metrics, &worker_events)
            })
            .await;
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
            events.publish(&ServiceEvent::Job {
                id: status.id,
                state: state_name(status.state),
            });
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
    /// Every kept job is still queued or running.
    #[error("{kept} training jobs are queued or running; wait for one to finish or cancel one")]
    Full {
        /// The limit (`max_jobs_kept`).
        kept: usize,
    },
}

/// A number for a message: plain when short, scientific when plain would be long (`1e308`).
fn short_number(value: f64) -> String {
    let plain = value.to_string();
    if plain.len() > 24 {
        format!("{value:e}")
    } else {
        plain
    }
}

fn learner_kind(name: &str) -> Result<LearnerKind, JobError> {
    LearnerKind::from_name(name).ok_or_else(|| JobError::Invalid {
        field: "agent",
        reason: format!("unknown agent {name:?}; use ddpg, dqn, qlearning or sarsa"),
    })
}

/// The paper's problem with the request's seed, energy weight, threshold and comfort model.
fn problem_spec(request: &JobRequest) -> ProblemSpec {
    let mut spec = ProblemSpec::paper(request.seed, &request.comfort);
    spec.problem.beta = request.beta;
    spec.problem.threshold = request.threshold;
    spec
}

/// Trains episode by episode so that a cancellation is seen within one episode; returns whether
/// the job was cancelled (its checkpoint saved either way). The policy directory is the one
/// `setpoint train` writes for the same problem and learner.
fn train(
    job: &Job,
    kind: LearnerKind,
    dir: &std::path::Path,
    metrics: &crate::service::metrics::Metrics,
    events: &Events,
) -> anyhow::Result<bool> {
    let request = job.status.lock().expect("never poisoned").request.clone();
    let (id, total_slots) = {
        let mut status = job.status.lock().expect("never poisoned");
        status.state = JobState::Running;
        status.started_at_ms = Some(now_ms());
        (status.id, status.total_slots)
    };
    events.publish(&ServiceEvent::Job {
        id,
        state: state_name(JobState::Running),
    });
    let spec = problem_spec(&request);
    let problem = spec.build_named()?;
    let agent = AgentConfig::defaults(kind)
        .for_run(request.seed, DeviceConfig::Cpu, 1)
        .build(&problem)?;
    let total = slots_in_hours(request.hours);
    let mut trainer =
        Trainer::new(problem, agent, total, SelectionConfig::on()).writing_to(PolicyDir::new(dir), &spec)?;
    while !job.cancel.load(Ordering::SeqCst) {
        let Some(r) = trainer.train_episode()? else { break };
        if !(r.episode_return.is_finite() && r.moving_avg_return.is_finite()) {
            anyhow::bail!(
                "episode {} has a return of {}: the reward is not finite at these settings",
                r.episode,
                r.episode_return
            );
        }
        let mut status = job.status.lock().expect("never poisoned");
        status.episode = r.episode;
        status.slots = r.slots;
        status.last_return = Some(r.episode_return);
        status.moving_avg_return = Some(r.moving_avg_return);
        let best = status
            .best_moving_avg_return
            .map_or(r.moving_avg_return, |b: f64| b.max(r.moving_avg_return));
        status.best_moving_avg_return = Some(best);
        drop(status);
        job.curve.lock().expect("never poisoned").push(CurvePoint {
            episode: r.episode,
            slots: r.slots,
            episode_return: r.episode_return,
            moving_avg_return: r.moving_avg_return,
        });
        events.publish(&ServiceEvent::JobProgress {
            id,
            episode: r.episode,
            slots: r.slots,
            total_slots,
            episode_return: r.episode_return,
            moving_avg_return: r.moving_avg_return,
        });
        metrics.training_episodes.set(r.episode as i64);
    }
    // A cancelled job keeps its last policy, so that training can resume from where it stopped.
    if trainer.is_done() {
        trainer.finish_evaluated()?;
        Ok(false)
    } else {
        trainer.stop()?;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_curve_is_sampled_evenly_with_its_ends() {
        let picked: Vec<usize> = even_indices(1000, 500).collect();
        assert_eq!(picked.len(), 500);
        assert_eq!((picked[0], picked[499]), (0, 999));
        assert!(picked.windows(2).all(|w| w[0] < w[1]), "distinct and in order");
        assert_eq!(even_indices(3, 3).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert_eq!(even_indices(7, 1).collect::<Vec<_>>(), vec![6]);
        assert_eq!(even_indices(0, 0).count(), 0);
    }
}
