//! `setpoint bench soak`: the service as operators run it, in a process of its own (`setpoint
//! serve` with a trained DDPG policy, no dashboard client), controlling many zones for a
//! simulated week through a fresh database while the simulator's lockstep loop plays the
//! buildings. It samples the service's resident memory and CPU time from `/proc`, and reports:
//!
//! - RSS over time (and a PNG of it), and its growth after warm-up (the first simulated day);
//! - decision latency, p50/p99/max: a set-point row's write time minus its state row's, read from
//!   the database, so it is what a building waits;
//! - statements per slot the service sent, counted by the server for a database user of the
//!   service's own (MariaDB's `userstat`; not available on SQLite or MySQL);
//! - the idle service's CPU, over a quiet period after the last slot.
//!
//! It fails (exit status 1, after the report) when RSS grows after warm-up by more than
//! `--max-rss-growth-pct` or the idle service uses more than `--max-idle-cpu-pct` of a core.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use serde::Serialize;

use crate::sim::bridge::stats::{self, StatementCounter};
use crate::sim::bridge::{self, redact, Backend, Database};

/// Options of `setpoint bench soak`.
#[derive(Debug, clap::Args)]
pub struct SoakArgs {
    /// Database server (a fresh database is created on it and dropped after), or `sqlite://` for
    /// a temporary SQLite file.
    #[arg(long, default_value = "mysql://root@127.0.0.1:3306/test")]
    pub database_url: String,
    /// Zones the service controls.
    #[arg(long, default_value_t = 1000)]
    pub zones: usize,
    /// Simulated days (48 slots each).
    #[arg(long, default_value_t = 7)]
    pub days: u64,
    /// Seconds of quiet after the last slot over which the idle CPU is measured.
    #[arg(long, default_value_t = 30)]
    pub idle_s: u64,
    /// Milliseconds between samples of the service's memory and CPU.
    #[arg(long, default_value_t = 500)]
    pub sample_ms: u64,
    /// Trained policy to serve (default: a DDPG policy trained for `--train-hours` first).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Simulated hours of the DDPG policy trained when `--policy` is absent.
    #[arg(long, default_value_t = 240.0)]
    pub train_hours: f64,
    /// Largest accepted RSS growth from the end of warm-up to the end of the run, in percent.
    #[arg(long, default_value_t = 5.0)]
    pub max_rss_growth_pct: f64,
    /// Largest accepted idle CPU, in percent of one core.
    #[arg(long, default_value_t = 1.0)]
    pub max_idle_cpu_pct: f64,
    /// Where to draw RSS over time (PNG).
    #[arg(long, default_value = "out/bench/soak_rss.png")]
    pub plot: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One sample of the service process.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Seconds since the simulator started.
    pub t_s: f64,
    /// Highest slot with a set-point row (-1 before the first).
    pub slot: i64,
    /// Resident set size, MiB.
    pub rss_mib: f64,
    /// CPU seconds (user + system) since the service started.
    pub cpu_s: f64,
}

/// Percentiles of the decision latency, milliseconds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Latency {
    /// Decisions measured.
    pub n: usize,
    /// Median.
    pub p50_ms: f64,
    /// 99th percentile.
    pub p99_ms: f64,
    /// Largest.
    pub max_ms: f64,
}

/// The report of one soak run.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    /// `mysql` or `sqlite`.
    pub backend: String,
    /// Zones.
    pub zones: usize,
    /// Slots simulated.
    pub slots: u64,
    /// Wall seconds of the run (without the idle period).
    pub wall_s: f64,
    /// Zone-slots per second.
    pub zone_slots_per_s: f64,
    /// Zone-slots the simulator held because no set-point came in time.
    pub held: u64,
    /// Set-point rows that are fallbacks.
    pub fallbacks: i64,
    /// RSS at the end of the first simulated day, MiB.
    pub rss_warm_mib: f64,
    /// RSS at the end of the run, MiB.
    pub rss_end_mib: f64,
    /// Largest RSS seen, MiB.
    pub rss_max_mib: f64,
    /// `rss_end_mib` over `rss_warm_mib`, in percent above 100.
    pub rss_growth_pct: f64,
    /// Least-squares slope of RSS after warm-up, MiB per simulated day.
    pub rss_slope_mib_per_day: f64,
    /// Decision latency.
    pub latency: Latency,
    /// Statements the service sent, counted by the server (`null` where it cannot count).
    pub statements: Option<i64>,
    /// `statements` per slot (all zones together).
    pub statements_per_slot: Option<f64>,
    /// `statements` per zone-slot.
    pub statements_per_zone_slot: Option<f64>,
    /// CPU of the idle service after the run, percent of one core.
    pub idle_cpu_pct: f64,
    /// CPU of the service during the run, percent of one core.
    pub busy_cpu_pct: f64,
    /// Whether RSS growth and idle CPU are within their limits.
    pub passed: bool,
    /// The samples.
    pub samples: Vec<Sample>,
}

