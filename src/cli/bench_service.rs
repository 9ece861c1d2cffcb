//! `setpoint bench http` and `setpoint bench bridge`: the controller service under load.
//!
//! - `http` drives `POST /setpoint` of the real service (a trained DDPG policy, the comfort
//!   network, every middleware) with `wrk` on loopback, alternating with a bare axum endpoint that
//!   parses the same JSON and answers without inference, so both are measured in the same run.
//! - `bridge` runs the simulator's lockstep loop against the service's bridge loop through a fresh
//!   database, for each zone count, and the same with the simulator's trivial echo controller.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context};
use axum::routing::post;
use axum::{Json, Router};
use serde::Serialize;

use super::train::TrainArgs;
use crate::api::setpoint::{PolicyRef, SetpointRequest, SetpointResponse};
use crate::config::ServiceConfig;
use crate::service::{self, policy::Policy, AppState};
use crate::sim::bridge::{self, redact, Backend, Database};

/// A request body like a building-management system would send.
const BODY: &str = r#"{"t_in":26.5,"rh_in":62.0,"t_out":31.0,"rh_out":78.0}"#;

/// Options of `setpoint bench http`.
#[derive(Debug, clap::Args)]
pub struct HttpBenchArgs {
    /// Trained policy to serve (default: a DDPG policy trained for `--train-hours` first).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Simulated hours of the DDPG policy trained when `--policy` is absent.
    #[arg(long, default_value_t = 240.0)]
    pub train_hours: f64,
    /// wrk connections.
    #[arg(long, default_value_t = 16)]
    pub connections: u32,
    /// wrk threads.
    #[arg(long, default_value_t = 2)]
    pub wrk_threads: u32,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 10)]
    pub duration_s: u64,
    /// Measurements of each endpoint, alternating.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Worker threads of the server's runtime (default: one per core).
    #[arg(long)]
    pub workers: Option<usize>,
    /// The wrk executable.
    #[arg(long, default_value = "wrk")]
    pub wrk: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One wrk measurement.
#[derive(Debug, Clone, Serialize)]
pub struct WrkRun {
    /// `service` or `bare`.
    pub endpoint: String,
    /// Requests per second.
    pub requests_per_s: f64,
    /// Latency percentiles, ms.
    pub p50_ms: f64,
    /// 90th percentile, ms.
    pub p90_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Requests completed.
    pub requests: u64,
}

/// Median and range of one endpoint's measurements.
#[derive(Debug, Clone, Serialize)]
pub struct Spread {
    /// Median requests per second.
    pub requests_per_s: f64,
    /// Lowest and highest requests per second.
    pub requests_per_s_range: (f64, f64),
    /// Median p99, ms.
    pub p99_ms: f64,
    /// Lowest and highest p99, ms.
    pub p99_ms_range: (f64, f64),
}

/// The report of `setpoint bench http`.
#[derive(Debug, Clone, Serialize)]
pub struct HttpBenchReport {
    /// The policy that answered (`name@version`, kind).
    pub policy: String,
    /// The comfort model that predicted the `comfort` field.
    pub comfort_model: String,
    /// wrk threads and connections, seconds per run.
    pub load: String,
    /// Server runtime worker threads.
    pub workers: usize,
    /// The service's `POST /setpoint`.
    pub service: Spread,
    /// The bare endpoint.
    pub bare: Spread,
    /// Median service throughput over median bare throughput.
    pub throughput_ratio: f64,
    /// Every measurement, in the order taken.
    pub runs: Vec<WrkRun>,
    /// Inferences that fell back during the runs (must be 0).
    pub fallbacks: u64,
}

