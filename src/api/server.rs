//! The HTTP server of `setpoint serve`: binds the listener and serves [`super::app`] with graceful
//! shutdown beside the service's background work (bridge loop, training jobs). A stop cancels the
//! training jobs while in-flight requests finish; then the bridge loop and the jobs are awaited,
//! and the database is closed.

use std::sync::Arc;

use anyhow::Context;
use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::comfort::bayes_net::BayesNet;
use crate::config::ServiceConfig;
use crate::service::policy::Policy;
use crate::service::{AppState, Background};
use crate::sim::bridge::redact;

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
    let background = Background::start(&state, stop_rx.clone());
    let app = super::app(Arc::clone(&state));
    let mut server_stop = stop_rx;
    let task = tokio::spawn(async move {
        // The stop also cancels the training jobs (in `background`) while requests finish.
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = server_stop.wait_for(|stopped| *stopped).await;
            })
            .await
            .context("while serving HTTP")?;
        background.finish().await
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
    let db = crate::sim::bridge::connect_with_retry(&config.database_url)
        .await
        .with_context(|| format!("while connecting to {}", redact(&config.database_url)))?;
    let state = Arc::new(AppState::new(config, db, policy, comfort_net));
    let running = start(state).await?;
    crate::sim::lifecycle::shutdown_signal().await;
    tracing::info!("shutting down: finishing in-flight requests and the bridge batch");
    running.shutdown().await
}
