//! Control policies as the service uses them: a batched, thread-safe decision from the bridge's
//! state features to set-points, swappable while requests are in flight.

use std::sync::Arc;

use arc_swap::ArcSwap;
use serde::{Deserialize, Serialize};

use crate::comfort::OutdoorAir;
use crate::sim::SetPoint;

/// What a policy sees of one zone at the start of a slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PolicyInput {
    /// Indoor air temperature, °C.
    pub t_in_c: f64,
    /// Indoor relative humidity, %.
    pub rh_in_pct: f64,
    /// Outdoor temperature, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// Local hour of day, 0..24, for policies that use it.
    pub hour_of_day: Option<f64>,
    /// People present, for policies that use it.
    pub occupants: Option<f64>,
}

impl PolicyInput {
    /// The outdoor air of the request, for the comfort model.
    pub fn outdoor(&self) -> OutdoorAir {
        OutdoorAir {
            t_c: self.t_out_c,
            rh_pct: self.rh_out_pct,
        }
    }
}

/// How a policy is named in answers, rows and `GET /policies`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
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

impl PolicyInfo {
    /// `name@version`, as written to `setpoint.decided_by`.
    pub fn label(&self) -> String {
        format!("{}@{}", self.name, self.version)
    }
}

/// Why a policy could not decide.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The input lacks a feature the policy needs.
    #[error("policy {policy} needs the feature {feature}")]
    MissingFeature {
        /// The policy.
        policy: String,
        /// The feature.
        feature: &'static str,
    },
    /// The model failed or produced a non-finite value.
    #[error("policy {policy} failed: {reason}")]
    Inference {
        /// The policy.
        policy: String,
        /// What happened.
        reason: String,
    },
}

/// A control policy the service can run.
pub trait Policy: Send + Sync {
    /// Its name and version.
    fn info(&self) -> &PolicyInfo;

    /// Set-points for each input, in order.
    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<SetPoint>, PolicyError>;
}

/// The fixed rule: the same set-points whatever the state (24 °C / 60 % by default).
#[derive(Debug, Clone)]
pub struct FixedPolicy {
    setpoint: SetPoint,
    info: PolicyInfo,
}

impl FixedPolicy {
    /// The rule with these set-points.
    pub fn new(setpoint: SetPoint) -> Self {
        let info = PolicyInfo {
            name: "fixed".into(),
            version: format!("{}C-{}pct", setpoint.t_set_c, setpoint.rh_set_pct),
            kind: "fixed".into(),
            features: Vec::new(),
        };
        Self { setpoint, info }
    }
}

impl Policy for FixedPolicy {
    fn info(&self) -> &PolicyInfo {
        &self.info
    }

    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<SetPoint>, PolicyError> {
        Ok(vec![self.setpoint; inputs.len()])
    }
}

/// The active policy, replaced atomically: a request that started with the old one finishes with
/// it, the next one gets the new one.
pub struct ActivePolicy {
    current: ArcSwap<Box<dyn Policy>>,
}

impl ActivePolicy {
    /// Starts with `policy`.
    pub fn new(policy: Box<dyn Policy>) -> Self {
        Self {
            current: ArcSwap::from_pointee(policy),
        }
    }

    /// The policy now active.
    pub fn get(&self) -> Arc<Box<dyn Policy>> {
        self.current.load_full()
    }

    /// Activates `policy`, returning the one it replaced.
    pub fn swap(&self, policy: Box<dyn Policy>) -> Arc<Box<dyn Policy>> {
        self.current.swap(Arc::new(policy))
    }
}

