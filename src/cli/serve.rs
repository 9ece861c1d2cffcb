//! `setpoint serve`: the controller service (REST API, bridge loop, training jobs).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use serde::Serialize;

use crate::comfort::bayes_net::BayesNet;
use crate::config::{ApiToken, ServiceConfig};
use crate::service;

/// Options of `setpoint serve`; each overrides the configuration file and `SETPOINT_*` variables.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Configuration file (TOML).
    #[arg(long, env = "SETPOINT_CONFIG")]
    pub config: Option<PathBuf>,
    /// Bridge database URL (mysql://… or sqlite://…).
    #[arg(long)]
    pub database_url: Option<String>,
    /// Address to listen on.
    #[arg(long)]
    pub listen: Option<String>,
    /// Trained policy directory to activate at start-up (the fixed rule when absent).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Trained comfort model file (PMV alone when absent).
    #[arg(long)]
    pub comfort_model: Option<PathBuf>,
    /// Serve the API without the bridge loop.
    #[arg(long)]
    pub no_bridge: bool,
}

#[derive(Serialize)]
struct Overrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    database_url: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    listen: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    policy_dir: Option<PathBuf>,
    #[serde(skip_serializing_if = "Option::is_none")]
    comfort_model: Option<PathBuf>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bridge: Option<BridgeOverrides>,
}

#[derive(Serialize)]
struct BridgeOverrides {
    enabled: bool,
}

impl ServeArgs {
    /// The layered configuration.
    pub fn load_config(&self) -> anyhow::Result<ServiceConfig> {
        let overrides = Overrides {
            database_url: self.database_url.clone(),
            listen: self.listen.clone(),
            policy_dir: self.policy.clone(),
            comfort_model: self.comfort_model.clone(),
            bridge: self.no_bridge.then_some(BridgeOverrides { enabled: false }),
        };
        Ok(ServiceConfig::load(self.config.as_deref(), overrides)?)
    }

    /// Runs the service until ctrl-c or SIGTERM.
    pub fn run(self) -> anyhow::Result<()> {
        let config = self.load_config()?;
        let (policy, comfort_net) = load_models(&config)?;
        if config.api_token.is_none() {
            tracing::warn!(
                "no API token configured: training and policy changes are refused (set SETPOINT_API_TOKEN)"
            );
        }
        tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .context("while starting the async runtime")?
            .block_on(crate::api::serve(config, policy, comfort_net))
    }
}

/// The trained models a service starts with: a policy and a comfort network, each optional.
pub type LoadedModels = (Option<Box<dyn service::policy::Policy>>, Option<Arc<BayesNet>>);

/// Loads the configured policy and comfort network, failing before anything starts.
pub fn load_models(config: &ServiceConfig) -> anyhow::Result<LoadedModels> {
    let policy = config
        .policy_dir
        .as_deref()
        .map(|dir| {
            service::policy::load_trained(dir)
                .with_context(|| format!("while loading the policy in {}", dir.display()))
        })
        .transpose()?;
    let comfort_net = config
        .comfort_model
        .as_deref()
        .map(|path| {
            BayesNet::load(path)
                .map(Arc::new)
                .with_context(|| format!("while loading the comfort model {}", path.display()))
        })
        .transpose()?;
    Ok((policy, comfort_net))
}

/// A random token for the demo, 32 hex characters.
pub fn generate_token() -> ApiToken {
    use rand::Rng;
    let mut rng = rand::rng();
    ApiToken::new(
        (0..16)
            .map(|_| format!("{:02x}", rng.random::<u8>()))
            .collect::<String>(),
    )
}
