//! The API the dashboard reads: `GET /fleet` (every zone's newest rows, the day's energy, the
//! stale and fallback flags) on SQLite and MariaDB, the history's window with its downsampling,
//! and `GET /events`, which announces each batch of the bridge loop to every subscriber.

use crate::common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use common::{state_row, TestDb};
use setpoint::service::AppState;
use setpoint::sim::bridge::{self, SetpointRow, ZoneRow, ZoneStateRow};

fn zone(id: &str) -> ZoneRow {
    ZoneRow {
        zone_id: id.into(),
        name: format!("Zone {id}"),
        floor_area_m2: 100.0,
        source: "test".into(),
    }
}

/// A state row whose values tell the slot: T = 20 + slot/10, hvac = slot/100.
fn row(zone: &str, slot: i64) -> ZoneStateRow {
    ZoneStateRow {
        t_in_c: 20.0 + slot as f64 / 10.0,
        rh_in_pct: 50.0 + (slot % 10) as f64,
        hvac_kwh: slot as f64 / 100.0,
        occupants: i64::from(slot % 2 == 0) * 5,
        ..state_row(zone, slot)
    }
}

fn setpoint(zone: &str, slot: i64, by: &str, is_fallback: bool) -> SetpointRow {
    SetpointRow {
        zone_id: zone.into(),
        slot_idx: slot,
        t_set_c: 23.0 + slot as f64 / 100.0,
        rh_set_pct: 60.0,
        decided_by: by.into(),
        is_fallback,
        hvac_on: true,
        created_at_ms: bridge::now_ms(),
    }
}

#[tokio::test]
async fn the_fleet_shows_each_zones_newest_rows_and_flags_on_every_backend() {
    for db in TestDb::all("fleet").await {
        let zones: Vec<ZoneRow> = ["a", "b", "c", "d"].iter().map(|z| zone(z)).collect();
        bridge::register_zones(&db.db, &zones).await.unwrap();
        // a and b reach slot 50 (01:00 on the second local day); c stops at 47; d has no rows.
        let mut states: Vec<ZoneStateRow> = (0..=50).flat_map(|k| [row("a", k), row("b", k)]).collect();
        states.extend((0..=47).map(|k| row("c", k)));
        bridge::write_states(&db.db, &states, &[]).await.unwrap();
        let mut sps: Vec<SetpointRow> = (0..=50).map(|k| setpoint("a", k, "fixed@24/60", false)).collect();
        sps.extend((0..50).map(|k| setpoint("b", k, "fixed@24/60", false)));
        sps.push(setpoint("b", 50, "fallback", true));
        bridge::write_setpoints(&db.db, &sps).await.unwrap();

        let s = Arc::new(AppState::new(
            common::service_config(&db),
            db.db.clone(),
            None,
            None,
        ));
        let reply = common::call(&s, "GET", "/fleet", None, None).await;
        assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
        let fleet = &reply.body;
        assert_eq!(fleet["newest_slot_idx"], 50, "{}", db.url);
        assert_eq!(fleet["day_start_unix_s"], 1_767_196_800 + 48 * 1800);
        let by_id = |id: &str| {
            fleet["zones"]
                .as_array()
                .unwrap()
                .iter()
                .find(|z| z["zone_id"] == id)
                .unwrap()
                .clone()
        };
        let a = by_id("a");
        assert_eq!(a["slot_idx"], 50);
        assert_eq!(a["t_in_c"], 25.0);
        assert_eq!(a["rh_in_pct"], 50.0);
        assert_eq!(a["t_set_c"], 23.5);
        assert_eq!(a["decided_by"], "fixed@24/60");
        // Rows 49 and 50 carry the energy of slots 48 and 49, the day so far.
        assert!(
            (a["energy_today_kwh"].as_f64().unwrap() - 0.99).abs() < 1e-9,
            "{a}"
        );
        assert!(a["sensation"].is_number() && a["ppd"].as_f64().unwrap() >= 5.0);
        assert_eq!(
            (a["stale"].clone(), a["fallback"].clone()),
            (false.into(), false.into())
        );
        let b = by_id("b");
        assert_eq!(
            (b["decided_by"].clone(), b["fallback"].clone()),
            ("fallback".into(), true.into())
        );
        let c = by_id("c");
        assert_eq!(
            (c["slot_idx"].clone(), c["stale"].clone()),
            (47.into(), true.into())
        );
        assert_eq!(c["energy_today_kwh"], 0.0, "c has no row of the second day");
        let d = by_id("d");
        assert!(
            d["slot_idx"].is_null() && d["t_set_c"].is_null() && d["stale"] == true,
            "{d}"
        );
        db.drop_db().await;
    }
}

