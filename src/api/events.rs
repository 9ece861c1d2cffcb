//! `GET /events`: the service's live events as server-sent events. Each connection subscribes to
//! the one broadcast of `service::events`; nothing here reads the database. The stream opens with
//! a `hello` event (the active policy and the subscriber count), then relays `slots`, `policy` and
//! `job` events as they are published; a subscriber too slow to keep up gets a `resync` event
//! (reload what you show), and every stream ends when the service stops.

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::routing::get;
use axum::Router;
use futures_util::stream::Stream;
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::{broadcast, watch};

use crate::service::events::EventFrame;
use crate::service::AppState;

/// How often an idle stream sends a comment, so that proxies keep it open.
pub const KEEP_ALIVE: Duration = Duration::from_secs(15);

/// The routes of this resource.
pub fn router() -> Router<Arc<AppState>> {
    Router::new().route("/events", get(events))
}

/// Where a stream is: the greeting still to send, the subscription, the stop signal.
struct Subscriber {
    hello: Option<Event>,
    events: broadcast::Receiver<EventFrame>,
    closed: watch::Receiver<bool>,
}

async fn events(State(state): State<Arc<AppState>>) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let events = state.events.subscribe();
    let hello = serde_json::json!({
        "kind": "hello",
        "policy": state.policy.get().info().label(),
        "subscribers": state.events.subscribers(),
    });
    let subscriber = Subscriber {
        hello: Some(Event::default().event("hello").data(hello.to_string())),
        events,
        closed: state.events.closed(),
    };
    let stream = futures_util::stream::unfold(subscriber, |mut s| async move {
        if let Some(hello) = s.hello.take() {
            return Some((Ok(hello), s));
        }
        if *s.closed.borrow_and_update() {
            return None;
        }
        let received = tokio::select! {
            received = s.events.recv() => received,
            // Closed (or the service's state dropped): the service stops.
            _ = s.closed.changed() => return None,
        };
        let event = match received {
            Ok(frame) => Event::default().event(frame.name).data(&*frame.json),
            Err(RecvError::Lagged(missed)) => Event::default()
                .event("resync")
                .data(format!("{{\"kind\":\"resync\",\"missed\":{missed}}}")),
            Err(RecvError::Closed) => return None,
        };
        Some((Ok(event), s))
    });
    Sse::new(stream).keep_alive(KeepAlive::new().interval(KEEP_ALIVE))
}
