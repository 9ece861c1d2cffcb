//! The SQL bridge: the table contract between a building and its controller, and the queries both
//! sides run. This is the only module of the workspace that knows SQL.
//!
//! The contract (documented for integrators in `docs/tables.md`; the schema itself in
//! `migrations/`): a `zone` registry, `zone_state` rows written by the building each slot,
//! `setpoint` rows written by the controller, both keyed by `(zone_id, slot_idx)` so that a
//! retried write never duplicates a row, and the simulator's private `sim_checkpoint`, one row per
//! zone that only moves forward. MySQL/MariaDB and SQLite are supported through one code path
//! (sqlx's `Any` driver); the few statements whose syntax differs are picked per [`Backend`].
//! Both sides ride out an unreachable database with [`retry`] and poll with [`PollInterval`].

mod fleet;
mod queries;
mod retry;
mod rows;
pub mod stats;

use std::str::FromStr;
use std::time::Duration;

use sqlx::any::{AnyConnectOptions, AnyPoolOptions};
use sqlx::{AnyPool, ConnectOptions, Executor};

pub use fleet::*;
pub use queries::*;
pub use retry::{connect_with_retry, retry, PollInterval};
pub use rows::*;

/// The database systems the bridge speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// MySQL 8 or MariaDB 10.5+.
    MySql,
    /// SQLite 3 (file or in memory).
    Sqlite,
}

impl Backend {
    /// Picks the backend from a database URL's scheme.
    pub fn from_url(url: &str) -> Result<Self, BridgeError> {
        let scheme = url.split(':').next().unwrap_or_default();
        match scheme {
            "mysql" | "mariadb" => Ok(Self::MySql),
            "sqlite" => Ok(Self::Sqlite),
            _ => Err(BridgeError::UnsupportedUrl { url: redact(url) }),
        }
    }

    /// The name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::MySql => "mysql",
            Self::Sqlite => "sqlite",
        }
    }
}

/// A connection pool to the bridge database, with its backend.
#[derive(Debug, Clone)]
pub struct Database {
    pool: AnyPool,
    backend: Backend,
}

/// Why a bridge operation failed.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The URL names no supported database.
    #[error("unsupported database URL {url}: use mysql://… (MySQL/MariaDB) or sqlite:… (SQLite)")]
    UnsupportedUrl {
        /// The URL, without its password.
        url: String,
    },
    /// The database answered with an error, or could not be reached.
    #[error("database error: {0}")]
    Sql(#[from] sqlx::Error),
    /// The migrations could not be applied.
    #[error("database migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// A row holds a value that the contract does not allow.
    #[error("table {table}, zone {zone_id}, slot {slot_idx}: {reason}")]
    BadRow {
        /// The table.
        table: &'static str,
        /// The row's zone.
        zone_id: String,
        /// The row's slot.
        slot_idx: i64,
        /// What is wrong.
        reason: String,
    },
}

impl BridgeError {
    /// Whether retrying may help: the database was unreachable or the connection dropped, as
    /// opposed to a statement or a row the database rejected.
    pub fn is_transient(&self) -> bool {
        match self {
            Self::Sql(e) => {
                matches!(
                    e,
                    sqlx::Error::Io(_)
                        | sqlx::Error::PoolTimedOut
                        | sqlx::Error::PoolClosed
                        | sqlx::Error::WorkerCrashed
                        | sqlx::Error::Tls(_)
                        | sqlx::Error::Protocol(_)
                ) || e.as_database_error().is_some_and(|d| {
                    // SQLite busy or locked, and a MySQL deadlock (SQLSTATE 40001): retry the transaction.
                    let code = d.code().unwrap_or_default();
                    matches!(code.as_ref(), "5" | "6" | "517" | "40001")
                })
            }
            Self::Migrate(_) | Self::UnsupportedUrl { .. } | Self::BadRow { .. } => false,
        }
    }
}

static SQLITE_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/sqlite");
static MYSQL_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/mysql");

impl Database {
    /// Connects to `url` (`mysql://user:pass@host/db`, `sqlite://path.db`, `sqlite::memory:`),
    /// creating a missing SQLite file, and applies the migrations.
    pub async fn connect(url: &str) -> Result<Self, BridgeError> {
        sqlx::any::install_default_drivers();
        let backend = Backend::from_url(url)?;
        let url = match backend {
            Backend::Sqlite if !url.contains("mode=") && !url.contains(":memory:") => {
                format!("{url}{}mode=rwc", if url.contains('?') { '&' } else { '?' })
            }
            _ => url.to_owned(),
        };
        let options = AnyConnectOptions::from_str(&url)?.log_statements(tracing::log::LevelFilter::Trace);
        // One in-memory SQLite database lives as long as its connection: keep a single one.
        let max_connections = if url.contains(":memory:") { 1 } else { 8 };
        let pool = AnyPoolOptions::new()
            .max_connections(max_connections)
            .min_connections(if url.contains(":memory:") { 1 } else { 0 })
            .idle_timeout(if url.contains(":memory:") {
                None
            } else {
                Some(Duration::from_secs(600))
            })
            .max_lifetime(if url.contains(":memory:") {
                None
            } else {
                Some(Duration::from_secs(1800))
            })
            .acquire_timeout(Duration::from_secs(10))
            .after_connect(move |conn, _meta| {
                Box::pin(async move {
                    if backend == Backend::Sqlite {
                        // WAL lets the simulator and the controller read and write concurrently;
                        // the busy timeout makes a writer wait for the other instead of failing.
                        conn.execute("PRAGMA journal_mode = WAL").await?;
                        conn.execute("PRAGMA synchronous = NORMAL").await?;
                        conn.execute("PRAGMA busy_timeout = 10000").await?;
                        conn.execute("PRAGMA foreign_keys = ON").await?;
                    }
                    Ok(())
                })
            })
            .connect_with(options)
            .await?;
        let migrator = match backend {
            Backend::Sqlite => &SQLITE_MIGRATOR,
            Backend::MySql => &MYSQL_MIGRATOR,
        };
        migrator.run(&pool).await?;
        Ok(Self { pool, backend })
    }

