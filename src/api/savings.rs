//! `GET /savings`: the energy and comfort story of the run so far, in two parts that are kept
//! apart because they answer different questions.
//!
//! * **Measured**: what the fleet did, from the database, grouped by who decided each slot (the
//!   served policy, the fixed rule, fallbacks, simulator holds). A slot's electricity and the
//!   comfort it led to are read from the state row of the slot after. These are observations,
//!   but not a paired comparison: the controllers ran at different hours, with different weather
//!   and occupancy, and the fixed rule's counterfactual in the same hours is never observed.
//! * **Expected**: the active policy against the fixed rule on the same test days of the problem
//!   it was trained on, simulated when it was trained (`evaluation.json` of its policy directory,
//!   written by `train::PolicyDir`). A paired comparison, but of the simulated building the policy
//!   was trained for, not a measurement of this fleet.
//!
//! Measurement and verification practice (IPMVP) would model the baseline on the building's own
//! data; the service does not know the buildings it controls, so it does not pretend to.

use std::collections::BTreeMap;
use std::sync::Arc;

use axum::extract::State;
use axum::routing::get;
use axum::{Json, Router};
use serde::Serialize;

use super::error::{from_db, ApiError};
use super::fleet::SLOT_S;
use super::history::COMFORT_THRESHOLD;
use crate::service::policy;
use crate::service::AppState;
use crate::sim::bridge::{self, now_ms};
use crate::train::evaluation::ControllerFigures;
use crate::train::PolicyDir;

/// Slots in a day.
const SLOTS_PER_DAY: f64 = 86_400.0 / SLOT_S as f64;

/// The savings view (`Savings` in `openapi.yaml`).
#[derive(Debug, Serialize)]
pub struct Savings {
    /// When the answer was made, ms since the Unix epoch.
    pub generated_at_ms: i64,
    /// The active policy's `name@version`.
    pub active_policy: String,
    /// The comfort model behind the measured sensation.
    pub comfort_model: String,
    /// The comfort threshold D: a slot is comfortable when |sensation| ≤ D.
    pub comfort_threshold: f64,
    /// What the fleet did in this run, one entry per decider, the most slots first.
    pub measured: Vec<MeasuredController>,
    /// The active policy against the fixed rule in simulation; null when there is none to show.
    pub expected: Option<ExpectedSavings>,
    /// Why `expected` is null.
    pub expected_unavailable: Option<String>,
}

/// One decider's slots in this run (`MeasuredController` in `openapi.yaml`).
#[derive(Debug, Serialize, PartialEq)]
pub struct MeasuredController {
    /// Who decided (`setpoint.decided_by`): a policy's `name@version`, `fallback…`, `simulator-hold`.
    pub decided_by: String,
    /// Whether it is the active policy.
    pub active: bool,
    /// Whether it is the fixed rule (`fixed@…`).
    pub fixed_rule: bool,
    /// Zones it decided at least one slot of.
    pub zones: usize,
    /// Zone-slots it decided whose next state row has arrived.
    pub zone_slots: usize,
    /// HVAC electricity of those slots, kWh.
    pub hvac_kwh: f64,
    /// HVAC electricity per zone-day, kWh (48 zone-slots make a zone-day).
    pub kwh_per_zone_day: f64,
    /// Of them, slots with people present at their end.
    pub occupied_slots: usize,
    /// Mean |sensation| at the end of the occupied slots; null without one.
    pub mean_abs_sensation: Option<f64>,
    /// Share of the occupied slots with |sensation| above D; null without one.
    pub occupied_discomfort_share: Option<f64>,
    /// Mean ISO 7730 PPD at the end of the occupied slots, %; null without one.
    pub mean_ppd: Option<f64>,
}

/// The active policy against the fixed rule on test days (`ExpectedSavings` in `openapi.yaml`).
#[derive(Debug, Serialize)]
pub struct ExpectedSavings {
    /// The policy, `name@version`.
    pub policy: String,
    /// Test days simulated, the same for both controllers.
    pub test_days: usize,
    /// The fixed rule's temperature set-point, °C.
    pub fixed_t_set_c: f64,
    /// The fixed rule's humidity set-point, %.
    pub fixed_rh_set_pct: f64,
    /// The comfort threshold D of the policy's problem.
    pub threshold: f64,
    /// The comfort model of the policy's problem.
    pub comfort_model: Option<String>,
    /// The trained policy's figures.
    pub policy_figures: ExpectedFigures,
    /// The fixed rule's figures.
    pub fixed_figures: ExpectedFigures,
    /// Electricity saved against the fixed rule, % of the rule's (negative: the policy uses more).
    pub energy_saving_pct: f64,
}

/// One controller's simulated figures (`ExpectedFigures` in `openapi.yaml`).
#[derive(Debug, Serialize)]
pub struct ExpectedFigures {
    /// HVAC electricity over the test days, kWh.
    pub hvac_kwh: f64,
    /// HVAC electricity per day, kWh.
    pub kwh_per_day: f64,
    /// Mean |sensation| over the slots the comfort term counts.
    pub mean_abs_comfort: f64,
    /// Share of occupied slots with |sensation| above D.
    pub occupied_violation_share: f64,
    /// Mean PPD over occupied slots, %.
    pub mean_ppd: f64,
    /// Mean return per day.
    pub mean_reward: f64,
}