impl SoakArgs {
    /// Runs the soak and prints the report; an error when a limit is broken.
    pub fn run(self) -> anyhow::Result<()> {
        anyhow::ensure!(self.zones >= 1, "--zones must be at least 1");
        anyhow::ensure!(self.days >= 2, "--days must be at least 2 (the first is warm-up)");
        anyhow::ensure!(self.sample_ms >= 10, "--sample-ms must be at least 10");
        let backend = Backend::from_url(&self.database_url)?;
        let tmp = tempfile::tempdir().context("while creating a temporary directory")?;
        let policy_dir =
            super::bench_service::policy_dir_or_train(self.policy.as_deref(), self.train_hours, tmp.path())?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .context("while starting the async runtime")?;
        let report = runtime.block_on(self.soak(backend, &policy_dir, tmp.path()))?;
        if let Some(parent) = self.plot.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("while creating {}", parent.display()))?;
        }
        draw_rss(&self.plot, &report)?;
        if self.json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            print_report(&report, &self.plot);
        }
        if !report.passed {
            bail!(
                "soak failed: RSS grew {:.1} % after warm-up (limit {} %) and the idle service used {:.2} % of a core (limit {} %)",
                report.rss_growth_pct,
                self.max_rss_growth_pct,
                report.idle_cpu_pct,
                self.max_idle_cpu_pct
            );
        }
        Ok(())
    }

    async fn soak(&self, backend: Backend, policy_dir: &Path, tmp: &Path) -> anyhow::Result<SoakReport> {
        let db_name = format!("setpoint_soak_{}", std::process::id());
        let url = match backend {
            Backend::MySql => bridge::with_database_name(&self.database_url, &db_name),
            Backend::Sqlite => format!("sqlite://{}", tmp.join("soak.db").display()),
        };
        bridge::create_database(&url)
            .await
            .with_context(|| format!("while creating {}", redact(&url)))?;
        let db = Database::connect(&url)
            .await
            .with_context(|| format!("while connecting to {}", redact(&url)))?;
        let counter = StatementCounter::create(&db, &db_name, &db_name).await?;
        if counter.is_none() {
            tracing::warn!("this database cannot count the service's statements (MariaDB's userstat); statements are not reported");
        }
        let service_url = match &counter {
            Some(counter) => with_user(&url, counter.user())?,
            None => url.clone(),
        };
        let result = self
            .measure(&db, &service_url, counter.as_ref(), policy_dir, tmp)
            .await;
        if let Some(counter) = counter {
            counter.remove(&db).await?;
        }
        db.close().await;
        bridge::drop_database(&url).await?;
        result
    }

    async fn measure(
        &self,
        db: &Database,
        service_url: &str,
        counter: Option<&StatementCounter>,
        policy_dir: &Path,
        tmp: &Path,
    ) -> anyhow::Result<SoakReport> {
        let mut service = Service::start(service_url, policy_dir, tmp).await?;
        let statements_before = match counter {
            Some(c) => Some(c.statements(db).await?),
            None => None,
        };
        let slots = self.days * 48;
        let template = crate::sim::Environment::new(
            &crate::sim::building::BuildingConfig::paper_lab(),
            crate::sim::weather::Weather::synthetic(0),
            0,
        )?;
        let run_config = crate::sim::run::RunConfig {
            zones: self.zones,
            zone_prefix: "soak-".into(),
            slots,
            setpoint_timeout: Duration::from_secs(60),
            ..Default::default()
        };
        let samples = Arc::new(Mutex::new(Vec::new()));
        let done = Arc::new(AtomicBool::new(false));
        let started = Instant::now();
        let sampler = tokio::spawn(sample_loop(
            db.clone(),
            service.pid(),
            Duration::from_millis(self.sample_ms),
            slots,
            started,
            Arc::clone(&samples),
            Arc::clone(&done),
        ));
        let outcome = crate::sim::run::run(db, &template, &run_config).await;
        done.store(true, Ordering::SeqCst);
        sampler.await.context("the sampler panicked")??;
        let outcome = outcome.context("the simulator's run failed")?;
        let wall_s = started.elapsed().as_secs_f64();
        let busy_end = read_proc(service.pid())?;
        let statements = match (counter, statements_before) {
            (Some(c), Some(before)) => Some(c.statements(db).await? - before),
            _ => None,
        };
        // The quiet period: nothing is written, the service only polls.
        tokio::time::sleep(Duration::from_secs(2)).await;
        let idle_start = (Instant::now(), read_proc(service.pid())?);
        tokio::time::sleep(Duration::from_secs(self.idle_s)).await;
        let idle_end = (Instant::now(), read_proc(service.pid())?);
        service.stop()?;

        let mut latencies = stats::decision_latencies_ms(db).await?;
        let fallbacks = stats::fallback_count(db).await?;
        let samples = std::mem::take(&mut *samples.lock().expect("sampler lock"));
        let first = samples.first().map_or(0.0, |s| s.cpu_s);
        let idle_cpu_pct = 100.0 * (idle_end.1.cpu_s - idle_start.1.cpu_s)
            / idle_end.0.duration_since(idle_start.0).as_secs_f64();
        let busy_cpu_pct = 100.0 * (busy_end.cpu_s - first) / wall_s;
        let rss = RssTrend::of(&samples);
        let passed = rss.growth_pct <= self.max_rss_growth_pct && idle_cpu_pct <= self.max_idle_cpu_pct;
        Ok(SoakReport {
            backend: db.backend().name().into(),
            zones: self.zones,
            slots: outcome.slots,
            wall_s,
            zone_slots_per_s: (outcome.slots * self.zones as u64) as f64 / wall_s,
            held: outcome.held,
            fallbacks,
            rss_warm_mib: rss.warm_mib,
            rss_end_mib: rss.end_mib,
            rss_max_mib: rss.max_mib,
            rss_growth_pct: rss.growth_pct,
            rss_slope_mib_per_day: rss.slope_mib_per_day,
            latency: latency(&mut latencies),
            statements,
            statements_per_slot: statements.map(|n| n as f64 / outcome.slots as f64),
            statements_per_zone_slot: statements
                .map(|n| n as f64 / (outcome.slots * self.zones as u64) as f64),
            idle_cpu_pct,
            busy_cpu_pct,
            passed,
            samples,
        })
    }
}