impl HttpBenchArgs {
    /// Runs the benchmark and prints the report.
    pub fn run(self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.repeats >= 1 && self.duration_s >= 1 && self.connections >= 1 && self.wrk_threads >= 1,
            "--repeats, --duration-s, --connections and --wrk-threads must be at least 1"
        );
        check_wrk(&self.wrk)?;
        let tmp = tempfile::tempdir().context("while creating a temporary directory")?;
        let policy = served_policy(self.policy.as_deref(), self.train_hours, tmp.path())?;
        let workers = self
            .workers
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(workers.max(1))
            .enable_all()
            .build()
            .context("while starting the async runtime")?;
        let report = runtime.block_on(self.measure(policy, tmp.path(), workers))?;
        if self.json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            print_http(&report);
        }
        Ok(())
    }

    async fn measure(
        &self,
        policy: Box<dyn Policy>,
        tmp: &Path,
        workers: usize,
    ) -> anyhow::Result<HttpBenchReport> {
        let url = format!("sqlite://{}", tmp.join("bench.db").display());
        let db = Database::connect(&url)
            .await
            .context("while opening the benchmark database")?;
        let config = ServiceConfig {
            listen: ([127, 0, 0, 1], 0).into(),
            database_url: url,
            bridge: crate::config::BridgeConfig {
                enabled: false,
                ..Default::default()
            },
            ..ServiceConfig::default()
        };
        let comfort = Arc::new(crate::comfort::embedded_model()?);
        let state = Arc::new(AppState::new(config, db, Some(policy), Some(comfort)));
        let running = crate::api::start(Arc::clone(&state)).await?;
        let service_url = format!("http://{}/setpoint", running.addr);

        let bare_listener = tokio::net::TcpListener::bind(("127.0.0.1", 0)).await?;
        let bare_url = format!("http://{}/setpoint", bare_listener.local_addr()?);
        let bare = tokio::spawn(async move { axum::serve(bare_listener, bare_router()).await });

        // One checked request each: the service must answer with its policy, not a fallback.
        let first: serde_json::Value = post_once(&service_url).await?;
        let info = state.policy.get().info().clone();
        anyhow::ensure!(
            first["policy"]["name"] == info.name.as_str(),
            "the service answered {first} instead of using the policy {}",
            info.name
        );
        post_once::<serde_json::Value>(&bare_url).await?;

        let script = tmp.join("post.lua");
        std::fs::write(
            &script,
            format!(
                "wrk.method = \"POST\"\nwrk.body = '{BODY}'\nwrk.headers[\"Content-Type\"] = \"application/json\"\n"
            ),
        )?;
        let fallbacks_before = state.metrics.fallback_total();
        // A short warm-up of each, then alternate so that drifts of the machine hit both alike.
        for url in [&service_url, &bare_url] {
            self.wrk_run(&script, url, 2).await?;
        }
        let mut runs = Vec::new();
        for _ in 0..self.repeats {
            for (endpoint, url) in [("service", &service_url), ("bare", &bare_url)] {
                let mut run = self.wrk_run(&script, url, self.duration_s).await?;
                run.endpoint = endpoint.to_owned();
                tracing::info!(
                    endpoint,
                    rps = run.requests_per_s,
                    p99_ms = run.p99_ms,
                    "measured"
                );
                runs.push(run);
            }
        }
        let fallbacks = state.metrics.fallback_total() - fallbacks_before;
        bare.abort();
        running.shutdown().await?;

        let service = spread(&runs, "service");
        let bare = spread(&runs, "bare");
        Ok(HttpBenchReport {
            policy: format!("{} ({})", info.label(), info.kind),
            comfort_model: state.comfort.model_name().to_owned(),
            load: format!(
                "wrk -t{} -c{} -d{}s, {} repeats",
                self.wrk_threads, self.connections, self.duration_s, self.repeats
            ),
            workers,
            throughput_ratio: service.requests_per_s / bare.requests_per_s,
            service,
            bare,
            runs,
            fallbacks,
        })
    }

    async fn wrk_run(&self, script: &Path, url: &str, seconds: u64) -> anyhow::Result<WrkRun> {
        let output = tokio::process::Command::new(&self.wrk)
            .arg(format!("-t{}", self.wrk_threads))
            .arg(format!("-c{}", self.connections))
            .arg(format!("-d{seconds}s"))
            .arg("--latency")
            .arg("-s")
            .arg(script)
            .arg(url)
            .stdin(Stdio::null())
            .output()
            .await
            .with_context(|| format!("while running {}", self.wrk.display()))?;
        let text = String::from_utf8_lossy(&output.stdout);
        if !output.status.success() {
            bail!(
                "{} failed ({}): {}{}",
                self.wrk.display(),
                output.status,
                text,
                String::from_utf8_lossy(&output.stderr)
            );
        }
        parse_wrk(&text).with_context(|| format!("while reading wrk's report:\n{text}"))
    }
}

