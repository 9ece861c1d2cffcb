//! The REST API through `tower::ServiceExt::oneshot`, and a real server on port 0 with its bridge
//! loop, over a fresh SQLite database per test.

use crate::common;

use std::sync::Arc;
use std::time::Duration;

use axum::http::StatusCode;
use common::{get_json, state_row, TestDb, TOKEN};
use serde_json::{json, Value};
use setpoint::config::ServiceConfig;
use setpoint::service::AppState;
use setpoint::sim::bridge::{self, ZoneRow};

async fn state(db: &TestDb) -> Arc<AppState> {
    let net = Arc::new(setpoint::comfort::embedded_model().unwrap());
    Arc::new(AppState::new(
        common::service_config(db),
        db.db.clone(),
        None,
        Some(net),
    ))
}

async fn call(
    state: &Arc<AppState>,
    method: &str,
    uri: &str,
    body: Option<Value>,
    token: Option<&str>,
) -> (StatusCode, Value) {
    let reply = common::call(state, method, uri, body.as_ref(), token).await;
    (reply.status, reply.body)
}

/// An unauthenticated POST of a JSON body.
async fn post(state: &Arc<AppState>, uri: &str, body: Value) -> (StatusCode, Value) {
    call(state, "POST", uri, Some(body), None).await
}

/// A request with a JSON body and the right token.
async fn with_token(state: &Arc<AppState>, method: &str, uri: &str, body: Value) -> (StatusCode, Value) {
    call(state, method, uri, Some(body), Some(TOKEN)).await
}

/// One request with a raw body, an optional `content-type` and an optional `authorization`
/// header value, exactly as given.
pub(crate) async fn call_raw(
    state: &Arc<AppState>,
    method: &str,
    uri: &str,
    body: &str,
    content_type: Option<&str>,
    authorization: Option<&str>,
) -> common::Reply {
    use http_body_util::BodyExt;
    use tower::ServiceExt;
    let mut request = axum::http::Request::builder().method(method).uri(uri);
    if let Some(c) = content_type {
        request = request.header("content-type", c);
    }
    if let Some(a) = authorization {
        request = request.header("authorization", a);
    }
    let response = setpoint::api::app(Arc::clone(state))
        .oneshot(request.body(axum::body::Body::from(body.to_owned())).unwrap())
        .await
        .unwrap();
    let status = response.status();
    let content_type = response
        .headers()
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned);
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let body = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| Value::String(String::from_utf8_lossy(&bytes).into()));
    common::Reply {
        status,
        content_type,
        body,
    }
}

