//! The service's one typed configuration, loaded once at start-up from layered sources:
//! built-in defaults, then a TOML file (`--config` or `SETPOINT_CONFIG`), then `SETPOINT_*`
//! environment variables, then command-line flags.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use figment::providers::{Env, Format, Serialized, Toml};
use figment::Figment;
use serde::{Deserialize, Serialize};

use crate::env::building::HumidityLimit;

use crate::sim::SetPoint;

/// Everything `setpoint serve` needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServiceConfig {
    /// Bridge database: `mysql://…` (MySQL/MariaDB) or `sqlite://file.db`.
    pub database_url: String,
    /// Address the HTTP API listens on.
    pub listen: SocketAddr,
    /// Bearer token that endpoints which change anything require.
    pub api_token: Option<ApiToken>,
    /// Directory of a trained policy to activate at start-up; the fixed rule when absent.
    pub policy_dir: Option<PathBuf>,
    /// Directories searched for trained policies (`GET /policies`).
    pub policy_dirs: Vec<PathBuf>,
    /// Trained comfort model file; PMV answers alone when absent.
    pub comfort_model: Option<PathBuf>,
    /// Where training jobs write their policies (searched for policies too).
    pub jobs_dir: PathBuf,
    /// Most training jobs kept in memory: beyond it the oldest finished job is forgotten (its
    /// policy stays on disk), and a new job is refused while every kept job is still active.
    pub max_jobs_kept: usize,
    /// Occupant-side comfort inputs the buildings do not measure.
    pub comfort: crate::comfort::control::ControlComfortConfig,
    /// Set-point bounds and safety limits.
    pub control: ControlConfig,
    /// The bridge loop.
    pub bridge: BridgeConfig,
    /// HTTP limits.
    pub http: HttpConfig,
}

/// Bounds, fallback and rate limits applied to every set-point the service writes or returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Lowest and highest temperature set-point, °C.
    pub t_set_range_c: (f64, f64),
    /// Lowest and highest relative-humidity set-point, %.
    pub rh_set_range_pct: (f64, f64),
    /// Set-points used when the state is stale or inference fails.
    pub fallback: SetPoint,
    /// Largest change of the temperature set-point from one slot to the next, K (no limit when
    /// absent).
    pub max_t_change_per_slot_k: Option<f64>,
    /// Largest change of the humidity set-point from one slot to the next, % (no limit when absent).
    pub max_rh_change_per_slot_pct: Option<f64>,
    /// The fixed rule's set-points, the active policy when no trained one is loaded.
    pub fixed_rule: SetPoint,
    /// Clamp every humidity set-point to the humidity limit at its temperature set-point.
    pub enforce_humidity_limit: bool,
    /// The indoor humidity limit (ASHRAE 55-2020: 0.012 kg/kg; ASHRAE 62.1: 65 % RH).
    pub humidity_limit: HumidityLimit,
}

/// The loop that answers `zone_state` rows with `setpoint` rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BridgeConfig {
    /// Run the bridge loop (off: the API alone).
    pub enabled: bool,
    /// A state row older than this many slots behind the zone's newest is stale.
    pub stale_after_slots: i64,
    /// A state row written more than this long ago (wall clock) is stale, s; 0 disables the check.
    pub stale_after_s: f64,
    /// Longest wait between two polls of the state table, ms.
    pub max_poll_ms: u64,
    /// Most state rows handled in one batch.
    pub batch_limit: i64,
    /// Offset of the buildings' local time from UTC, hours (the hour-of-day feature).
    pub utc_offset_h: f64,
}

/// Limits of the HTTP API.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HttpConfig {
    /// Largest request body, bytes.
    pub body_limit_bytes: usize,
    /// Longest a request may take, ms.
    pub request_timeout_ms: u64,
    /// Longest a request waits for the database before answering 503, ms; below
    /// `request_timeout_ms`, so that a database outage is a 503 with a body, not a timeout.
    pub database_timeout_ms: u64,
    /// Most zones in one batch request.
    pub max_batch: usize,
    /// Most zones whose last answer `POST /setpoint` remembers for the per-slot change limit;
    /// the least recently answered is forgotten first.
    pub max_api_zones: usize,
    /// Longest a connection may take to send a request's headers, ms; then it is closed.
    pub header_read_timeout_ms: u64,
}

