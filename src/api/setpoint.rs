//! `POST /setpoint` and `POST /setpoint/batch`: the active policy's set-points for a zone's state.

use std::sync::Arc;

use axum::extract::State;
use axum::routing::post;
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use super::error::{check_range, ApiError, ValidJson};
use crate::service::policy::{constrain, Decision, PolicyInput};
use crate::service::AppState;

/// The state of one zone.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointRequest {
    /// Indoor air temperature, °C.
    pub t_in: f64,
    /// Indoor relative humidity, %.
    pub rh_in: f64,
    /// Outdoor temperature, °C.
    pub t_out: f64,
    /// Outdoor relative humidity, %.
    pub rh_out: f64,
    /// Local hour of day (for policies that use it).
    pub hour_of_day: Option<f64>,
    /// People present (for policies that use it).
    pub occupants: Option<f64>,
    /// Whether the day is a working day of the occupancy schedule, Monday to Friday (for policies
    /// that use it).
    pub workday: Option<bool>,
    /// Mean radiant temperature, °C (for policies that use it).
    pub t_mrt: Option<f64>,
    /// The zone, to apply the per-slot change limit against its previous answer (null: none).
    /// Naming one needs the bearer token: the zone's memory is shared state.
    pub zone: Option<String>,
}

/// Many zones in one request.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// One state per zone.
    pub requests: Vec<SetpointRequest>,
}

/// The policy that answered.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyRef {
    /// Its name.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// Set-points for one zone.
#[derive(Debug, Clone, Serialize)]
pub struct SetpointResponse {
    /// Temperature set-point, °C.
    pub t_set: f64,
    /// Relative-humidity set-point, %.
    pub rh_set: f64,
    /// Whether the HVAC should run (false: the policy switches it off).
    pub hvac_on: bool,
    /// Predicted thermal sensation at the zone's current conditions on the seven-point scale,
    /// clamped to −3..+3 (PMV extrapolates beyond it, where it no longer means a vote); null if
    /// the model gave no finite value.
    pub comfort: Option<f64>,
    /// The comfort model that predicted it.
    pub comfort_model: String,
    /// The policy that decided.
    pub policy: PolicyRef,
    /// The zone, when the request named one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zone: Option<String>,
}

/// Answers for many zones, in request order.
#[derive(Debug, Clone, Serialize)]
pub struct BatchResponse {
    /// One answer per request.
    pub results: Vec<SetpointResponse>,
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/setpoint", post(single))
        .route("/setpoint/batch", post(batch))
}

/// A request that names a zone changes what later requests for that zone get (the per-slot
/// change limit's baseline), so it needs the bearer token; zones the bridge loop controls are
/// not affected either way (it keeps its own memory of them).
fn check_zone_access(
    state: &AppState,
    headers: &axum::http::HeaderMap,
    requests: &[SetpointRequest],
) -> Result<(), ApiError> {
    if requests.iter().any(|r| r.zone.is_some()) && !super::has_valid_token(state, headers) {
        return Err(ApiError::Unauthorized(
            "naming a zone keeps its last answer for the per-slot change limit and needs the bearer token; leave zone out otherwise",
        ));
    }
    Ok(())
}

async fn single(
    State(state): State<Arc<AppState>>,
    headers: axum::http::HeaderMap,
    ValidJson(request): ValidJson<SetpointRequest>,
) -> Result<Json<SetpointResponse>, ApiError> {
    let input = parse(&request, "")?;
    check_zone_access(&state, &headers, std::slice::from_ref(&request))?;
    let mut answers = answer(&state, &[input], std::slice::from_ref(&request))?;
    Ok(Json(answers.pop().expect("one answer per request")))
}