#[tokio::test]
async fn setpoint_answers_with_the_fixed_rule_when_no_policy_is_trained() {
    let db = TestDb::sqlite().await;
    let s = state(&db).await;
    let (status, body) = post(
        &s,
        "/setpoint",
        json!({"t_in": 26.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body["t_set"], 24.0);
    assert_eq!(body["rh_set"], 60.0);
    assert_eq!(body["policy"]["name"], "fixed");
    assert_eq!(body["comfort_model"], "bayesian_net");
    assert!(body["comfort"].as_f64().unwrap().is_finite());

    let (status, body) = with_token(
        &s,
        "POST",
        "/setpoint/batch",
        json!({"requests": [
            {"t_in": 26.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0, "zone": "a"},
            {"t_in": 22.0, "rh_in": 55.0, "t_out": 29.0, "rh_out": 85.0, "zone": "b"}
        ]}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body["results"].as_array().unwrap().len(), 2);
    assert_eq!(body["results"][1]["zone"], "b");
}

#[tokio::test]
async fn bad_input_is_422_naming_the_field() {
    let db = TestDb::sqlite().await;
    let s = state(&db).await;
    let cases = [
        (
            json!({"t_in": 99.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}),
            "t_in",
        ),
        (
            json!({"t_in": 25.0, "rh_in": 165.0, "t_out": 31.0, "rh_out": 80.0}),
            "rh_in",
        ),
        (json!({"t_in": 25.0, "rh_in": 65.0, "rh_out": 80.0}), "t_out"),
        (
            json!({"t_in": "warm", "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}),
            "t_in",
        ),
        (
            json!({"t_in": 25.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0, "colour": 1}),
            "colour",
        ),
    ];
    for (body, field) in cases {
        let (status, answer) = post(&s, "/setpoint", body.clone()).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body} → {answer}");
        assert_eq!(answer["error"], "invalid_input");
        assert_eq!(answer["field"], field, "{body} → {answer}");
    }
    let (status, answer) = post(
        &s,
        "/setpoint/batch",
        json!({"requests": [{"t_in": 25.0, "rh_in": 65.0, "t_out": 91.0, "rh_out": 80.0}]}),
    )
    .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(answer["field"], "requests[0].t_out");
    // An oversized body is refused before it is read whole.
    let big = json!({"requests": vec![json!({"t_in": 25.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}); 10_000]});
    let (status, _) = post(&s, "/setpoint/batch", big).await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
}

/// Every data error names the JSON path of the offending value, whatever kind of error it is.
#[tokio::test]
async fn error_fields_are_the_json_path_every_time() {
    let db = TestDb::sqlite().await;
    let s = state(&db).await;
    let room = json!({"t_in": 25.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0});
    let mut missing = room.clone();
    missing.as_object_mut().unwrap().remove("t_in");
    let cases = [
        ("/setpoint", json!({"t_in": true}), "t_in"),
        (
            "/setpoint",
            json!({"t_in": "25", "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}),
            "t_in",
        ),
        (
            "/setpoint",
            json!({"t_in": 25.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": "80"}),
            "rh_out",
        ),
        (
            "/setpoint",
            json!({"t_in": 25.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0, "zone": 7}),
            "zone",
        ),
        (
            "/setpoint",
            json!({"rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}),
            "t_in",
        ),
        ("/setpoint", json!([1, 2]), "body"),
        (
            "/setpoint/batch",
            json!({"requests": [room.clone(), missing]}),
            "requests[1].t_in",
        ),
        (
            "/setpoint/batch",
            json!({"requests": [room.clone(), {"t_in": null}]}),
            "requests[1].t_in",
        ),
        (
            "/setpoint/batch",
            json!({"requests": [room.clone(), {"t_in": 1, "x": 1}]}),
            "requests[1].x",
        ),
        ("/setpoint/batch", json!({"requests": 5}), "requests"),
        ("/comfort/predict", json!({"ta": 22.0, "rh": "humid"}), "rh"),
        (
            "/comfort/predict",
            json!({"ta": 22.0, "rh": 50.0, "allow_out_of_range": 1}),
            "allow_out_of_range",
        ),
    ];
    for (uri, body, field) in cases {
        let (status, answer) = post(&s, uri, body.clone()).await;
        assert_eq!(
            status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{uri} {body} → {answer}"
        );
        assert_eq!(answer["field"], field, "{uri} {body} → {answer}");
    }
    let training = [
        (json!({"agent": "ddpg", "seed": -1}), "seed"),
        (json!({"agent": "ddpg", "seed": "1"}), "seed"),
        (json!({"agent": "ddpg", "seed": 1.5}), "seed"),
        // One above 2^53 - 1, the schema's maximum.
        (
            json!({"agent": "ddpg", "seed": 9_007_199_254_740_992_u64}),
            "seed",
        ),
        (json!({"agent": "ddpg", "hours": "10"}), "hours"),
        (json!({"agent": "ddpg", "hours": 1, "threshold": -1}), "threshold"),
        (json!({"agent": "ddpg", "hours": 1, "threshold": 4}), "threshold"),
        (json!({"agent": "ddpg", "hours": 1, "beta": 1e308}), "beta"),
        (json!({"agent": "ddpg", "comfort": "/etc/passwd"}), "comfort"),
        (json!({"agent": 5}), "agent"),
        (json!({"hours": 5}), "agent"),
    ];
    for (body, field) in training {
        let (status, answer) = with_token(&s, "POST", "/training", body.clone()).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body} → {answer}");
        assert_eq!(answer["field"], field, "{body} → {answer}");
        // Numbers are echoed as numbers are written, not as 309 digits.
        let message = answer["message"].as_str().unwrap();
        assert!(message.len() < 200, "{message}");
    }
    let (_, answer) = with_token(&s, "POST", "/training", json!({"agent": "ddpg", "beta": 1e308})).await;
    assert!(answer["message"].as_str().unwrap().contains("1e308"), "{answer}");
    let (status, answer) = with_token(&s, "PUT", "/policies/active", json!({"name": 3})).await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("name"))
    );
    let (status, answer) = call(&s, "GET", "/zones/a/history?limit=abc", None, None).await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("limit")),
        "{answer}"
    );
    let (status, answer) = call(&s, "GET", "/zones/a/history?lmit=3", None, None).await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("lmit")),
        "{answer}"
    );
    // Malformed JSON and trailing bytes are the body's fault.
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        "{\"t_in\": 2",
        Some("application/json"),
        None,
    )
    .await;
    assert_eq!(
        (reply.status, reply.body["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("body"))
    );
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &format!("{room} x"),
        Some("application/json"),
        None,
    )
    .await;
    assert_eq!(
        (reply.status, reply.body["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("body"))
    );
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room.to_string(),
        Some("text/plain"),
        None,
    )
    .await;
    assert_eq!(reply.body["field"], "content-type", "{}", reply.body);
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room.to_string(),
        Some("application/merge-patch+json"),
        None,
    )
    .await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
}

#[tokio::test]
async fn comfort_predict_gives_the_network_and_pmv() {
    let db = TestDb::sqlite().await;
    let s = state(&db).await;
    let (status, body) = post(
        &s,
        "/comfort/predict",
        json!({"ta": 22.0, "rh": 60.0, "tr": 22.0, "vel": 0.1, "met": 1.2, "clo": 0.5}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert!((body["pmv"].as_f64().unwrap() - -0.75).abs() < 0.1, "{body}");
    assert!(body["ppd"].as_f64().unwrap() > 5.0);
    assert!(body["sensation"].as_f64().unwrap().abs() < 3.0);
    // Outside ISO 7730's range: 422 naming the input, unless asked to compute anyway.
    let (status, body) = post(&s, "/comfort/predict", json!({"ta": 34.0, "rh": 50.0})).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(body["field"], "ta");
    let (status, _) = post(
        &s,
        "/comfort/predict",
        json!({"ta": 34.0, "rh": 50.0, "allow_out_of_range": true}),
    )
    .await;
    assert_eq!(status, StatusCode::OK);
}

/// A small network that takes the outdoor air's temperature and humidity, trained on a smooth
/// synthetic relation.
fn outdoor_network() -> setpoint::comfort::BayesNet {
    use setpoint::comfort::bayes_net::{
        BayesNetConfig, Provenance, TrainingData, RH_OUT_INPUT_NAME, T_OUT_INPUT_NAME,
    };
    let mut rows = Vec::new();
    let mut targets = Vec::new();
    for i in 0..240 {
        let (ta, rh, t_out) = (
            18.0 + (i % 12) as f64,
            40.0 + (i % 5) as f64 * 5.0,
            15.0 + (i / 12) as f64,
        );
        let rh_out = 50.0 + (i % 7) as f64 * 6.0;
        rows.push(vec![ta, ta, rh, 0.1, 1.1, 0.5, t_out, rh_out]);
        targets.push(0.3 * (ta - 24.0) + 0.05 * (t_out - 25.0) + 0.01 * (rh_out - 70.0));
    }
    let config = BayesNetConfig {
        hidden_sizes: vec![3, 3],
        max_iterations: 10,
        committee_size: 1,
        extra_inputs: vec![T_OUT_INPUT_NAME.to_owned(), RH_OUT_INPUT_NAME.to_owned()],
        ..BayesNetConfig::default()
    };
    let data = TrainingData {
        rows: &rows,
        targets: &targets,
        monitor: None,
    };
    setpoint::comfort::BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap()
}

#[tokio::test]
async fn a_network_that_takes_the_outdoor_air_needs_it() {
    let db = TestDb::sqlite().await;
    let config = ServiceConfig {
        database_url: db.url.clone(),
        policy_dirs: vec![],
        ..ServiceConfig::default()
    };
    let s = Arc::new(AppState::new(
        config,
        db.db.clone(),
        None,
        Some(Arc::new(outdoor_network())),
    ));
    for (request, field) in [
        (json!({"ta": 24.0, "rh": 50.0, "rh_out": 70.0}), "t_out"),
        (json!({"ta": 24.0, "rh": 50.0, "t_out": 30.0}), "rh_out"),
        (
            json!({"ta": 24.0, "rh": 50.0, "t_out": 30.0, "rh_out": 170.0}),
            "rh_out",
        ),
    ] {
        let (status, body) = post(&s, "/comfort/predict", request).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(body["field"], field, "{body}");
    }
    let predict = |t_out: f64| {
        let s = Arc::clone(&s);
        async move {
            let (status, body) = post(
                &s,
                "/comfort/predict",
                json!({"ta": 24.0, "rh": 50.0, "t_out": t_out, "rh_out": 70.0}),
            )
            .await;
            assert_eq!(status, StatusCode::OK, "{body}");
            assert_eq!(body["inputs"]["t_out_c"], t_out);
            assert_eq!(body["inputs"]["rh_out_pct"], 70.0);
            body["sensation"].as_f64().unwrap()
        }
    };
    let (mild, hot) = (predict(16.0).await, predict(34.0).await);
    assert!(mild.is_finite() && hot.is_finite() && mild != hot, "{mild} {hot}");
    // The set-point answer's comfort uses the request's outdoor air.
    let (status, body) = post(
        &s,
        "/setpoint",
        json!({"t_in": 24.0, "rh_in": 50.0, "t_out": 30.0, "rh_out": 70.0}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert!(body["comfort"].as_f64().unwrap().is_finite(), "{body}");
}

#[tokio::test]
async fn changing_the_policy_needs_the_token() {
    let db = TestDb::sqlite().await;
    let s = state(&db).await;
    let body = Some(json!({"name": "fixed"}));
    let (status, answer) = call(&s, "PUT", "/policies/active", body.clone(), None).await;
    assert_eq!(status, StatusCode::UNAUTHORIZED, "{answer}");
    let (status, _) = call(
        &s,
        "PUT",
        "/policies/active",
        body.clone(),
        Some("wrong-token-0123456789"),
    )
    .await;
    assert_eq!(status, StatusCode::UNAUTHORIZED);
    let (status, answer) = call(&s, "PUT", "/policies/active", body, Some(TOKEN)).await;
    assert_eq!(status, StatusCode::OK, "{answer}");
    assert_eq!(answer["name"], "fixed");
    let (status, answer) = with_token(&s, "PUT", "/policies/active", json!({"name": "nope"})).await;
    assert_eq!(status, StatusCode::NOT_FOUND, "{answer}");
    let (status, answer) = call(&s, "GET", "/policies", None, None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(answer["active"]["name"], "fixed");
}

#[tokio::test]
async fn health_metrics_and_unknown_routes() {
    let db = TestDb::sqlite().await;
    let s = state(&db).await;
    let (status, body) = call(&s, "GET", "/health", None, None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(body["database"]["reachable"], true);
    post(
        &s,
        "/setpoint",
        json!({"t_in": 26.0, "rh_in": 65.0, "t_out": 31.0, "rh_out": 80.0}),
    )
    .await;
    let (status, body) = call(&s, "GET", "/metrics", None, None).await;
    assert_eq!(status, StatusCode::OK);
    let text = body.as_str().unwrap();
    assert!(
        text.contains("setpoint_http_requests_total{route=\"/setpoint\",method=\"POST\",status=\"200\"} 1"),
        "{text}"
    );
    assert!(text.contains("setpoint_setpoint_decisions_total"), "{text}");
    let (status, body) = call(&s, "GET", "/nope", None, None).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(body["error"], "not_found");
    let (status, _) = call(&s, "GET", "/zones/ghost/history", None, None).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn a_real_server_answers_http_and_the_bridge_loop_answers_rows() {
    for db in TestDb::all("api_server").await {
        let s = state(&db).await;
        let running = setpoint::api::start(Arc::clone(&s)).await.unwrap();
        let base = format!("http://{}", running.addr);
        let client = reqwest::Client::new();
        let health = get_json(&client, &format!("{base}/health")).await;
        assert_eq!(health["status"], "ok");

        let zones = ["a", "b"].map(|z| ZoneRow {
            zone_id: z.into(),
            name: z.into(),
            floor_area_m2: 307.0,
            source: "test".into(),
        });
        bridge::register_zones(&db.db, &zones).await.unwrap();
        // Zone a is current at slot 0; zone b has slot 0 and a newer slot 3, so its slot 0 is stale.
        let rows = [state_row("a", 0), state_row("b", 0), state_row("b", 3)];
        bridge::write_states(&db.db, &rows, &[]).await.unwrap();
        let mut answered = Vec::new();
        for _ in 0..200 {
            let (_, _, n) = bridge::row_counts(&db.db).await.unwrap();
            if n == 3 {
                answered = bridge::zone_history(&db.db, "b", 10).await.unwrap().1;
                break;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        assert_eq!(
            answered.len(),
            2,
            "{}: the bridge loop answered every row",
            db.url
        );
        let stale = answered.iter().find(|r| r.slot_idx == 0).unwrap();
        assert!(stale.is_fallback && stale.decided_by == "fallback", "{stale:?}");
        let fresh = answered.iter().find(|r| r.slot_idx == 3).unwrap();
        assert!(
            !fresh.is_fallback && fresh.decided_by.starts_with("fixed@"),
            "{fresh:?}"
        );

        let history = get_json(&client, &format!("{base}/zones/a/history?limit=5")).await;
        assert_eq!(history["setpoints"].as_array().unwrap().len(), 1, "{history}");
        let metrics = client
            .get(format!("{base}/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        assert!(metrics.contains("reason=\"stale\""), "{metrics}");
        running.shutdown().await.unwrap();
        db.drop_db().await;
    }
}

#[tokio::test]
async fn a_training_job_runs_and_its_policy_can_be_activated() {
    let db = TestDb::sqlite().await;
    let dir = tempfile::tempdir().unwrap();
    let mut config = common::service_config(&db);
    // The default layout: policies/ searched, jobs writing to policies/jobs/job-N-agent.
    config.policy_dirs = vec![dir.path().join("policies")];
    config.jobs_dir = dir.path().join("policies").join("jobs");
    let s = Arc::new(AppState::new(config, db.db.clone(), None, None));

    // 1.0 is the integer 1, as JSON Schema reads it.
    let request = json!({"agent": "qlearning", "hours": 48, "comfort": "pmv", "seed": 1.0});
    let (status, _) = post(&s, "/training", request.clone()).await;
    assert_eq!(status, StatusCode::UNAUTHORIZED);
    let (status, body) = with_token(&s, "POST", "/training", json!({"agent": "ppo"})).await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("agent")),
        "{body}"
    );
    let (status, body) = with_token(&s, "POST", "/training", json!({"agent": "dqn", "beta": -1.0})).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
    assert_eq!(body["field"], "beta", "{body}");

    let (status, body) = with_token(&s, "POST", "/training", request).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{body}");
    assert_eq!(body["request"]["seed"], 1, "{body}");
    let id = body["id"].as_u64().unwrap();
    let mut job = Value::Null;
    for _ in 0..600 {
        job = call(&s, "GET", &format!("/training/{id}"), None, None).await.1;
        if job["state"] == "succeeded" || job["state"] == "failed" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["slots"], 96);
    assert_eq!(job["episode"], 2);
    let (_, list) = call(&s, "GET", "/training", None, None).await;
    assert_eq!(list["jobs"].as_array().unwrap().len(), 1);

    let name = format!("job-{id}-qlearning");
    let (_, policies) = call(&s, "GET", "/policies", None, None).await;
    let listed = policies["available"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name.as_str())
        .unwrap_or_else(|| panic!("{name} is not listed: {policies}"))
        .clone();
    // Where it lies on the server is for token holders only.
    assert!(listed.get("path").is_none(), "{policies}");
    let (_, policies) = call(&s, "GET", "/policies", None, Some(TOKEN)).await;
    let path = policies["available"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name.as_str())
        .and_then(|p| p["path"].as_str())
        .unwrap_or_else(|| panic!("{policies}"))
        .to_owned();
    assert!(path.ends_with(&format!("jobs/{name}")), "{path}");
    let (status, body) = with_token(&s, "PUT", "/policies/active", json!({"name": name})).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body["kind"], "qlearning");
    let (_, answer) = post(
        &s,
        "/setpoint",
        json!({"t_in": 27.0, "rh_in": 70.0, "t_out": 31.0, "rh_out": 80.0}),
    )
    .await;
    assert_eq!(answer["policy"]["name"], name.as_str(), "{answer}");
    let t = answer["t_set"].as_f64().unwrap();
    assert!((18.0..=30.0).contains(&t));
    let (status, _) = call(&s, "DELETE", "/training/99", None, Some(TOKEN)).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
}
