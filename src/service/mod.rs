//! The controller service: the state the REST API, the bridge loop and the training jobs share
//! over one configuration and one database pool, and the background work beside the API. The
//! HTTP server itself (`setpoint serve`) lives in the API module, `api::server`.

pub mod bridge_loop;
pub mod events;
pub mod jobs;
pub mod metrics;
pub mod policy;
pub mod recent;

use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::Context;
use tokio::sync::watch;

use crate::comfort::bayes_net::BayesNet;
use crate::comfort::control::{ControlComfort, OutdoorAir};
use crate::comfort::pmv::{self, Pmv, RangePolicy};
use crate::comfort::ComfortModel;
use crate::config::ServiceConfig;
use crate::sim::bridge::{Database, ZoneStateRow};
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
    /// The last set-points answered per zone through the API (for the per-slot change limit),
    /// at most `http.max_api_zones` zones; apart from the bridge loop's memory of its zones.
    pub last_api_setpoints: Mutex<recent::RecentSetpoints>,
    /// The live events of `GET /events`.
    pub events: Arc<events::Events>,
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
        let (max_api_zones, max_jobs_kept) = (config.http.max_api_zones, config.max_jobs_kept);
        let policy = policy.unwrap_or_else(|| Box::new(FixedPolicy::new(config.control.fixed_rule)));
        let events = Arc::new(events::Events::new());
        Self {
            config,
            db,
            policy: ActivePolicy::new(policy),
            comfort,
            comfort_net,
            metrics: Arc::new(Metrics::new()),
            jobs: jobs::Jobs::with_limit(jobs_dir, max_jobs_kept).publishing_to(Arc::clone(&events)),
            last_api_setpoints: Mutex::new(recent::RecentSetpoints::new(max_api_zones)),
            events,
            started: Instant::now(),
        }
    }

    /// The predicted comfort at a state row, as the overview, the charts, the savings and the live
    /// events all show it: the service's model's sensation and ISO 7730's PPD (computed outside
    /// the standard's ranges too), each `None` when not finite.
    pub fn comfort_at(&self, row: &ZoneStateRow) -> (Option<f64>, Option<f64>) {
        let outdoor = OutdoorAir {
            t_c: row.t_out_c,
            rh_pct: row.rh_out_pct,
        };
        let sensation = self
            .comfort
            .sensation(row.t_in_c, row.rh_in_pct, Some(row.t_mrt_c), outdoor);
        let inputs = self
            .comfort
            .inputs(row.t_in_c, row.rh_in_pct, Some(row.t_mrt_c), outdoor);
        let ppd = pmv::pmv_ppd(&inputs, RangePolicy::AllowOutOfRange)
            .ok()
            .map(|i| i.ppd);
        (
            Some(sensation).filter(|s| s.is_finite()),
            ppd.filter(|p| p.is_finite()),
        )
    }
}

/// The work the service runs beside its API: the bridge loop (when enabled) and the training
/// jobs. The API's server (`api::server`) starts it with its listener and finishes it once the
/// last request is answered.
pub struct Background {
    state: Arc<AppState>,
    bridge: Option<tokio::task::JoinHandle<()>>,
    cancel_jobs: tokio::task::JoinHandle<()>,
}

impl Background {
    /// Starts the bridge loop when the configuration enables it. When `stop` turns true, the
    /// bridge loop finishes its batch and running training jobs stop at the end of their episode
    /// and save a checkpoint.
    pub fn start(state: &Arc<AppState>, stop: watch::Receiver<bool>) -> Self {
        let bridge = state
            .config
            .bridge
            .enabled
            .then(|| tokio::spawn(bridge_loop::run(Arc::clone(state), stop.clone())));
        let jobs_state = Arc::clone(state);
        let mut jobs_stop = stop;
        let cancel_jobs = tokio::spawn(async move {
            let _ = jobs_stop.wait_for(|stopped| *stopped).await;
            jobs_state.jobs.cancel_all();
            jobs_state.events.close();
        });
        Self {
            state: Arc::clone(state),
            bridge,
            cancel_jobs,
        }
    }

    /// After the stop: waits for the bridge loop and for the jobs to stop, then closes the
    /// database.
    pub async fn finish(self) -> anyhow::Result<()> {
        self.cancel_jobs
            .await
            .context("cancelling the training jobs panicked")?;
        if let Some(bridge) = self.bridge {
            bridge.await.context("the bridge loop panicked")?;
        }
        while self.state.jobs.any_active() {
            tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        }
        self.state.db.close().await;
        tracing::info!("service stopped");
        Ok(())
    }
}