/// A bearer token; never printed.
#[derive(Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ApiToken(String);

impl ApiToken {
    /// Wraps a token.
    pub fn new(token: impl Into<String>) -> Self {
        Self(token.into())
    }

    /// The token itself, for comparison and for the demo's printout.
    pub fn expose(&self) -> &str {
        &self.0
    }

    /// Compares the SHA-256 digests in constant time, so that the time taken says nothing of
    /// where, or whether in length, the candidate differs.
    pub fn matches(&self, candidate: &str) -> bool {
        use sha2::{Digest, Sha256};
        use subtle::ConstantTimeEq;
        let (a, b) = (
            Sha256::digest(self.0.as_bytes()),
            Sha256::digest(candidate.as_bytes()),
        );
        a.ct_eq(&b).into()
    }
}

impl std::fmt::Debug for ApiToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ApiToken(***)")
    }
}

impl ServiceConfig {
    /// Where trained policies are looked for: `policy_dirs` and the training jobs' `jobs_dir`.
    pub fn policy_search_dirs(&self) -> Vec<PathBuf> {
        let mut dirs = self.policy_dirs.clone();
        if !dirs.contains(&self.jobs_dir) {
            dirs.push(self.jobs_dir.clone());
        }
        dirs
    }
}

impl Default for ServiceConfig {
    fn default() -> Self {
        Self {
            database_url: "sqlite://setpoint.db".into(),
            listen: SocketAddr::from(([127, 0, 0, 1], 8080)),
            api_token: None,
            policy_dir: None,
            policy_dirs: vec![PathBuf::from("policies")],
            comfort_model: None,
            jobs_dir: PathBuf::from("policies/jobs"),
            max_jobs_kept: 100,
            comfort: Default::default(),
            control: ControlConfig::default(),
            bridge: BridgeConfig::default(),
            http: HttpConfig::default(),
        }
    }
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            t_set_range_c: (18.0, 30.0),
            rh_set_range_pct: (40.0, 80.0),
            fallback: SetPoint {
                t_set_c: 24.0,
                rh_set_pct: 60.0,
            },
            max_t_change_per_slot_k: None,
            max_rh_change_per_slot_pct: None,
            fixed_rule: SetPoint {
                t_set_c: 24.0,
                rh_set_pct: 60.0,
            },
            enforce_humidity_limit: true,
            humidity_limit: HumidityLimit::default(),
        }
    }
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            stale_after_slots: 2,
            stale_after_s: 0.0,
            max_poll_ms: 10,
            batch_limit: 10_000,
            utc_offset_h: 8.0,
        }
    }
}

impl Default for HttpConfig {
    fn default() -> Self {
        Self {
            body_limit_bytes: 256 * 1024,
            request_timeout_ms: 10_000,
            database_timeout_ms: 2_000,
            max_batch: 1_000,
            max_api_zones: 10_000,
            header_read_timeout_ms: 5_000,
        }
    }
}