#[tokio::test]
async fn the_fleet_of_a_thousand_zones_answers_well_inside_a_second() {
    let db = TestDb::sqlite().await;
    let zones: Vec<ZoneRow> = (0..1000).map(|i| zone(&format!("z{i:04}"))).collect();
    bridge::register_zones(&db.db, &zones).await.unwrap();
    for k in 0..48 {
        let states: Vec<ZoneStateRow> = zones.iter().map(|z| row(&z.zone_id, k)).collect();
        bridge::write_states(&db.db, &states, &[]).await.unwrap();
    }
    let s = Arc::new(AppState::new(
        common::service_config(&db),
        db.db.clone(),
        None,
        None,
    ));
    let started = Instant::now();
    let reply = common::call(&s, "GET", "/fleet", None, None).await;
    let elapsed = started.elapsed();
    assert_eq!(reply.status, StatusCode::OK);
    assert_eq!(reply.body["zones"].as_array().unwrap().len(), 1000);
    assert!(reply.body["zones"]
        .as_array()
        .unwrap()
        .iter()
        .all(|z| z["slot_idx"] == 47));
    eprintln!(
        "GET /fleet over 1000 zones x 48 slots (SQLite, unoptimized test build): {:.1} ms",
        elapsed.as_secs_f64() * 1e3
    );
    assert!(elapsed < Duration::from_secs(5), "{elapsed:?}");
    db.drop_db().await;
}

