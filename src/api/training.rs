//! `GET/POST /training`, `GET/DELETE /training/{id}`: background training jobs. `GET
//! /training/{id}` carries the job's reward curve (at most 500 episodes, sampled evenly); its
//! state changes and each episode are also pushed as `job` and `job_progress` events
//! (`GET /events`).

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::routing::{delete, get, post};
use axum::{Json, Router};
use serde::{Deserialize, Deserializer, Serialize};

use super::error::{ApiError, ValidJson};
use crate::service::events::ServiceEvent;
use crate::service::jobs::{CurvePoint, JobError, JobRequest, JobState, JobStatus, MAX_CURVE_POINTS};
use crate::service::AppState;

/// A training job to start; everything but the agent has a default.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartTraining {
    /// `ddpg`, `dqn`, `qlearning` or `sarsa`.
    pub agent: String,
    /// Simulated training hours (default 10,000, the paper's).
    pub hours: Option<f64>,
    /// Electricity weight β (default 0.05).
    pub beta: Option<f64>,
    /// Comfort threshold D (default 0.5).
    pub threshold: Option<f64>,
    /// Seed (default 0): an integer from 0 to 2^53 − 1, the integers a JSON number holds
    /// exactly; `7.0` is the integer 7, as JSON Schema reads it.
    #[serde(default, deserialize_with = "json_seed")]
    pub seed: Option<u64>,
    /// Comfort model of the reward: `bayesian_net` (default) or `pmv`; a model file, which
    /// `setpoint train` takes, is not for HTTP callers to name.
    pub comfort: Option<String>,
}

/// The largest integer a JSON number holds exactly, the seed's bound in `openapi.yaml`.
const MAX_SAFE_INTEGER: u64 = (1 << 53) - 1;

/// A seed as JSON Schema's `integer` reads it: any number with no fractional part, from 0 to
/// [`MAX_SAFE_INTEGER`]; `null` or absent is the default.
fn json_seed<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Option<u64>, D::Error> {
    let Some(number) = Option::<serde_json::Number>::deserialize(deserializer)? else {
        return Ok(None);
    };
    let seed = match (number.as_u64(), number.as_f64()) {
        (Some(n), _) => Some(n),
        (None, Some(x)) if x.fract() == 0.0 && (0.0..=MAX_SAFE_INTEGER as f64).contains(&x) => Some(x as u64),
        _ => None,
    };
    match seed {
        Some(n) if n <= MAX_SAFE_INTEGER => Ok(Some(n)),
        _ => Err(serde::de::Error::custom(format!(
            "the seed must be an integer from 0 to {MAX_SAFE_INTEGER}, not {number}"
        ))),
    }
}

/// Every job.
#[derive(Debug, Serialize)]
pub struct JobList {
    /// Oldest first.
    pub jobs: Vec<TrainingJob>,
}

/// A job's status (`TrainingJob` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainingJob {
    /// Identifier.
    pub id: u64,
    /// State.
    pub state: TrainingState,
    /// What was asked, defaults filled in.
    pub request: TrainingJobRequest,
    /// Episodes completed.
    pub episode: u64,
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

/// One job with its reward curve (`TrainingJobDetail` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainingJobDetail {
    /// The job's status.
    #[serde(flatten)]
    pub job: TrainingJob,
    /// Its reward curve.
    pub reward_curve: TrainingRewardCurve,
}

/// A job's reward curve (`TrainingRewardCurve` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainingRewardCurve {
    /// Episodes completed.
    pub episodes: u64,
    /// At most 500 of them, sampled evenly, the first and the last always: every episode while
    /// there are no more than 500.
    pub points: Vec<TrainingCurvePoint>,
}

/// One episode of a reward curve (`TrainingCurvePoint` in `openapi.yaml`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TrainingCurvePoint {
    /// Episodes completed (1-based).
    pub episode: u64,
    /// Slots trained at its end.
    pub slots: u64,
    /// Its return.
    pub episode_return: f64,
    /// Moving average of the last 20 returns.
    pub moving_avg_return: f64,
}

impl From<&CurvePoint> for TrainingCurvePoint {
    fn from(p: &CurvePoint) -> Self {
        Self {
            episode: p.episode as u64,
            slots: p.slots,
            episode_return: p.episode_return,
            moving_avg_return: p.moving_avg_return,
        }
    }
}

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainingState {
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

/// What a job trains, every default filled in (`TrainingJobRequest` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainingJobRequest {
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
    /// Comfort model of the reward.
    pub comfort: String,
}

