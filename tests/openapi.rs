//! `openapi.yaml` and the router agree: every operation the spec lists is routed, and every route
//! of the router is in the spec.

mod common;

use std::collections::BTreeSet;
use std::sync::Arc;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use common::TestDb;
use http_body_util::BodyExt;
use setpoint::config::ServiceConfig;
use setpoint::service::AppState;
use tower::ServiceExt;

/// The (method, path) operations of the spec, read from its `paths:` section.
fn spec_operations() -> BTreeSet<(String, String)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let paths = text
        .split("\npaths:\n")
        .nth(1)
        .expect("the spec has a paths section");
    let mut ops = BTreeSet::new();
    let mut current = None;
    for line in paths.lines() {
        if let Some(path) = line.strip_prefix("  /").and_then(|l| l.strip_suffix(':')) {
            current = Some(format!("/{path}"));
        } else if let Some(method) = line.strip_prefix("    ").and_then(|l| l.strip_suffix(':')) {
            if ["get", "post", "put", "delete", "patch"].contains(&method) {
                ops.insert((
                    method.to_uppercase(),
                    current.clone().expect("a method under a path"),
                ));
            }
        }
    }
    ops
}

#[tokio::test]
async fn spec_and_router_agree() {
    let spec = spec_operations();
    let routed: BTreeSet<(String, String)> = setpoint::api::ROUTES
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    assert_eq!(
        spec, routed,
        "openapi.yaml and api::ROUTES list different operations"
    );

    let db = TestDb::sqlite().await;
    let config = ServiceConfig {
        database_url: db.url.clone(),
        ..ServiceConfig::default()
    };
    let state = Arc::new(AppState::new(config, db.db.clone(), None, None));
    let app = setpoint::api::app(state);
    for (method, path) in &spec {
        let uri = path.replace("{id}", "1");
        let request = Request::builder()
            .method(method.as_str())
            .uri(&uri)
            .header("content-type", "application/json");
        let response = app
            .clone()
            .oneshot(request.body(Body::from("{}")).unwrap())
            .await
            .unwrap();
        let status = response.status();
        let body = response.into_body().collect().await.unwrap().to_bytes();
        let unrouted = status == StatusCode::METHOD_NOT_ALLOWED
            || (status == StatusCode::NOT_FOUND && String::from_utf8_lossy(&body).contains("no such route"));
        assert!(
            !unrouted,
            "{method} {uri} is in openapi.yaml but not routed ({status})"
        );
    }
}