/// The bare endpoint: the same JSON in and out, no inference, no middleware.
fn bare_router() -> Router {
    async fn bare(Json(request): Json<SetpointRequest>) -> Json<SetpointResponse> {
        Json(SetpointResponse {
            t_set: 24.0,
            rh_set: 60.0,
            hvac_on: true,
            comfort: Some(0.0),
            comfort_model: "none".into(),
            policy: PolicyRef {
                name: "bare".into(),
                version: "0".into(),
            },
            zone: request.zone,
        })
    }
    Router::new().route("/setpoint", post(bare))
}

async fn post_once<T: serde::de::DeserializeOwned>(url: &str) -> anyhow::Result<T> {
    let response = reqwest::Client::new()
        .post(url)
        .header("content-type", "application/json")
        .body(BODY)
        .send()
        .await
        .with_context(|| format!("while posting to {url}"))?;
    let status = response.status();
    let text = response.text().await?;
    anyhow::ensure!(status.is_success(), "{url} answered {status}: {text}");
    Ok(serde_json::from_str(&text)?)
}

fn check_wrk(wrk: &Path) -> anyhow::Result<()> {
    match std::process::Command::new(wrk)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
    {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
            "the load generator {} is not installed (Debian: apt-get install wrk), or pass --wrk PATH",
            wrk.display()
        ),
        Err(e) => Err(e).with_context(|| format!("while running {}", wrk.display())),
    }
}

/// A wrk duration such as `812.00us`, `1.25ms` or `2.01s`, in milliseconds.
fn parse_duration_ms(text: &str) -> Option<f64> {
    let split = text.find(|c: char| c.is_ascii_alphabetic())?;
    let (number, unit) = text.split_at(split);
    let value: f64 = number.parse().ok()?;
    let scale = match unit {
        "us" => 1e-3,
        "ms" => 1.0,
        "s" => 1e3,
        "m" => 60e3,
        _ => return None,
    };
    Some(value * scale)
}

/// Reads throughput and latency percentiles from `wrk --latency` output.
fn parse_wrk(text: &str) -> anyhow::Result<WrkRun> {
    let mut run = WrkRun {
        endpoint: String::new(),
        requests_per_s: f64::NAN,
        p50_ms: f64::NAN,
        p90_ms: f64::NAN,
        p99_ms: f64::NAN,
        requests: 0,
    };
    for line in text.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        match fields.as_slice() {
            ["Requests/sec:", value] => run.requests_per_s = value.parse()?,
            ["50%", value] => run.p50_ms = parse_duration_ms(value).context("bad p50")?,
            ["90%", value] => run.p90_ms = parse_duration_ms(value).context("bad p90")?,
            ["99%", value] => run.p99_ms = parse_duration_ms(value).context("bad p99")?,
            [count, "requests", "in", ..] => run.requests = count.parse()?,
            ["Non-2xx", "or", "3xx", "responses:", count] => {
                bail!("{count} responses were not 2xx: the benchmark measured errors")
            }
            _ => {}
        }
    }
    anyhow::ensure!(
        run.requests_per_s.is_finite() && run.p99_ms.is_finite() && run.requests > 0,
        "no throughput or latency distribution found"
    );
    Ok(run)
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