impl From<&ControllerFigures> for ExpectedFigures {
    fn from(f: &ControllerFigures) -> Self {
        Self {
            hvac_kwh: f.hvac_kwh,
            kwh_per_day: f.kwh_per_day,
            mean_abs_comfort: f.mean_abs_comfort,
            occupied_violation_share: f.occupied_violation_share,
            mean_ppd: f.mean_ppd,
            mean_reward: f.mean_reward,
        }
    }
}

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new().route("/savings", get(savings))
}

/// Comfort sums of one decider's occupied slots.
#[derive(Default)]
struct ComfortTally {
    sum_abs_sensation: f64,
    sensed: usize,
    uncomfortable: usize,
    sum_ppd: f64,
    ppds: usize,
}

async fn savings(State(state): State<Arc<AppState>>) -> Result<Json<Savings>, ApiError> {
    let totals = from_db(&state, bridge::answered_totals(&state.db)).await?;
    let occupied = from_db(&state, bridge::occupied_answered_slots(&state.db)).await?;
    let active = state.policy.get().info().clone();
    let active_label = active.label();
    let mut comfort: BTreeMap<&str, ComfortTally> = BTreeMap::new();
    for row in &occupied {
        let t = comfort.entry(row.setpoint.decided_by.as_str()).or_default();
        let (sensation, ppd) = state.comfort_at(&row.next);
        if let Some(s) = sensation {
            t.sensed += 1;
            t.sum_abs_sensation += s.abs();
            t.uncomfortable += usize::from(s.abs() > COMFORT_THRESHOLD);
        }
        if let Some(p) = ppd {
            t.ppds += 1;
            t.sum_ppd += p;
        }
    }
    let ratio = |a: f64, n: usize| (n > 0).then(|| a / n as f64);
    let empty = ComfortTally::default();
    let mut measured: Vec<MeasuredController> = totals
        .into_iter()
        .map(|t| {
            let c = comfort.get(t.decided_by.as_str()).unwrap_or(&empty);
            let zone_slots = usize::try_from(t.zone_slots).unwrap_or(0);
            MeasuredController {
                active: t.decided_by == active_label,
                fixed_rule: t.decided_by.starts_with("fixed@"),
                zones: usize::try_from(t.zones).unwrap_or(0),
                zone_slots,
                hvac_kwh: t.hvac_kwh,
                kwh_per_zone_day: t.hvac_kwh / (zone_slots as f64 / SLOTS_PER_DAY),
                occupied_slots: usize::try_from(t.occupied_slots).unwrap_or(0),
                mean_abs_sensation: ratio(c.sum_abs_sensation, c.sensed),
                occupied_discomfort_share: ratio(c.uncomfortable as f64, c.sensed),
                mean_ppd: ratio(c.sum_ppd, c.ppds),
                decided_by: t.decided_by,
            }
        })
        .collect();
    measured.sort_by(|a, b| {
        b.zone_slots
            .cmp(&a.zone_slots)
            .then(a.decided_by.cmp(&b.decided_by))
    });
    let (expected, expected_unavailable) = match recorded_evaluation(&state, &active).await {
        Ok(e) => (Some(e), None),
        Err(why) => (None, Some(why)),
    };
    Ok(Json(Savings {
        generated_at_ms: now_ms(),
        active_policy: active_label,
        comfort_model: state.comfort.model_name().to_owned(),
        comfort_threshold: COMFORT_THRESHOLD,
        measured,
        expected,
        expected_unavailable,
    }))
}

/// The active policy's recorded evaluation, or why there is none.
async fn recorded_evaluation(
    state: &AppState,
    active: &policy::PolicyInfo,
) -> Result<ExpectedSavings, String> {
    if active.kind == "fixed" {
        return Err(
            "the fixed rule is the active policy: there is no trained policy to compare with it".into(),
        );
    }
    let dirs = state.config.policy_search_dirs();
    let name = active.name.clone();
    let label = active.label();
    let read = tokio::task::spawn_blocking(move || {
        let found = policy::discover(&dirs).into_iter().find(|p| p.name == name)?;
        let dir = PolicyDir::new(&found.dir);
        Some((dir.read_evaluation(), dir.read_problem_if_present()))
    })
    .await
    .map_err(|e| format!("reading the policy directory stopped: {e}"))?;
    let Some((evaluation, problem)) = read else {
        return Err(format!(
            "the directory of {label} is no longer among the policy directories"
        ));
    };
    let evaluation = match evaluation {
        Ok(Some(e)) => e,
        Ok(None) => {
            return Err(format!(
                "the directory of {label} has no evaluation.json (trained before it was recorded, or stopped early)"
            ))
        }
        Err(e) => {
            tracing::warn!(error = %format!("{e:#}"), "an evaluation did not read");
            return Err(format!("the evaluation.json of {label} does not read"));
        }
    };
    Ok(ExpectedSavings {
        policy: label,
        test_days: evaluation.test_days,
        fixed_t_set_c: evaluation.fixed_t_set_c,
        fixed_rh_set_pct: evaluation.fixed_rh_set_pct,
        threshold: evaluation.threshold,
        comfort_model: problem.ok().flatten().map(|p| p.comfort),
        policy_figures: ExpectedFigures::from(&evaluation.policy),
        fixed_figures: ExpectedFigures::from(&evaluation.fixed),
        energy_saving_pct: evaluation.energy_saving_pct,
    })
}
