//! The API under conditions a hostile or unlucky client brings: the database gone (unreachable
//! or silent), a flood of zone names, foreign requests for a zone, half-open connections, bearer
//! schemes in any case, oversized and chunked bodies, methods a path does not serve, and more
//! training jobs than the service keeps.

use crate::api::call_raw;
use crate::common;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use common::{TestDb, TOKEN};
use serde_json::{json, Value};
use setpoint::service::policy::{Decision, Policy, PolicyError, PolicyInfo, PolicyInput};
use setpoint::service::AppState;
use setpoint::sim::SetPoint;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// A TCP forwarder to a database server that a test can cut: open connections are dropped,
/// and new ones are then refused (the port closed) or, when `silent`, accepted and never answered
/// (a network partition).
struct Cable {
    addr: SocketAddr,
    cut: Arc<AtomicBool>,
    accept: tokio::task::JoinHandle<()>,
    links: Arc<Mutex<Vec<tokio::task::JoinHandle<()>>>>,
    held: Arc<Mutex<Vec<TcpStream>>>,
}

impl Cable {
    async fn to(target: SocketAddr) -> Cable {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let cut = Arc::new(AtomicBool::new(false));
        let links: Arc<Mutex<Vec<tokio::task::JoinHandle<()>>>> = Arc::default();
        let held: Arc<Mutex<Vec<TcpStream>>> = Arc::default();
        let accept = tokio::spawn({
            let (cut, links, held) = (Arc::clone(&cut), Arc::clone(&links), Arc::clone(&held));
            async move {
                while let Ok((mut client, _)) = listener.accept().await {
                    if cut.load(Ordering::SeqCst) {
                        held.lock().unwrap().push(client);
                        continue;
                    }
                    let link = tokio::spawn(async move {
                        if let Ok(mut server) = TcpStream::connect(target).await {
                            let _ = tokio::io::copy_bidirectional(&mut client, &mut server).await;
                        }
                    });
                    links.lock().unwrap().push(link);
                }
            }
        });
        Cable {
            addr,
            cut,
            accept,
            links,
            held,
        }
    }

    /// Drops every open connection; then refuses new ones, or holds them silent.
    fn cut(&self, silent: bool) {
        self.cut.store(true, Ordering::SeqCst);
        if !silent {
            self.accept.abort();
        }
        for link in self.links.lock().unwrap().drain(..) {
            link.abort();
        }
    }
}

impl Drop for Cable {
    fn drop(&mut self) {
        self.accept.abort();
        self.held.lock().unwrap().clear();
    }
}

/// With the database unreachable or silent, `/health` answers 503 within its own short wait with
/// a body naming the database, and the endpoints that read it answer 503 with an `Error` body,
/// long before the request timeout.
#[tokio::test]
async fn a_database_outage_is_a_prompt_503_with_a_body() {
    for silent in [false, true] {
        let Some(server) = TestDb::mysql("api_outage").await else {
            return;
        };
        let url = server.url.clone();
        let rest = url.split_once("://").unwrap().1;
        let host_port = rest.rsplit_once('@').map_or(rest, |(_, h)| h);
        let host_port = host_port.split('/').next().unwrap();
        let target: SocketAddr = tokio::net::lookup_host(host_port).await.unwrap().next().unwrap();
        let cable = Cable::to(target).await;
        let through = url.replacen(host_port, &cable.addr.to_string(), 1);
        let db = setpoint::sim::bridge::Database::connect(&through).await.unwrap();
        let mut config = common::service_config(&server);
        config.database_url = through;
        let s = Arc::new(AppState::new(config, db.clone(), None, None));
        let (status, body) = get(&s, "/health").await;
        assert_eq!(
            (status, body["status"].as_str()),
            (StatusCode::OK, Some("ok")),
            "{body}"
        );
        assert_eq!(body["down"], json!([]));

        cable.cut(silent);
        let request_timeout = Duration::from_millis(s.config.http.request_timeout_ms);
        let started = Instant::now();
        let (status, body) = get(&s, "/health").await;
        let health_took = started.elapsed();
        assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "silent {silent}: {body}");
        assert_eq!(body["status"], "degraded", "{body}");
        assert_eq!(body["down"], json!(["database"]), "{body}");
        assert_eq!(body["database"]["reachable"], false, "{body}");
        assert!(body["database"]["error"].is_string(), "{body}");
        // The health check's own wait is 800 ms; it never waits for the pool's acquire timeout.
        assert!(
            health_took < Duration::from_secs(3),
            "silent {silent}: {health_took:?}"
        );
        for uri in ["/zones", "/zones/a/history"] {
            let started = Instant::now();
            let (status, body) = get(&s, uri).await;
            assert_eq!(
                status,
                StatusCode::SERVICE_UNAVAILABLE,
                "{uri}, silent {silent}: {body}"
            );
            assert_eq!(body["error"], "unavailable", "{body}");
            assert!(
                started.elapsed() < request_timeout,
                "{uri}: {:?}",
                started.elapsed()
            );
        }
        drop(cable);
        db.close().await;
        server.drop_db().await;
    }
}