/// Why the configuration was rejected.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A source could not be read or parsed.
    #[error("configuration: {0}")]
    Load(#[from] Box<figment::Error>),
    /// A value is outside its range.
    #[error("configuration: {field} = {value}: {expected}")]
    Invalid {
        /// Dotted path of the setting.
        field: &'static str,
        /// The value found.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

impl ServiceConfig {
    /// Loads defaults, then `file` (if any), then `SETPOINT_*` variables (nested keys with a double
    /// underscore: `SETPOINT_CONTROL__MAX_T_CHANGE_PER_SLOT_K=1`), then `overrides` (the flags).
    pub fn load(file: Option<&Path>, overrides: impl Serialize) -> Result<Self, ConfigError> {
        let mut figment = Figment::from(Serialized::defaults(ServiceConfig::default()));
        if let Some(file) = file {
            figment = figment.merge(Toml::file_exact(file));
        }
        let config: ServiceConfig = figment
            .merge(Env::prefixed("SETPOINT_").filter(is_service_setting).split("__"))
            .merge(Serialized::defaults(overrides))
            .extract()
            .map_err(Box::new)?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let c = &self.control;
        let range = |field: &'static str, (lo, hi): (f64, f64), limits: (f64, f64)| {
            if lo.is_finite() && hi.is_finite() && lo < hi && lo >= limits.0 && hi <= limits.1 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    field,
                    value: format!("({lo}, {hi})"),
                    expected: "an increasing pair inside the plant's range (10..35 °C, 20..95 %)",
                })
            }
        };
        range("control.t_set_range_c", c.t_set_range_c, SetPoint::T_RANGE_C)?;
        range(
            "control.rh_set_range_pct",
            c.rh_set_range_pct,
            SetPoint::RH_RANGE_PCT,
        )?;
        for (field, sp) in [
            ("control.fallback", c.fallback),
            ("control.fixed_rule", c.fixed_rule),
        ] {
            let inside = (c.t_set_range_c.0..=c.t_set_range_c.1).contains(&sp.t_set_c)
                && (c.rh_set_range_pct.0..=c.rh_set_range_pct.1).contains(&sp.rh_set_pct);
            if !inside {
                return Err(ConfigError::Invalid {
                    field,
                    value: format!("{} °C / {} %", sp.t_set_c, sp.rh_set_pct),
                    expected: "set-points inside control.t_set_range_c and control.rh_set_range_pct",
                });
            }
            // The safety layer would lower a humidity set-point above its clamp, so a fallback
            // or rule there would not be served as written: refused here instead.
            let clamp = c
                .humidity_limit
                .clamp_rh_set_pct_at(sp.t_set_c, crate::sim::psychro::STANDARD_PRESSURE_PA);
            if c.enforce_humidity_limit && sp.rh_set_pct > clamp + 1e-9 {
                return Err(ConfigError::Invalid {
                    field,
                    value: format!("{} °C / {} %", sp.t_set_c, sp.rh_set_pct),
                    expected: "set-points at least 1 % RH inside control.humidity_limit, where the safety \
                               layer clamps (or control.enforce_humidity_limit = false)",
                });
            }
        }
        for (field, limit) in [
            ("control.max_t_change_per_slot_k", c.max_t_change_per_slot_k),
            ("control.max_rh_change_per_slot_pct", c.max_rh_change_per_slot_pct),
        ] {
            if let Some(v) = limit {
                if !(v.is_finite() && v > 0.0) {
                    return Err(ConfigError::Invalid {
                        field,
                        value: v.to_string(),
                        expected: "a positive number",
                    });
                }
            }
        }
        if self.bridge.stale_after_slots < 1 {
            return Err(ConfigError::Invalid {
                field: "bridge.stale_after_slots",
                value: self.bridge.stale_after_slots.to_string(),
                expected: "at least 1",
            });
        }
        if !(self.bridge.stale_after_s.is_finite() && self.bridge.stale_after_s >= 0.0) {
            return Err(ConfigError::Invalid {
                field: "bridge.stale_after_s",
                value: self.bridge.stale_after_s.to_string(),
                expected: "a number of seconds, 0 to disable",
            });
        }
        if self.http.body_limit_bytes < 1024 {
            return Err(ConfigError::Invalid {
                field: "http.body_limit_bytes",
                value: self.http.body_limit_bytes.to_string(),
                expected: "at least 1024",
            });
        }
        for (field, value) in [
            ("http.max_api_zones", self.http.max_api_zones as u64),
            ("http.header_read_timeout_ms", self.http.header_read_timeout_ms),
            ("max_jobs_kept", self.max_jobs_kept as u64),
        ] {
            if value == 0 {
                return Err(ConfigError::Invalid {
                    field,
                    value: value.to_string(),
                    expected: "at least 1",
                });
            }
        }
        if self.http.database_timeout_ms == 0 || self.http.database_timeout_ms >= self.http.request_timeout_ms
        {
            return Err(ConfigError::Invalid {
                field: "http.database_timeout_ms",
                value: self.http.database_timeout_ms.to_string(),
                expected: "positive and below http.request_timeout_ms",
            });
        }
        if let Some(token) = &self.api_token {
            if token.expose().len() < 16 {
                return Err(ConfigError::Invalid {
                    field: "api_token",
                    value: "(hidden)".into(),
                    expected: "at least 16 characters",
                });
            }
        }
        Ok(())
    }
}

