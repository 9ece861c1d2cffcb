//! Shared helpers of the integration tests: a fresh database per test on every backend.

#![allow(dead_code)]

use setpoint::sim::bridge::{self, Database};

/// The MariaDB/MySQL server the tests use; override with `SETPOINT_TEST_MYSQL_URL`.
pub fn mysql_server_url() -> String {
    std::env::var("SETPOINT_TEST_MYSQL_URL").unwrap_or_else(|_| "mysql://root@127.0.0.1:3306/test".into())
}

/// A database created for one test and dropped by [`TestDb::drop_db`].
pub struct TestDb {
    pub url: String,
    pub db: Database,
    _dir: Option<tempfile::TempDir>,
}

impl TestDb {
    /// A fresh SQLite file in a temporary directory.
    pub async fn sqlite() -> TestDb {
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}", dir.path().join("bridge.db").display());
        let db = Database::connect(&url).await.expect("SQLite opens");
        TestDb {
            url,
            db,
            _dir: Some(dir),
        }
    }

    /// A fresh database on the MariaDB/MySQL server, or `None` (said loudly) when the server is
    /// unreachable and `SETPOINT_REQUIRE_MYSQL` is not set. CI sets it, so there it fails instead.
    pub async fn mysql(test: &str) -> Option<TestDb> {
        let name = format!("setpoint_test_{}_{}_{}", test, std::process::id(), unique());
        let url = bridge::with_database_name(&mysql_server_url(), &name);
        match bridge::create_database(&url).await {
            Ok(()) => {}
            Err(e) if std::env::var_os("SETPOINT_REQUIRE_MYSQL").is_none() => {
                eprintln!("SKIPPED the MariaDB half of {test}: server unreachable ({e}); set SETPOINT_TEST_MYSQL_URL");
                return None;
            }
            Err(e) => panic!("MariaDB is required (SETPOINT_REQUIRE_MYSQL) but unreachable: {e}"),
        }
        let db = Database::connect(&url)
            .await
            .expect("the fresh MariaDB database accepts the migrations");
        Some(TestDb { url, db, _dir: None })
    }

    /// Every backend available here: SQLite always, MariaDB when reachable.
    pub async fn all(test: &str) -> Vec<TestDb> {
        let mut dbs = vec![TestDb::sqlite().await];
        dbs.extend(TestDb::mysql(test).await);
        dbs
    }

    /// Closes the pool and drops the database.
    pub async fn drop_db(self) {
        self.db.close().await;
        bridge::drop_database(&self.url)
            .await
            .expect("the test database drops");
    }
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// The bearer token of [`service_config`].
pub const TOKEN: &str = "test-token-0123456789abcdef";

/// A service configuration over `db`: the token [`TOKEN`], port 0, and no policy directories.
pub fn service_config(db: &TestDb) -> setpoint::config::ServiceConfig {
    let mut config = setpoint::config::ServiceConfig {
        database_url: db.url.clone(),
        ..setpoint::config::ServiceConfig::default()
    };
    config.api_token = Some(setpoint::config::ApiToken::new(TOKEN));
    config.listen = "127.0.0.1:0".parse().unwrap();
    config.policy_dirs = vec![];
    config
}

/// An answer of [`call`].
pub struct Reply {
    /// Its status.
    pub status: axum::http::StatusCode,
    /// Its `content-type`, if any.
    pub content_type: Option<String>,
    /// Its body as JSON, or the text as a JSON string when it is not JSON.
    pub body: serde_json::Value,
}

/// One request to the API over `state`, without a socket; a JSON body when `body` is given, and
/// `Authorization: Bearer <token>` when `token` is.
pub async fn call(
    state: &std::sync::Arc<setpoint::service::AppState>,
    method: &str,
    uri: &str,
    body: Option<&serde_json::Value>,
    token: Option<&str>,
) -> Reply {
    use http_body_util::BodyExt;
    use tower::ServiceExt;
    let mut request = axum::http::Request::builder().method(method).uri(uri);
    if let Some(t) = token {
        request = request.header("authorization", format!("Bearer {t}"));
    }
    let request = match body {
        Some(b) => request
            .header("content-type", "application/json")
            .body(axum::body::Body::from(b.to_string())),
        None => request.body(axum::body::Body::empty()),
    };
    let response = setpoint::api::app(std::sync::Arc::clone(state))
        .oneshot(request.unwrap())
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
        .unwrap_or_else(|_| serde_json::Value::String(String::from_utf8_lossy(&bytes).into()));
    Reply {
        status,
        content_type,
        body,
    }
}

/// `GET url` over a real socket, its body parsed as JSON.
pub async fn get_json(client: &reqwest::Client, url: &str) -> serde_json::Value {
    client.get(url).send().await.unwrap().json().await.unwrap()
}

/// A state row of `zone` at `slot` (slot 0 starts on 2026-01-01).
pub fn state_row(zone: &str, slot: i64) -> bridge::ZoneStateRow {
    bridge::ZoneStateRow {
        zone_id: zone.into(),
        slot_idx: slot,
        slot_start_unix_s: 1_767_196_800 + slot * 1800,
        t_in_c: 26.0,
        rh_in_pct: 62.0,
        t_out_c: 31.0,
        rh_out_pct: 78.0,
        t_mrt_c: 26.5,
        occupants: 20,
        hvac_kwh: 2.0,
        cooling_load_kwh: 7.0,
        heating_kwh: 0.0,
        created_at_ms: bridge::now_ms(),
    }
}

/// The `setpoint-sim` binary beside the `setpoint` one this test binary was built with.
pub fn sim_binary() -> std::path::PathBuf {
    let path = std::path::PathBuf::from(env!("CARGO_BIN_EXE_setpoint")).with_file_name("setpoint-sim");
    assert!(
        path.is_file(),
        "{} is missing: build the workspace first (`cargo test --workspace` does)",
        path.display()
    );
    path
}

/// A loopback port free at the time of the call.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}