/// Clamps set-points to the configured bounds and, when `previous` is known, to the largest
/// change per slot.
pub fn constrain(
    sp: SetPoint,
    previous: Option<SetPoint>,
    control: &crate::config::ControlConfig,
) -> SetPoint {
    let (t_lo, t_hi) = control.t_set_range_c;
    let (h_lo, h_hi) = control.rh_set_range_pct;
    let mut t = if sp.t_set_c.is_finite() {
        sp.t_set_c.clamp(t_lo, t_hi)
    } else {
        control.fallback.t_set_c
    };
    let mut h = if sp.rh_set_pct.is_finite() {
        sp.rh_set_pct.clamp(h_lo, h_hi)
    } else {
        control.fallback.rh_set_pct
    };
    if let Some(prev) = previous {
        if let Some(dt) = control.max_t_change_per_slot_k {
            t = t.clamp(prev.t_set_c - dt, prev.t_set_c + dt);
        }
        if let Some(dh) = control.max_rh_change_per_slot_pct {
            h = h.clamp(prev.rh_set_pct - dh, prev.rh_set_pct + dh);
        }
    }
    SetPoint {
        t_set_c: t,
        rh_set_pct: h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ControlConfig;

    #[test]
    fn constrain_clamps_to_bounds_and_rate() {
        let mut control = ControlConfig::default();
        let sp = constrain(
            SetPoint {
                t_set_c: 40.0,
                rh_set_pct: 10.0,
            },
            None,
            &control,
        );
        assert_eq!((sp.t_set_c, sp.rh_set_pct), (30.0, 40.0));
        control.max_t_change_per_slot_k = Some(1.0);
        control.max_rh_change_per_slot_pct = Some(5.0);
        let prev = SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        };
        let sp = constrain(
            SetPoint {
                t_set_c: 28.0,
                rh_set_pct: 45.0,
            },
            Some(prev),
            &control,
        );
        assert_eq!((sp.t_set_c, sp.rh_set_pct), (25.0, 55.0));
        let nan = constrain(
            SetPoint {
                t_set_c: f64::NAN,
                rh_set_pct: 60.0,
            },
            None,
            &control,
        );
        assert_eq!(nan.t_set_c, control.fallback.t_set_c);
    }

    #[test]
    fn swapping_keeps_the_old_policy_alive_for_its_holders() {
        let active = ActivePolicy::new(Box::new(FixedPolicy::new(SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        })));
        let held = active.get();
        active.swap(Box::new(FixedPolicy::new(SetPoint {
            t_set_c: 26.0,
            rh_set_pct: 65.0,
        })));
        let input = PolicyInput {
            t_in_c: 25.0,
            rh_in_pct: 60.0,
            t_out_c: 30.0,
            rh_out_pct: 80.0,
            hour_of_day: None,
            occupants: None,
        };
        assert_eq!(held.decide(&[input]).unwrap()[0].t_set_c, 24.0);
        assert_eq!(active.get().decide(&[input]).unwrap()[0].t_set_c, 26.0);
    }
}

/// A trained policy found on disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FoundPolicy {
    /// Its directory name.
    pub name: String,
    /// Kind of agent.
    pub kind: String,
    /// Its directory.
    pub dir: std::path::PathBuf,
}

/// Trained policies in `dirs`: each directory (or sub-directory) that holds a policy checkpoint.
pub fn discover(dirs: &[std::path::PathBuf]) -> Vec<FoundPolicy> {
    let mut found = Vec::new();
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        let mut candidates: Vec<std::path::PathBuf> = std::iter::once(dir.clone())
            .chain(entries.flatten().map(|e| e.path()))
            .collect();
        candidates.sort();
        for candidate in candidates {
            if let Some(kind) = trained_kind(&candidate) {
                let name = candidate
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                found.push(FoundPolicy {
                    name,
                    kind,
                    dir: candidate,
                });
            }
        }
    }
    found
}

/// The kind of trained policy a directory holds, if any.
fn trained_kind(dir: &std::path::Path) -> Option<String> {
    if !dir.join(crate::cli::train::PROBLEM_FILE).is_file() {
        return None;
    }
    crate::agent::checkpoint_kind(dir).ok()
}

/// How a served agent computes its actions.
enum Inference {
    /// A lock-free copy of the greedy policy (DDPG's actor, outside libtorch).
    Frozen(Box<dyn crate::agent::frozen::GreedyPolicy>),
    /// The agent itself, one caller at a time.
    Locked(std::sync::Mutex<Box<dyn crate::agent::Agent>>),
}

/// A trained agent served as a policy: its checkpoint and the problem it was trained on (which
/// features it observes, which set-point bounds its actions map to).
pub struct AgentPolicy {
    inference: Inference,
    problem: crate::env::building::BuildingProblemConfig,
    info: PolicyInfo,
}

