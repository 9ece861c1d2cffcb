//! Control policies as the service uses them: a batched, thread-safe decision from the bridge's
//! state features to set-points and the HVAC switch, swappable while requests are in flight.

use std::sync::Arc;

use arc_swap::ArcSwap;
use serde::{Deserialize, Serialize};

use crate::env::observation::{action_command, action_setpoint, feature_names, observation_vector};
use crate::sim::SetPoint;
use crate::train::PolicyDir;

pub use crate::env::observation::PolicyInput;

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

/// What a policy decides for one zone and slot: the set-points, and whether the HVAC runs
/// (tracking them) or is off (the zone floats; the set-points are then what it would track).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The set-points.
    pub setpoint: SetPoint,
    /// Whether the HVAC runs.
    pub hvac_on: bool,
}

impl Decision {
    /// The HVAC tracking `setpoint`.
    pub fn on(setpoint: SetPoint) -> Self {
        Self {
            setpoint,
            hvac_on: true,
        }
    }
}

/// A control policy the service can run.
pub trait Policy: Send + Sync {
    /// Its name and version.
    fn info(&self) -> &PolicyInfo;

    /// A decision for each input, in order.
    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<Decision>, PolicyError>;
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

    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<Decision>, PolicyError> {
        Ok(vec![Decision::on(self.setpoint); inputs.len()])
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
/// change per slot; then, when the humidity limit is enforced, the humidity set-point to the
/// highest one that keeps air at the temperature set-point within the limit, less a margin for a
/// room held a little off its set-points ([`crate::env::humidity::HumidityLimit::clamp_rh_set_pct_at`], as the problem
/// clamps it in training; safety before rate).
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
    if control.enforce_humidity_limit {
        h = h.min(
            control
                .humidity_limit
                .clamp_rh_set_pct_at(t, crate::sim::psychro::STANDARD_PRESSURE_PA),
        );
    }
    SetPoint {
        t_set_c: t,
        rh_set_pct: h,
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

/// Trained policies in `dirs`: each directory (or sub-directory) that holds a policy checkpoint,
/// each found once; the first of two with the same name wins (names are what
/// `PUT /policies/active` takes).
pub fn discover(dirs: &[std::path::PathBuf]) -> Vec<FoundPolicy> {
    let mut found: Vec<FoundPolicy> = Vec::new();
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        let mut candidates: Vec<std::path::PathBuf> = std::iter::once(dir.clone())
            .chain(entries.flatten().map(|e| e.path()))
            .collect();
        candidates.sort();
        for candidate in candidates {
            let policy = PolicyDir::new(&candidate);
            let name = policy.name_or("");
            if found.iter().any(|f| f.dir == candidate || f.name == name) {
                continue;
            }
            if let Some(kind) = policy.trained_kind() {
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
    /// The observation vector, built as in training.
    fn features(&self, input: &PolicyInput) -> Result<Vec<f32>, PolicyError> {
        observation_vector(&self.problem.features, input, &[]).map_err(|e| PolicyError::MissingFeature {
            policy: self.info.name.clone(),
            feature: e.0,
        })
    }
}

impl Policy for AgentPolicy {
    fn info(&self) -> &PolicyInfo {
        &self.info
    }

    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<Decision>, PolicyError> {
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
        let (t, rh) = (self.problem.t_set_bounds_c, self.problem.rh_set_bounds_pct);
        Ok(actions
            .iter()
            .map(|action| Decision {
                setpoint: action_setpoint(t, rh, action),
                hvac_on: action_command(t, rh, self.problem.hvac_off_action, action).is_some(),
            })
            .collect())
    }
}

/// Loads the trained policy stored in `dir` (a [`PolicyDir`] written by training).
pub fn load_trained(dir: &std::path::Path) -> anyhow::Result<Box<dyn Policy>> {
    let policy_dir = PolicyDir::new(dir);
    let spec = policy_dir.read_problem()?;
    if spec.problem.features.forecast_slots > 0 {
        anyhow::bail!(
            "{} observes a weather forecast, which the service does not receive; serve a policy trained without --forecast-slots",
            dir.display()
        );
    }
    let agent = policy_dir.load_agent()?;
    let kind = agent.name().to_owned();
    Ok(Box::new(AgentPolicy {
        inference: match agent.freeze() {
            Some(frozen) => Inference::Frozen(frozen),
            None => Inference::Locked(std::sync::Mutex::new(agent)),
        },
        info: PolicyInfo {
            name: policy_dir.name_or(&kind),
            version: policy_dir.version(),
            kind,
            features: feature_names(&spec.problem.features),
        },
        problem: spec.problem,
    }))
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

    /// The served path (a state row's fields, the served policy's observation and action
    /// mapping) gives what the training path (the simulator's observation, the problem's
    /// features and set-points) gives, for every optional feature and for non-finite actions.
    #[test]
    fn serving_sees_and_acts_as_training_does() {
        use crate::env::building::{test_problem, BuildingProblemConfig, Features};
        let config = BuildingProblemConfig {
            features: Features {
                hour_of_day: true,
                occupancy: true,
                workday: true,
                radiant_temperature: true,
                forecast_slots: 0,
            },
            hvac_off_action: true,
            ..BuildingProblemConfig::default()
        };
        let mut problem = test_problem(config.clone());
        problem.reset_to_day(3);
        for _ in 0..20 {
            // Step into the working day, so that occupants are present.
            crate::env::Environment::step(&mut problem, &[23.0, 55.0]);
        }
        let obs = *problem.current();
        assert!(obs.occupants > 0);
        // The state as the bridge loop reads it from a `zone_state` row.
        let served_input = PolicyInput {
            t_in_c: obs.t_in_c,
            rh_in_pct: obs.rh_in_pct,
            t_out_c: obs.t_out_c,
            rh_out_pct: obs.rh_out_pct,
            hour_of_day: Some(obs.hour_of_day),
            occupants: Some(obs.occupants as f64),
            workday: Some(obs.weekday < 5),
            t_mrt_c: Some(obs.t_mrt_c),
        };
        for action in [
            vec![f32::NAN, 55.0],
            vec![24.0, f32::NAN],
            vec![f32::INFINITY, f32::NEG_INFINITY],
            vec![99.0, -5.0],
            vec![25.5, 62.5],
            vec![25.5, 62.5, -0.5],
            vec![25.5, 62.5, 0.5],
            vec![25.5, 62.5, f32::NAN],
        ] {
            let policy = AgentPolicy {
                inference: Inference::Locked(std::sync::Mutex::new(Box::new(
                    crate::agent::fixed::FixedRule::new(action.clone()),
                ))),
                problem: config.clone(),
                info: FixedPolicy::new(crate::config::ControlConfig::default().fallback).info,
            };
            assert_eq!(policy.features(&served_input).unwrap(), problem.features(&obs));
            let served = policy.decide(&[served_input]).unwrap()[0];
            let trained = problem.setpoint(&action);
            assert_eq!(
                (served.setpoint.t_set_c, served.setpoint.rh_set_pct),
                (trained.t_set_c, trained.rh_set_pct),
                "{action:?}"
            );
            assert_eq!(served.hvac_on, problem.command(&action).is_some(), "{action:?}");
        }
        let no_hour = PolicyInput {
            hour_of_day: None,
            ..served_input
        };
        let policy = AgentPolicy {
            inference: Inference::Locked(std::sync::Mutex::new(Box::new(
                crate::agent::fixed::FixedRule::new(vec![24.0, 60.0]),
            ))),
            problem: config,
            info: FixedPolicy::new(crate::config::ControlConfig::default().fallback).info,
        };
        assert!(matches!(
            policy.decide(&[no_hour]),
            Err(PolicyError::MissingFeature {
                feature: "hour_of_day",
                ..
            })
        ));
    }

    #[test]
    fn humidity_set_points_are_clamped_to_the_limit_unless_told_otherwise() {
        let mut control = ControlConfig::default();
        let humid = SetPoint {
            t_set_c: 26.0,
            rh_set_pct: 80.0,
        };
        let sp = constrain(humid, None, &control);
        assert_eq!(sp.t_set_c, 26.0);
        assert!(sp.rh_set_pct < 65.0, "{sp:?}");
        let w = crate::sim::psychro::humidity_ratio(26.0, sp.rh_set_pct / 100.0, 101_325.0);
        assert!(w <= 0.012 + 1e-9, "{w}");
        // The margin keeps the room within the limit when it ends a slot a little warmer, or a
        // little more humid, than its set-points.
        for (t, rh) in [(26.3, sp.rh_set_pct), (26.0, sp.rh_set_pct + 0.9)] {
            let w = crate::sim::psychro::humidity_ratio(t, rh / 100.0, 101_325.0);
            assert!(!control.humidity_limit.is_exceeded(w, rh), "{t} °C, {rh} %: {w}");
        }
        // The clamp wins over the rate limit.
        control.max_rh_change_per_slot_pct = Some(1.0);
        let previous = SetPoint {
            t_set_c: 26.0,
            rh_set_pct: 79.0,
        };
        assert!(constrain(humid, Some(previous), &control).rh_set_pct < 65.0);
        // Cool, dry set-points pass unchanged.
        let dry = SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 55.0,
        };
        assert_eq!(constrain(dry, None, &control), dry);
        control.enforce_humidity_limit = false;
        control.max_rh_change_per_slot_pct = None;
        assert_eq!(constrain(humid, None, &control).rh_set_pct, 80.0);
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
            workday: None,
            t_mrt_c: None,
        };
        assert_eq!(held.decide(&[input]).unwrap()[0].setpoint.t_set_c, 24.0);
        assert_eq!(active.get().decide(&[input]).unwrap()[0].setpoint.t_set_c, 26.0);
    }
}