fn spread(runs: &[WrkRun], endpoint: &str) -> Spread {
    let mut rps: Vec<f64> = runs
        .iter()
        .filter(|r| r.endpoint == endpoint)
        .map(|r| r.requests_per_s)
        .collect();
    let mut p99: Vec<f64> = runs
        .iter()
        .filter(|r| r.endpoint == endpoint)
        .map(|r| r.p99_ms)
        .collect();
    let range = |v: &[f64]| (v[0], v[v.len() - 1]);
    let requests_per_s = median(&mut rps);
    let p99_ms = median(&mut p99);
    Spread {
        requests_per_s,
        requests_per_s_range: range(&rps),
        p99_ms,
        p99_ms_range: range(&p99),
    }
}

fn print_http(r: &HttpBenchReport) {
    println!("POST /setpoint, {}; server runtime {} workers", r.load, r.workers);
    println!("policy {}; comfort {}", r.policy, r.comfort_model);
    println!(
        "{:<10} {:>12} {:>22} {:>9} {:>18}",
        "endpoint", "req/s (med)", "req/s (range)", "p99 ms", "p99 range ms"
    );
    for (name, s) in [("service", &r.service), ("bare", &r.bare)] {
        println!(
            "{:<10} {:>12.0} {:>10.0} .. {:>8.0} {:>9.2} {:>8.2} .. {:>6.2}",
            name,
            s.requests_per_s,
            s.requests_per_s_range.0,
            s.requests_per_s_range.1,
            s.p99_ms,
            s.p99_ms_range.0,
            s.p99_ms_range.1
        );
    }
    println!(
        "service / bare throughput: {:.2}; fallbacks during the runs: {}",
        r.throughput_ratio, r.fallbacks
    );
}

/// The policy to serve: the one given, or a DDPG policy trained briefly into `tmp`.
fn served_policy(dir: Option<&Path>, train_hours: f64, tmp: &Path) -> anyhow::Result<Box<dyn Policy>> {
    let dir = policy_dir_or_train(dir, train_hours, tmp)?;
    service::policy::load_trained(&dir)
        .with_context(|| format!("while loading the policy in {}", dir.display()))
}

/// The policy directory given, or one with a DDPG policy trained for `train_hours` into `tmp`.
pub(super) fn policy_dir_or_train(
    dir: Option<&Path>,
    train_hours: f64,
    tmp: &Path,
) -> anyhow::Result<PathBuf> {
    Ok(match dir {
        Some(dir) => dir.to_path_buf(),
        None => {
            let dir = tmp.join("policy-ddpg");
            eprintln!("bench: training a DDPG policy for {train_hours} simulated hours to serve…");
            TrainArgs::demo_ddpg(train_hours, 0, dir.clone())
                .run_with(Arc::new(crate::comfort::embedded_model()?))?;
            dir
        }
    })
}

