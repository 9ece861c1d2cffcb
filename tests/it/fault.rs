//! Fault injection, as deployed: `setpoint serve` and `setpoint-sim run` as processes over a
//! multi-zone run, with the controller killed (-9) and restarted, the database broken (on MariaDB
//! a private `mariadbd` of this test, killed -9 and restarted; on SQLite an exclusive lock that
//! stalls every writer) and the simulator killed and restarted, at seeded random points. Mid-run
//! a building system joins with late rows below the slots already answered, poisoned ones among
//! them. Afterwards every zone has exactly one state row and one set-point row per slot,
//! with no gaps. `SETPOINT_FAULT_SEED` picks another schedule.

use crate::common::{self, free_port, sim_binary};

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use setpoint::sim::bridge::{self, Database, ZoneRow, SIMULATOR_HOLD};

/// Zones of the simulated run.
const ZONES: usize = 6;
/// Simulated hours: 24 slots and the closing state row.
const HOURS: u64 = 12;
/// Paced so that the run lasts about 12 s without faults (a slot each half second).
const SPEED: &str = "3600";

/// A child process killed (-9) when dropped.
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Proc {
    fn kill9(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }

    /// Stops the process with SIGTERM and waits for it: a clean shutdown.
    fn terminate(&mut self) {
        let _ = Command::new("kill")
            .arg("-TERM")
            .arg(self.0.id().to_string())
            .status();
        let _ = self.0.wait();
    }

    fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.0.try_wait().unwrap()
    }
}

