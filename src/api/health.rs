//! `GET /health` (process and database) and `GET /metrics` (Prometheus text). Health answers
//! within [`HEALTH_DB_TIMEOUT`] whatever the database does: a database that does not answer in
//! time is reported down (503), with a body that says so.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::routing::get;
use axum::{Json, Router};
use serde::Serialize;

use crate::service::AppState;

/// The longest `/health` waits for the database (or `http.database_timeout_ms`, when shorter).
pub const HEALTH_DB_TIMEOUT: Duration = Duration::from_millis(800);

/// The health answer.
#[derive(Debug, Serialize)]
pub struct Health {
    /// `ok` or `degraded`.
    pub status: &'static str,
    /// The dependencies that are down (`database`); empty when healthy.
    pub down: Vec<&'static str>,
    /// Seconds since start-up.
    pub uptime_s: f64,
    /// Database backend and reachability.
    pub database: DatabaseHealth,
    /// The active policy's name and version.
    pub policy: String,
    /// The comfort model answering predictions.
    pub comfort_model: String,
    /// The service's version.
    pub version: &'static str,
}

/// Whether the database answers.
#[derive(Debug, Serialize)]
pub struct DatabaseHealth {
    /// `mysql` or `sqlite`.
    pub backend: &'static str,
    /// Whether `SELECT 1` succeeded in time.
    pub reachable: bool,
    /// What went wrong, when unreachable.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/health", get(health))
        .route("/metrics", get(metrics))
}

async fn health(State(state): State<Arc<AppState>>) -> impl IntoResponse {
    let wait = HEALTH_DB_TIMEOUT.min(Duration::from_millis(state.config.http.database_timeout_ms));
    let error = match tokio::time::timeout(wait, state.db.ping()).await {
        Ok(Ok(())) => None,
        Ok(Err(e)) => {
            tracing::warn!(error = %e, "health: the database refused the query");
            Some("the database refused the connection or the query".to_owned())
        }
        Err(_) => Some(format!(
            "the database did not answer within {} ms",
            wait.as_millis()
        )),
    };
    let reachable = error.is_none();
    let body = Health {
        status: if reachable { "ok" } else { "degraded" },
        down: if reachable { vec![] } else { vec!["database"] },
        uptime_s: state.started.elapsed().as_secs_f64(),
        database: DatabaseHealth {
            backend: state.db.backend().name(),
            reachable,
            error,
        },
        policy: state.policy.get().info().label(),
        comfort_model: state.comfort.model_name().to_owned(),
        version: env!("CARGO_PKG_VERSION"),
    };
    let status = if reachable {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (status, Json(body))
}

async fn metrics(State(state): State<Arc<AppState>>) -> impl IntoResponse {
    (
        [(
            header::CONTENT_TYPE,
            "application/openmetrics-text; version=1.0.0; charset=utf-8",
        )],
        state.metrics.render(),
    )
}