/// Options of `setpoint bench bridge`.
#[derive(Debug, clap::Args)]
pub struct BridgeBenchArgs {
    /// Bridge database server (a fresh database is created on it for each measurement), or
    /// `sqlite://` for temporary SQLite files.
    #[arg(long, default_value = "mysql://root@127.0.0.1:3306/test")]
    pub database_url: String,
    /// Zone counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "100,1000")]
    pub zones: Vec<usize>,
    /// Slots per measurement.
    #[arg(long, default_value_t = 48)]
    pub slots: u64,
    /// Trained policy to serve (default: a DDPG policy trained for `--train-hours` first).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Simulated hours of the DDPG policy trained when `--policy` is absent.
    #[arg(long, default_value_t = 240.0)]
    pub train_hours: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One lockstep measurement.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeRun {
    /// `service` (the bridge loop with the policy) or `echo` (the simulator's trivial controller).
    pub controller: String,
    /// `mysql` or `sqlite`.
    pub backend: String,
    /// Zones in lockstep.
    pub zones: usize,
    /// Slots run.
    pub slots: u64,
    /// Slots per second (every zone advanced by one slot).
    pub slots_per_s: f64,
    /// Zone-slots per second.
    pub zone_slots_per_s: f64,
    /// Set-point rows the service wrote as fallbacks (must be 0).
    pub fallbacks: u64,
}

impl BridgeBenchArgs {
    /// Runs the benchmark and prints the report.
    pub fn run(self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.slots >= 1 && !self.zones.is_empty() && !self.zones.contains(&0),
            "--slots and every --zones count must be at least 1"
        );
        let backend = Backend::from_url(&self.database_url)?;
        let tmp = tempfile::tempdir().context("while creating a temporary directory")?;
        let policy_dir = match &self.policy {
            Some(dir) => dir.clone(),
            None => {
                // Trained once, loaded fresh for each measurement.
                served_policy(None, self.train_hours, tmp.path())?;
                tmp.path().join("policy-ddpg")
            }
        };
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .context("while starting the async runtime")?;
        let template = crate::sim::Environment::new(
            &crate::sim::building::BuildingConfig::paper_lab(),
            crate::sim::weather::Weather::synthetic(0),
            0,
        )?;
        let mut runs = Vec::new();
        for &zones in &self.zones {
            for controller in ["service", "echo"] {
                let url = fresh_url(
                    &self.database_url,
                    backend,
                    tmp.path(),
                    &format!("{controller}_{zones}"),
                );
                let run = runtime.block_on(async {
                    bridge::create_database(&url)
                        .await
                        .with_context(|| format!("while creating {}", redact(&url)))?;
                    let db = Database::connect(&url)
                        .await
                        .with_context(|| format!("while connecting to {}", redact(&url)))?;
                    let run = if controller == "service" {
                        let policy = service::policy::load_trained(&policy_dir)?;
                        service_lockstep(db.clone(), policy, &template, zones, self.slots).await
                    } else {
                        crate::sim::bench::db_throughput(&db, &template, zones, self.slots)
                            .await
                            .map(|b| BridgeRun {
                                controller: "echo".into(),
                                backend: b.backend,
                                zones,
                                slots: b.slots,
                                slots_per_s: b.slots_per_s,
                                zone_slots_per_s: b.zone_slots_per_s,
                                fallbacks: 0,
                            })
                            .map_err(anyhow::Error::from)
                    };
                    db.close().await;
                    bridge::drop_database(&url).await?;
                    run
                })?;
                tracing::info!(
                    controller,
                    zones,
                    zone_slots_per_s = run.zone_slots_per_s,
                    "measured"
                );
                runs.push(run);
            }
        }
        if self.json {
            println!("{}", serde_json::to_string(&serde_json::json!({ "runs": runs }))?);
        } else {
            println!(
                "{:<8} {:<7} {:>6} {:>6} {:>10} {:>16} {:>9}",
                "control", "backend", "zones", "slots", "slots/s", "zone-slots/s", "fallback"
            );
            for r in &runs {
                println!(
                    "{:<8} {:<7} {:>6} {:>6} {:>10.1} {:>16.0} {:>9}",
                    r.controller, r.backend, r.zones, r.slots, r.slots_per_s, r.zone_slots_per_s, r.fallbacks
                );
            }
        }
        Ok(())
    }
}

fn fresh_url(server: &str, backend: Backend, tmp: &Path, tag: &str) -> String {
    match backend {
        Backend::MySql => {
            bridge::with_database_name(server, &format!("setpoint_bench_{}_{tag}", std::process::id()))
        }
        Backend::Sqlite => format!("sqlite://{}", tmp.join(format!("bridge-{tag}.db")).display()),
    }
}

