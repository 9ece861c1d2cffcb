//! `GET /policies` and `PUT /policies/active`: the policies the service can run, and swapping the
//! active one without dropping a request.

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
    let mut available = vec![AvailablePolicy {
        name: "fixed".into(),
        kind: "fixed".into(),
        path: None,
        seed: None,
        comfort: None,
        features: None,
    }];
    for found in policy::discover(&state.config.policy_search_dirs()) {
        // Provenance, where the directory records it (a policy trained before problem.json
        // existed has none).
        let spec = PolicyDir::new(&found.dir)
            .read_problem_if_present()
            .ok()
            .flatten();
        available.push(AvailablePolicy {
            name: found.name,
            kind: found.kind,
            path: show_paths.then(|| found.dir.display().to_string()),
            seed: spec.as_ref().map(|s| s.seed),
            comfort: spec.as_ref().map(|s| s.comfort.clone()),
            features: spec
                .as_ref()
                .map(|s| crate::env::observation::feature_names(&s.problem.features)),
        });
    }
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
