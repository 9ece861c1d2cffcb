//! `setpoint serve`: one process hosting the REST API, the bridge loop and training jobs over
//! one configuration and one database pool.

pub mod bridge_loop;
pub mod metrics;
pub mod policy;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::Context;
use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::comfort::{ComfortInputs, ComfortModel};
use crate::config::ServiceConfig;
use crate::sim::bridge::{redact, Database};
use crate::sim::SetPoint;
use metrics::Metrics;
use policy::{ActivePolicy, FixedPolicy, Policy};

/// Comfort predictions for control and for the API: the configured model at documented defaults
/// for the inputs a building does not measure (air speed 0.1 m/s, 1.1 met, 0.5 clo).
pub struct ComfortService {
    model: Arc<dyn ComfortModel>,
}

impl ComfortService {
    /// Air speed assumed when the caller gives none, m/s.
    pub const DEFAULT_VEL_M_S: f64 = 0.1;
    /// Metabolic rate assumed when the caller gives none, met.
    pub const DEFAULT_MET: f64 = 1.1;
    /// Clothing assumed when the caller gives none, clo.
    pub const DEFAULT_CLO: f64 = 0.5;

    /// Wraps a model.
    pub fn new(model: Arc<dyn ComfortModel>) -> Self {
        Self { model }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        self.model.name()
    }

    /// The model.
    pub fn model(&self) -> &Arc<dyn ComfortModel> {
        &self.model
    }

    /// Thermal sensation at air temperature `ta_c` and humidity `rh_pct`; the radiant
    /// temperature is the air's when not given.
    pub fn sensation(&self, ta_c: f64, rh_pct: f64, tr_c: Option<f64>) -> f64 {
        self.model.sensation(&ComfortInputs {
            ta_c,
            tr_c: tr_c.unwrap_or(ta_c),
            rh_pct,
            vel_m_s: Self::DEFAULT_VEL_M_S,
            met: Self::DEFAULT_MET,
            clo: Self::DEFAULT_CLO,
        })
    }
}

/// Everything the handlers and the background tasks share.
pub struct AppState {
    /// The configuration, loaded once.
    pub config: ServiceConfig,
    /// The bridge database.
    pub db: Database,
    /// The active policy.
    pub policy: ActivePolicy,
    /// Comfort predictions.
    pub comfort: ComfortService,
    /// The service's metrics.
    pub metrics: Metrics,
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
        comfort: Arc<dyn ComfortModel>,
    ) -> Self {
        let policy = policy.unwrap_or_else(|| Box::new(FixedPolicy::new(config.control.fixed_rule)));
        Self {
            config,
            db,
            policy: ActivePolicy::new(policy),
            comfort: ComfortService::new(comfort),
            metrics: Metrics::new(),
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
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = server_stop.wait_for(|stopped| *stopped).await;
            })
            .await
            .context("while serving HTTP")?;
        if let Some(bridge) = bridge {
            bridge.await.context("the bridge loop panicked")?;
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
    comfort: Arc<dyn ComfortModel>,
) -> anyhow::Result<()> {
    tracing::info!(url = %redact(&config.database_url), "connecting to the bridge database");
    let db = crate::sim::run::connect_with_retry(&config.database_url)
        .await
        .with_context(|| format!("while connecting to {}", redact(&config.database_url)))?;
    let state = Arc::new(AppState::new(config, db, policy, comfort));
    let running = start(state).await?;
    shutdown_signal().await;
    tracing::info!("shutting down: finishing in-flight requests and the bridge batch");
    running.shutdown().await
}

/// Resolves on ctrl-c or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = terminate => {}
    }
}
