//! `openapi.yaml` and the router agree: every operation the spec lists is routed, every route of
//! the router is in the spec, and every answer the tests can provoke has the status, content type
//! and body (checked against the response schema, `$ref`s resolved) that the spec documents.

use crate::common;

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use common::{state_row, TestDb, TOKEN};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use setpoint::config::ServiceConfig;
use setpoint::service::AppState;
use setpoint::sim::bridge::{self, SetpointRow, ZoneRow};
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
        if response
            .headers()
            .get("content-type")
            .is_some_and(|t| t.as_bytes().starts_with(b"text/event-stream"))
        {
            // A stream that never ends: routed, as its answer shows.
            assert_eq!(status, StatusCode::OK, "{method} {uri}");
            continue;
        }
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

/// `node` as JSON, keys as text.
fn to_json(node: &yaml_rust2::Yaml) -> Value {
    use yaml_rust2::Yaml;
    match node {
        Yaml::Real(text) => Value::from(text.parse::<f64>().expect("a YAML real parses")),
        Yaml::Integer(n) => Value::from(*n),
        Yaml::String(text) => Value::from(text.as_str()),
        Yaml::Boolean(b) => Value::from(*b),
        Yaml::Null => Value::Null,
        Yaml::Array(items) => Value::Array(items.iter().map(to_json).collect()),
        Yaml::Hash(hash) => Value::Object(
            hash.iter()
                .map(|(key, value)| {
                    let key = match key {
                        Yaml::String(text) | Yaml::Real(text) => text.clone(),
                        Yaml::Integer(n) => n.to_string(),
                        Yaml::Boolean(b) => b.to_string(),
                        other => panic!("unexpected key {other:?}"),
                    };
                    (key, to_json(value))
                })
                .collect(),
        ),
        other => panic!("unexpected YAML node {other:?}"),
    }
}

/// The schema keywords [`Spec::check`] understands. A schema that uses any other fails the test,
/// so that no constraint of the spec is silently left unchecked.
const KEYWORDS: &[&str] = &[
    "$ref",
    "type",
    "nullable",
    "enum",
    "properties",
    "required",
    "additionalProperties",
    "items",
    "minItems",
    "maxItems",
    "minLength",
    "minimum",
    "maximum",
    "maxLength",
    "default",
    "description",
];

/// `openapi.yaml` as JSON, with a small validator of bodies against its schemas. Every object
/// schema is closed: a property it does not document is a violation unless the schema names
/// `additionalProperties`.
struct Spec(Value);

impl Spec {
    fn load() -> Self {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
        let docs = yaml_rust2::YamlLoader::load_from_str(&text).expect("openapi.yaml is valid YAML");
        Self(to_json(&docs[0]))
    }

    /// A schema of `components.schemas`.
    fn schema(&self, name: &str) -> &Value {
        let schema = &self.0["components"]["schemas"][name];
        assert!(schema.is_object(), "no schema {name}");
        schema
    }

    /// `node` with its `$ref`s followed.
    fn resolve<'a>(&'a self, mut node: &'a Value) -> &'a Value {
        while let Some(target) = node.get("$ref").and_then(Value::as_str) {
            let pointer = target
                .strip_prefix('#')
                .unwrap_or_else(|| panic!("{target} is not a local reference"));
            node = self
                .0
                .pointer(pointer)
                .unwrap_or_else(|| panic!("{target} does not resolve"));
        }
        node
    }

    /// Everything wrong with `value` against `schema`, each naming where (`$.policy.name`).
    fn violations(&self, schema: &Value, value: &Value) -> Vec<String> {
        let mut found = Vec::new();
        self.check(schema, value, "$", &mut found);
        found
    }

