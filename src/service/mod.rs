//! `setpoint serve`: one process hosting the REST API, the bridge loop and training jobs over
//! one configuration and one database pool.

pub mod bridge_loop;
pub mod jobs;
pub mod metrics;
pub mod policy;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::Context;
use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::comfort::bayes_net::BayesNet;
use crate::comfort::control::ControlComfort;
use crate::comfort::pmv::Pmv;
use crate::comfort::ComfortModel;
use crate::config::ServiceConfig;
use crate::sim::bridge::{redact, Database};
use crate::sim::SetPoint;
use metrics::Metrics;
use policy::{ActivePolicy, FixedPolicy, Policy};

/// Everything the handlers and the background tasks share.
pub struct AppState {
    /// The configuration, loaded once.
    pub config: ServiceConfig,
    /// The bridge database.
    pub db: Database,
    /// The active policy.
    pub policy: ActivePolicy,
    /// Comfort for control: the network when one is loaded, PMV otherwise, at the configured
    /// occupant defaults.
    pub comfort: ControlComfort,
    /// The trained comfort network, when one is loaded.
    pub comfort_net: Option<Arc<BayesNet>>,
    /// The service's metrics.
    pub metrics: Arc<Metrics>,
    /// Training jobs.
    pub jobs: jobs::Jobs,
    /// The last set-points answered per zone through the API (for the per-slot change limit).
    pub last_api_setpoints: Mutex<HashMap<String, SetPoint>>,
    /// When the process started.
    pub started: Instant,
}

impl AppState {
    /// Builds the state over an open database, with the fixed rule active unless `policy` is given.
    pub fn new(
        config: ServiceConfig,
        db: Database,
        policy: Option<Box<dyn Policy>>,
        comfort_net: Option<Arc<BayesNet>>,
    ) -> Self {
        let model: Arc<dyn ComfortModel> = match &comfort_net {
            Some(net) => Arc::clone(net) as Arc<dyn ComfortModel>,
            None => Arc::new(Pmv),
        };
        let comfort = ControlComfort::new(model, config.comfort);
        let jobs_dir = config.jobs_dir.clone();
        let policy = policy.unwrap_or_else(|| Box::new(FixedPolicy::new(config.control.fixed_rule)));
        Self {
            config,
            db,
            policy: ActivePolicy::new(policy),
            comfort,
            comfort_net,
            metrics: Arc::new(Metrics::new()),
            jobs: jobs::Jobs::new(jobs_dir),
            last_api_setpoints: Mutex::new(HashMap::new()),
            started: Instant::now(),
        }
    }
}

/// A running service: its address and the handle that stops it.
pub struct Running {
    /// The address the API listens on (with the real port when configured as 0).
    pub addr: std::net::SocketAddr,
    /// Shared state, for tests.
    pub state: Arc<AppState>,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<anyhow::Result<()>>,
}

impl Running {
    /// Asks the service to stop, as SIGTERM does, and waits for it.
    pub async fn shutdown(self) -> anyhow::Result<()> {
        let _ = self.stop.send(true);
        self.task.await.context("the service task panicked")?
    }
}

/// Starts the API (and the bridge loop when enabled) on an already-built state.
pub async fn start(state: Arc<AppState>) -> anyhow::Result<Running> {
    let listener = TcpListener::bind(state.config.listen)
        .await
        .with_context(|| format!("while binding {}", state.config.listen))?;
    let addr = listener.local_addr()?;
    let (stop, stop_rx) = watch::channel(false);
    let bridge = state
        .config
        .bridge
        .enabled
        .then(|| tokio::spawn(bridge_loop::run(Arc::clone(&state), stop_rx.clone())));
    let app = crate::api::app(Arc::clone(&state));
    let mut server_stop = stop_rx.clone();
    let task_state = Arc::clone(&state);
    let task = tokio::spawn(async move {
        let jobs_state = Arc::clone(&task_state);
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = server_stop.wait_for(|stopped| *stopped).await;
                // Running training jobs stop at the end of their episode and save a checkpoint.
                jobs_state.jobs.cancel_all();
            })
            .await
            .context("while serving HTTP")?;
        if let Some(bridge) = bridge {
            bridge.await.context("the bridge loop panicked")?;
        }
        while task_state.jobs.any_active() {
            tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        }
        task_state.db.close().await;
        tracing::info!("service stopped");
        Ok(())
    });
    tracing::info!(%addr, "API listening");
    Ok(Running {
        addr,
        state,
        stop,
        task,
    })
}

/// `setpoint serve`: connects, migrates, starts everything, and runs until ctrl-c or SIGTERM.
pub async fn serve(
    config: ServiceConfig,
    policy: Option<Box<dyn Policy>>,
    comfort_net: Option<Arc<BayesNet>>,
) -> anyhow::Result<()> {
    tracing::info!(url = %redact(&config.database_url), "connecting to the bridge database");
    let db = crate::sim::run::connect_with_retry(&config.database_url)
        .await
        .with_context(|| format!("while connecting to {}", redact(&config.database_url)))?;
    let state = Arc::new(AppState::new(config, db, policy, comfort_net));
    let running = start(state).await?;
    crate::sim::run::shutdown_signal().await;
    tracing::info!("shutting down: finishing in-flight requests and the bridge batch");
    running.shutdown().await
}
