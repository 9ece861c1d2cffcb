//! `POST /comfort/predict`: the comfort network's predicted sensation with PMV and PPD beside it.

use std::sync::Arc;

use axum::extract::State;
use axum::routing::post;
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use super::error::{check_range, ApiError, ValidJson};
use crate::comfort::pmv::{self, PmvError, RangePolicy};
use crate::comfort::{self, ComfortModel};
use crate::service::AppState;

/// Conditions to assess; the optional ones default to the service's comfort defaults.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComfortRequest {
    /// Air temperature, °C.
    pub ta: f64,
    /// Relative humidity, %.
    pub rh: f64,
    /// Mean radiant temperature, °C (default: the air temperature).
    pub tr: Option<f64>,
    /// Relative air speed, m/s.
    pub vel: Option<f64>,
    /// Metabolic rate, met.
    pub met: Option<f64>,
    /// Clothing insulation, clo.
    pub clo: Option<f64>,
    /// Outdoor air temperature, °C; required when the comfort network takes it.
    pub t_out: Option<f64>,
    /// Outdoor relative humidity, %; required when the comfort network takes it.
    pub rh_out: Option<f64>,
    /// Compute PMV outside the ISO 7730 validity ranges instead of answering 422.
    #[serde(default)]
    pub allow_out_of_range: bool,
}

/// The predictions.
#[derive(Debug, Clone, Serialize)]
pub struct ComfortResponse {
    /// The comfort network's predicted thermal sensation (−3..+3); null without a network.
    pub sensation: Option<f64>,
    /// Whether the inputs lie in the network's training support (`docs/comfort.md`); null
    /// without a network or when its file records no support.
    pub in_support: Option<bool>,
    /// Fanger's predicted mean vote (ISO 7730).
    pub pmv: f64,
    /// Predicted percentage of dissatisfied, %.
    pub ppd: f64,
    /// The inputs used, defaults filled in.
    pub inputs: ComfortInputs,
}

/// The inputs a prediction used (`ComfortInputs` in `openapi.yaml`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ComfortInputs {
    /// Air temperature, °C.
    pub ta_c: f64,
    /// Mean radiant temperature, °C.
    pub tr_c: f64,
    /// Relative humidity, %.
    pub rh_pct: f64,
    /// Relative air speed, m/s.
    pub vel_m_s: f64,
    /// Metabolic rate, met.
    pub met: f64,
    /// Clothing insulation, clo.
    pub clo: f64,
    /// Outdoor air temperature, °C, when the request gave it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_out_c: Option<f64>,
    /// Outdoor relative humidity, %, when the request gave it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rh_out_pct: Option<f64>,
}

impl From<&comfort::ComfortInputs> for ComfortInputs {
    fn from(inputs: &comfort::ComfortInputs) -> Self {
        Self {
            ta_c: inputs.ta_c,
            tr_c: inputs.tr_c,
            rh_pct: inputs.rh_pct,
            vel_m_s: inputs.vel_m_s,
            met: inputs.met,
            clo: inputs.clo,
            t_out_c: inputs.t_out_c,
            rh_out_pct: inputs.rh_out_pct,
        }
    }
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new().route("/comfort/predict", post(predict))
}

async fn predict(
    State(state): State<Arc<AppState>>,
    ValidJson(r): ValidJson<ComfortRequest>,
) -> Result<Json<ComfortResponse>, ApiError> {
    let defaults = state.comfort.config();
    let ta = check_range("ta", r.ta, -20.0, 60.0, "°C")?;
    let inputs = comfort::ComfortInputs {
        ta_c: ta,
        tr_c: check_range("tr", r.tr.unwrap_or(ta), -20.0, 80.0, "°C")?,
        rh_pct: check_range("rh", r.rh, 0.0, 100.0, "%")?,
        vel_m_s: check_range("vel", r.vel.unwrap_or(defaults.vel_m_s), 0.0, 5.0, "m/s")?,
        met: check_range("met", r.met.unwrap_or(defaults.met), 0.5, 6.0, "met")?,
        clo: check_range("clo", r.clo.unwrap_or(defaults.clo), 0.0, 3.0, "clo")?,
        t_out_c: r
            .t_out
            .map(|t| check_range("t_out", t, -60.0, 60.0, "°C"))
            .transpose()?,
        rh_out_pct: r
            .rh_out
            .map(|rh| check_range("rh_out", rh, 0.0, 100.0, "%"))
            .transpose()?,
    };
    if let Some(input) = state
        .comfort_net
        .as_ref()
        .and_then(|net| net.missing_input(&inputs))
    {
        return Err(ApiError::invalid(
            input.name,
            format!(
                "the comfort network takes the {}; send {} ({})",
                input.what, input.name, input.unit
            ),
        ));
    }
    let policy = if r.allow_out_of_range {
        RangePolicy::AllowOutOfRange
    } else {
        RangePolicy::Enforce
    };
    let indices = pmv::pmv_ppd(&inputs, policy).map_err(|e| match e {
        PmvError::OutOfRange {
            input,
            value,
            min,
            max,
            unit,
        } => ApiError::invalid(
            input,
            format!(
                "{value} is outside the ISO 7730:2005 range {min}..{max} {unit}; \
                 send \"allow_out_of_range\": true to compute anyway"
            ),
        ),
        PmvError::InvalidValue { input, value } => {
            ApiError::invalid(input, format!("{value} is not a usable value"))
        }
        other => ApiError::Internal(other.into()),
    })?;
    let sensation = state
        .comfort_net
        .as_ref()
        .map(|net| net.sensation(&inputs))
        .filter(|s| s.is_finite());
    let in_support = state
        .comfort_net
        .as_ref()
        .and_then(|net| net.support_check(&inputs))
        .map(|check| check.in_support);
    Ok(Json(ComfortResponse {
        sensation,
        in_support,
        pmv: indices.pmv,
        ppd: indices.ppd,
        inputs: ComfortInputs::from(&inputs),
    }))
}
