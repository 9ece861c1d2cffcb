//! The comfort term of the controller: a comfort model evaluated at the zone's air temperature and
//! humidity, with the occupant-side inputs fixed to documented defaults.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{ComfortInputs, ComfortModel};

/// The inputs the zone state does not supply, with the values assumed for office occupants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlComfortConfig {
    /// Relative air speed, m/s: still indoor air.
    pub vel_m_s: f64,
    /// Metabolic rate, met: seated office work.
    pub met: f64,
    /// Clothing insulation, clo: light summer clothing.
    pub clo: f64,
}

impl Default for ControlComfortConfig {
    fn default() -> Self {
        Self {
            vel_m_s: 0.1,
            met: 1.1,
            clo: 0.5,
        }
    }
}

/// The outdoor air at the time: comfort networks trained on it take its temperature
/// (`t_out`) and humidity (`rh_out`); PMV ignores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutdoorAir {
    /// Air temperature, °C.
    pub t_c: f64,
    /// Relative humidity, %.
    pub rh_pct: f64,
}

/// Φ(T_in, H_in, [T_r], T_out, H_out): the thermal sensation the controller penalizes.
#[derive(Clone)]
pub struct ControlComfort {
    model: Arc<dyn ComfortModel>,
    config: ControlComfortConfig,
}

impl std::fmt::Debug for ControlComfort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControlComfort")
            .field("model", &self.model.name())
            .field("config", &self.config)
            .finish()
    }
}

impl ControlComfort {
    /// Wraps a comfort model with the given defaults.
    pub fn new(model: Arc<dyn ComfortModel>, config: ControlComfortConfig) -> Self {
        Self { model, config }
    }

    /// The wrapped model's name.
    pub fn model_name(&self) -> &str {
        self.model.name()
    }

    /// The defaults in use.
    pub fn config(&self) -> &ControlComfortConfig {
        &self.config
    }

    /// The comfort inputs for a zone state and the outdoor air; the mean radiant temperature
    /// equals the air temperature when the caller has none.
    pub fn inputs(
        &self,
        t_in_c: f64,
        rh_in_pct: f64,
        tr_c: Option<f64>,
        outdoor: OutdoorAir,
    ) -> ComfortInputs {
        ComfortInputs {
            ta_c: t_in_c,
            tr_c: tr_c.unwrap_or(t_in_c),
            rh_pct: rh_in_pct,
            vel_m_s: self.config.vel_m_s,
            met: self.config.met,
            clo: self.config.clo,
            t_out_c: Some(outdoor.t_c),
            rh_out_pct: Some(outdoor.rh_pct),
        }
    }

    /// Predicted thermal sensation for a zone state and the outdoor air.
    pub fn sensation(&self, t_in_c: f64, rh_in_pct: f64, tr_c: Option<f64>, outdoor: OutdoorAir) -> f64 {
        self.model
            .sensation(&self.inputs(t_in_c, rh_in_pct, tr_c, outdoor))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::Pmv;

    #[test]
    fn defaults_are_the_documented_ones() {
        let config: ControlComfortConfig = serde_json::from_str("{}").unwrap();
        assert_eq!(
            config,
            ControlComfortConfig {
                vel_m_s: 0.1,
                met: 1.1,
                clo: 0.5
            }
        );
        let config: ControlComfortConfig = serde_json::from_str(r#"{"clo": 1.0}"#).unwrap();
        assert_eq!(config.clo, 1.0);
        assert_eq!(config.met, 1.1);
    }

    #[test]
    fn radiant_temperature_defaults_to_air_temperature() {
        let comfort = ControlComfort::new(Arc::new(Pmv), ControlComfortConfig::default());
        let outdoor = OutdoorAir {
            t_c: 30.0,
            rh_pct: 80.0,
        };
        assert_eq!(comfort.inputs(24.0, 50.0, None, outdoor).tr_c, 24.0);
        assert_eq!(comfort.inputs(24.0, 50.0, Some(27.0), outdoor).tr_c, 27.0);
        let inputs = comfort.inputs(24.0, 50.0, None, outdoor);
        assert_eq!((inputs.t_out_c, inputs.rh_out_pct), (Some(30.0), Some(80.0)));
        let same = comfort.sensation(24.0, 50.0, None, outdoor);
        let explicit = comfort.sensation(24.0, 50.0, Some(24.0), outdoor);
        assert_eq!(same, explicit);
        assert!(comfort.sensation(24.0, 50.0, Some(28.0), outdoor) > same);
        assert_eq!(comfort.model_name(), "pmv");
    }
}