/// `setpoint serve` as a child process.
struct Service {
    child: Child,
}

impl Service {
    async fn start(database_url: &str, policy_dir: &Path, tmp: &Path) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("while finding the setpoint binary")?;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").context("while picking a port")?;
        let port = listener.local_addr()?.port();
        drop(listener);
        let log = std::fs::File::create(tmp.join("serve.log")).context("while creating the service's log")?;
        let child = Command::new(exe)
            .args(["serve", "--database-url", database_url, "--listen"])
            .arg(format!("127.0.0.1:{port}"))
            .arg("--policy")
            .arg(policy_dir)
            .env("RUST_LOG", "warn")
            .env(
                "SETPOINT_POLICY_DIRS",
                format!("[\"{}\"]", tmp.join("policies").display()),
            )
            .env("SETPOINT_JOBS_DIR", tmp.join("jobs"))
            .env_remove("SETPOINT_API_TOKEN")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .context("while starting setpoint serve")?;
        let mut service = Self { child };
        let health = format!("http://127.0.0.1:{port}/health");
        let client = reqwest::Client::new();
        for _ in 0..300 {
            if let Some(status) = service.child.try_wait()? {
                let log = std::fs::read_to_string(tmp.join("serve.log")).unwrap_or_default();
                bail!("setpoint serve exited with {status} before it was healthy:\n{log}");
            }
            if client
                .get(&health)
                .timeout(Duration::from_secs(1))
                .send()
                .await
                .is_ok_and(|r| r.status().is_success())
            {
                return Ok(service);
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        service.stop()?;
        bail!("setpoint serve did not become healthy within 30 s")
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGTERM, then waits (SIGKILL after 10 s).
    fn stop(&mut self) -> anyhow::Result<()> {
        if self.child.try_wait()?.is_some() {
            return Ok(());
        }
        let _ = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status();
        for _ in 0..100 {
            if self.child.try_wait()?.is_some() {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        self.child.kill().context("while killing setpoint serve")?;
        self.child.wait()?;
        Ok(())
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

/// Samples the service until `done`, with a progress bar over the slots.
async fn sample_loop(
    db: Database,
    pid: u32,
    every: Duration,
    slots: u64,
    started: Instant,
    samples: Arc<Mutex<Vec<Sample>>>,
    done: Arc<AtomicBool>,
) -> anyhow::Result<()> {
    let bar = indicatif::ProgressBar::new(slots);
    bar.set_style(
        indicatif::ProgressStyle::with_template("soak {bar:40} {pos}/{len} slots {msg}")
            .expect("a valid template"),
    );
    while !done.load(Ordering::SeqCst) {
        let proc = read_proc(pid)?;
        let slot = stats::latest_setpoint_slot(&db).await?.unwrap_or(-1);
        bar.set_position((slot + 1).max(0) as u64);
        bar.set_message(format!("RSS {:.1} MiB", proc.rss_mib));
        samples.lock().expect("sampler lock").push(Sample {
            t_s: started.elapsed().as_secs_f64(),
            slot,
            rss_mib: proc.rss_mib,
            cpu_s: proc.cpu_s,
        });
        tokio::time::sleep(every).await;
    }
    bar.finish_and_clear();
    Ok(())
}

/// What `/proc` says of a process.
#[derive(Debug, Clone, Copy)]
struct ProcStat {
    rss_mib: f64,
    cpu_s: f64,
}

fn read_proc(pid: u32) -> anyhow::Result<ProcStat> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).with_context(|| {
        format!("while reading /proc/{pid}/status (is this Linux, and is the service alive?)")
    })?;
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .with_context(|| format!("while reading /proc/{pid}/stat"))?;
    parse_proc(&status, &stat).with_context(|| format!("while parsing /proc/{pid}"))
}

/// VmRSS from `status`; utime + stime from `stat` (fields 14 and 15, after the command name).
fn parse_proc(status: &str, stat: &str) -> anyhow::Result<ProcStat> {
    let rss_kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .context("no VmRSS line")?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .context("VmRSS is not a number")?;
    let after_name = stat.rsplit_once(')').context("no command name in stat")?.1;
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    // After the name: state is field 3 of the man page, so utime (14) is index 11 here.
    let ticks = |i: usize| -> anyhow::Result<f64> {
        Ok(fields.get(i).context("stat has too few fields")?.parse::<f64>()?)
    };
    let clock_ticks = 100.0; // USER_HZ, 100 on every Linux architecture the project runs on
    Ok(ProcStat {
        rss_mib: rss_kib / 1024.0,
        cpu_s: (ticks(11)? + ticks(12)?) / clock_ticks,
    })
}

/// RSS after warm-up.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RssTrend {
    warm_mib: f64,
    end_mib: f64,
    max_mib: f64,
    growth_pct: f64,
    slope_mib_per_day: f64,
}

impl RssTrend {
    /// Warm-up ends with the first simulated day (slot 47); `warm_mib` is the largest RSS by then,
    /// `end_mib` the largest over the last tenth of the samples, so one allocation's timing does
    /// not decide it.
    fn of(samples: &[Sample]) -> Self {
        let max = |s: &[Sample]| s.iter().map(|s| s.rss_mib).fold(0.0, f64::max);
        let warm_end = samples.iter().position(|s| s.slot >= 47).unwrap_or(samples.len());
        let warm_mib = max(&samples[..warm_end.max(1).min(samples.len())]);
        let tail = &samples[samples.len() - (samples.len() / 10).max(1).min(samples.len())..];
        let end_mib = max(tail);
        let after: Vec<(f64, f64)> = samples[warm_end.min(samples.len())..]
            .iter()
            .map(|s| (s.slot as f64 / 48.0, s.rss_mib))
            .collect();
        Self {
            warm_mib,
            end_mib,
            max_mib: max(samples),
            growth_pct: if warm_mib > 0.0 {
                100.0 * (end_mib / warm_mib - 1.0)
            } else {
                0.0
            },
            slope_mib_per_day: slope(&after),
        }
    }
}

/// Least-squares slope of y over x (0 for fewer than two distinct x).
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    if points.len() < 2 {
        return 0.0;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), &(x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx).powi(2))
    });
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