    fn check(&self, schema: &Value, value: &Value, at: &str, found: &mut Vec<String>) {
        let schema = self.resolve(schema);
        let keywords = schema
            .as_object()
            .unwrap_or_else(|| panic!("{at}: the schema {schema} is not a mapping"));
        if let Some(unknown) = keywords.keys().find(|k| !KEYWORDS.contains(&k.as_str())) {
            panic!("{at}: the validator does not know the schema keyword {unknown:?}");
        }
        if let Some(types) = keywords.get("type") {
            let mut allowed: Vec<&str> = match types {
                Value::String(name) => vec![name.as_str()],
                Value::Array(names) => names
                    .iter()
                    .map(|n| n.as_str().expect("type names are text"))
                    .collect(),
                other => panic!("{at}: type {other}"),
            };
            if keywords.get("nullable") == Some(&Value::Bool(true)) {
                allowed.push("null");
            }
            if !allowed.iter().any(|name| has_type(value, name)) {
                found.push(format!("{at}: {value} is not of type {}", allowed.join(" or ")));
                return;
            }
        }
        if let Some(options) = keywords.get("enum").and_then(Value::as_array) {
            if !value.is_null() && !options.contains(value) {
                found.push(format!("{at}: {value} is not one of {options:?}"));
            }
        }
        match value {
            Value::Object(fields) => {
                let required = keywords.get("required").and_then(Value::as_array);
                for name in required.into_iter().flatten() {
                    let name = name.as_str().expect("required names are text");
                    if !fields.contains_key(name) {
                        found.push(format!("{at}: the required property {name:?} is missing"));
                    }
                }
                let properties = keywords.get("properties").and_then(Value::as_object);
                for (name, field) in fields {
                    let at = format!("{at}.{name}");
                    match (
                        properties.and_then(|p| p.get(name)),
                        keywords.get("additionalProperties"),
                    ) {
                        (Some(schema), _) => self.check(schema, field, &at, found),
                        (None, Some(Value::Bool(true))) => {}
                        (None, Some(extra)) if extra.is_object() => self.check(extra, field, &at, found),
                        (None, _) => found.push(format!("{at}: the property is not documented")),
                    }
                }
            }
            Value::Array(items) => {
                if let Some(min) = keywords.get("minItems").and_then(Value::as_u64) {
                    if (items.len() as u64) < min {
                        found.push(format!("{at}: {} items, fewer than {min}", items.len()));
                    }
                }
                if let Some(max) = keywords.get("maxItems").and_then(Value::as_u64) {
                    if (items.len() as u64) > max {
                        found.push(format!("{at}: {} items, more than {max}", items.len()));
                    }
                }
                if let Some(schema) = keywords.get("items") {
                    for (i, item) in items.iter().enumerate() {
                        self.check(schema, item, &format!("{at}[{i}]"), found);
                    }
                }
            }
            Value::Number(number) => {
                let x = number.as_f64().expect("a JSON number");
                if let Some(min) = keywords.get("minimum").and_then(Value::as_f64) {
                    if x < min {
                        found.push(format!("{at}: {x} is below the minimum {min}"));
                    }
                }
                if let Some(max) = keywords.get("maximum").and_then(Value::as_f64) {
                    if x > max {
                        found.push(format!("{at}: {x} is above the maximum {max}"));
                    }
                }
            }
            Value::String(text) => {
                if let Some(min) = keywords.get("minLength").and_then(Value::as_u64) {
                    if (text.chars().count() as u64) < min {
                        found.push(format!("{at}: shorter than {min} characters"));
                    }
                }
                if let Some(max) = keywords.get("maxLength").and_then(Value::as_u64) {
                    if text.chars().count() as u64 > max {
                        found.push(format!("{at}: longer than {max} characters"));
                    }
                }
            }
            Value::Bool(_) | Value::Null => {}
        }
    }
}

/// Whether `value` is of the JSON Schema type `name`.
fn has_type(value: &Value, name: &str) -> bool {
    match name {
        "null" => value.is_null(),
        "boolean" => value.is_boolean(),
        "string" => value.is_string(),
        "number" => value.is_number(),
        "integer" => value.is_i64() || value.is_u64(),
        "array" => value.is_array(),
        "object" => value.is_object(),
        other => panic!("unknown type {other:?}"),
    }
}

/// Asserts that `spec` rejects `body` against `schema` with a violation at `at`.
fn assert_rejected(spec: &Spec, schema: &Value, body: &Value, at: &str) {
    let found = spec.violations(schema, body);
    assert!(
        found.iter().any(|v| v.starts_with(&format!("{at}:"))),
        "{body} should break the schema at {at}; found {found:?}"
    );
}