impl From<JobState> for TrainingState {
    fn from(state: JobState) -> Self {
        match state {
            JobState::Queued => Self::Queued,
            JobState::Running => Self::Running,
            JobState::Succeeded => Self::Succeeded,
            JobState::Failed => Self::Failed,
            JobState::Cancelled => Self::Cancelled,
        }
    }
}

impl From<&JobRequest> for TrainingJobRequest {
    fn from(request: &JobRequest) -> Self {
        Self {
            agent: request.agent.clone(),
            hours: request.hours,
            beta: request.beta,
            threshold: request.threshold,
            seed: request.seed,
            comfort: request.comfort.clone(),
        }
    }
}

impl From<&JobStatus> for TrainingJob {
    fn from(status: &JobStatus) -> Self {
        Self {
            id: status.id,
            state: status.state.into(),
            request: TrainingJobRequest::from(&status.request),
            episode: status.episode as u64,
            slots: status.slots,
            total_slots: status.total_slots,
            last_return: status.last_return,
            moving_avg_return: status.moving_avg_return,
            best_moving_avg_return: status.best_moving_avg_return,
            created_at_ms: status.created_at_ms,
            started_at_ms: status.started_at_ms,
            finished_at_ms: status.finished_at_ms,
            error: status.error.clone(),
            policy_dir: status.policy_dir.clone(),
        }
    }
}

/// The open routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/training", get(list))
        .route("/training/{id}", get(show))
}

/// The routes that need the bearer token.
pub fn protected_router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/training", post(start))
        .route("/training/{id}", delete(cancel))
}

async fn list(State(state): State<Arc<AppState>>) -> Json<JobList> {
    Json(JobList {
        jobs: state.jobs.list().iter().map(TrainingJob::from).collect(),
    })
}

/// Tells the dashboards that a job changed.
fn publish_job(state: &AppState, status: &JobStatus) {
    let job = TrainingJob::from(status);
    let state_name = serde_json::to_value(job.state)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default();
    state.events.publish(&ServiceEvent::Job {
        id: job.id,
        state: state_name,
    });
}

fn parse_id(raw: &str) -> Result<u64, ApiError> {
    raw.parse()
        .map_err(|_| ApiError::invalid("id", format!("{raw:?} is not a job id")))
}

async fn show(
    State(state): State<Arc<AppState>>,
    Path(id): Path<String>,
) -> Result<Json<TrainingJobDetail>, ApiError> {
    let id = parse_id(&id)?;
    let missing = || ApiError::NotFound(format!("no training job {id}"));
    let status = state.jobs.get(id).ok_or_else(missing)?;
    let curve = state.jobs.curve(id, MAX_CURVE_POINTS).ok_or_else(missing)?;
    Ok(Json(TrainingJobDetail {
        job: TrainingJob::from(&status),
        reward_curve: TrainingRewardCurve {
            episodes: curve.episodes as u64,
            points: curve.points.iter().map(TrainingCurvePoint::from).collect(),
        },
    }))
}

async fn start(
    State(state): State<Arc<AppState>>,
    ValidJson(r): ValidJson<StartTraining>,
) -> Result<(StatusCode, Json<TrainingJob>), ApiError> {
    if let Some(comfort) = r.comfort.as_deref() {
        if !["bayesian_net", "pmv"].contains(&comfort) {
            return Err(ApiError::invalid(
                "comfort",
                format!("unknown comfort model {comfort:?}; use bayesian_net or pmv"),
            ));
        }
    }
    let request = JobRequest {
        agent: r.agent,
        hours: r.hours.unwrap_or(10_000.0),
        beta: r.beta.unwrap_or(0.05),
        threshold: r.threshold.unwrap_or(0.5),
        seed: r.seed.unwrap_or(0),
        comfort: r.comfort.unwrap_or_else(|| "bayesian_net".into()),
    };
    let status = state
        .jobs
        .submit(request, Arc::clone(&state.metrics))
        .map_err(|e| match e {
            JobError::Invalid { field, reason } => ApiError::invalid(field, reason),
            full @ JobError::Full { .. } => ApiError::Conflict(full.to_string()),
        })?;
    tracing::info!(job = status.id, agent = %status.request.agent, "training job queued");
    publish_job(&state, &status);
    Ok((StatusCode::ACCEPTED, Json(TrainingJob::from(&status))))
}

async fn cancel(
    State(state): State<Arc<AppState>>,
    Path(id): Path<String>,
) -> Result<(StatusCode, Json<TrainingJob>), ApiError> {
    let id = parse_id(&id)?;
    if !state.jobs.cancel(id) {
        return Err(ApiError::NotFound(format!("no training job {id}")));
    }
    let status = state.jobs.get(id).expect("the job exists");
    publish_job(&state, &status);
    Ok((StatusCode::ACCEPTED, Json(TrainingJob::from(&status))))
}