    /// The backend behind the pool.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The pool, for the queries of this module.
    pub(crate) fn pool(&self) -> &AnyPool {
        &self.pool
    }

    /// Checks that the database answers.
    pub async fn ping(&self) -> Result<(), BridgeError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    /// Runs one statement as given and returns the rows it changed: for operators' tools and for
    /// tests that write what a faulty building system might (the bridge's own statements are the
    /// functions of this module).
    pub async fn execute_sql(&self, sql: &str) -> Result<u64, BridgeError> {
        Ok(sqlx::query(sql).execute(&self.pool).await?.rows_affected())
    }

    /// Closes every connection.
    pub async fn close(&self) {
        self.pool.close().await;
    }
}

/// A database URL with its database name replaced by `name` (`mysql://h/test` → `mysql://h/name`).
pub fn with_database_name(url: &str, name: &str) -> String {
    let (base, query) = url.split_once('?').map_or((url, None), |(b, q)| (b, Some(q)));
    let scheme_end = base.find("://").map_or(0, |i| i + 3);
    let path_start = base[scheme_end..]
        .find('/')
        .map_or(base.len(), |i| scheme_end + i);
    let mut out = format!("{}/{name}", &base[..path_start]);
    if let Some(q) = query {
        out.push('?');
        out.push_str(q);
    }
    out
}

/// Creates a database on the server of `url` (MySQL) or the file (SQLite) if missing.
pub async fn create_database(url: &str) -> Result<(), BridgeError> {
    use sqlx::migrate::MigrateDatabase;
    sqlx::any::install_default_drivers();
    if !sqlx::Any::database_exists(url).await? {
        sqlx::Any::create_database(url).await?;
    }
    Ok(())
}

/// Drops the database of `url` (MySQL) or deletes the file (SQLite) if present.
pub async fn drop_database(url: &str) -> Result<(), BridgeError> {
    use sqlx::migrate::MigrateDatabase;
    sqlx::any::install_default_drivers();
    if sqlx::Any::database_exists(url).await? {
        sqlx::Any::drop_database(url).await?;
    }
    Ok(())
}

/// A URL with its password replaced, for messages.
pub fn redact(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme_end), Some(at)) if at > scheme_end => {
            let credentials = &url[scheme_end + 3..at];
            match credentials.find(':') {
                Some(colon) => format!(
                    "{}{}:***{}",
                    &url[..scheme_end + 3],
                    &credentials[..colon],
                    &url[at..]
                ),
                None => url.to_owned(),
            }
        }
        _ => url.to_owned(),
    }
}

/// Milliseconds since the Unix epoch, for `created_at_ms`.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backend_comes_from_the_scheme() {
        assert_eq!(
            Backend::from_url("mysql://root@127.0.0.1/test").unwrap(),
            Backend::MySql
        );
        assert_eq!(
            Backend::from_url("sqlite://setpoint.db").unwrap(),
            Backend::Sqlite
        );
        assert_eq!(Backend::from_url("sqlite::memory:").unwrap(), Backend::Sqlite);
        let err = Backend::from_url("postgres://u:secret@h/db")
            .unwrap_err()
            .to_string();
        assert!(err.contains("u:***@h/db") && !err.contains("secret"), "{err}");
    }

    #[test]
    fn replaces_the_database_name() {
        assert_eq!(
            with_database_name("mysql://root@127.0.0.1:3306/test", "x"),
            "mysql://root@127.0.0.1:3306/x"
        );
        assert_eq!(with_database_name("mysql://root@h", "x"), "mysql://root@h/x");
        assert_eq!(
            with_database_name("mysql://u:p@h/db?ssl-mode=disabled", "x"),
            "mysql://u:p@h/x?ssl-mode=disabled"
        );
    }

    #[test]
    fn redacts_only_the_password() {
        assert_eq!(redact("mysql://root@h/db"), "mysql://root@h/db");
        assert_eq!(redact("mysql://app:pw@h:3306/db"), "mysql://app:***@h:3306/db");
    }
}