async fn get(s: &Arc<AppState>, uri: &str) -> (StatusCode, Value) {
    let reply = common::call(s, "GET", uri, None, None).await;
    (reply.status, reply.body)
}

/// A policy that follows the room: two kelvin below the indoor temperature.
struct FollowTheRoom(PolicyInfo);

impl Policy for FollowTheRoom {
    fn info(&self) -> &PolicyInfo {
        &self.0
    }

    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<Decision>, PolicyError> {
        Ok(inputs
            .iter()
            .map(|i| {
                Decision::on(SetPoint {
                    t_set_c: i.t_in_c - 2.0,
                    rh_set_pct: 55.0,
                })
            })
            .collect())
    }
}

fn follow_the_room() -> Box<dyn Policy> {
    Box::new(FollowTheRoom(PolicyInfo {
        name: "follow".into(),
        version: "1".into(),
        kind: "fixed".into(),
        features: vec![],
    }))
}

fn room(t_in: f64, zone: &str) -> Value {
    json!({"t_in": t_in, "rh_in": 60.0, "t_out": 30.0, "rh_out": 80.0, "zone": zone})
}

/// Naming a zone needs the token, so foreign requests cannot move a zone's baseline of the
/// per-slot change limit; and however many zone names arrive, the memory holds at most
/// `http.max_api_zones`.
#[tokio::test]
async fn zone_memory_is_bounded_and_only_the_token_moves_it() {
    let db = TestDb::sqlite().await;
    let mut config = common::service_config(&db);
    config.control.max_t_change_per_slot_k = Some(0.5);
    config.http.max_api_zones = 100;
    let s = Arc::new(AppState::new(
        config,
        db.db.clone(),
        Some(follow_the_room()),
        None,
    ));
    let t_set = |body: &Value| body["t_set"].as_f64().unwrap();

    // The legitimate client: a warm room, 26 °C → 24 °C, then held there by steady requests.
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room(26.0, "lab").to_string(),
        Some("application/json"),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
    let baseline = t_set(&reply.body);
    assert_eq!(baseline, 24.0);
    // Ten foreign "cold" requests for the same zone, without the token or with a wrong one.
    for authorization in [None, Some("Bearer wrong-token-0123456789")] {
        for _ in 0..5 {
            let reply = call_raw(
                &s,
                "POST",
                "/setpoint",
                &room(12.0, "lab").to_string(),
                Some("application/json"),
                authorization,
            )
            .await;
            assert_eq!(reply.status, StatusCode::UNAUTHORIZED, "{}", reply.body);
            let batch = json!({"requests": [room(12.0, "lab")]}).to_string();
            let reply = call_raw(
                &s,
                "POST",
                "/setpoint/batch",
                &batch,
                Some("application/json"),
                authorization,
            )
            .await;
            assert_eq!(reply.status, StatusCode::UNAUTHORIZED, "{}", reply.body);
        }
    }
    // The baseline did not move: the next warm answer is still 24 °C, not stepped down.
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room(26.0, "lab").to_string(),
        Some("application/json"),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(t_set(&reply.body), baseline, "{}", reply.body);
    // The token holder does move it, by at most 0.5 K a request.
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room(12.0, "lab").to_string(),
        Some("application/json"),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(t_set(&reply.body), baseline - 0.5, "{}", reply.body);
    // Without a zone, anyone is answered, statelessly.
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &json!({"t_in": 12.0, "rh_in": 60.0, "t_out": 30.0, "rh_out": 80.0, "zone": null}).to_string(),
        Some("application/json"),
        None,
    )
    .await;
    assert_eq!(
        (reply.status, t_set(&reply.body)),
        (StatusCode::OK, 18.0),
        "{}",
        reply.body
    );

    // A flood of distinct names, in batches of 500: the memory stays at its bound.
    for chunk in 0..20 {
        let requests: Vec<Value> = (0..500)
            .map(|i| room(25.0, &format!("flood-{chunk}-{i}")))
            .collect();
        let body = json!({ "requests": requests }).to_string();
        let reply = call_raw(
            &s,
            "POST",
            "/setpoint/batch",
            &body,
            Some("application/json"),
            Some(&format!("bearer {TOKEN}")),
        )
        .await;
        assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
        let memory = s.last_api_setpoints.lock().unwrap();
        assert!(
            memory.len() <= 100 && memory.queued() <= 2 * 100 + 16,
            "{} {}",
            memory.len(),
            memory.queued()
        );
    }
    assert_eq!(s.last_api_setpoints.lock().unwrap().len(), 100);
    // A zone name is at most 64 characters, counted as characters.
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room(25.0, &"é".repeat(64)).to_string(),
        Some("application/json"),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
    let reply = call_raw(
        &s,
        "POST",
        "/setpoint",
        &room(25.0, &"é".repeat(65)).to_string(),
        Some("application/json"),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(
        (reply.status, reply.body["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("zone"))
    );
}

/// The bearer scheme is case-insensitive (RFC 9110 §11.1); a method a protected path does not
/// serve is 405 with or without a token; an oversized body is 413 with the JSON error body
/// whether it is chunked or has a content-length.
#[tokio::test]
async fn authorization_methods_and_body_limits() {
    let db = TestDb::sqlite().await;
    let s = Arc::new(AppState::new(
        common::service_config(&db),
        db.db.clone(),
        None,
        None,
    ));
    let fixed = json!({"name": "fixed"}).to_string();
    for scheme in ["Bearer", "bearer", "BEARER", "bEaReR"] {
        let auth = format!("{scheme} {TOKEN}");
        let reply = call_raw(
            &s,
            "PUT",
            "/policies/active",
            &fixed,
            Some("application/json"),
            Some(&auth),
        )
        .await;
        assert_eq!(reply.status, StatusCode::OK, "{scheme}: {}", reply.body);
    }
    for auth in [
        format!("Basic {TOKEN}"),
        TOKEN.to_owned(),
        format!("Bearer {TOKEN}x"),
    ] {
        let reply = call_raw(
            &s,
            "PUT",
            "/policies/active",
            &fixed,
            Some("application/json"),
            Some(&auth),
        )
        .await;
        assert_eq!(reply.status, StatusCode::UNAUTHORIZED, "{auth}: {}", reply.body);
    }
    for (method, uri) in [
        ("GET", "/policies/active"),
        ("POST", "/policies/active"),
        ("PATCH", "/training"),
        ("PUT", "/training/1"),
        ("POST", "/health"),
    ] {
        for auth in [None, Some(format!("Bearer {TOKEN}"))] {
            let reply = call_raw(&s, method, uri, "", None, auth.as_deref()).await;
            assert_eq!(
                reply.status,
                StatusCode::METHOD_NOT_ALLOWED,
                "{method} {uri} {auth:?}"
            );
        }
    }

    // A real socket, for a chunked body and a content-length one.
    let running = setpoint::api::start(Arc::clone(&s)).await.unwrap();
    let big = vec![b'x'; s.config.http.body_limit_bytes + 1];
    let head =
        "POST /setpoint/batch HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nConnection: close\r\n";
    let sized = [
        format!("{head}Content-Length: {}\r\n\r\n", big.len()).into_bytes(),
        big.clone(),
    ]
    .concat();
    let mut chunked = format!("{head}Transfer-Encoding: chunked\r\n\r\n").into_bytes();
    for chunk in big.chunks(8192) {
        chunked.extend(format!("{:x}\r\n", chunk.len()).into_bytes());
        chunked.extend(chunk);
        chunked.extend(b"\r\n");
    }
    chunked.extend(b"0\r\n\r\n");
    for request in [sized, chunked] {
        let (status, content_type, body) = exchange_raw(running.addr, &request).await;
        assert_eq!(status, 413, "{body}");
        assert!(content_type.starts_with("application/json"), "{content_type}");
        let body: Value = serde_json::from_str(&body).unwrap();
        assert_eq!(body["error"], "too_large", "{body}");
    }
    running.shutdown().await.unwrap();
}

/// Sends `request` as bytes (the server may answer before it has read them all) and reads the
/// answer's status, content type and body.
async fn exchange_raw(addr: SocketAddr, request: &[u8]) -> (u16, String, String) {
    let mut stream = TcpStream::connect(addr).await.unwrap();
    let _ = stream.write_all(request).await;
    let mut answer = Vec::new();
    let _ = tokio::time::timeout(Duration::from_secs(10), stream.read_to_end(&mut answer)).await;
    let text = String::from_utf8_lossy(&answer).into_owned();
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    let status = head.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let content_type = head
        .lines()
        .find_map(|l| {
            l.to_ascii_lowercase()
                .strip_prefix("content-type:")
                .map(|v| v.trim().to_owned())
        })
        .unwrap_or_default();
    (status, content_type, body.to_owned())
}

/// Connections that never finish their headers are closed after `http.header_read_timeout_ms`,
/// whether they sent part of a request or nothing; the server answers others all along.
#[tokio::test]
async fn half_open_connections_are_closed_after_the_header_timeout() {
    let db = TestDb::sqlite().await;
    let mut config = common::service_config(&db);
    config.http.header_read_timeout_ms = 300;
    config.bridge.enabled = false;
    let s = Arc::new(AppState::new(config, db.db.clone(), None, None));
    let running = setpoint::api::start(Arc::clone(&s)).await.unwrap();
    let mut idle = Vec::new();
    for i in 0..200 {
        let mut stream = TcpStream::connect(running.addr).await.unwrap();
        if i % 2 == 0 {
            stream
                .write_all(b"GET /health HTTP/1.1\r\nHost: x\r\nX-Slow: ")
                .await
                .unwrap();
        }
        idle.push(stream);
    }
    let health = reqwest::get(format!("http://{}/health", running.addr))
        .await
        .unwrap();
    assert_eq!(health.status(), StatusCode::OK);
    let mut closed = 0;
    for mut stream in idle {
        let mut buf = [0u8; 512];
        // Closed (EOF, perhaps after a 408) well within the wait; an open one would time out.
        let deadline = tokio::time::timeout(Duration::from_secs(10), async {
            loop {
                match stream.read(&mut buf).await {
                    Ok(0) | Err(_) => break true,
                    Ok(_) => continue,
                }
            }
        });
        if deadline.await.unwrap_or(false) {
            closed += 1;
        }
    }
    assert_eq!(closed, 200, "connections left open");
    running.shutdown().await.unwrap();
}

/// Beyond `max_jobs_kept`, the oldest finished job is forgotten; while every kept job is active,
/// a new one is refused with 409.
#[tokio::test]
async fn training_jobs_are_kept_within_the_limit() {
    let db = TestDb::sqlite().await;
    let dir = tempfile::tempdir().unwrap();
    let mut config = common::service_config(&db);
    config.jobs_dir = dir.path().join("jobs");
    config.max_jobs_kept = 2;
    let s = Arc::new(AppState::new(config, db.db.clone(), None, None));
    let submit = |body: Value| {
        let s = Arc::clone(&s);
        async move {
            let reply = common::call(&s, "POST", "/training", Some(&body), Some(TOKEN)).await;
            (reply.status, reply.body)
        }
    };
    let long = json!({"agent": "qlearning", "hours": 100000, "comfort": "pmv"});
    let (first, a) = submit(long.clone()).await;
    let (second, b) = submit(long.clone()).await;
    assert_eq!(
        (first, second),
        (StatusCode::ACCEPTED, StatusCode::ACCEPTED),
        "{a} {b}"
    );
    let (status, body) = submit(long.clone()).await;
    assert_eq!(
        (status, body["error"].as_str()),
        (StatusCode::CONFLICT, Some("conflict")),
        "{body}"
    );
    for job in [&a, &b] {
        let reply = common::call(
            &s,
            "DELETE",
            &format!("/training/{}", job["id"]),
            None,
            Some(TOKEN),
        )
        .await;
        assert_eq!(reply.status, StatusCode::ACCEPTED);
    }
    for _ in 0..1200 {
        if !s.jobs.any_active() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(!s.jobs.any_active(), "the cancelled jobs stop");
    let (status, c) = submit(json!({"agent": "qlearning", "hours": 1, "comfort": "pmv"})).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{c}");
    let ids: Vec<u64> = s.jobs.list().iter().map(|j| j.id).collect();
    assert_eq!(ids, vec![b["id"].as_u64().unwrap(), c["id"].as_u64().unwrap()]);
    assert!(c["id"].as_u64() > b["id"].as_u64());
    for _ in 0..1200 {
        if !s.jobs.any_active() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