#[test]
fn the_validator_rejects_bodies_that_break_the_schema() {
    let spec = Spec::load();
    let response = spec.schema("SetpointResponse");
    let good = json!({
        "t_set": 24.0, "rh_set": 60.0, "hvac_on": true, "comfort": 0.2, "comfort_model": "pmv",
        "policy": {"name": "fixed", "version": "24/60"}, "zone": "a"
    });
    assert_eq!(spec.violations(response, &good), Vec::<String>::new());
    let edited = |edit: &dyn Fn(&mut Value)| {
        let mut body = good.clone();
        edit(&mut body);
        body
    };
    let missing = edited(&|b| {
        b.as_object_mut().unwrap().remove("policy");
    });
    assert_rejected(&spec, response, &missing, "$");
    assert_rejected(
        &spec,
        response,
        &edited(&|b| b["t_set"] = json!("warm")),
        "$.t_set",
    );
    assert_rejected(
        &spec,
        response,
        &edited(&|b| b["comfort"] = json!(16.29)),
        "$.comfort",
    );
    assert_rejected(&spec, response, &edited(&|b| b["colour"] = json!(1)), "$.colour");
    let nested = edited(&|b| {
        b["policy"].as_object_mut().unwrap().remove("version");
    });
    assert_rejected(&spec, response, &nested, "$.policy");

    // Through references, arrays, enums, integers and nullable types.
    let job = json!({
        "id": 1, "state": "running",
        "request": {"agent": "dqn", "hours": 48.0, "beta": 0.05, "threshold": 0.5, "seed": 0, "comfort": "pmv"},
        "episode": 1, "slots": 48, "total_slots": 96, "last_return": -3.5, "moving_avg_return": null,
        "best_moving_avg_return": null, "created_at_ms": 1, "started_at_ms": 2, "finished_at_ms": null,
        "error": null, "policy_dir": "jobs/job-1-dqn"
    });
    let list = json!({"jobs": [job]});
    let schema =
        &spec.0["paths"]["/training"]["get"]["responses"]["200"]["content"]["application/json"]["schema"];
    assert_eq!(spec.violations(schema, &list), Vec::<String>::new());
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut body = list.clone();
        edit(&mut body["jobs"][0]);
        body
    };
    assert_rejected(
        &spec,
        schema,
        &with(&|j| j["state"] = json!("paused")),
        "$.jobs[0].state",
    );
    assert_rejected(&spec, schema, &with(&|j| j["id"] = json!(1.5)), "$.jobs[0].id");
    assert_rejected(
        &spec,
        schema,
        &with(&|j| j["error"] = json!(3)),
        "$.jobs[0].error",
    );
    assert_rejected(
        &spec,
        schema,
        &with(&|j| j["request"]["seed"] = json!(-1)),
        "$.jobs[0].request.seed",
    );
    let no_slots = with(&|j| {
        j.as_object_mut().unwrap().remove("slots");
    });
    assert_rejected(&spec, schema, &no_slots, "$.jobs[0]");
    assert_rejected(&spec, schema, &json!({"jobs": {}}), "$.jobs");
}

/// Requests against the app, each checked against the operation of the spec it exercises.
struct Exercise {
    spec: Spec,
    seen: BTreeSet<(String, String)>,
}

