//! `GET/POST /training`, `GET/DELETE /training/{id}`: background training jobs.

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::routing::{delete, get, post};
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use super::error::{ApiError, ValidJson};
use crate::service::jobs::{JobError, JobRequest, JobStatus};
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
    /// Seed (default 0).
    pub seed: Option<u64>,
    /// Comfort model of the reward: `bayesian_net` (default) or `pmv`.
    pub comfort: Option<String>,
}

/// Every job.
#[derive(Debug, Serialize)]
pub struct JobList {
    /// Oldest first.
    pub jobs: Vec<JobStatus>,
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
        jobs: state.jobs.list(),
    })
}

fn parse_id(raw: &str) -> Result<u64, ApiError> {
    raw.parse()
        .map_err(|_| ApiError::invalid("id", format!("{raw:?} is not a job id")))
}

async fn show(
    State(state): State<Arc<AppState>>,
    Path(id): Path<String>,
) -> Result<Json<JobStatus>, ApiError> {
    let id = parse_id(&id)?;
    state
        .jobs
        .get(id)
        .map(Json)
        .ok_or_else(|| ApiError::NotFound(format!("no training job {id}")))
}

async fn start(
    State(state): State<Arc<AppState>>,
    ValidJson(r): ValidJson<StartTraining>,
) -> Result<(StatusCode, Json<JobStatus>), ApiError> {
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
        })?;
    tracing::info!(job = status.id, agent = %status.request.agent, "training job queued");
    Ok((StatusCode::ACCEPTED, Json(status)))
}

async fn cancel(
    State(state): State<Arc<AppState>>,
    Path(id): Path<String>,
) -> Result<(StatusCode, Json<JobStatus>), ApiError> {
    let id = parse_id(&id)?;
    if !state.jobs.cancel(id) {
        return Err(ApiError::NotFound(format!("no training job {id}")));
    }
    let status = state.jobs.get(id).expect("the job exists");
    Ok((StatusCode::ACCEPTED, Json(status)))
}