fn latency(values: &mut [i64]) -> Latency {
    values.sort_unstable();
    let at = |q: f64| -> f64 {
        if values.is_empty() {
            return f64::NAN;
        }
        let i = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
        values[i] as f64
    };
    Latency {
        n: values.len(),
        p50_ms: at(0.5),
        p99_ms: at(0.99),
        max_ms: values.last().map_or(f64::NAN, |&v| v as f64),
    }
}

/// `url` with its user replaced by `user` (and no password).
fn with_user(url: &str, user: &str) -> anyhow::Result<String> {
    let (scheme, rest) = url
        .split_once("://")
        .with_context(|| format!("{} has no scheme", redact(url)))?;
    let host_and_path = rest.rsplit_once('@').map_or(rest, |(_, h)| h);
    Ok(format!("{scheme}://{user}@{host_and_path}"))
}

fn draw_rss(path: &Path, report: &SoakReport) -> anyhow::Result<()> {
    let points = report
        .samples
        .iter()
        .filter(|s| s.slot >= 0)
        .map(|s| (s.slot as f64 / 48.0, s.rss_mib))
        .collect();
    crate::plot::line_chart(
        path,
        &format!("setpoint serve, {} zones: resident memory", report.zones),
        "simulated day",
        "RSS (MiB)",
        &[crate::plot::Series {
            label: "RSS",
            points,
            color: crate::plot::palette(0),
        }],
    )?;
    Ok(())
}