impl Exercise {
    /// `method uri` (an instance of the spec's `path`) must answer `expected`, a status the
    /// operation documents, with the documented content type and a body its schema accepts. A
    /// request body of a successful call must match the documented request schema too.
    async fn exchange(
        &mut self,
        state: &Arc<AppState>,
        (method, path, uri): (&str, &str, &str),
        body: Option<Value>,
        token: Option<&str>,
        expected: StatusCode,
    ) -> Value {
        let reply = common::call(state, method, uri, body.as_ref(), token).await;
        let what = format!("{method} {uri}");
        assert_eq!(reply.status, expected, "{what}: {}", reply.body);
        self.seen.insert((method.to_owned(), path.to_owned()));
        let operation = &self.spec.0["paths"][path][method.to_lowercase()];
        assert!(operation.is_object(), "{method} {path} is not in the spec");
        if let (Some(body), true) = (&body, expected.is_success()) {
            let schema = &operation["requestBody"]["content"]["application/json"]["schema"];
            let found = self.spec.violations(schema, body);
            assert!(
                found.is_empty(),
                "{what}: the request {body} breaks the spec: {found:?}"
            );
        }
        let response = self.spec.resolve(&operation["responses"][expected.as_str()]);
        assert!(
            response.is_object(),
            "{what}: {expected} is not documented for {method} {path}"
        );
        let content = response["content"].as_object().unwrap_or_else(|| {
            panic!(
                "{what}: {expected} documents no body, but one came: {}",
                reply.body
            )
        });
        assert_eq!(content.len(), 1, "{what}: one media type per answer");
        let (media, documented) = content.iter().next().unwrap();
        let content_type = reply.content_type.clone().unwrap_or_default();
        assert!(
            content_type.starts_with(media.as_str()),
            "{what}: content-type {content_type:?}, documented {media:?}"
        );
        let found = self.spec.violations(&documented["schema"], &reply.body);
        assert!(
            found.is_empty(),
            "{what}: the answer {} breaks the {expected} schema: {found:#?}",
            reply.body
        );
        reply.body
    }
}

