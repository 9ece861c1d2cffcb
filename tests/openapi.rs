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

/// Every `$ref` under `node`.
fn references(node: &yaml_rust2::Yaml, found: &mut Vec<String>) {
    use yaml_rust2::Yaml;
    match node {
        Yaml::Hash(hash) => {
            for (key, value) in hash {
                match (key.as_str(), value.as_str()) {
                    (Some("$ref"), Some(target)) => found.push(target.to_owned()),
                    _ => references(value, found),
                }
            }
        }
        Yaml::Array(items) => items.iter().for_each(|item| references(item, found)),
        _ => {}
    }
}

#[test]
fn spec_is_well_formed_yaml_whose_references_resolve() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let docs = yaml_rust2::YamlLoader::load_from_str(&text).expect("openapi.yaml is valid YAML");
    let spec = &docs[0];
    assert!(spec["openapi"].as_str().is_some_and(|v| v.starts_with("3.")));
    let schemas = spec["components"]["schemas"]
        .as_hash()
        .expect("components.schemas");

    // A plain scalar with ", " inside a flow mapping splits into stray keys; every response
    // therefore holds only the keys of an OpenAPI response object, with a text description, or
    // is a reference.
    let paths = spec["paths"].as_hash().expect("paths");
    let responses_of_components = spec["components"]["responses"].as_hash().into_iter().flatten();
    let operations = paths.iter().flat_map(|(path, item)| {
        let item = item
            .as_hash()
            .unwrap_or_else(|| panic!("{path:?}: not a mapping"));
        let methods = ["get", "put", "post", "delete", "patch"];
        let operations = item
            .iter()
            .filter(move |(key, _)| key.as_str().is_some_and(|k| methods.contains(&k)));
        operations.flat_map(move |(method, operation)| {
            let where_ = format!("{path:?} {method:?}");
            let responses = operation["responses"]
                .as_hash()
                .unwrap_or_else(|| panic!("{where_}: no responses"));
            responses
                .iter()
                .map(move |(code, response)| (format!("{where_} {code:?}"), response))
        })
    });
    let named = responses_of_components.map(|(name, response)| (format!("responses {name:?}"), response));
    for (where_, response) in operations.chain(named) {
        let response = response
            .as_hash()
            .unwrap_or_else(|| panic!("{where_}: not a mapping"));
        let key = |k: &str| yaml_rust2::Yaml::String(k.to_owned());
        if response.contains_key(&key("$ref")) {
            assert_eq!(response.len(), 1, "{where_}: a reference with other keys");
            continue;
        }
        for k in response.keys() {
            let k = k.as_str().unwrap_or_default();
            assert!(
                ["description", "content", "headers", "links"].contains(&k),
                "{where_}: unexpected key {k:?}"
            );
        }
        assert!(
            response
                .get(&key("description"))
                .and_then(|d| d.as_str())
                .is_some(),
            "{where_}: no description"
        );
    }
    // Every schema property is a mapping with a type or a reference, and descriptions are text.
    for (name, schema) in schemas {
        let Some(properties) = schema["properties"].as_hash() else {
            continue;
        };
        for (property, definition) in properties {
            let where_ = format!("{name:?}.{property:?}");
            assert!(
                !definition["type"].is_badvalue() || !definition["$ref"].is_badvalue(),
                "{where_}: neither a type nor a reference"
            );
            let description = &definition["description"];
            assert!(
                description.is_badvalue() || description.as_str().is_some(),
                "{where_}: the description is not text"
            );
            for key in definition.as_hash().unwrap().keys() {
                assert!(
                    key.as_str().is_some_and(|k| !k.is_empty() && k.is_ascii()),
                    "{where_}: key {key:?}"
                );
            }
        }
    }
    let mut found = Vec::new();
    references(spec, &mut found);
    assert!(!found.is_empty());
    for target in found {
        let (section, name) = target
            .strip_prefix("#/components/")
            .and_then(|rest| rest.split_once('/'))
            .unwrap_or_else(|| panic!("unexpected reference {target}"));
        assert!(
            !spec["components"][section][name].is_badvalue(),
            "{target} does not resolve"
        );
    }
}
