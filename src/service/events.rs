//! The service's live events (`GET /events`): one broadcast channel that the bridge loop, the
//! policy swap and the training jobs publish to, and that every connected dashboard reads. An event
//! is serialized once, when published; each subscriber then only copies its text, so a slot costs
//! the service the same serialization whatever the number of dashboards, and no subscriber polls
//! the database.

use std::sync::Arc;

use serde::Serialize;
use tokio::sync::{broadcast, watch};

/// Events kept for a slow subscriber before it misses some (and is told to resynchronize).
pub const EVENT_BUFFER: usize = 256;

/// What happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ServiceEvent {
    /// The bridge loop answered a batch of state rows with set-points.
    Slots {
        /// The oldest slot of the batch.
        oldest_slot_idx: i64,
        /// The newest slot of the batch.
        newest_slot_idx: i64,
        /// Set-point rows written.
        rows: usize,
        /// Of them, fallbacks.
        fallbacks: usize,
        /// Each zone of the batch at its newest slot there, so that a dashboard can update its
        /// overview without asking the service again (empty when no dashboard listens).
        zones: Vec<ZoneUpdate>,
    },
    /// The active policy changed.
    Policy {
        /// The new policy's `name@version`.
        label: String,
    },
    /// A training job was queued, cancelled, or changed state.
    Job {
        /// The job.
        id: u64,
        /// Its state (`queued`, `running`, `succeeded`, `failed`, `cancelled`).
        state: String,
    },
}

impl ServiceEvent {
    /// The event's name on the wire (the SSE `event:` field).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Slots { .. } => "slots",
            Self::Policy { .. } => "policy",
            Self::Job { .. } => "job",
        }
    }
}

/// A zone's newest state row of a batch with the set-points that answered it and the comfort
/// predicted at it: a row of the dashboard's overview (`GET /fleet`) as the bridge loop sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneUpdate {
    /// The zone.
    pub zone_id: String,
    /// The slot.
    pub slot_idx: i64,
    /// Its start, Unix seconds.
    pub slot_start_unix_s: i64,
    /// Indoor air temperature, °C.
    pub t_in_c: f64,
    /// Indoor relative humidity, %.
    pub rh_in_pct: f64,
    /// Outdoor temperature, °C.
    pub t_out_c: f64,
    /// Outdoor relative humidity, %.
    pub rh_out_pct: f64,
    /// People present.
    pub occupants: i64,
    /// HVAC electricity of the slot before, kWh.
    pub hvac_kwh: f64,
    /// When the state row was written, ms since the Unix epoch.
    pub created_at_ms: i64,
    /// Temperature set-point answered, °C.
    pub t_set_c: f64,
    /// Humidity set-point answered, %.
    pub rh_set_pct: f64,
    /// Who decided.
    pub decided_by: String,
    /// Whether the answer is a fallback.
    pub is_fallback: bool,
    /// Whether the HVAC runs during the slot (false: off, the zone floats).
    pub hvac_on: bool,
    /// Predicted sensation at the state (−3..+3), when finite.
    pub sensation: Option<f64>,
    /// ISO 7730 PPD at the state, %, when finite.
    pub ppd: Option<f64>,
}

/// A published event: its name and its JSON, serialized once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EventFrame {
    /// The SSE event name.
    pub name: &'static str,
    /// The event as JSON.
    pub json: Arc<str>,
}

/// The broadcast of [`ServiceEvent`]s.
#[derive(Debug)]
pub struct Events {
    sender: broadcast::Sender<EventFrame>,
    /// Turns true when the service stops, so that the open streams end and the server's graceful
    /// shutdown does not wait on them.
    closed: watch::Sender<bool>,
}

impl Default for Events {
    fn default() -> Self {
        Self::new()
    }
}

impl Events {
    /// A broadcast with no subscriber yet.
    pub fn new() -> Self {
        Self {
            sender: broadcast::channel(EVENT_BUFFER).0,
            closed: watch::channel(false).0,
        }
    }

    /// Ends every stream: the service is stopping.
    pub fn close(&self) {
        self.closed.send_replace(true);
    }

    /// Turns true once [`Events::close`] is called.
    pub fn closed(&self) -> watch::Receiver<bool> {
        self.closed.subscribe()
    }

    /// Sends `event` to every subscriber; nothing happens without one.
    pub fn publish(&self, event: &ServiceEvent) {
        if self.sender.receiver_count() == 0 {
            return;
        }
        match serde_json::to_string(event) {
            Ok(json) => {
                let _ = self.sender.send(EventFrame {
                    name: event.name(),
                    json: json.into(),
                });
            }
            Err(e) => tracing::warn!(error = %e, "an event did not serialize"),
        }
    }

    /// A new subscriber, which sees the events published from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<EventFrame> {
        self.sender.subscribe()
    }

    /// Subscribers connected now.
    pub fn subscribers(&self) -> usize {
        self.sender.receiver_count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn every_subscriber_gets_each_event_serialized_once() {
        let events = Events::new();
        events.publish(&ServiceEvent::Policy { label: "lost".into() });
        let (mut a, mut b) = (events.subscribe(), events.subscribe());
        assert_eq!(events.subscribers(), 2);
        events.publish(&ServiceEvent::Slots {
            oldest_slot_idx: 3,
            newest_slot_idx: 4,
            rows: 10,
            fallbacks: 1,
            zones: vec![],
        });
        let (fa, fb) = (a.recv().await.unwrap(), b.recv().await.unwrap());
        assert_eq!(fa.name, "slots");
        assert_eq!(
            &*fa.json,
            r#"{"kind":"slots","oldest_slot_idx":3,"newest_slot_idx":4,"rows":10,"fallbacks":1,"zones":[]}"#
        );
        assert!(Arc::ptr_eq(&fa.json, &fb.json), "one serialization for all");
        assert!(
            a.try_recv().is_err(),
            "nothing published before subscribing arrives"
        );
    }
}
