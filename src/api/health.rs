//! `GET /health` (process and database) and `GET /metrics` (Prometheus text).

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::routing::get;
use axum::{Json, Router};
use serde::Serialize;

use crate::service::AppState;

/// The health answer.
#[derive(Debug, Serialize)]
pub struct Health {
    /// `ok` or `degraded`.
    pub status: &'static str,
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
    /// Whether `SELECT 1` succeeded.
    pub reachable: bool,
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/health", get(health))
        .route("/metrics", get(metrics))
}

async fn health(State(state): State<Arc<AppState>>) -> impl IntoResponse {
    let reachable = state.db.ping().await.is_ok();
    let body = Health {
        status: if reachable { "ok" } else { "degraded" },
        uptime_s: state.started.elapsed().as_secs_f64(),
        database: DatabaseHealth {
            backend: state.db.backend().name(),
            reachable,
        },
        policy: state.policy.get().info().label(),
        comfort_model: state.comfort.name().to_owned(),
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
