//! Read-only statistics of a run for the benchmarks: how long each decision took, how far the
//! controller has got, and how many statements a database user sent (MariaDB's user statistics).

use sqlx::Row;

use super::{Backend, BridgeError, Database};

/// For every set-point row the controller wrote (not the simulator's holds), the milliseconds
/// between the state row's write and the set-point row's write: the delay a building sees.
#[tracing::instrument(skip(db))]
pub async fn decision_latencies_ms(db: &Database) -> Result<Vec<i64>, BridgeError> {
    let rows = sqlx::query(
        "SELECT s.created_at_ms - z.created_at_ms AS latency_ms \
         FROM setpoint s JOIN zone_state z ON z.zone_id = s.zone_id AND z.slot_idx = s.slot_idx \
         WHERE s.decided_by NOT LIKE 'simulator%'",
    )
    .fetch_all(db.pool())
    .await?;
    rows.iter().map(|r| Ok(r.try_get("latency_ms")?)).collect()
}

/// The highest slot with a set-point row, if any.
#[tracing::instrument(skip(db))]
pub async fn latest_setpoint_slot(db: &Database) -> Result<Option<i64>, BridgeError> {
    let row = sqlx::query("SELECT MAX(slot_idx) AS slot FROM setpoint")
        .fetch_one(db.pool())
        .await?;
    Ok(row.try_get("slot")?)
}

/// Set-point rows that are fallbacks rather than a policy's answer.
#[tracing::instrument(skip(db))]
pub async fn fallback_count(db: &Database) -> Result<i64, BridgeError> {
    let row = sqlx::query("SELECT COUNT(*) AS n FROM setpoint WHERE is_fallback = 1")
        .fetch_one(db.pool())
        .await?;
    Ok(row.try_get("n")?)
}

/// A MariaDB user whose statements the server counts (`userstat`), so that a benchmark can
/// attribute statements to one client. Created on [`StatementCounter::create`], dropped (and
/// `userstat` set back) on [`StatementCounter::remove`].
#[derive(Debug)]
pub struct StatementCounter {
    user: String,
    userstat_was_on: bool,
}

impl StatementCounter {
    /// Creates `user` with every privilege on `database` and turns on the server's user
    /// statistics. `None` when the server is not MariaDB (MySQL has no `userstat`) or SQLite.
    pub async fn create(admin: &Database, user: &str, database: &str) -> Result<Option<Self>, BridgeError> {
        if admin.backend() != Backend::MySql || !is_simple_name(user) || !is_simple_name(database) {
            return Ok(None);
        }
        let Ok(row) = sqlx::query("SELECT @@userstat AS on_")
            .fetch_one(admin.pool())
            .await
        else {
            return Ok(None);
        };
        let userstat_was_on = row.try_get::<i64, _>("on_")? != 0;
        for host in ["%", "localhost"] {
            admin
                .execute_sql(&format!("CREATE USER IF NOT EXISTS '{user}'@'{host}'"))
                .await?;
            admin
                .execute_sql(&format!("GRANT ALL ON `{database}`.* TO '{user}'@'{host}'"))
                .await?;
        }
        admin.execute_sql("SET GLOBAL userstat = 1").await?;
        admin.execute_sql("FLUSH USER_STATISTICS").await?;
        Ok(Some(Self {
            user: user.to_owned(),
            userstat_was_on,
        }))
    }

    /// The user's name.
    pub fn user(&self) -> &str {
        &self.user
    }

    /// Statements the user has sent since it was created (selects, updates and the rest).
    pub async fn statements(&self, admin: &Database) -> Result<i64, BridgeError> {
        let row = sqlx::query(
            "SELECT CAST(COALESCE(SUM(SELECT_COMMANDS + UPDATE_COMMANDS + OTHER_COMMANDS), 0) AS SIGNED) AS n \
             FROM information_schema.USER_STATISTICS WHERE USER = ?",
        )
        .bind(&self.user)
        .fetch_one(admin.pool())
        .await?;
        Ok(row.try_get("n")?)
    }

    /// Drops the user and sets `userstat` back as it was.
    pub async fn remove(self, admin: &Database) -> Result<(), BridgeError> {
        for host in ["%", "localhost"] {
            admin
                .execute_sql(&format!("DROP USER IF EXISTS '{}'@'{host}'", self.user))
                .await?;
        }
        if !self.userstat_was_on {
            admin.execute_sql("SET GLOBAL userstat = 0").await?;
        }
        Ok(())
    }
}

/// Letters, digits and underscores only, so that the name can be spliced into DDL.
fn is_simple_name(name: &str) -> bool {
    !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_simple_names_reach_ddl() {
        assert!(is_simple_name("setpoint_soak_123"));
        assert!(!is_simple_name("x'; DROP USER root; --"));
        assert!(!is_simple_name(""));
    }
}
