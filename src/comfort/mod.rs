//! Thermal comfort: the models that map indoor conditions to a thermal sensation on the ASHRAE
//! seven-point scale (−3 cold … +3 hot), which the controller's reward penalizes beyond a threshold.
//!
//! [`pmv`] is Fanger's model as ISO 7730:2005 states it; [`dataset`] loads the ASHRAE Global
//! Thermal Comfort Database II the data-driven models learn from; [`bayes_net`] is the
//! Bayesian-regularized network the controller uses; [`control`] evaluates a model at a zone's
//! state for the controller's reward; [`monotonicity`] checks a model's directions on a grid.

pub mod baselines;
pub mod bayes_net;
pub mod control;
pub mod dataset;
pub mod evaluate;
pub mod monotonicity;
pub mod plots;
pub mod pmv;

pub use bayes_net::BayesNet;
pub use control::{ControlComfort, ControlComfortConfig, OutdoorAir};
pub use pmv::Pmv;

/// A value given to a comfort computation that it cannot accept; the command line exits with
/// status 2 on it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {input}: {reason}")]
pub struct InvalidInput {
    /// The input's name.
    pub input: String,
    /// What is wrong with it.
    pub reason: String,
}

/// The six inputs every comfort model takes, in the units of the ASHRAE Global Thermal Comfort
/// Database II, and the outdoor air's temperature and humidity for the models that also take them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// Outdoor air temperature at the time, °C, where known. PMV ignores it; a comfort network
    /// trained with it as an input (`t_out`) needs it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_out_c: Option<f64>,
    /// Outdoor relative humidity at the time, %, where known. PMV ignores it; a comfort network
    /// trained with it as an input (`rh_out`) needs it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rh_out_pct: Option<f64>,
}

impl ComfortInputs {
    /// The six indoor inputs, with the outdoor air unknown.
    pub fn indoors(ta_c: f64, tr_c: f64, rh_pct: f64, vel_m_s: f64, met: f64, clo: f64) -> ComfortInputs {
        ComfortInputs {
            ta_c,
            tr_c,
            rh_pct,
            vel_m_s,
            met,
            clo,
            t_out_c: None,
            rh_out_pct: None,
        }
    }

    /// The six indoor inputs by the names the command line and the data files use (`ta`, `tr`,
    /// `rh`, `vel`, `met`, `clo`), in that order.
    pub fn named(&self) -> [(&'static str, f64); 6] {
        [
            ("ta", self.ta_c),
            ("tr", self.tr_c),
            ("rh", self.rh_pct),
            ("vel", self.vel_m_s),
            ("met", self.met),
            ("clo", self.clo),
        ]
    }
}

/// Anything that predicts a thermal sensation from the six comfort inputs.
pub trait ComfortModel: Send + Sync {
    /// A short, stable name for reports and API answers (`"bayesian_net"`, `"pmv"`, ...).
    fn name(&self) -> &str;

    /// Predicted thermal sensation on the ASHRAE seven-point scale.
    fn sensation(&self, inputs: &ComfortInputs) -> f64;
}

/// The comfort network trained by the project (`models/comfort_bayes_net.json`, see
/// `models/README.md` for the command that made it), embedded in the binary: monotone by
/// construction in the six inputs, and additive (a plane plus one function each of the air speed
/// and the metabolic rate).
pub const EMBEDDED_MODEL_JSON: &str = include_str!("../../models/comfort_bayes_net.json");

/// The paper's unconstrained network (`models/comfort_bayes_net_paper.json`), embedded too.
pub const EMBEDDED_PAPER_MODEL_JSON: &str = include_str!("../../models/comfort_bayes_net_paper.json");

/// The name of the paper's unconstrained network among the comfort models.
pub const PAPER_MODEL_NAME: &str = "bayesian_net_paper";

/// Parses the embedded comfort network.
pub fn embedded_model() -> Result<bayes_net::BayesNet, bayes_net::BayesNetError> {
    bayes_net::BayesNet::from_json(
        EMBEDDED_MODEL_JSON,
        std::path::Path::new("models/comfort_bayes_net.json"),
    )
}

/// Parses the embedded paper network.
pub fn embedded_paper_model() -> Result<bayes_net::BayesNet, bayes_net::BayesNetError> {
    bayes_net::BayesNet::from_json(
        EMBEDDED_PAPER_MODEL_JSON,
        std::path::Path::new("models/comfort_bayes_net_paper.json"),
    )
}

/// A comfort model answering under another name.
struct Renamed<M> {
    name: &'static str,
    model: M,
}

impl<M: ComfortModel> ComfortModel for Renamed<M> {
    fn name(&self) -> &str {
        self.name
    }

    fn sensation(&self, inputs: &ComfortInputs) -> f64 {
        self.model.sensation(inputs)
    }
}

/// A comfort network by name: `bayesian_net` and `bayesian_net_paper` (embedded), or else the
/// path of a model file. Returns the name it answers to with the network.
pub fn network_by_name(name: &str) -> anyhow::Result<(String, BayesNet)> {
    use anyhow::Context;
    match name {
        "bayesian_net" => Ok((name.to_owned(), embedded_model()?)),
        PAPER_MODEL_NAME => Ok((name.to_owned(), embedded_paper_model()?)),
        path => {
            let net = BayesNet::load(std::path::Path::new(path))
                .with_context(|| format!("while loading the comfort model {path}"))?;
            Ok((net.name().to_owned(), net))
        }
    }
}

/// The comfort models this build offers, by name: `pmv` (ISO 7730), `bayesian_net` (the
/// monotone network committed under `models/`, embedded in the binary), `bayesian_net_paper`
/// (the paper's unconstrained network, embedded too), or the path of a trained model file
/// (`.json`).
pub fn by_name(name: &str) -> anyhow::Result<std::sync::Arc<dyn ComfortModel>> {
    match name {
        "pmv" => Ok(std::sync::Arc::new(Pmv)),
        PAPER_MODEL_NAME => Ok(std::sync::Arc::new(Renamed {
            name: PAPER_MODEL_NAME,
            model: embedded_paper_model()?,
        })),
        name if name == "bayesian_net" || name.ends_with(".json") => {
            Ok(std::sync::Arc::new(network_by_name(name)?.1))
        }
        other => anyhow::bail!(
            "unknown comfort model {other:?}: use pmv, bayesian_net, bayesian_net_paper, or the path of a model file (.json)"
        ),
    }
}
