//! End to end, as deployed: `setpoint serve` and `setpoint-sim run` as two processes exchanging
//! rows through MariaDB and through SQLite for two simulated days.

use crate::common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{free_port, sim_binary, TestDb};
use setpoint::sim::bridge;

struct Service(Child);

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_healthy(port: u16, service: &mut Service) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        assert!(
            service.0.try_wait().unwrap().is_none(),
            "setpoint serve exited early"
        );
        if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("setpoint serve did not listen within 60 s");
}

#[tokio::test(flavor = "multi_thread")]
async fn serve_and_simulator_processes_exchange_two_days_of_rows() {
    for db in TestDb::all("e2e").await {
        let port = free_port();
        let dir = tempfile::tempdir().unwrap();
        let mut service = Service(
            Command::new(env!("CARGO_BIN_EXE_setpoint"))
                .args([
                    "serve",
                    "--database-url",
                    &db.url,
                    "--listen",
                    &format!("127.0.0.1:{port}"),
                ])
                .env("SETPOINT_JOBS_DIR", dir.path())
                .env("SETPOINT_POLICY_DIRS", "[]")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        wait_healthy(port, &mut service);

        let zones = 3;
        let sim = Command::new(sim_binary())
            .args([
                "run",
                "--database-url",
                &db.url,
                "--zones",
                &zones.to_string(),
                "--hours",
                "48",
                "--json",
            ])
            .output()
            .unwrap();
        assert!(
            sim.status.success(),
            "{}: {}",
            db.url,
            String::from_utf8_lossy(&sim.stderr)
        );
        let outcome: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
        assert_eq!(outcome["slots"], 96);
        assert_eq!(
            outcome["held"], 0,
            "{}: the service answered every slot in time",
            db.url
        );
        assert!(outcome["totals"]["hvac_kwh"].as_f64().unwrap() > 0.0);
        assert!(outcome["totals"]["hvac_kwh_per_m2"].as_f64().unwrap() > 0.0);

        for z in 1..=zones {
            let zone = format!("zone-{z:03}");
            let (states, setpoints) = bridge::zone_history(&db.db, &zone, 1000).await.unwrap();
            // Every slot 0..96 of the run has exactly one set-point, decided by the fixed rule.
            let mut slots: Vec<i64> = setpoints.iter().map(|s| s.slot_idx).filter(|&k| k < 96).collect();
            slots.sort_unstable();
            assert_eq!(slots, (0..96).collect::<Vec<_>>(), "{}: {zone}", db.url);
            assert!(setpoints
                .iter()
                .all(|s| s.decided_by.starts_with("fixed@") && !s.is_fallback));
            assert_eq!(
                states.len(),
                97,
                "{}: {zone} has a state row per slot and the closing one",
                db.url
            );
            // The zone followed the controller's 24 °C.
            assert!((states[0].t_in_c - 24.0).abs() < 0.05, "{:?}", states[0]);
        }
        let client = reqwest::Client::new();
        let zones_json = common::get_json(&client, &format!("http://127.0.0.1:{port}/zones")).await;
        assert_eq!(zones_json["zones"].as_array().unwrap().len(), zones);
        drop(service);
        db.drop_db().await;
    }
}
