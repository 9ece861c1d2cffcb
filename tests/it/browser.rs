//! The dashboard in a real browser: Debian's Chromium, driven over WebDriver (chromedriver) with
//! reqwest, against a real `setpoint serve` that a `setpoint-sim run` feeds through SQLite. The
//! tests check what an operator would: the overview shows the database's newest rows, a zone's
//! chart has a point per slot and grows without a reload, a policy switch is refused with a wrong
//! token and takes effect with the right one, the comfort explorer shows `POST /comfort/predict`'s
//! numbers, and the console stays free of errors. They write a screenshot of each view to
//! `target/browser-screens/` (and, with `SETPOINT_README_SCREENSHOT=1`, the README's
//! `docs/img/dashboard.png`), and measure the overview's first meaningful paint at 100 and 1,000
//! zones. Without chromium and chromedriver (`scripts/install-chromium.sh`) they skip, loudly.

mod webdriver;

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{TestDb, TOKEN};
use serde_json::{json, Value};
use setpoint::sim::bridge::{self, SetpointRow, ZoneRow, ZoneStateRow};
use webdriver::{browser_tools, free_port, screens_dir, Browser, Proc};

/// A `setpoint serve` on a free port over `db`, with the test token and the embedded comfort
/// network; `bridge` runs the bridge loop.
async fn serve(db: &TestDb, jobs: &Path, bridge: bool) -> (Proc, String) {
    let port = free_port();
    let model = jobs.join("comfort_bayes_net.json");
    std::fs::create_dir_all(jobs).unwrap();
    std::fs::write(&model, setpoint::comfort::EMBEDDED_MODEL_JSON).unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_setpoint"));
    command
        .args(["serve", "--database-url", &db.url])
        .args(["--listen", &format!("127.0.0.1:{port}")])
        .arg("--comfort-model")
        .arg(&model)
        .env("SETPOINT_API_TOKEN", TOKEN)
        .env("SETPOINT_JOBS_DIR", jobs.join("jobs"))
        .env("SETPOINT_POLICY_DIRS", "[]")
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    if !bridge {
        command.arg("--no-bridge");
    }
    let mut child = Proc(command.spawn().unwrap());
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        assert!(
            child.0.try_wait().unwrap().is_none(),
            "setpoint serve exited early"
        );
        if client.get(format!("{base}/health")).send().await.is_ok() {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "setpoint serve did not listen within 60 s"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    (child, base)
}

fn sim(db: &TestDb, args: &[&str]) -> Command {
    let path = PathBuf::from(env!("CARGO_BIN_EXE_setpoint")).with_file_name("setpoint-sim");
    assert!(
        path.is_file(),
        "{} is missing: build the workspace first",
        path.display()
    );
    let mut command = Command::new(path);
    command.args(["run", "--database-url", &db.url]).args(args);
    command
}

async fn wait_answered(db: &TestDb) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while bridge::pending_count(&db.db).await.unwrap() > 0 {
        assert!(Instant::now() < deadline, "the service did not answer every row");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The browser log's errors, but for the refusals the test provoked on purpose (a 401 from
/// `PUT /policies/active`, which Chromium logs as a failed load).
fn unexpected_errors(logs: &[Value]) -> Vec<Value> {
    logs.iter()
        .filter(|e| e["level"] == "SEVERE")
        .filter(|e| {
            let m = e["message"].as_str().unwrap_or_default();
            !(m.contains("/policies/active") && m.contains("401"))
        })
        .cloned()
        .collect()
}

#[tokio::test(flavor = "multi_thread")]
async fn an_operator_watches_the_fleet_switches_the_policy_and_explores_comfort() {
    let Some((chromium, chromedriver)) = browser_tools("the dashboard's browser test") else {
        return;
    };
    let db = TestDb::sqlite().await;
    let dir = tempfile::tempdir().unwrap();
    let (_service, base) = serve(&db, dir.path(), true).await;
    // A finished run of three zones, so that the overview can be compared with fixed rows.
    let finished = sim(&db, &["--zones", "3", "--hours", "3"]).output().unwrap();
    assert!(
        finished.status.success(),
        "{}",
        String::from_utf8_lossy(&finished.stderr)
    );
    wait_answered(&db).await;
    let browser = Browser::start(&chromium, &chromedriver).await;
    browser.goto(&format!("{base}/")).await;
    browser
        .wait_for(
            "the overview",
            "return document.querySelectorAll('#fleet-body tr').length === 3",
            json!([]),
        )
        .await;

    // The overview: each zone's values are its newest rows.
    let fleet_rows = bridge::fleet_latest(&db.db).await.unwrap();
    assert_eq!(fleet_rows.len(), 3);
    for row in &fleet_rows {
        let shown = browser
            .js(
                "const tr = document.querySelector(`#fleet-body tr[data-zone=\"${arguments[0]}\"]`);
                 const out = {};
                 for (const td of tr.querySelectorAll('td[data-field]')) out[td.dataset.field] = {text: td.textContent, value: td.dataset.value};
                 return out;",
                json!([row.zone.zone_id]),
            )
            .await;
        let s = row.state.as_ref().unwrap();
        let p = row.setpoint.as_ref().unwrap();
        assert_eq!(p.slot_idx, s.slot_idx, "every row is answered");
        for (field, value, digits) in [
            ("t_in_c", s.t_in_c, 2),
            ("rh_in_pct", s.rh_in_pct, 1),
            ("t_set_c", p.t_set_c, 2),
            ("rh_set_pct", p.rh_set_pct, 1),
        ] {
            assert_eq!(
                shown[field]["text"],
                format!("{value:.digits$}"),
                "{field}: {shown}"
            );
            let raw: f64 = shown[field]["value"].as_str().unwrap().parse().unwrap();
            assert_eq!(raw, value, "{field}");
        }
        assert_eq!(shown["decided_by"]["text"], p.decided_by.as_str());
    }
    // Sortable: a second click on a header reverses its order.
    let order = "document.querySelector('#fleet-table th[data-key=zone_id] button').click();
                 return [...document.querySelectorAll('#fleet-body tr')].map(tr => tr.dataset.zone);";
    let reversed = browser.js(order, json!([])).await;
    assert_eq!(reversed, json!(["zone-003", "zone-002", "zone-001"]));
    let ascending = browser.js(order, json!([])).await;
    assert_eq!(ascending, json!(["zone-001", "zone-002", "zone-003"]));
    assert!(unexpected_errors(&browser.logs().await).is_empty());
    browser.screenshot("overview").await;
    if std::env::var_os("SETPOINT_README_SCREENSHOT").is_some() {
        let readme = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/img/dashboard.png");
        std::fs::create_dir_all(readme.parent().unwrap()).unwrap();
        std::fs::copy(screens_dir().join("overview.png"), readme).unwrap();
    }

    // A live run: a zone's chart has a point per slot and grows without a reload.
    let live = Proc(
        sim(
            &db,
            &[
                "--zones",
                "2",
                "--zone-prefix",
                "live-",
                "--hours",
                "48",
                "--speed",
                "900",
            ],
        )
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap(),
    );
    // Open the zone once the live run has registered it (before, the page would say 404).
    let deadline = Instant::now() + Duration::from_secs(30);
    while bridge::zone_history(&db.db, "live-001", 1)
        .await
        .unwrap()
        .0
        .is_empty()
    {
        assert!(Instant::now() < deadline, "the live run wrote no row");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    browser.goto(&format!("{base}/#/zone/live-001")).await;
    browser
        .js("window.__notReloaded = true; return true;", json!([]))
        .await;
    let count = "(() => { const u = window.setpointDashboard && window.setpointDashboard.charts['chart-temperature']; \
                 return u ? u.data[0].length : 0; })()";
    let points = format!("return {count};");
    let mut seen = 0;
    let deadline = Instant::now() + Duration::from_secs(60);
    while seen < 3 {
        // Count the slots first: the chart may then be equal or one ahead, never behind for long.
        let slots = bridge::zone_history(&db.db, "live-001", 1000)
            .await
            .unwrap()
            .0
            .len() as i64;
        let drawn = browser.js(&points, json!([])).await.as_i64().unwrap();
        if drawn == slots && slots > 0 {
            seen = slots;
        }
        assert!(
            Instant::now() < deadline,
            "the chart never matched the slots ({drawn} vs {slots})"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let grown = browser
        .wait_for(
            "a new slot on the chart",
            &format!("return window.__notReloaded === true && {count} > arguments[0] ? true : null"),
            json!([seen]),
        )
        .await;
    assert_eq!(grown, true);
    browser.screenshot("zone").await;

    // The overview follows the live run from the events alone: once the run stops, the page
    // shows each live zone's newest rows without having asked for the fleet again.
    browser.goto(&format!("{base}/#/")).await;
    let shown_slot = "const td = document.querySelector('#fleet-body tr[data-zone=\"live-001\"] td[data-field=t_in_c]');
                      return td ? window.setpointDashboard.state.fleet.zones.find(z => z.zone_id === 'live-001').slot_idx : null;";
    let first = browser
        .wait_for("the live zone in the overview", shown_slot, json!([]))
        .await;
    browser
        .js("window.__fleetLoads = 0; const f = window.fetch; window.fetch = (u, o) => { if (String(u).startsWith('/fleet')) window.__fleetLoads++; return f(u, o); }; return true;", json!([]))
        .await;
    browser
        .wait_for(
            "two more slots in the overview",
            &format!("const s = (() => {{ {shown_slot} }})(); return s !== null && s >= arguments[0] + 2;"),
            json!([first]),
        )
        .await;
    drop(live);
    wait_answered(&db).await;
    for zone in ["live-001", "live-002"] {
        let (states, setpoints) = bridge::zone_history(&db.db, zone, 1).await.unwrap();
        let (s, p) = (&states[0], &setpoints[0]);
        let script = "const tr = document.querySelector(`#fleet-body tr[data-zone=\"${arguments[0]}\"]`);
                      const v = (f) => tr.querySelector(`td[data-field=${f}]`).dataset.value;
                      return v('t_in_c') === String(arguments[1]) && v('t_set_c') === String(arguments[2]) ? true : null;";
        browser
            .wait_for(
                "the newest rows from the events",
                script,
                json!([zone, s.t_in_c, p.t_set_c]),
            )
            .await;
    }
    let loads = browser.js("return window.__fleetLoads;", json!([])).await;
    assert_eq!(
        loads, 0,
        "the overview followed the events without reloading the fleet"
    );

    // Training: a short job started from the page, with the token entered once.
    browser.goto(&format!("{base}/#/training")).await;
    let set_token = "document.getElementById('token').value = arguments[0];
                     document.getElementById('token-form').requestSubmit(); return true;";
    browser.js(set_token, json!([TOKEN])).await;
    browser
        .js(
            "document.getElementById('train-agent').value = 'qlearning';
             document.getElementById('train-hours').value = '48';
             document.getElementById('train-comfort').value = 'pmv';
             document.getElementById('training-form').requestSubmit(); return true;",
            json!([]),
        )
        .await;
    browser
        .wait_for(
            "the job to succeed",
            "const td = document.querySelector('#training-list tr[data-job=\"1\"] td[data-field=state]');
             return td && td.textContent.startsWith('succeeded');",
            json!([]),
        )
        .await;
    browser.screenshot("training").await;

    // Policies: a wrong token is refused in the page, the right one takes effect.
    browser.goto(&format!("{base}/#/policies")).await;
    let activate = "const b = document.querySelector('button[data-activate=\"job-1-qlearning\"]');
                    if (!b) return null; b.click(); return true;";
    browser.js(set_token, json!(["not-the-token"])).await;
    browser.wait_for("the trained policy", activate, json!([])).await;
    let refused = browser
        .wait_for(
            "the refusal",
            "const m = document.getElementById('policy-message'); \
             return m.classList.contains('error') ? m.textContent : null;",
            json!([]),
        )
        .await;
    assert!(refused.as_str().unwrap().contains("401"), "{refused}");
    let client = reqwest::Client::new();
    let health = common::get_json(&client, &format!("{base}/health")).await;
    assert!(
        health["policy"].as_str().unwrap().starts_with("fixed@"),
        "{health}"
    );
    browser.js(set_token, json!([TOKEN])).await;
    browser.wait_for("the trained policy", activate, json!([])).await;
    browser
        .wait_for(
            "the switch",
            "const n = document.getElementById('policy-active-name'); \
             return n && n.textContent === 'job-1-qlearning';",
            json!([]),
        )
        .await;
    let health = common::get_json(&client, &format!("{base}/health")).await;
    assert!(
        health["policy"].as_str().unwrap().starts_with("job-1-qlearning@"),
        "{health}"
    );
    let provenance = browser
        .js(
            "return document.getElementById('policy-active').textContent;",
            json!([]),
        )
        .await;
    assert!(
        provenance.as_str().unwrap().contains("seed 0 · comfort pmv"),
        "the active policy's provenance: {provenance}"
    );
    let url: Value = browser.command(reqwest::Method::GET, "/url", None).await;
    assert!(
        !url.as_str().unwrap().contains(TOKEN),
        "the token never enters the URL"
    );
    browser.screenshot("policies").await;

    // The comfort explorer shows what POST /comfort/predict answers.
    browser.goto(&format!("{base}/#/comfort")).await;
    let inputs = json!({"ta": 27.5, "tr": 28.0, "rh": 70.0, "vel": 0.2, "met": 1.2, "clo": 0.6, "t_out": 32.0, "rh_out": 80.0});
    browser
        .js(
            "for (const [k, v] of Object.entries(arguments[0])) document.getElementById('in-' + k).value = String(v);
             document.getElementById('comfort-form').dispatchEvent(new Event('input', {bubbles: true}));
             return true;",
            json!([inputs]),
        )
        .await;
    let shown = browser
        .wait_for(
            "the prediction",
            "const last = window.setpointDashboard.lastComfort;
             if (!last || last.request.ta !== 27.5 || last.request.rh_out !== 80) return null;
             const v = (id) => ({text: document.getElementById(id).textContent, value: document.getElementById(id).dataset.value});
             return {sensation: v('out-sensation'), pmv: v('out-pmv'), ppd: v('out-ppd'), in_support: v('out-support')};",
            json!([]),
        )
        .await;
    let mut request = inputs.clone();
    request["allow_out_of_range"] = json!(true);
    let expected: Value = client
        .post(format!("{base}/comfort/predict"))
        .json(&request)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    for (field, digits) in [("sensation", 3), ("pmv", 3), ("ppd", 2)] {
        let want = expected[field].as_f64().unwrap();
        let raw: f64 = shown[field]["value"].as_str().unwrap().parse().unwrap();
        assert_eq!(raw, want, "{field}: {shown} vs {expected}");
        assert_eq!(shown[field]["text"], format!("{want:.digits$}"), "{field}");
    }
    assert_eq!(shown["in_support"]["value"], expected["in_support"].to_string());
    browser.screenshot("comfort").await;

    // A phone's width: the page fits it (the tables scroll inside their frame).
    browser.resize(390, 844).await;
    browser.goto(&format!("{base}/")).await;
    let fits = browser
        .wait_for(
            "the overview at phone width",
            "return document.querySelectorAll('#fleet-body tr').length >= 3 ? \
             {inner: window.innerWidth, scroll: document.documentElement.scrollWidth} : null;",
            json!([]),
        )
        .await;
    assert!(fits["scroll"].as_i64() <= fits["inner"].as_i64(), "{fits}");
    browser.screenshot("overview-phone").await;
    browser.goto(&format!("{base}/#/zone/live-001")).await;
    let fits = browser
        .wait_for(
            "a zone at phone width",
            "const u = window.setpointDashboard.charts['chart-temperature']; \
             return u && u.data[0].length > 0 ? \
             {inner: window.innerWidth, scroll: document.documentElement.scrollWidth} : null;",
            json!([]),
        )
        .await;
    assert!(fits["scroll"].as_i64() <= fits["inner"].as_i64(), "{fits}");
    browser.screenshot("zone-phone").await;

    let errors = unexpected_errors(&browser.logs().await);
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    browser.quit().await;
    db.drop_db().await;
}

/// `n` zones with 48 answered slots each, written as a building and a controller would.
async fn fleet_of(db: &TestDb, n: usize) {
    let zones: Vec<ZoneRow> = (1..=n)
        .map(|i| ZoneRow {
            zone_id: format!("zone-{i:04}"),
            name: format!("Floor {} room {}", i / 20 + 1, i % 20 + 1),
            floor_area_m2: 120.0,
            source: "test".into(),
        })
        .collect();
    bridge::register_zones(&db.db, &zones).await.unwrap();
    for k in 0..48 {
        let states: Vec<ZoneStateRow> = zones
            .iter()
            .enumerate()
            .map(|(i, z)| ZoneStateRow {
                t_in_c: 23.0 + (i % 7) as f64 * 0.4,
                ..common::state_row(&z.zone_id, k)
            })
            .collect();
        let sps: Vec<SetpointRow> = zones
            .iter()
            .map(|z| SetpointRow {
                zone_id: z.zone_id.clone(),
                slot_idx: k,
                t_set_c: 24.0,
                rh_set_pct: 60.0,
                decided_by: "fixed@24/60".into(),
                is_fallback: false,
                hvac_on: true,
                created_at_ms: bridge::now_ms(),
            })
            .collect();
        bridge::write_states(&db.db, &states, &[]).await.unwrap();
        bridge::write_setpoints(&db.db, &sps).await.unwrap();
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn the_overview_paints_quickly_at_a_hundred_and_a_thousand_zones() {
    let Some((chromium, chromedriver)) = browser_tools("the dashboard's paint timing") else {
        return;
    };
    let browser = Browser::start(&chromium, &chromedriver).await;
    for (zones, goal_ms) in [(100, 300.0), (1000, 1000.0)] {
        let db = TestDb::sqlite().await;
        fleet_of(&db, zones).await;
        let dir = tempfile::tempdir().unwrap();
        let (_service, base) = serve(&db, dir.path(), false).await;
        let mut paints = Vec::new();
        for _ in 0..4 {
            browser.goto(&format!("{base}/?{}", paints.len())).await;
            let painted = browser
                .wait_for(
                    "the overview's paint",
                    "const m = performance.getEntriesByName('fleet-painted'); return m.length ? m[0].startTime : null;",
                    json!([]),
                )
                .await;
            paints.push(painted.as_f64().unwrap());
        }
        let rows = browser
            .js(
                "return document.querySelectorAll('#fleet-body tr').length;",
                json!([]),
            )
            .await;
        assert_eq!(rows, zones);
        // The first load also warms Chromium's caches; the median of the others is the figure.
        let mut warm = paints[1..].to_vec();
        warm.sort_by(f64::total_cmp);
        let median = warm[warm.len() / 2];
        let verdict = if median <= goal_ms {
            "goal met"
        } else {
            "GOAL MISSED"
        };
        eprintln!(
            "first meaningful paint of the overview, {zones} zones: {median:.0} ms (median of {:?} ms; goal {goal_ms} ms: {verdict})",
            warm.iter().map(|p| p.round()).collect::<Vec<_>>()
        );
        // The goal itself depends on the machine and its load (the suite runs tests in parallel);
        // three times it is a regression whatever the machine.
        assert!(
            median <= 3.0 * goal_ms,
            "{zones} zones painted in {median:.0} ms, over three times the goal of {goal_ms} ms"
        );
        if zones == 1000 {
            browser.screenshot("overview-1000").await;
        }
        let errors = unexpected_errors(&browser.logs().await);
        assert!(errors.is_empty(), "console errors: {errors:#?}");
        // Leave the page before the service goes, so that its event stream ends cleanly.
        browser.goto("about:blank").await;
        db.drop_db().await;
    }
    browser.quit().await;
}