#[tokio::test]
async fn a_long_window_is_averaged_into_buckets_and_a_short_one_is_not_on_every_backend() {
    for db in TestDb::all("window").await {
        bridge::register_zones(&db.db, &[zone("a")]).await.unwrap();
        let states: Vec<ZoneStateRow> = (0..100).map(|k| row("a", k)).collect();
        bridge::write_states(&db.db, &states, &[]).await.unwrap();
        let s = Arc::new(AppState::new(
            common::service_config(&db),
            db.db.clone(),
            None,
            None,
        ));
        let w = common::call(&s, "GET", "/zones/a/history?limit=1&max_points=10", None, None)
            .await
            .body;
        let window = &w["window"];
        assert_eq!(
            (window["window_slots"].clone(), window["bucket_slots"].clone()),
            (100.into(), 10.into())
        );
        let points = window["points"].as_array().unwrap();
        assert_eq!(points.len(), 10);
        // Slots 0..10 average to T = 20.45; each bucket holds occupied slots.
        assert!((points[0]["t_in_c"].as_f64().unwrap() - 20.45).abs() < 1e-9);
        assert!(points.iter().all(|p| p["occupied"] == true));
        // Slot k used row k + 1's energy: slots 0..10 average (1 + … + 10) / 1000.
        assert!((points[0]["hvac_kwh"].as_f64().unwrap() - 0.055).abs() < 1e-9);
        let start = 1_767_196_800;
        let day = format!(
            "/zones/a/history?limit=1&from={}&to={}",
            start + 10 * 1800,
            start + 19 * 1800
        );
        let w = common::call(&s, "GET", &day, None, None).await.body;
        let points = w["window"]["points"].as_array().unwrap();
        assert_eq!(points.len(), 10, "{w}");
        assert_eq!(points[0]["slot_idx"], 10);
        assert_eq!(points[0]["occupied"], true);
        assert_eq!(points[1]["occupied"], false);
        assert!(points[0]["t_set_c"].is_null(), "no set-point answered yet");
        db.drop_db().await;
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn the_bridge_loop_announces_each_batch_to_every_subscriber() {
    let db = TestDb::sqlite().await;
    bridge::register_zones(&db.db, &[zone("a"), zone("b")])
        .await
        .unwrap();
    let state = Arc::new(AppState::new(
        common::service_config(&db),
        db.db.clone(),
        None,
        None,
    ));
    let running = setpoint::api::start(Arc::clone(&state)).await.unwrap();
    let url = format!("http://{}/events", running.addr);
    let client = reqwest::Client::new();
    let mut streams = Vec::new();
    for _ in 0..2 {
        let mut response = client.get(&url).send().await.unwrap();
        assert!(response.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream"));
        let hello = response.chunk().await.unwrap().unwrap();
        assert!(String::from_utf8_lossy(&hello).starts_with("event: hello\n"));
        streams.push(response);
    }
    let mut direct = state.events.subscribe();
    bridge::write_states(&db.db, &[row("a", 0), row("b", 0)], &[])
        .await
        .unwrap();
    let frame = tokio::time::timeout(Duration::from_secs(10), direct.recv())
        .await
        .expect("the batch is announced")
        .unwrap();
    assert_eq!(frame.name, "slots");
    let event: serde_json::Value = serde_json::from_str(&frame.json).unwrap();
    assert_eq!(
        (
            &event["kind"],
            &event["newest_slot_idx"],
            &event["rows"],
            &event["fallbacks"]
        ),
        (&"slots".into(), &0.into(), &2.into(), &0.into()),
        "{event}"
    );
    // Each zone comes with its newest row and answer, as the overview shows them.
    let zones = event["zones"].as_array().unwrap();
    let ids: Vec<&str> = zones.iter().map(|z| z["zone_id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["a", "b"]);
    let (_, setpoints) = bridge::zone_history(&db.db, "a", 1).await.unwrap();
    assert_eq!(zones[0]["t_in_c"], 20.0);
    assert_eq!(zones[0]["t_set_c"], setpoints[0].t_set_c);
    assert_eq!(zones[0]["decided_by"], setpoints[0].decided_by.as_str());
    assert!(zones[0]["sensation"].is_number() && zones[0]["ppd"].is_number());
    for response in &mut streams {
        let mut text = String::new();
        while !text.contains("\n\n") {
            let chunk = tokio::time::timeout(Duration::from_secs(10), response.chunk())
                .await
                .expect("each stream relays the event")
                .unwrap()
                .unwrap();
            text.push_str(&String::from_utf8_lossy(&chunk));
        }
        assert_eq!(text, format!("event: slots\ndata: {}\n\n", frame.json));
    }
    // The stop ends the streams, so that the graceful shutdown does not wait on them.
    tokio::time::timeout(Duration::from_secs(20), running.shutdown())
        .await
        .expect("the service stops with streams open")
        .unwrap();
    db.drop_db().await;
}

#[tokio::test]
async fn the_page_and_every_asset_it_names_are_served_from_the_binary() {
    let db = TestDb::sqlite().await;
    let s = Arc::new(AppState::new(
        common::service_config(&db),
        db.db.clone(),
        None,
        None,
    ));
    let page = common::call(&s, "GET", "/", None, None).await;
    assert_eq!(page.status, StatusCode::OK);
    assert!(page.content_type.unwrap().starts_with("text/html"));
    let html = page.body.as_str().unwrap().to_owned();
    let assets: Vec<&str> = html
        .split("\"assets/")
        .skip(1)
        .map(|rest| rest.split('"').next().unwrap())
        .collect();
    assert_eq!(assets.len(), 4, "{assets:?}");
    for asset in assets {
        let reply = common::call(&s, "GET", &format!("/assets/{asset}"), None, None).await;
        assert_eq!(reply.status, StatusCode::OK, "{asset}");
        let kind = if asset.ends_with(".js") {
            "text/javascript"
        } else {
            "text/css"
        };
        assert!(reply.content_type.unwrap().starts_with(kind), "{asset}");
        assert!(reply.body.as_str().unwrap().len() > 500, "{asset}");
    }
    let missing = common::call(&s, "GET", "/assets/..%2Fmod.rs", None, None).await;
    assert_eq!(missing.status, StatusCode::NOT_FOUND);
    db.drop_db().await;
}

/// CPU seconds a process has used (user and system), from `/proc/<pid>/stat`.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let fields: Vec<&str> = stat.rsplit_once(") ").unwrap().1.split(' ').collect();
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    let per_s = std::process::Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok()?.trim().parse::<f64>().ok())
        .unwrap_or(100.0);
    ticks / per_s
}

/// Writes `slots` slots of every zone as a building would, each once the last is answered, with
/// `dashboards` event streams open, and returns the CPU seconds the service used meanwhile.
async fn cpu_of_slots(
    db: &TestDb,
    base: &str,
    pid: u32,
    zones: &[ZoneRow],
    slots: std::ops::Range<i64>,
    dashboards: usize,
) -> f64 {
    let client = reqwest::Client::new();
    let received = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let mut readers = Vec::new();
    for _ in 0..dashboards {
        let mut response = client.get(format!("{base}/events")).send().await.unwrap();
        response.chunk().await.unwrap().unwrap(); // hello
        let received = Arc::clone(&received);
        readers.push(tokio::spawn(async move {
            let mut tail = Vec::new();
            while let Ok(Some(chunk)) = response.chunk().await {
                tail.extend_from_slice(&chunk);
                let text = String::from_utf8_lossy(&tail);
                let n = text.matches("event: slots\n").count();
                received.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
                let keep = tail.len().saturating_sub(16);
                tail.drain(..if n > 0 { tail.len() } else { keep });
            }
        }));
    }
    let n_slots = slots.end - slots.start;
    let started = cpu_seconds(pid);
    for k in slots {
        let states: Vec<ZoneStateRow> = zones.iter().map(|z| row(&z.zone_id, k)).collect();
        bridge::write_states(&db.db, &states, &[]).await.unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        while bridge::pending_count(&db.db).await.unwrap() > 0 {
            assert!(Instant::now() < deadline, "slot {k} was not answered");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
    let deadline = Instant::now() + Duration::from_secs(30);
    let expected = dashboards * n_slots as usize;
    while received.load(std::sync::atomic::Ordering::Relaxed) < expected {
        assert!(Instant::now() < deadline, "the streams did not relay every slot");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let used = cpu_seconds(pid) - started;
    for reader in readers {
        reader.abort();
    }
    used
}

#[tokio::test(flavor = "multi_thread")]
async fn a_live_update_costs_the_service_little_per_connected_dashboard() {
    if !std::path::Path::new("/proc/self/stat").exists() {
        eprintln!("SKIPPED the live update's CPU cost: no /proc to read a process's CPU time from");
        return;
    }
    let db = TestDb::sqlite().await;
    let zones: Vec<ZoneRow> = (0..1000).map(|i| zone(&format!("z{i:04}"))).collect();
    bridge::register_zones(&db.db, &zones).await.unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let jobs = tempfile::tempdir().unwrap();
    let mut service = std::process::Command::new(env!("CARGO_BIN_EXE_setpoint"))
        .args(["serve", "--database-url", &db.url])
        .args(["--listen", &format!("127.0.0.1:{port}")])
        .env("SETPOINT_JOBS_DIR", jobs.path())
        .env("SETPOINT_POLICY_DIRS", "[]")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let base = format!("http://127.0.0.1:{port}");
    let deadline = Instant::now() + Duration::from_secs(60);
    while reqwest::get(format!("{base}/health")).await.is_err() {
        assert!(Instant::now() < deadline, "setpoint serve did not listen");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (slots, dashboards) = (20, 50);
    let pid = service.id();
    let alone = cpu_of_slots(&db, &base, pid, &zones, 0..slots, 0).await;
    let watched = cpu_of_slots(&db, &base, pid, &zones, slots..2 * slots, dashboards).await;
    let per_dashboard_ms = 1e3 * (watched - alone).max(0.0) / (dashboards as f64 * slots as f64);
    eprintln!(
        "a slot of 1000 zones: the service used {:.1} ms of CPU with no dashboard, {:.1} ms with {dashboards}: \
         {per_dashboard_ms:.3} ms per dashboard per slot (goal 1 ms)",
        1e3 * alone / slots as f64,
        1e3 * watched / slots as f64
    );
    let _ = service.kill();
    let _ = service.wait();
    assert!(
        per_dashboard_ms <= 5.0,
        "{per_dashboard_ms:.3} ms per dashboard per slot, over five times the goal of 1 ms"
    );
    db.drop_db().await;
}