/// The simulator's lockstep loop against the service's bridge loop, in one process.
async fn service_lockstep(
    db: Database,
    policy: Box<dyn Policy>,
    template: &crate::sim::Environment,
    zones: usize,
    slots: u64,
) -> anyhow::Result<BridgeRun> {
    let config = ServiceConfig {
        listen: ([127, 0, 0, 1], 0).into(),
        bridge: crate::config::BridgeConfig {
            max_poll_ms: 2,
            ..Default::default()
        },
        ..ServiceConfig::default()
    };
    let state = Arc::new(AppState::new(
        config,
        db.clone(),
        Some(policy),
        Some(Arc::new(crate::comfort::embedded_model()?)),
    ));
    let running = crate::api::start(Arc::clone(&state)).await?;
    let run_config = crate::sim::run::RunConfig {
        zones,
        zone_prefix: format!("bench-{zones}-"),
        slots,
        setpoint_timeout: Duration::from_secs(60),
        ..Default::default()
    };
    let outcome = crate::sim::run::run(&db, template, &run_config).await;
    let fallbacks = state.metrics.fallback_total();
    running.shutdown().await?;
    let outcome = outcome?;
    let slots_per_s = outcome.slots as f64 / outcome.wall_s;
    Ok(BridgeRun {
        controller: "service".into(),
        backend: db.backend().name().into(),
        zones,
        slots: outcome.slots,
        slots_per_s,
        zone_slots_per_s: slots_per_s * zones as f64,
        fallbacks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const WRK_OUTPUT: &str = "Running 10s test @ http://127.0.0.1:40000/setpoint
  2 threads and 16 connections
  Thread Stats   Avg      Stdev     Max   +/- Stdev
    Latency   180.52us  250.10us  12.01ms   97.10%
    Req/Sec    45.10k     3.20k   52.00k    70.00%
  Latency Distribution
     50%  140.00us
     75%  190.00us
     90%  260.00us
     99%    1.10ms
  897612 requests in 10.00s, 190.00MB read
Requests/sec:  89761.20
Transfer/sec:     19.00MB
";

    #[test]
    fn reads_wrk_reports() {
        let run = parse_wrk(WRK_OUTPUT).unwrap();
        assert_eq!(run.requests, 897_612);
        assert!((run.requests_per_s - 89_761.2).abs() < 1e-6);
        assert!((run.p50_ms - 0.14).abs() < 1e-9);
        assert!((run.p90_ms - 0.26).abs() < 1e-9);
        assert!((run.p99_ms - 1.1).abs() < 1e-9);
    }

    #[test]
    fn a_report_with_errors_is_refused() {
        let text = WRK_OUTPUT.replace("Requests/sec:", "  Non-2xx or 3xx responses: 12\nRequests/sec:");
        let err = parse_wrk(&text).unwrap_err();
        assert!(err.to_string().contains("12 responses were not 2xx"), "{err}");
        assert!(parse_wrk("garbage").is_err());
    }

    #[test]
    fn durations_in_every_unit() {
        assert_eq!(parse_duration_ms("812.00us"), Some(0.812));
        assert_eq!(parse_duration_ms("2.5ms"), Some(2.5));
        assert_eq!(parse_duration_ms("1.00s"), Some(1000.0));
        assert_eq!(parse_duration_ms("ms"), None);
        assert_eq!(parse_duration_ms("3.0h"), None);
    }

    #[test]
    fn medians_and_ranges() {
        let run = |endpoint: &str, rps: f64, p99: f64| WrkRun {
            endpoint: endpoint.into(),
            requests_per_s: rps,
            p50_ms: 0.1,
            p90_ms: 0.2,
            p99_ms: p99,
            requests: 1,
        };
        let runs = [
            run("service", 3.0, 1.0),
            run("bare", 9.0, 0.5),
            run("service", 1.0, 3.0),
            run("service", 2.0, 2.0),
        ];
        let s = spread(&runs, "service");
        assert_eq!(s.requests_per_s, 2.0);
        assert_eq!(s.requests_per_s_range, (1.0, 3.0));
        assert_eq!(s.p99_ms_range, (1.0, 3.0));
    }
}
