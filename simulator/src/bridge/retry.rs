//! Riding out an unreachable database, shared by both sides of the bridge: [`retry`] with
//! backoff, [`connect_with_retry`], and the [`PollInterval`] between two polls of a table.

use std::future::Future;
use std::time::Duration;

use super::{BridgeError, Database};

/// Runs `op` until it succeeds or fails with an error that retrying cannot mend, waiting with
/// exponential backoff (0.1 s doubling to 10 s) between tries and saying so in the log.
pub async fn retry<T, F, Fut>(what: &str, mut op: F) -> Result<T, BridgeError>
where
    F: FnMut() -> Fut,
    Fut: Future<Output = Result<T, BridgeError>>,
{
    let mut wait = Duration::from_millis(100);
    let mut attempt = 1u32;
    loop {
        match op().await {
            Ok(v) => {
                if attempt > 1 {
                    tracing::info!(what, attempt, "database reachable again");
                }
                return Ok(v);
            }
            Err(e) if e.is_transient() => {
                tracing::warn!(what, attempt, retry_in_s = wait.as_secs_f64(), error = %e, "database unreachable; retrying");
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(Duration::from_secs(10));
                attempt += 1;
            }
            Err(e) => return Err(e),
        }
    }
}

/// Connects to the bridge database, retrying while it is unreachable.
pub async fn connect_with_retry(url: &str) -> Result<Database, BridgeError> {
    retry("connect", || Database::connect(url)).await
}

/// The wait between two polls of a table: short at first, since the other side usually answers
/// within milliseconds, then growing so that an idle poller costs the database little.
#[derive(Debug, Clone)]
pub struct PollInterval {
    current: Duration,
}

impl PollInterval {
    const FIRST: Duration = Duration::from_micros(250);
    const LONGEST: Duration = Duration::from_millis(10);

    /// Starts at the shortest wait.
    pub fn new() -> Self {
        Self { current: Self::FIRST }
    }

    /// The next wait; each is a quarter longer than the one before, up to 10 ms.
    pub fn next_wait(&mut self) -> Duration {
        let wait = self.current;
        self.current = self.current.mul_f64(1.25).min(Self::LONGEST);
        wait
    }

    /// Back to the shortest wait, after progress.
    pub fn reset(&mut self) {
        self.current = Self::FIRST;
    }
}

impl Default for PollInterval {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use super::*;

    #[test]
    fn the_poll_interval_grows_by_a_quarter_up_to_10_ms_and_resets() {
        let mut poll = PollInterval::new();
        assert_eq!(poll.next_wait(), Duration::from_micros(250));
        let second = poll.next_wait();
        assert_eq!(second, Duration::from_micros(250).mul_f64(1.25));
        let waits: Vec<Duration> = (0..40).map(|_| poll.next_wait()).collect();
        assert!(waits.windows(2).all(|w| w[0] <= w[1]), "never shrinks");
        assert_eq!(
            *waits.last().unwrap(),
            Duration::from_millis(10),
            "capped at 10 ms"
        );
        poll.reset();
        assert_eq!(poll.next_wait(), Duration::from_micros(250));
        assert_eq!(PollInterval::default().next_wait(), Duration::from_micros(250));
    }

    #[tokio::test]
    async fn retry_tries_again_after_a_transient_error() {
        let calls = Cell::new(0);
        let out = retry("test", || {
            calls.set(calls.get() + 1);
            let n = calls.get();
            async move {
                if n == 1 {
                    Err(BridgeError::Sql(sqlx::Error::PoolTimedOut))
                } else {
                    Ok(n)
                }
            }
        })
        .await
        .unwrap();
        assert_eq!((out, calls.get()), (2, 2));
    }

    #[tokio::test]
    async fn retry_gives_up_at_once_on_an_error_retrying_cannot_mend() {
        let calls = Cell::new(0);
        let err = retry("test", || {
            calls.set(calls.get() + 1);
            async { Err::<(), _>(BridgeError::UnsupportedUrl { url: "x".into() }) }
        })
        .await
        .unwrap_err();
        assert!(matches!(err, BridgeError::UnsupportedUrl { .. }), "{err}");
        assert_eq!(calls.get(), 1);
    }
}