impl AgentPolicy {
    fn features(&self, input: &PolicyInput) -> Result<Vec<f32>, PolicyError> {
        let missing = |feature| PolicyError::MissingFeature {
            policy: self.info.name.clone(),
            feature,
        };
        let mut v = vec![
            input.t_in_c as f32,
            input.rh_in_pct as f32,
            input.t_out_c as f32,
            input.rh_out_pct as f32,
        ];
        if self.problem.features.hour_of_day {
            v.push(input.hour_of_day.ok_or_else(|| missing("hour_of_day"))? as f32);
        }
        if self.problem.features.occupancy {
            v.push(input.occupants.ok_or_else(|| missing("occupants"))? as f32);
        }
        Ok(v)
    }
}

impl Policy for AgentPolicy {
    fn info(&self) -> &PolicyInfo {
        &self.info
    }

    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<SetPoint>, PolicyError> {
        let observations = inputs
            .iter()
            .map(|i| self.features(i))
            .collect::<Result<Vec<_>, _>>()?;
        let actions = match &self.inference {
            Inference::Frozen(policy) => policy.act_batch(&observations),
            Inference::Locked(agent) => {
                let mut agent = agent.lock().map_err(|_| PolicyError::Inference {
                    policy: self.info.name.clone(),
                    reason: "an earlier inference panicked".into(),
                })?;
                observations.iter().map(|obs| agent.act(obs, false)).collect()
            }
        };
        let (t_lo, t_hi) = self.problem.t_set_bounds_c;
        let (h_lo, h_hi) = self.problem.rh_set_bounds_pct;
        actions
            .iter()
            .map(|action| {
                let (t, h) = (f64::from(action[0]), f64::from(action[1]));
                if !(t.is_finite() && h.is_finite()) {
                    return Err(PolicyError::Inference {
                        policy: self.info.name.clone(),
                        reason: format!("non-finite action {action:?}"),
                    });
                }
                Ok(SetPoint {
                    t_set_c: t.clamp(t_lo, t_hi),
                    rh_set_pct: h.clamp(h_lo, h_hi),
                })
            })
            .collect()
    }
}

/// Loads the trained policy stored in `dir` (written by `setpoint train`).
pub fn load_trained(dir: &std::path::Path) -> anyhow::Result<Box<dyn Policy>> {
    use anyhow::Context;
    let problem_path = dir.join(crate::cli::train::PROBLEM_FILE);
    let text = std::fs::read_to_string(&problem_path).with_context(|| {
        format!(
            "{} is not a trained policy: cannot read {}",
            dir.display(),
            problem_path.display()
        )
    })?;
    let record: crate::cli::train::ProblemRecord =
        serde_json::from_str(&text).with_context(|| format!("while parsing {}", problem_path.display()))?;
    if record.problem.features.forecast_slots > 0 {
        anyhow::bail!(
            "{} observes a weather forecast, which the service does not receive; serve a policy trained without --forecast-slots",
            dir.display()
        );
    }
    let agent = crate::agent::load_agent(dir)?;
    let kind = agent.name().to_owned();
    let checkpoint = std::fs::read(dir.join(crate::agent::CHECKPOINT_FILE)).unwrap_or_default();
    let digest = {
        use sha2::Digest;
        hex::encode(&sha2::Sha256::digest(&checkpoint)[..6])
    };
    let mut features = Vec::new();
    if record.problem.features.hour_of_day {
        features.push("hour_of_day".to_owned());
    }
    if record.problem.features.occupancy {
        features.push("occupants".to_owned());
    }
    let name = dir
        .file_name()
        .map_or_else(|| kind.clone(), |n| n.to_string_lossy().into_owned());
    Ok(Box::new(AgentPolicy {
        inference: match agent.freeze() {
            Some(frozen) => Inference::Frozen(frozen),
            None => Inference::Locked(std::sync::Mutex::new(agent)),
        },
        problem: record.problem,
        info: PolicyInfo {
            name,
            version: digest,
            kind,
            features,
        },
    }))
}