/// Whether an environment variable (its name after `SETPOINT_`, lowercased) is one of the
/// service's settings; other `SETPOINT_*` variables belong to other commands and are ignored.
fn is_service_setting(key: &figment::value::UncasedStr) -> bool {
    const TOP: [&str; 8] = [
        "database_url",
        "listen",
        "api_token",
        "policy_dir",
        "policy_dirs",
        "comfort_model",
        "jobs_dir",
        "max_jobs_kept",
    ];
    const NESTED: [&str; 4] = ["comfort__", "control__", "bridge__", "http__"];
    let key = key.as_str().to_ascii_lowercase();
    TOP.contains(&key.as_str()) || NESTED.iter().any(|prefix| key.starts_with(prefix))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ServiceConfig::default().validate().unwrap();
    }

    #[test]
    fn file_then_flags_override_defaults() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("setpoint.toml");
        std::fs::write(
            &path,
            "database_url = \"sqlite://x.db\"\n[control]\nmax_t_change_per_slot_k = 1.5\n",
        )
        .unwrap();
        #[derive(Serialize)]
        struct Flags {
            listen: &'static str,
        }
        let c = ServiceConfig::load(
            Some(&path),
            Flags {
                listen: "0.0.0.0:9000",
            },
        )
        .unwrap();
        assert_eq!(c.database_url, "sqlite://x.db");
        assert_eq!(c.control.max_t_change_per_slot_k, Some(1.5));
        assert_eq!(c.listen.port(), 9000);
    }

    #[test]
    fn an_inverted_range_is_rejected_with_its_name() {
        let mut c = ServiceConfig::default();
        c.control.t_set_range_c = (28.0, 20.0);
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("control.t_set_range_c"), "{err}");
    }

    #[test]
    fn a_fallback_beyond_the_humidity_limit_is_rejected_unless_the_limit_is_off() {
        let mut c = ServiceConfig::default();
        c.control.fallback.rh_set_pct = 75.0;
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.contains("control.fallback") && err.contains("humidity_limit"),
            "{err}"
        );
        c.control.enforce_humidity_limit = false;
        c.validate().unwrap();
    }

    #[test]
    fn a_fallback_the_safety_layer_would_lower_is_rejected_one_at_its_clamp_is_not() {
        // At 22 °C the limit is 65 % RH and the safety layer clamps to 64 %.
        let mut c = ServiceConfig::default();
        c.control.fallback.t_set_c = 22.0;
        c.control.fallback.rh_set_pct = 64.5;
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("control.fallback") && err.contains("64.5"), "{err}");
        c.control.fallback.rh_set_pct = 64.0;
        c.validate().unwrap();
        c.control.fixed_rule.t_set_c = 22.0;
        c.control.fixed_rule.rh_set_pct = 64.2;
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("control.fixed_rule"), "{err}");
    }

    #[test]
    fn an_unknown_key_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("setpoint.toml");
        std::fs::write(&path, "listn = \"0.0.0.0:1\"\n").unwrap();
        let err = ServiceConfig::load(Some(&path), std::collections::BTreeMap::<String, String>::new())
            .unwrap_err()
            .to_string();
        assert!(err.contains("listn"), "{err}");
    }

    #[test]
    fn the_token_never_prints() {
        let t = ApiToken::new("a-very-secret-token-123");
        assert_eq!(format!("{t:?}"), "ApiToken(***)");
        assert!(
            t.matches("a-very-secret-token-123") && !t.matches("a-very-secret-token-124") && !t.matches("")
        );
    }
}
