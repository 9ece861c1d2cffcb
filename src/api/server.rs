//! The HTTP server of `setpoint serve`: binds the listener and serves [`super::app`] over HTTP/1
//! with graceful shutdown beside the service's background work (bridge loop, training jobs). A
//! connection that does not send a request's headers within `http.header_read_timeout_ms` is
//! closed, so that half-open connections cannot pile up. A stop cancels the training jobs while
//! in-flight requests finish; then the bridge loop and the jobs are awaited, and the database is
//! closed.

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
    let header_timeout = std::time::Duration::from_millis(state.config.http.header_read_timeout_ms);
    let task = tokio::spawn(async move {
        // The stop also cancels the training jobs (in `background`) while requests finish.
        serve_http(listener, app, header_timeout, stop_rx).await;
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

/// Accepts connections until `stop`, each served by hyper's HTTP/1 with a header-read timeout;
/// then lets the open ones finish their request and close.
async fn serve_http(
    listener: TcpListener,
    app: axum::Router,
    header_timeout: std::time::Duration,
    mut stop: watch::Receiver<bool>,
) {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(header_timeout);
    loop {
        let accepted = tokio::select! {
            accepted = listener.accept() => accepted,
            _ = stop.wait_for(|stopped| *stopped) => break,
        };
        let (stream, peer) = match accepted {
            Ok(accepted) => accepted,
            Err(e) => {
                // Out of file descriptors and the like: wait a little rather than spin.
                tracing::warn!(error = %e, "accepting a connection failed");
                tokio::time::sleep(std::time::Duration::from_millis(50)).await;
                continue;
            }
        };
        let service = hyper_util::service::TowerToHyperService::new(app.clone());
        let connection = graceful.watch(builder.serve_connection(TokioIo::new(stream), service));
        tokio::spawn(async move {
            if let Err(e) = connection.await {
                tracing::debug!(%peer, error = %e, "connection closed with an error");
            }
        });
    }
    drop(listener);
    graceful.shutdown().await;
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
