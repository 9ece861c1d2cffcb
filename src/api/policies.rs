//! `GET /policies` and `PUT /policies/active`: the policies the service can run, each with the
//! provenance its directory records (`train::PolicyDir::provenance`: seed, training hours, the
//! selection score, the expected saving), and swapping the active one without dropping a request.

use std::sync::Arc;

use axum::extract::State;
use axum::routing::{get, put};
use axum::{Json, Router};
use serde::{Deserialize, Serialize};

use super::error::{ApiError, ValidJson};
use crate::service::policy::{self, FixedPolicy};
use crate::service::AppState;
use crate::train::PolicyDir;

/// The policies.
#[derive(Debug, Serialize)]
pub struct PolicyList {
    /// The active policy.
    pub active: PolicyInfo,
    /// Every policy that can be activated by name.
    pub available: Vec<AvailablePolicy>,
}

/// A policy's identity (`PolicyInfo` in `openapi.yaml`).
#[derive(Debug, Clone, Serialize)]
pub struct PolicyInfo {
    /// Name (`fixed`, or the trained policy's directory name).
    pub name: String,
    /// Version (the trained policy's checksum or training time; the rule's set-points).
    pub version: String,
    /// Kind of agent (`fixed`, `ddpg`, `dqn`, `qlearning`, `sarsa`).
    pub kind: String,
    /// Optional features the policy needs beyond the four of the paper.
    pub features: Vec<String>,
}

impl From<&policy::PolicyInfo> for PolicyInfo {
    fn from(info: &policy::PolicyInfo) -> Self {
        Self {
            name: info.name.clone(),
            version: info.version.clone(),
            kind: info.kind.clone(),
            features: info.features.clone(),
        }
    }
}

/// A policy that can be activated.
#[derive(Debug, Serialize)]
pub struct AvailablePolicy {
    /// The name to pass to `PUT /policies/active`.
    pub name: String,
    /// Kind of agent.
    pub kind: String,
    /// Where it is stored (absent for the built-in rule, and without the bearer token: server
    /// paths are not for anonymous callers).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// The seed it was trained with, from its `problem.json` (absent for the built-in rule).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The comfort model of its reward, from its `problem.json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comfort: Option<String>,
    /// The optional state features it observes beyond the paper's four.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub features: Option<Vec<String>>,
    /// Simulated hours it was trained for, from its training curve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub training_hours: Option<f64>,
    /// Episodes it was trained for, from its training curve.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episodes: Option<u64>,
    /// The selection score of the deployed policy: its mean greedy return per validation
    /// (training) day, from its `selection.json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selection_score: Option<f64>,
    /// The episode after which the deployed policy was scored and chosen.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selection_episode: Option<u64>,
    /// Validation days each selection check scored.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_days: Option<u64>,
    /// Electricity it saved against the fixed rule on test days in simulation, %, from its
    /// `evaluation.json` (`GET /savings` has the whole evaluation of the active one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub expected_energy_saving_pct: Option<f64>,
}

impl AvailablePolicy {
    /// The built-in rule, which has no provenance.
    fn fixed_rule() -> Self {
        Self {
            name: "fixed".into(),
            kind: "fixed".into(),
            path: None,
            seed: None,
            comfort: None,
            features: None,
            training_hours: None,
            episodes: None,
            selection_score: None,
            selection_episode: None,
            validation_days: None,
            expected_energy_saving_pct: None,
        }
    }

    /// A trained policy with what its directory records about its training (a policy trained
    /// before a file existed lacks what that file holds).
    fn trained(found: policy::FoundPolicy, show_path: bool) -> Self {
        let provenance = match PolicyDir::new(&found.dir).provenance() {
            Ok(p) => Some(p),
            Err(e) => {
                tracing::warn!(policy = %found.name, error = %format!("{e:#}"), "a policy's provenance does not read");
                None
            }
        };
        let p = provenance.as_ref();
        let spec = p.and_then(|p| p.problem.as_ref());
        let selection = p.and_then(|p| p.selection.as_ref());
        let chosen = selection.and_then(|s| s.chosen);
        Self {
            path: show_path.then(|| found.dir.display().to_string()),
            seed: spec.map(|s| s.seed),
            comfort: spec.map(|s| s.comfort.clone()),
            features: spec.map(|s| crate::env::observation::feature_names(&s.problem.features)),
            training_hours: p.and_then(|p| p.training_hours()),
            episodes: p.and_then(|p| p.episodes).map(|e| e as u64),
            selection_score: chosen.map(|c| c.mean_return),
            selection_episode: chosen.map(|c| c.episode as u64),
            validation_days: selection.map(|s| s.validation_days.len() as u64),
            expected_energy_saving_pct: p.and_then(|p| p.evaluation.as_ref()).map(|e| e.energy_saving_pct),
            name: found.name,
            kind: found.kind,
        }
    }
}

/// Which policy to activate.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActivateRequest {
    /// A name from `GET /policies` (`fixed` for the built-in rule).
    pub name: String,
}

/// The open routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new().route("/policies", get(list))
}

/// The routes that need the bearer token.
pub fn protected_router() -> Router<Arc<AppState>> {
    Router::new().route("/policies/active", put(activate))
}

async fn list(State(state): State<Arc<AppState>>, headers: axum::http::HeaderMap) -> Json<PolicyList> {
    let show_paths = super::has_valid_token(&state, &headers);
    let dirs = state.config.policy_search_dirs();
    // The directories are read off the async workers: a training curve can be long.
    let trained = tokio::task::spawn_blocking(move || {
        policy::discover(&dirs)
            .into_iter()
            .map(|found| AvailablePolicy::trained(found, show_paths))
            .collect::<Vec<_>>()
    })
    .await
    .unwrap_or_default();
    let available = std::iter::once(AvailablePolicy::fixed_rule())
        .chain(trained)
        .collect();
    Json(PolicyList {
        active: PolicyInfo::from(state.policy.get().info()),
        available,
    })
}

async fn activate(
    State(state): State<Arc<AppState>>,
    ValidJson(request): ValidJson<ActivateRequest>,
) -> Result<Json<PolicyInfo>, ApiError> {
    let new: Box<dyn policy::Policy> = if request.name == "fixed" {
        Box::new(FixedPolicy::new(state.config.control.fixed_rule))
    } else {
        let found = policy::discover(&state.config.policy_search_dirs())
            .into_iter()
            .find(|p| p.name == request.name)
            .ok_or_else(|| {
                ApiError::NotFound(format!("no policy named {:?}; see GET /policies", request.name))
            })?;
        let dir = found.dir.clone();
        tokio::task::spawn_blocking(move || policy::load_trained(&dir))
            .await
            .map_err(|e| ApiError::Internal(e.into()))?
            .map_err(|e| ApiError::Conflict(format!("policy {:?} cannot be loaded: {e:#}", request.name)))?
    };
    let (info, label) = (PolicyInfo::from(new.info()), new.info().label());
    let old = state.policy.swap(new);
    state
        .events
        .publish(&crate::service::events::ServiceEvent::Policy { label: label.clone() });
    tracing::info!(from = %old.info().label(), to = %label, "active policy swapped");
    Ok(Json(info))
}