#[tokio::test]
async fn every_answer_the_tests_can_provoke_matches_its_schema() {
    let db = TestDb::sqlite().await;
    let jobs = tempfile::tempdir().unwrap();
    let mut config = common::service_config(&db);
    config.jobs_dir = jobs.path().join("jobs");
    let net = Arc::new(setpoint::comfort::embedded_model().unwrap());
    let s = Arc::new(AppState::new(config.clone(), db.db.clone(), None, Some(net)));
    let pmv_only = Arc::new(AppState::new(config, db.db.clone(), None, None));
    let mut x = Exercise {
        spec: Spec::load(),
        seen: BTreeSet::new(),
    };
    let ok = StatusCode::OK;
    let (unauthorized, not_found, invalid) = (
        StatusCode::UNAUTHORIZED,
        StatusCode::NOT_FOUND,
        StatusCode::UNPROCESSABLE_ENTITY,
    );

    let health = x
        .exchange(&s, ("GET", "/health", "/health"), None, None, ok)
        .await;
    assert_eq!(health["status"], "ok");
    let metrics = ("GET", "/metrics", "/metrics");
    x.exchange(&s, metrics, None, None, ok).await;

    // Zones, with rows of both kinds so that their items are checked too.
    let zone = ZoneRow {
        zone_id: "a".into(),
        name: "Zone A".into(),
        floor_area_m2: 307.0,
        source: "test".into(),
    };
    bridge::register_zones(&db.db, &[zone]).await.unwrap();
    bridge::write_states(&db.db, &[state_row("a", 0), state_row("a", 1)], &[])
        .await
        .unwrap();
    let answered = SetpointRow {
        zone_id: "a".into(),
        slot_idx: 0,
        t_set_c: 24.0,
        rh_set_pct: 60.0,
        decided_by: "fixed@24/60".into(),
        is_fallback: false,
        hvac_on: true,
        created_at_ms: bridge::now_ms(),
    };
    bridge::write_setpoints(&db.db, &[answered]).await.unwrap();
    let zones = x.exchange(&s, ("GET", "/zones", "/zones"), None, None, ok).await;
    assert_eq!(zones["zones"].as_array().unwrap().len(), 1);
    let history = "/zones/{id}/history";
    let rows = x
        .exchange(&s, ("GET", history, "/zones/a/history?limit=5"), None, None, ok)
        .await;
    assert_eq!(
        (
            rows["states"].as_array().unwrap().len(),
            rows["setpoints"].as_array().unwrap().len()
        ),
        (2, 1)
    );
    x.exchange(
        &s,
        ("GET", history, "/zones/ghost/history"),
        None,
        None,
        not_found,
    )
    .await;
    x.exchange(
        &s,
        ("GET", history, "/zones/a/history?limit=0"),
        None,
        None,
        invalid,
    )
    .await;

    // The window of the history: every slot joined with its set-points, and its bounds checked.
    let window = x
        .exchange(
            &s,
            ("GET", history, "/zones/a/history?limit=1&max_points=100"),
            None,
            None,
            ok,
        )
        .await;
    let points = window["window"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{window}");
    assert_eq!(points[0]["t_set_c"], 24.0);
    assert_eq!(points[0]["hvac_kwh"], 2.0, "slot 0's energy comes with row 1");
    assert!(points[1]["t_set_c"].is_null() && points[1]["hvac_kwh"].is_null());
    x.exchange(
        &s,
        ("GET", history, "/zones/a/history?max_points=1"),
        None,
        None,
        invalid,
    )
    .await;
    x.exchange(
        &s,
        ("GET", history, "/zones/a/history?from=10&to=5"),
        None,
        None,
        invalid,
    )
    .await;

    // The fleet, the dashboard and its assets.
    let fleet = x.exchange(&s, ("GET", "/fleet", "/fleet"), None, None, ok).await;
    assert_eq!(fleet["zones"][0]["slot_idx"], 1, "{fleet}");
    assert_eq!(fleet["zones"][0]["setpoint_slot_idx"], 0, "{fleet}");
    let savings = x
        .exchange(&s, ("GET", "/savings", "/savings"), None, None, ok)
        .await;
    assert!(savings["expected"].is_null(), "{savings}");
    let page = x.exchange(&s, ("GET", "/", "/"), None, None, ok).await;
    assert!(page.as_str().unwrap().contains("assets/dashboard.js"));
    let asset = "/assets/{file}";
    x.exchange(&s, ("GET", asset, "/assets/dashboard.js"), None, None, ok)
        .await;
    x.exchange(&s, ("GET", asset, "/assets/secret.txt"), None, None, not_found)
        .await;
    // The event stream: documented type, and it opens with its hello event.
    let response = setpoint::api::app(Arc::clone(&s))
        .oneshot(Request::get("/events").body(Body::empty()).unwrap())
        .await
        .unwrap();
    assert_eq!(response.status(), ok);
    let documented = &x.spec.0["paths"]["/events"]["get"]["responses"]["200"]["content"];
    let content_type = response.headers()["content-type"].to_str().unwrap().to_owned();
    assert!(documented.get(&content_type).is_some(), "{content_type}");
    let mut body = response.into_body();
    let frame = tokio::time::timeout(Duration::from_secs(5), body.frame())
        .await
        .expect("the hello event comes at once")
        .unwrap()
        .unwrap();
    let text = String::from_utf8(frame.into_data().unwrap().to_vec()).unwrap();
    assert!(text.starts_with("event: hello\ndata: {"), "{text:?}");
    x.seen.insert(("GET".into(), "/events".into()));

    // Set-points, one and many, with and without a zone.
    let single = ("POST", "/setpoint", "/setpoint");
    let conditions = json!({"t_in": 26.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0});
    x.exchange(&s, single, Some(conditions.clone()), None, ok).await;
    let mut in_zone = conditions.clone();
    in_zone["zone"] = json!("a");
    in_zone["hour_of_day"] = json!(14.0);
    in_zone["t_mrt"] = json!(27.0);
    x.exchange(&s, single, Some(in_zone.clone()), Some(TOKEN), ok)
        .await;
    x.exchange(&s, single, Some(in_zone.clone()), None, unauthorized)
        .await;
    let mut hot = conditions.clone();
    hot["t_in"] = json!(99.0);
    x.exchange(&s, single, Some(hot), None, invalid).await;
    let mut hot_walls = conditions.clone();
    hot_walls["t_mrt"] = json!(99.0);
    let body = x.exchange(&s, single, Some(hot_walls), None, invalid).await;
    assert_eq!(body["field"], "t_mrt", "{body}");
    let batch = ("POST", "/setpoint/batch", "/setpoint/batch");
    let two = json!({"requests": [conditions, in_zone]});
    let answers = x.exchange(&s, batch, Some(two), Some(TOKEN), ok).await;
    assert_eq!(answers["results"].as_array().unwrap().len(), 2);
    x.exchange(&s, batch, Some(json!({"requests": []})), None, invalid)
        .await;
    // Too large, with a content-length: still the documented JSON body.
    let room = json!({"t_in": 26.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0});
    let big = json!({"requests": vec![room; 10_000]});
    x.exchange(&s, batch, Some(big), None, StatusCode::PAYLOAD_TOO_LARGE)
        .await;

    // Comfort: with the network, with the outdoor air, without a network (a null sensation).
    let predict = ("POST", "/comfort/predict", "/comfort/predict");
    let room = json!({"ta": 22.0, "rh": 60.0, "tr": 22.0, "vel": 0.1, "met": 1.2, "clo": 0.5});
    let body = x.exchange(&s, predict, Some(room.clone()), None, ok).await;
    assert!(body["sensation"].is_number(), "{body}");
    let outdoor = json!({"ta": 24.0, "rh": 50.0, "t_out": 30.0, "rh_out": 70.0});
    let body = x.exchange(&s, predict, Some(outdoor), None, ok).await;
    assert_eq!(body["inputs"]["t_out_c"], 30.0);
    let body = x.exchange(&pmv_only, predict, Some(room), None, ok).await;
    assert!(body["sensation"].is_null(), "{body}");
    x.exchange(&s, predict, Some(json!({"ta": 34.0, "rh": 50.0})), None, invalid)
        .await;

    // Policies.
    x.exchange(&s, ("GET", "/policies", "/policies"), None, None, ok)
        .await;
    let activate = ("PUT", "/policies/active", "/policies/active");
    let fixed = json!({"name": "fixed"});
    x.exchange(&s, activate, Some(fixed.clone()), None, unauthorized)
        .await;
    x.exchange(&s, activate, Some(fixed), Some(TOKEN), ok).await;
    x.exchange(
        &s,
        activate,
        Some(json!({"name": "nope"})),
        Some(TOKEN),
        not_found,
    )
    .await;
    x.exchange(&s, activate, Some(json!({})), Some(TOKEN), invalid)
        .await;

    // Training: a job queued, listed, shown, cancelled and followed to its end.
    let list = ("GET", "/training", "/training");
    x.exchange(&s, list, None, None, ok).await;
    let submit = ("POST", "/training", "/training");
    let request = json!({"agent": "qlearning", "hours": 48, "comfort": "pmv", "seed": 1});
    x.exchange(&s, submit, Some(request.clone()), None, unauthorized)
        .await;
    x.exchange(&s, submit, Some(json!({"agent": "ppo"})), Some(TOKEN), invalid)
        .await;
    let job = x
        .exchange(&s, submit, Some(request), Some(TOKEN), StatusCode::ACCEPTED)
        .await;
    let one = format!("/training/{}", job["id"]);
    let (show, cancel) = (
        ("GET", "/training/{id}", one.as_str()),
        ("DELETE", "/training/{id}", one.as_str()),
    );
    let jobs_now = x.exchange(&s, list, None, None, ok).await;
    assert_eq!(jobs_now["jobs"].as_array().unwrap().len(), 1);
    x.exchange(&s, show, None, None, ok).await;
    x.exchange(&s, cancel, None, Some(TOKEN), StatusCode::ACCEPTED)
        .await;
    let mut state = Value::Null;
    for _ in 0..1200 {
        state = x.exchange(&s, show, None, None, ok).await["state"].clone();
        if state != "queued" && state != "running" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(state == "cancelled" || state == "succeeded", "{state}");
    x.exchange(
        &s,
        ("GET", "/training/{id}", "/training/99"),
        None,
        None,
        not_found,
    )
    .await;
    x.exchange(&s, ("GET", "/training/{id}", "/training/x"), None, None, invalid)
        .await;
    x.exchange(
        &s,
        ("DELETE", "/training/{id}", "/training/99"),
        None,
        Some(TOKEN),
        not_found,
    )
    .await;
    x.exchange(
        &s,
        ("DELETE", "/training/{id}", "/training/1"),
        None,
        None,
        unauthorized,
    )
    .await;

    // An unknown route answers the spec's error body.
    let reply = common::call(&s, "GET", "/nope", None, None).await;
    assert_eq!(reply.status, StatusCode::NOT_FOUND);
    let found = x.spec.violations(x.spec.schema("Error"), &reply.body);
    assert!(found.is_empty(), "{}: {found:?}", reply.body);

    assert_eq!(
        x.seen,
        spec_operations(),
        "every operation of the spec is exercised"
    );
}