async fn batch(
    State(state): State<Arc<AppState>>,
    headers: axum::http::HeaderMap,
    ValidJson(batch): ValidJson<BatchRequest>,
) -> Result<Json<BatchResponse>, ApiError> {
    let max = state.config.http.max_batch;
    if batch.requests.is_empty() || batch.requests.len() > max {
        return Err(ApiError::invalid(
            "requests",
            format!("needs 1 to {max} zones, got {}", batch.requests.len()),
        ));
    }
    let inputs = batch
        .requests
        .iter()
        .enumerate()
        .map(|(i, r)| parse(r, &format!("requests[{i}].")))
        .collect::<Result<Vec<_>, _>>()?;
    check_zone_access(&state, &headers, &batch.requests)?;
    Ok(Json(BatchResponse {
        results: answer(&state, &inputs, &batch.requests)?,
    }))
}

/// Checks every field and builds the policy's input.
fn parse(r: &SetpointRequest, prefix: &str) -> Result<PolicyInput, ApiError> {
    // Field names are built only for batch entries; a single request names them as they are.
    let f = |name: &'static str| -> std::borrow::Cow<'static, str> {
        if prefix.is_empty() {
            name.into()
        } else {
            format!("{prefix}{name}").into()
        }
    };
    if let Some(zone) = &r.zone {
        if zone.is_empty() || zone.chars().count() > 64 {
            return Err(ApiError::invalid(f("zone"), "must be 1 to 64 characters"));
        }
    }
    Ok(PolicyInput {
        t_in_c: check_range(&f("t_in"), r.t_in, -10.0, 60.0, "°C")?,
        rh_in_pct: check_range(&f("rh_in"), r.rh_in, 0.0, 100.0, "%")?,
        t_out_c: check_range(&f("t_out"), r.t_out, -60.0, 60.0, "°C")?,
        rh_out_pct: check_range(&f("rh_out"), r.rh_out, 0.0, 100.0, "%")?,
        hour_of_day: r
            .hour_of_day
            .map(|h| check_range(&f("hour_of_day"), h, 0.0, 24.0, "h"))
            .transpose()?,
        occupants: r
            .occupants
            .map(|n| check_range(&f("occupants"), n, 0.0, 100_000.0, "people"))
            .transpose()?,
        workday: r.workday,
        t_mrt_c: r
            .t_mrt
            .map(|t| check_range(&f("t_mrt"), t, -10.0, 60.0, "°C"))
            .transpose()?,
    })
}

fn answer(
    state: &AppState,
    inputs: &[PolicyInput],
    requests: &[SetpointRequest],
) -> Result<Vec<SetpointResponse>, ApiError> {
    let policy = state.policy.get();
    let info = policy.info();
    let control = &state.config.control;
    let (decided, fallback) = match policy.decide(inputs) {
        Ok(sps) if sps.len() == inputs.len() => (sps, false),
        Ok(_) | Err(_) => (vec![Decision::on(control.fallback); inputs.len()], true),
    };
    state
        .metrics
        .decided("api", fallback.then_some("inference"), inputs.len() as u64);
    // The per-zone history is locked only by requests that name a zone.
    let mut last = requests.iter().any(|r| r.zone.is_some()).then(|| {
        state
            .last_api_setpoints
            .lock()
            .expect("the lock is never poisoned")
    });
    Ok(inputs
        .iter()
        .zip(decided)
        .zip(requests)
        .map(|((input, decision), request)| {
            let sp = decision.setpoint;
            let sp = match (&request.zone, last.as_mut()) {
                (Some(zone), Some(last)) => {
                    let sp = constrain(sp, last.get(zone), control);
                    last.insert(zone, sp);
                    sp
                }
                _ => constrain(sp, None, control),
            };
            let comfort = state
                .comfort
                .sensation(input.t_in_c, input.rh_in_pct, None, input.outdoor());
            let comfort = comfort.is_finite().then(|| comfort.clamp(-3.0, 3.0));
            SetpointResponse {
                t_set: sp.t_set_c,
                rh_set: sp.rh_set_pct,
                hvac_on: decision.hvac_on,
                comfort,
                comfort_model: state.comfort.model_name().to_owned(),
                policy: PolicyRef {
                    name: if fallback {
                        "fallback".into()
                    } else {
                        info.name.clone()
                    },
                    version: info.version.clone(),
                },
                zone: request.zone.clone(),
            }
        })
        .collect())
}