fn print_report(r: &SoakReport, plot: &Path) {
    println!(
        "soak: {} zones × {} slots on {} in {:.1} s ({:.0} zone-slots/s), {} held, {} fallbacks",
        r.zones, r.slots, r.backend, r.wall_s, r.zone_slots_per_s, r.held, r.fallbacks
    );
    println!(
        "RSS: {:.1} MiB after warm-up, {:.1} MiB at the end ({:+.1} %, {:+.2} MiB/day), {:.1} MiB at most; {}",
        r.rss_warm_mib,
        r.rss_end_mib,
        r.rss_growth_pct,
        r.rss_slope_mib_per_day,
        r.rss_max_mib,
        plot.display()
    );
    println!(
        "decision latency: p50 {:.0} ms, p99 {:.0} ms, max {:.0} ms over {} decisions",
        r.latency.p50_ms, r.latency.p99_ms, r.latency.max_ms, r.latency.n
    );
    match (r.statements, r.statements_per_slot, r.statements_per_zone_slot) {
        (Some(n), Some(per_slot), Some(per_zone_slot)) => {
            println!("statements: {n} ({per_slot:.1} per slot, {per_zone_slot:.4} per zone-slot)")
        }
        _ => println!("statements: not counted on this database"),
    }
    println!(
        "CPU: {:.1} % of a core while running, {:.2} % idle; {}",
        r.busy_cpu_pct,
        r.idle_cpu_pct,
        if r.passed { "passed" } else { "FAILED" }
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_rss_and_cpu_time_from_proc() {
        let status = "Name:\tsetpoint\nVmPeak:\t  200000 kB\nVmRSS:\t   51200 kB\nThreads:\t9\n";
        // A command name with spaces and a parenthesis, as /proc allows.
        let stat = "4242 (setpoint (x) y) S 1 4242 4242 0 -1 4194560 900 0 0 0 250 50 0 0 20 0 9 0";
        let p = parse_proc(status, stat).unwrap();
        assert_eq!(p.rss_mib, 50.0);
        assert!((p.cpu_s - 3.0).abs() < 1e-12);
        assert!(parse_proc("Name:\tx\n", stat).is_err());
    }

    #[test]
    fn growth_is_measured_from_the_end_of_the_first_day() {
        let sample = |slot: i64, rss_mib: f64| Sample {
            t_s: slot as f64,
            slot,
            rss_mib,
            cpu_s: 0.0,
        };
        // Grows while warming up, flat after.
        let flat: Vec<Sample> = (0..200)
            .map(|s| sample(s, if s < 30 { 10.0 + s as f64 } else { 40.0 }))
            .collect();
        let t = RssTrend::of(&flat);
        assert_eq!((t.warm_mib, t.end_mib, t.growth_pct), (40.0, 40.0, 0.0));
        assert!(t.slope_mib_per_day.abs() < 1e-9);
        // A leak after warm-up: 1 MiB per day from 40 MiB.
        let leak: Vec<Sample> = (0..480)
            .map(|s| sample(s, 40.0 + (s.max(47) - 47) as f64 / 48.0))
            .collect();
        let t = RssTrend::of(&leak);
        assert!((t.slope_mib_per_day - 1.0).abs() < 1e-6, "{t:?}");
        assert!(t.growth_pct > 20.0, "{t:?}");
    }

    #[test]
    fn percentiles_by_rank() {
        let mut v: Vec<i64> = (1..=100).rev().collect();
        let l = latency(&mut v);
        assert_eq!((l.n, l.p50_ms, l.p99_ms, l.max_ms), (100, 50.0, 99.0, 100.0));
        assert!(latency(&mut []).p99_ms.is_nan());
    }

    #[test]
    fn swaps_the_user_of_a_url() {
        assert_eq!(
            with_user("mysql://root:pw@127.0.0.1:3306/db", "svc").unwrap(),
            "mysql://svc@127.0.0.1:3306/db"
        );
        assert_eq!(with_user("mysql://h/db", "svc").unwrap(), "mysql://svc@h/db");
        assert!(with_user("no-scheme", "svc").is_err());
    }
}