fn controller(url: &str, jobs: &Path) -> Proc {
    Proc(
        Command::new(env!("CARGO_BIN_EXE_setpoint"))
            .args(["serve", "--database-url", url, "--listen"])
            .arg(format!("127.0.0.1:{}", free_port()))
            .env("SETPOINT_JOBS_DIR", jobs)
            .env("SETPOINT_POLICY_DIRS", "[]")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn simulator(url: &str, out: &Path) -> Proc {
    Proc(
        Command::new(sim_binary())
            .args(["run", "--database-url", url, "--zones", &ZONES.to_string()])
            .args(["--hours", &HOURS.to_string(), "--speed", SPEED])
            .args(["--setpoint-timeout-s", "1.5", "--json"])
            .stdout(std::fs::File::create(out).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// The database under test and how to break it.
enum Target {
    /// A private MariaDB server of this test: killed -9 and restarted on its data directory.
    MariaDb {
        server: Proc,
        dir: tempfile::TempDir,
        port: u16,
    },
    /// A SQLite file: locked exclusively by a `sqlite3` process.
    Sqlite { path: PathBuf, _dir: tempfile::TempDir },
}

fn start_mariadbd(dir: &Path, port: u16) -> Proc {
    Proc(
        Command::new("mariadbd")
            .arg("--no-defaults")
            .arg(format!("--datadir={}", dir.join("data").display()))
            .arg(format!("--socket={}", dir.join("mysqld.sock").display()))
            .arg(format!("--port={port}"))
            .args(["--bind-address=127.0.0.1", "--skip-grant-tables", "--user=root"])
            .args([
                "--skip-log-bin",
                "--innodb-buffer-pool-size=32M",
                "--skip-name-resolve",
            ])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("mariadbd.log")).unwrap())
            .spawn()
            .unwrap(),
    )
}

async fn wait_for_port(port: u16, dir: &Path) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            Instant::now() < deadline,
            "the private mariadbd did not listen within 30 s; its log:\n{}",
            std::fs::read_to_string(dir.join("mariadbd.log")).unwrap_or_default()
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

fn has(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

impl Target {
    async fn mariadb() -> Option<(Self, String)> {
        if !has("mariadbd") {
            assert!(
                std::env::var_os("SETPOINT_REQUIRE_MYSQL").is_none(),
                "mariadbd is required (SETPOINT_REQUIRE_MYSQL is set) but not installed"
            );
            println!("SKIPPED: fault injection on MariaDB: mariadbd is not installed");
            return None;
        }
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("data")).unwrap();
        let port = free_port();
        let mut server = start_mariadbd(dir.path(), port);
        wait_for_port(port, dir.path()).await;
        let url = format!("mysql://root@127.0.0.1:{port}/fault");
        bridge::create_database(&url).await.unwrap();
        // A new data directory is only durable after a first clean shutdown (a kill -9 before
        // InnoDB's first checkpoint leaves ibdata1 without its header); the faults start after.
        server.terminate();
        let server = start_mariadbd(dir.path(), port);
        wait_for_port(port, dir.path()).await;
        Some((Self::MariaDb { server, dir, port }, url))
    }

    fn sqlite() -> Option<(Self, String)> {
        if !has("sqlite3") {
            println!("SKIPPED: fault injection on SQLite: the sqlite3 shell is not installed");
            return None;
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("fault.db");
        let url = format!("sqlite://{}", path.display());
        Some((Self::Sqlite { path, _dir: dir }, url))
    }

    /// Breaks the database for `outage`, then mends it.
    async fn outage(&mut self, outage: Duration) {
        match self {
            Self::MariaDb { server, dir, port } => {
                server.kill9();
                tokio::time::sleep(outage).await;
                *server = start_mariadbd(dir.path(), *port);
                wait_for_port(*port, dir.path()).await;
            }
            Self::Sqlite { path, .. } => {
                // Longer than the writers' 10 s busy timeout would make the test slow; a lock of a
                // few seconds still stalls every writer and reader of the exclusive lock.
                let mut lock = Command::new("sqlite3")
                    .arg(&*path)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap();
                use std::io::Write;
                let mut stdin = lock.stdin.take().unwrap();
                writeln!(stdin, ".timeout 10000\nBEGIN EXCLUSIVE;").unwrap();
                tokio::time::sleep(outage).await;
                writeln!(stdin, "COMMIT;").unwrap();
                drop(stdin);
                lock.wait().unwrap();
            }
        }
    }
}

/// What one seeded run did.
#[derive(Debug, Default)]
struct Faults {
    controller_kills: u32,
    simulator_kills: u32,
    outages: u32,
}

async fn run_with_faults(mut target: Target, url: &str, seed: u64) {
    let name = match target {
        Target::MariaDb { .. } => "mariadb",
        Target::Sqlite { .. } => "sqlite",
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let jobs = tempfile::tempdir().unwrap();
    let out = jobs.path().join("sim.json");
    let db = bridge::connect_with_retry(url).await.unwrap();
    let mut ctl = controller(url, jobs.path());
    let mut sim = simulator(url, &out);
    let mut faults = Faults::default();
    let mut ctl_exits = 0u32;
    let started = Instant::now();
    let mut late_written = false;
    // Every kind of fault happens at least once, in a seeded order, before the random ones.
    let mut first_faults = vec![0u32, 1, 2];
    first_faults.shuffle(&mut rng);
    let outcome = loop {
        tokio::time::sleep(Duration::from_millis(rng.random_range(300..1200))).await;
        if let Some(status) = sim.exited() {
            if status.success() {
                break std::fs::read_to_string(&out).unwrap();
            }
            panic!("{name}: setpoint-sim run failed: {status}");
        }
        if ctl.exited().is_some() {
            // It gives up only when the database breaks in the middle of its migrations.
            ctl_exits += 1;
            ctl = controller(url, jobs.path());
        }
        assert!(
            started.elapsed() < Duration::from_secs(240),
            "{name}: the run did not finish in 240 s"
        );
        if started.elapsed() > Duration::from_secs(3) && !late_written {
            late_written = late_and_poisoned_rows(&db, name == "sqlite").await;
        }
        let fault = first_faults.pop().unwrap_or_else(|| rng.random_range(0..4));
        match fault {
            0 => {
                ctl.kill9();
                faults.controller_kills += 1;
                tokio::time::sleep(Duration::from_millis(rng.random_range(0..2000))).await;
                ctl = controller(url, jobs.path());
            }
            1 => {
                sim.kill9();
                faults.simulator_kills += 1;
                tokio::time::sleep(Duration::from_millis(rng.random_range(0..1000))).await;
                sim = simulator(url, &out);
            }
            2 => {
                target
                    .outage(Duration::from_millis(rng.random_range(500..3000)))
                    .await;
                faults.outages += 1;
            }
            _ => {}
        }
    };
    assert!(
        faults.controller_kills > 0 && faults.simulator_kills > 0 && faults.outages > 0,
        "{name}: the run ended before every kind of fault happened: {faults:?}"
    );
    assert!(
        late_written,
        "{name}: the run ended before the late rows were written"
    );
    let outcome: serde_json::Value = serde_json::from_str(&outcome).unwrap();

    // Every state row, the closing one included, gets its set-point.
    let deadline = Instant::now() + Duration::from_secs(30);
    while bridge::retry("pending", || bridge::pending_count(&db))
        .await
        .unwrap()
        > 0
    {
        assert!(Instant::now() < deadline, "{name}: rows still pending after 30 s");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let slots = (HOURS * 2) as i64;
    let (mut holds, mut fallbacks) = (0, 0);
    for z in 1..=ZONES {
        let zone = format!("zone-{z:03}");
        let (states, setpoints) = bridge::zone_history(&db, &zone, 1000).await.unwrap();
        let mut state_slots: Vec<i64> = states.iter().map(|s| s.slot_idx).collect();
        let mut setpoint_slots: Vec<i64> = setpoints.iter().map(|s| s.slot_idx).collect();
        state_slots.sort_unstable();
        setpoint_slots.sort_unstable();
        let all: Vec<i64> = (0..=slots).collect();
        assert_eq!(
            state_slots, all,
            "{name}: {zone}: one state row per slot, no gaps"
        );
        assert_eq!(
            setpoint_slots, all,
            "{name}: {zone}: one set-point row per slot, no gaps"
        );
        holds += setpoints
            .iter()
            .filter(|s| s.decided_by == SIMULATOR_HOLD)
            .count();
        fallbacks += setpoints
            .iter()
            .filter(|s| s.is_fallback && s.decided_by != SIMULATOR_HOLD)
            .count();
    }
    let (_, late) = bridge::zone_history(&db, "bms-late", 100).await.unwrap();
    assert_eq!(
        late.len(),
        4,
        "{name}: every late row of the joining zone was answered"
    );
    let poisoned_answers = late
        .iter()
        .filter(|s| s.decided_by.contains("bad state row"))
        .count();
    let expected_poisoned = if name == "sqlite" { 2 } else { 1 };
    assert_eq!(poisoned_answers, expected_poisoned, "{name}: {late:?}");
    println!(
        "fault injection, {name}, seed {seed}: {ZONES} zones x {} slots in {:.1} s; \
         {} controller kills, {} simulator kills, {} database outages, {ctl_exits} controller \
         exits; {holds} simulator holds, {fallbacks} controller fallbacks; the last simulator \
         process held {}",
        slots + 1,
        started.elapsed().as_secs_f64(),
        faults.controller_kills,
        faults.simulator_kills,
        faults.outages,
        outcome["held"],
    );
    db.close().await;
}

/// A building system that joins mid-run with rows for slots 0..4, below those the controller has
/// answered: one out of range and, on SQLite, one with text in a number column. Returns whether
/// they were written (the database may be down at that moment; every write is safe to repeat).
async fn late_and_poisoned_rows(db: &Database, sqlite: bool) -> bool {
    let zone = ZoneRow {
        zone_id: "bms-late".into(),
        name: "late".into(),
        floor_area_m2: 100.0,
        source: "test".into(),
    };
    let mut rows: Vec<_> = [1, 2, 3].map(|k| common::state_row("bms-late", k)).into();
    rows[1].rh_in_pct = -5.0;
    let written = async {
        bridge::register_zones(db, &[zone]).await?;
        bridge::write_states(db, &rows, &[]).await?;
        if sqlite {
            db.execute_sql(
                "INSERT INTO zone_state (zone_id, slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, \
                 t_out_c, rh_out_pct, t_mrt_c, occupants, hvac_kwh, cooling_load_kwh, heating_kwh, \
                 created_at_ms) VALUES ('bms-late', 0, 0, 'abc', 60, 30, 80, 25, 3, 0, 0, 0, 1) \
                 ON CONFLICT DO NOTHING",
            )
            .await?;
        } else {
            bridge::write_states(db, &[common::state_row("bms-late", 0)], &[]).await?;
        }
        Ok::<(), bridge::BridgeError>(())
    }
    .await;
    written.is_ok()
}

fn seed() -> u64 {
    std::env::var("SETPOINT_FAULT_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(19)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sqlite_every_slot_keeps_one_state_and_one_setpoint_through_injected_faults() {
    if let Some((target, url)) = Target::sqlite() {
        run_with_faults(target, &url, seed()).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mariadb_every_slot_keeps_one_state_and_one_setpoint_through_injected_faults() {
    if let Some((target, url)) = Target::mariadb().await {
        run_with_faults(target, &url, seed()).await;
    }
}
