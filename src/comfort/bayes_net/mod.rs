//! The comfort network: a committee of feed-forward networks with two sigmoid hidden layers and a
//! linear output, trained with Bayesian regularization.
//!
//! The training follows D. J. C. MacKay, "Bayesian interpolation" (Neural Computation, 1992) as
//! F. D. Foresee and M. T. Hagan, "Gauss-Newton approximation to Bayesian learning" (ICNN 1997)
//! apply it to networks: minimize F = β·E_D + α·E_W, where E_D is the sum of squared errors and
//! E_W the sum of squared weights, with Levenberg-Marquardt steps on the Gauss-Newton Hessian
//! JᵀJ, and after each step re-estimate the effective number of parameters
//! γ = N_w − 2α·tr((∇²F)⁻¹) and the hyper-parameters α = γ / (2·E_W), β = (N − γ) / (2·E_D).
//! Gao, Li and Wen (2019) use such a network as the thermal-comfort model of their controller.
//!
//! The parts: `inputs` names the inputs and builds the feature rows ([`feature`],
//! [`feature_rows`]); `config` is [`BayesNetConfig`]; `network` is one network's forward and
//! backward pass; `training` is one network's Levenberg-Marquardt training with the evidence
//! re-estimation of α, β and γ; `committee` is [`BayesNet`], the committee, its training and its
//! prediction; `support` is the training support ([`Support`]); `file` is the versioned model
//! file format.
//!
//! A monotone network ([`BayesNetConfig::monotone`], the default) holds its weights to signs
//! (first layer: the sign of the input's direction, [`input_direction`]; later layers:
//! non-negative) through the parametrization w = ±θ², so that the same Levenberg-Marquardt
//! training applies to θ and the prediction is monotone in those inputs by construction.

mod committee;
mod config;
mod file;
mod inputs;
mod network;
mod support;
#[cfg(test)]
mod testing;
mod training;

pub use committee::{BayesNet, Member, TrainingData};
pub use config::{BayesNetConfig, DEFAULT_COMMITTEE_SIZE};
pub use file::{Provenance, FORMAT_VERSION, FORMAT_VERSION_SINGLE};
pub use inputs::{
    feature, feature_rows, features, input_direction, ExtraInput, FeatureRows, BASE_INPUT_NAMES,
    KNOWN_EXTRA_INPUTS, PMV_INPUT_NAME, RH_OUT_INPUT_NAME, T_OUT_INPUT_NAME,
};
pub use network::{n_weights, Activation};
pub use support::{Support, SupportCheck};
pub use training::{CurvePoint, StopReason, TrainingReport};

/// Why a network could not be trained, loaded or used.
#[derive(Debug, thiserror::Error)]
pub enum BayesNetError {
    /// The configuration cannot describe a network.
    #[error("invalid network configuration: {0}")]
    InvalidConfig(String),
    /// The training data cannot be used.
    #[error("invalid training data: {0}")]
    InvalidData(String),
    /// The model file could not be read or written.
    #[error("model file {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The model file is not JSON of the expected shape.
    #[error("model file {path} is not a comfort network: {source}")]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// The model file parses but its contents are inconsistent.
    #[error("model file is invalid: {0}")]
    InvalidModel(String),
}
