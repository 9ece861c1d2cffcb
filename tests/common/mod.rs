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
