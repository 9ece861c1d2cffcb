//! The REST API (described in `openapi.yaml`). Each resource module returns its own router;
//! [`app`] merges them with the shared layers: body limit, timeout, metrics, and bearer-token
//! authentication on the routes that change anything; [`server`] runs it (`setpoint serve`). This
//! is the only module that knows HTTP: its bodies are its own types, mapped from the service's.

pub mod comfort;
pub mod dashboard;
pub mod error;
pub mod events;
pub mod fleet;
pub mod health;
pub mod history;
pub mod policies;
pub mod savings;
pub mod server;
pub mod setpoint;
pub mod training;
pub mod zones;

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::DefaultBodyLimit;
use axum::extract::{MatchedPath, Request, State};
use axum::http::{Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::Router;
use tower_http::timeout::TimeoutLayer;

use crate::service::metrics::{RequestLabels, RouteLabels};
use crate::service::AppState;
pub use error::ApiError;
pub use server::{serve, start, Running};

/// Every (method, path) operation the router serves; `openapi.yaml` describes exactly these (a
/// test checks both against each other and against the router).
pub const ROUTES: &[(&str, &str)] = &[
    ("POST", "/setpoint"),
    ("POST", "/setpoint/batch"),
    ("POST", "/comfort/predict"),
    ("GET", "/training"),
    ("POST", "/training"),
    ("GET", "/training/{id}"),
    ("DELETE", "/training/{id}"),
    ("GET", "/policies"),
    ("PUT", "/policies/active"),
    ("GET", "/zones"),
    ("GET", "/zones/{id}/history"),
    ("GET", "/fleet"),
    ("GET", "/savings"),
    ("GET", "/events"),
    ("GET", "/health"),
    ("GET", "/metrics"),
    ("GET", "/"),
    ("GET", "/assets/{file}"),
];

/// The whole API over `state`.
pub fn app(state: Arc<AppState>) -> Router {
    let protected = Router::new()
        .merge(policies::protected_router())
        .merge(training::protected_router())
        .route_layer(middleware::from_fn_with_state(Arc::clone(&state), require_token));
    Router::new()
        .merge(setpoint::router())
        .merge(comfort::router())
        .merge(policies::router())
        .merge(zones::router())
        .merge(fleet::router())
        .merge(savings::router())
        .merge(events::router())
        .merge(dashboard::router())
        .merge(training::router())
        .merge(health::router())
        .merge(protected)
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(Arc::clone(&state), record_metrics))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            Duration::from_millis(state.config.http.request_timeout_ms),
        ))
        // The limit applies where a body is read (`ValidJson`), which answers 413 with an `Error`
        // body whether the body is chunked or has a content-length.
        .layer(DefaultBodyLimit::max(state.config.http.body_limit_bytes))
        .with_state(state)
}

async fn not_found() -> ApiError {
    ApiError::NotFound("no such route".into())
}

/// The credentials a request presents (`Authorization: Bearer <token>`, the scheme in any case as
/// RFC 9110 allows).
fn bearer_token(headers: &axum::http::HeaderMap) -> Option<&str> {
    let value = headers.get(axum::http::header::AUTHORIZATION)?.to_str().ok()?;
    let (scheme, token) = value.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

/// Whether the request carries the configured bearer token.
pub fn has_valid_token(state: &AppState, headers: &axum::http::HeaderMap) -> bool {
    match (&state.config.api_token, bearer_token(headers)) {
        (Some(token), Some(candidate)) => token.matches(candidate),
        _ => false,
    }
}

/// Rejects a request without the configured bearer token with 401. A method the path does not
/// serve passes through to the router's 405.
async fn require_token(State(state): State<Arc<AppState>>, request: Request, next: Next) -> Response {
    let served = request.extensions().get::<MatchedPath>().is_some_and(|p| {
        ROUTES
            .iter()
            .any(|(m, path)| *path == p.as_str() && *m == request.method().as_str())
    });
    if !served {
        return next.run(request).await;
    }
    let Some(token) = &state.config.api_token else {
        return ApiError::Unauthorized(
            "this endpoint needs an API token, and none is configured (set SETPOINT_API_TOKEN)",
        )
        .into_response();
    };
    match bearer_token(request.headers()) {
        Some(candidate) if token.matches(candidate) => next.run(request).await,
        Some(_) => ApiError::Unauthorized("wrong bearer token").into_response(),
        None => ApiError::Unauthorized("missing bearer token (Authorization: Bearer …)").into_response(),
    }
}

/// Counts every request by route template, method and status, and records its latency.
async fn record_metrics(State(state): State<Arc<AppState>>, request: Request, next: Next) -> Response {
    let started = Instant::now();
    // Labels are the static route templates, so counting allocates nothing.
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .and_then(|p| ROUTES.iter().find(|(_, path)| *path == p.as_str()))
        .map_or("unmatched", |(_, path)| *path);
    let method = match *request.method() {
        Method::GET => "GET",
        Method::POST => "POST",
        Method::PUT => "PUT",
        Method::DELETE => "DELETE",
        _ => "other",
    };
    let response = next.run(request).await;
    state
        .metrics
        .latency
        .get_or_create(&RouteLabels { route })
        .observe(started.elapsed().as_secs_f64());
    state
        .metrics
        .requests
        .get_or_create(&RequestLabels {
            route,
            method,
            status: response.status().as_u16(),
        })
        .inc();
    response
}
