//! The service's Prometheus metrics (`GET /metrics`): requests and their latency, bridge lag and
//! fallbacks, training progress.

use std::sync::atomic::AtomicU64;

use prometheus_client::encoding::text::encode;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;

/// Labels of a served request.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RequestLabels {
    /// The route template (`/zones/{id}/history`), not the raw path.
    pub route: &'static str,
    /// HTTP method.
    pub method: &'static str,
    /// Status code.
    pub status: u16,
}

/// Labels of a route.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RouteLabels {
    /// The route template.
    pub route: &'static str,
}

/// Labels of a set-point decision.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct DecisionLabels {
    /// `policy` or `fallback`.
    pub kind: &'static str,
    /// Why a fallback was used (`stale`, `inference`), or `none`.
    pub reason: &'static str,
    /// `api` or `bridge`.
    pub source: &'static str,
}

/// Every metric of the service, registered once.
pub struct Metrics {
    registry: Registry,
    /// Requests served.
    pub requests: Family<RequestLabels, Counter>,
    /// Request latency, seconds.
    pub latency: Family<RouteLabels, Histogram, fn() -> Histogram>,
    /// Set-points decided, by kind.
    pub decisions: Family<DecisionLabels, Counter>,
    /// Slots between the newest state row and the oldest one still unanswered.
    pub bridge_lag_slots: Gauge,
    /// Age of the oldest unanswered state row when it was answered, seconds.
    pub bridge_lag_seconds: Gauge<f64, AtomicU64>,
    /// Batches the bridge loop committed.
    pub bridge_batches: Counter,
    /// Bridge database errors (each retried).
    pub bridge_errors: Counter,
    /// Training jobs running.
    pub training_running: Gauge,
    /// Episodes completed by running training jobs.
    pub training_episodes: Gauge,
}

fn latency_histogram() -> Histogram {
    // 50 µs to about 1.6 s.
    Histogram::new(exponential_buckets(5e-5, 2.0, 16))
}

impl Metrics {
    /// Creates and registers every metric.
    pub fn new() -> Self {
        let mut registry = Registry::with_prefix("setpoint");
        let requests = Family::<RequestLabels, Counter>::default();
        let latency =
            Family::<RouteLabels, Histogram, fn() -> Histogram>::new_with_constructor(latency_histogram);
        let decisions = Family::<DecisionLabels, Counter>::default();
        let bridge_lag_slots = Gauge::default();
        let bridge_lag_seconds = Gauge::<f64, AtomicU64>::default();
        let bridge_batches = Counter::default();
        let bridge_errors = Counter::default();
        let training_running = Gauge::default();
        let training_episodes = Gauge::default();
        registry.register("http_requests", "HTTP requests served", requests.clone());
        registry.register(
            "http_request_duration_seconds",
            "HTTP request latency",
            latency.clone(),
        );
        registry.register(
            "setpoint_decisions",
            "Set-points decided, policy or fallback",
            decisions.clone(),
        );
        registry.register(
            "bridge_lag_slots",
            "Slots between the newest state row and the oldest unanswered one",
            bridge_lag_slots.clone(),
        );
        registry.register(
            "bridge_lag_seconds",
            "Age of the oldest state row when answered",
            bridge_lag_seconds.clone(),
        );
        registry.register(
            "bridge_batches",
            "Batches of set-points the bridge committed",
            bridge_batches.clone(),
        );
        registry.register(
            "bridge_errors",
            "Bridge database errors (retried)",
            bridge_errors.clone(),
        );
        registry.register(
            "training_jobs_running",
            "Training jobs running",
            training_running.clone(),
        );
        registry.register(
            "training_episodes",
            "Episodes completed by running training jobs",
            training_episodes.clone(),
        );
        Self {
            registry,
            requests,
            latency,
            decisions,
            bridge_lag_slots,
            bridge_lag_seconds,
            bridge_batches,
            bridge_errors,
            training_running,
            training_episodes,
        }
    }

    /// Counts `n` set-points.
    pub fn decided(&self, source: &'static str, fallback_reason: Option<&'static str>, n: u64) {
        let labels = DecisionLabels {
            kind: if fallback_reason.is_some() {
                "fallback"
            } else {
                "policy"
            },
            reason: fallback_reason.unwrap_or("none"),
            source,
        };
        self.decisions.get_or_create(&labels).inc_by(n);
    }

    /// Set-points decided by the fallback so far, from every source and for every reason.
    pub fn fallback_total(&self) -> u64 {
        let mut total = 0;
        for source in ["api", "bridge"] {
            for reason in ["stale", "inference"] {
                let labels = DecisionLabels {
                    kind: "fallback",
                    reason,
                    source,
                };
                total += self.decisions.get_or_create(&labels).get();
            }
        }
        total
    }

    /// The Prometheus text exposition of every metric.
    pub fn render(&self) -> String {
        let mut out = String::new();
        encode(&mut out, &self.registry).expect("writing to a String cannot fail");
        out
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}
