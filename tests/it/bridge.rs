//! The SQL bridge against real databases: SQLite always, MariaDB when it runs (CI requires it).

use crate::common;

use std::sync::Arc;
use std::time::Duration;

use common::TestDb;
use setpoint::env::observation::{local_hour, local_weekday};
use setpoint::service::policy::{Decision, Policy, PolicyError, PolicyInfo, PolicyInput};
use setpoint::service::{bridge_loop, AppState};
use setpoint::sim::bench::echo_controller;
use setpoint::sim::bridge::{self, CheckpointRow, SetpointRow, ZoneRow, ZoneStateRow, SIMULATOR_HOLD};
use setpoint::sim::run::{self, RunConfig};
use setpoint::sim::{BuildingConfig, Environment, SetPoint, Weather};
use tokio::sync::watch;

fn template() -> Environment {
    Environment::new(&BuildingConfig::paper_lab(), Weather::synthetic(4), 4).unwrap()
}

fn state(zone: &str, slot: i64, t_in: f64) -> ZoneStateRow {
    ZoneStateRow {
        zone_id: zone.into(),
        slot_idx: slot,
        slot_start_unix_s: 1_767_196_800 + slot * 1800,
        t_in_c: t_in,
        rh_in_pct: 60.0,
        t_out_c: 30.0,
        rh_out_pct: 80.0,
        t_mrt_c: 25.0,
        occupants: 12,
        hvac_kwh: 1.5,
        cooling_load_kwh: 5.0,
        heating_kwh: 0.0,
        created_at_ms: 1,
    }
}

fn setpoint(zone: &str, slot: i64, t: f64, by: &str) -> SetpointRow {
    SetpointRow {
        zone_id: zone.into(),
        slot_idx: slot,
        t_set_c: t,
        rh_set_pct: 60.0,
        decided_by: by.into(),
        is_fallback: false,
        hvac_on: true,
        created_at_ms: 1,
    }
}

async fn zone(db: &TestDb, id: &str) {
    let row = ZoneRow {
        zone_id: id.into(),
        name: id.into(),
        floor_area_m2: 307.0,
        source: "test".into(),
    };
    bridge::register_zones(&db.db, &[row]).await.unwrap();
}

/// Runs the lockstep loop with an echo controller beside it.
async fn run_with_echo(db: &TestDb, config: &RunConfig) -> run::RunOutcome {
    let (stop, stop_rx) = watch::channel(false);
    let controller = tokio::spawn(echo_controller(
        db.db.clone(),
        SetPoint {
            t_set_c: 24.0,
            rh_set_pct: 60.0,
        },
        stop_rx,
    ));
    let outcome = run::run(&db.db, &template(), config).await.unwrap();
    stop.send(true).unwrap();
    controller.await.unwrap().unwrap();
    outcome
}

#[tokio::test]
async fn migrations_run_twice_and_writes_are_idempotent() {
    for db in TestDb::all("idempotent").await {
        // A second connection re-runs the migrations: nothing to do, no error.
        bridge::Database::connect(&db.url).await.unwrap().close().await;
        zone(&db, "a").await;
        zone(&db, "a").await;
        let rows = [state("a", 0, 25.0), state("a", 1, 24.5)];
        bridge::write_states(&db.db, &rows, &[]).await.unwrap();
        // A retried write, even with other values, neither duplicates nor changes a row.
        bridge::write_states(&db.db, &[state("a", 1, 99.0)], &[])
            .await
            .unwrap();
        bridge::write_setpoints(&db.db, &[setpoint("a", 0, 23.0, "first")])
            .await
            .unwrap();
        bridge::write_setpoints(&db.db, &[setpoint("a", 0, 27.0, "second")])
            .await
            .unwrap();
        let (zones, states, setpoints) = bridge::row_counts(&db.db).await.unwrap();
        assert_eq!((zones, states, setpoints), (1, 2, 1), "{}", db.url);
        let (history, sps) = bridge::zone_history(&db.db, "a", 10).await.unwrap();
        assert_eq!(history[0].slot_idx, 1);
        assert_eq!(history[0].t_in_c, 24.5, "the first write wins");
        assert_eq!(history[1], state("a", 0, 25.0));
        assert_eq!(sps[0].decided_by, "first");
        // Slot 1 has no set-point yet: it is the controller's pending work.
        let pending = bridge::pending_states(&db.db, 100).await.unwrap();
        assert_eq!(pending, vec![Ok(state("a", 1, 24.5))]);
        assert_eq!(bridge::pending_count(&db.db).await.unwrap(), 1);
        db.drop_db().await;
    }
}

#[tokio::test]
async fn a_checkpoint_only_moves_forward_and_a_retried_slot_write_duplicates_nothing() {
    let checkpoint = |zone: &str, slot: i64, state_json: &str| CheckpointRow {
        zone_id: zone.into(),
        slot_idx: slot,
        state_json: state_json.into(),
    };
    for db in TestDb::all("checkpoint").await {
        zone(&db, "a").await;
        zone(&db, "b").await;
        let slot_5 = [state("a", 5, 25.0), state("b", 5, 25.0)];
        let checkpoints_5 = [checkpoint("a", 5, "a@5"), checkpoint("b", 5, "b@5")];
        bridge::write_states(&db.db, &slot_5, &checkpoints_5)
            .await
            .unwrap();
        // The same slot written again, as a retry after a lost acknowledgement would, with other
        // values: no row is duplicated and neither the state nor the checkpoint changes.
        bridge::write_states(&db.db, &[state("a", 5, 99.0)], &[checkpoint("a", 5, "a@5 again")])
            .await
            .unwrap();
        // A stale writer's earlier slot: its state row is new and kept, the checkpoint stays.
        bridge::write_states(&db.db, &[state("a", 3, 26.0)], &[checkpoint("a", 3, "a@3")])
            .await
            .unwrap();
        // A later slot advances the checkpoint.
        bridge::write_states(&db.db, &[state("b", 6, 24.5)], &[checkpoint("b", 6, "b@6")])
            .await
            .unwrap();
        let mut rows = bridge::checkpoints(&db.db, &["a".into(), "b".into()])
            .await
            .unwrap();
        rows.sort_by(|x, y| x.zone_id.cmp(&y.zone_id));
        assert_eq!(
            rows,
            [checkpoint("a", 5, "a@5"), checkpoint("b", 6, "b@6")],
            "{}: one checkpoint per zone, never moved backwards",
            db.url
        );
        let (_, states, _) = bridge::row_counts(&db.db).await.unwrap();
        assert_eq!(states, 4, "{}: a5, b5, a3, b6 and no duplicate", db.url);
        let (history, _) = bridge::zone_history(&db.db, "a", 10).await.unwrap();
        assert_eq!(history[0], state("a", 5, 25.0), "the first write of a slot wins");
        db.drop_db().await;
    }
}

#[tokio::test]
async fn a_state_row_for_an_unknown_zone_is_rejected_and_nothing_else_is_lost() {
    for db in TestDb::all("unknown_zone").await {
        zone(&db, "a").await;
        bridge::write_states(&db.db, &[state("a", 0, 25.0)], &[])
            .await
            .unwrap();
        let err = bridge::write_states(&db.db, &[state("a", 1, 25.0), state("ghost", 1, 25.0)], &[]).await;
        assert!(
            err.is_err(),
            "{}: a row for an unregistered zone must fail",
            db.url
        );
        // The failed batch rolled back as a whole; the earlier row is intact.
        let (_, states, _) = bridge::row_counts(&db.db).await.unwrap();
        assert_eq!(states, 1, "{}", db.url);
        db.drop_db().await;
    }
}

#[tokio::test]
async fn lockstep_run_gives_every_slot_of_every_zone_exactly_one_setpoint() {
    for db in TestDb::all("lockstep").await {
        let config = RunConfig {
            zones: 3,
            slots: 48,
            ..RunConfig::default()
        };
        let outcome = run_with_echo(&db, &config).await;
        assert_eq!((outcome.slots, outcome.held, outcome.resumed), (48, 0, false));
        let (zones, states, setpoints) = bridge::row_counts(&db.db).await.unwrap();
        // States for slots 0..=48 (the last one closes the run), set-points for 0..48 at least.
        assert_eq!((zones, states), (3, 3 * 49), "{}", db.url);
        assert!((3 * 48..=3 * 49).contains(&setpoints), "{}: {setpoints}", db.url);
        for id in config.zone_ids() {
            let (states, sps) = bridge::zone_history(&db.db, &id, 1000).await.unwrap();
            let mut slots: Vec<i64> = sps.iter().map(|s| s.slot_idx).collect();
            slots.sort_unstable();
            slots.truncate(48);
            assert_eq!(
                slots,
                (0..48).collect::<Vec<_>>(),
                "{}: set-points of {id}",
                db.url
            );
            assert!(sps.iter().all(|s| s.decided_by == "echo" && !s.is_fallback));
            // The controller's 24 °C is what the zone reached.
            let last = &states[0];
            assert_eq!(last.slot_idx, 48);
            assert!((last.t_in_c - 24.0).abs() < 0.01, "{last:?}");
            assert!(states.iter().filter(|s| s.slot_idx > 0).all(|s| s.hvac_kwh > 0.0));
        }
        assert!(outcome.totals.hvac_kwh > 0.0);
        db.drop_db().await;
    }
}

#[tokio::test]
async fn without_a_controller_the_simulator_holds_and_records_it() {
    for db in TestDb::all("hold").await {
        let config = RunConfig {
            zones: 2,
            slots: 3,
            setpoint_timeout: Duration::from_millis(50),
            ..RunConfig::default()
        };
        let outcome = run::run(&db.db, &template(), &config).await.unwrap();
        assert_eq!(outcome.held, 6, "{}", db.url);
        let (_, sps) = bridge::zone_history(&db.db, "zone-001", 10).await.unwrap();
        assert_eq!(sps.len(), 3);
        for sp in sps {
            assert_eq!(sp.decided_by, SIMULATOR_HOLD);
            assert!(sp.is_fallback);
            assert_eq!(
                (sp.t_set_c, sp.rh_set_pct),
                (24.0, 60.0),
                "the initial set-points are held"
            );
        }
        db.drop_db().await;
    }
}

#[tokio::test]
async fn an_interrupted_run_resumes_where_it_stopped_and_matches_an_uninterrupted_one() {
    for (reference, interrupted) in TestDb::all("resume_ref")
        .await
        .into_iter()
        .zip(TestDb::all("resume").await)
    {
        let config = RunConfig {
            zones: 2,
            slots: 30,
            ..RunConfig::default()
        };
        run_with_echo(&reference, &config).await;

        // Kill the run part-way, as a crash would: the future is dropped mid-transaction.
        let (stop, stop_rx) = watch::channel(false);
        let controller = tokio::spawn(echo_controller(
            interrupted.db.clone(),
            SetPoint {
                t_set_c: 24.0,
                rh_set_pct: 60.0,
            },
            stop_rx,
        ));
        // Paced at 10 ms a slot, the 30 slots take 0.3 s: the cut at 0.1 s lands inside the run.
        let paced = RunConfig {
            speed: Some(180_000.0),
            ..config.clone()
        };
        let env = template();
        let cut = tokio::time::timeout(
            Duration::from_millis(100),
            run::run(&interrupted.db, &env, &paced),
        )
        .await;
        stop.send(true).unwrap();
        controller.await.unwrap().unwrap();
        assert!(cut.is_err(), "the run was cut");
        let outcome = run_with_echo(&interrupted, &config).await;
        assert!(outcome.resumed, "{}", interrupted.url);
        assert!(
            outcome.first_slot > 0 && outcome.first_slot < 30,
            "{}: resumed at {}",
            interrupted.url,
            outcome.first_slot
        );

        for id in config.zone_ids() {
            let (a, _) = bridge::zone_history(&reference.db, &id, 1000).await.unwrap();
            let (b, _) = bridge::zone_history(&interrupted.db, &id, 1000).await.unwrap();
            assert_eq!(
                a.len(),
                b.len(),
                "{}: no slot skipped or duplicated",
                interrupted.url
            );
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.slot_idx, y.slot_idx);
                assert_eq!(
                    (x.t_in_c, x.rh_in_pct, x.hvac_kwh),
                    (y.t_in_c, y.rh_in_pct, y.hvac_kwh),
                    "slot {}",
                    x.slot_idx
                );
            }
        }
        reference.drop_db().await;
        interrupted.drop_db().await;
    }
}

#[tokio::test]
async fn an_unreachable_database_is_retried_not_fatal() {
    // Nothing listens on port 1: connecting keeps retrying with backoff instead of failing.
    let attempt = tokio::time::timeout(
        Duration::from_millis(700),
        bridge::connect_with_retry("mysql://root@127.0.0.1:1/test"),
    )
    .await;
    assert!(attempt.is_err(), "still retrying after 0.7 s");
    // A URL that can never work fails at once with a clear message.
    let err = bridge::connect_with_retry("postgres://x@h/db")
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("unsupported database URL"), "{err}");
}

/// The service's bridge loop over `db`, in this process, with the fixed rule active.
struct Controller {
    state: Arc<AppState>,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<()>,
}

impl Controller {
    fn start(db: &TestDb) -> Self {
        let state = Arc::new(AppState::new(
            common::service_config(db),
            db.db.clone(),
            None,
            None,
        ));
        let (stop, rx) = watch::channel(false);
        let task = tokio::spawn(bridge_loop::run(Arc::clone(&state), rx));
        Self { state, stop, task }
    }

    async fn stop(self) {
        self.stop.send(true).unwrap();
        self.task.await.unwrap();
    }
}

/// Waits until every state row has its set-point (at most 20 s) and returns the set-point count.
async fn all_answered(db: &TestDb) -> i64 {
    for _ in 0..400 {
        let (_, states, setpoints) = bridge::row_counts(&db.db).await.unwrap();
        if states == setpoints && bridge::pending_count(&db.db).await.unwrap() == 0 {
            return setpoints;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (_, states, setpoints) = bridge::row_counts(&db.db).await.unwrap();
    panic!(
        "{}: {setpoints} set-points for {states} state rows after 20 s",
        db.url
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn late_rows_new_zones_and_a_second_run_are_all_answered_whatever_their_slot() {
    for db in TestDb::all("late_rows").await {
        let controller = Controller::start(&db);
        for z in ["bms-1", "bms-2"] {
            zone(&db, z).await;
        }
        // Zones that join one after the other, the second at an earlier slot than the first.
        bridge::write_states(&db.db, &[state("bms-1", 1000, 25.0)], &[])
            .await
            .unwrap();
        assert_eq!(all_answered(&db).await, 1);
        bridge::write_states(&db.db, &[state("bms-2", 999, 25.0)], &[])
            .await
            .unwrap();
        assert_eq!(all_answered(&db).await, 2, "{}: bms-2 at slot 999", db.url);
        // A late writer: slots far below everything answered so far.
        bridge::write_states(&db.db, &[state("bms-1", 3, 25.0), state("bms-2", 0, 25.0)], &[])
            .await
            .unwrap();
        assert_eq!(all_answered(&db).await, 4, "{}: late rows", db.url);
        let (_, sps) = bridge::zone_history(&db.db, "bms-2", 10).await.unwrap();
        assert_eq!(sps.iter().map(|s| s.slot_idx).collect::<Vec<_>>(), vec![999, 0]);
        assert!(sps.iter().all(|s| s.decided_by.starts_with("fixed@")), "{sps:?}");

        // A first simulator run, finished, then a second one with other zones from slot 0 again.
        for prefix in ["a-", "b-"] {
            let config = RunConfig {
                zones: 2,
                zone_prefix: prefix.into(),
                slots: 4,
                setpoint_timeout: Duration::from_secs(10),
                ..RunConfig::default()
            };
            let outcome = run::run(&db.db, &template(), &config).await.unwrap();
            assert_eq!(outcome.held, 0, "{}: run {prefix} was answered in time", db.url);
        }
        assert_eq!(all_answered(&db).await, 4 + 2 * 2 * 5);
        controller.stop().await;
        db.drop_db().await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_state_row_is_quarantined_with_a_fallback_and_the_other_zones_go_on() {
    for db in TestDb::all("bad_row").await {
        let controller = Controller::start(&db);
        for z in ["zone-001", "zone-002", "zone-003"] {
            zone(&db, z).await;
        }
        let mut bad = vec![state("zone-001", 0, 500.0)];
        bad[0].rh_in_pct = 101.0;
        bridge::write_states(&db.db, &bad, &[]).await.unwrap();
        let mut expected = vec![("zone-001", 0, "t_in_c = 500 is outside -10..60 °C")];
        if db.db.backend() == bridge::Backend::Sqlite {
            // SQLite's typing lets a writer store text in a number column.
            let n = db
                .db
                .execute_sql(
                    "INSERT INTO zone_state (zone_id, slot_idx, slot_start_unix_s, t_in_c, rh_in_pct, \
                     t_out_c, rh_out_pct, t_mrt_c, occupants, hvac_kwh, cooling_load_kwh, heating_kwh, \
                     created_at_ms) VALUES ('zone-001', 1, 0, 'abc', 60, 30, 80, 25, 3, 0, 0, 0, 1)",
                )
                .await
                .unwrap();
            assert_eq!(n, 1);
            expected.push(("zone-001", 1, "t_in_c is not a number"));
        }
        bridge::write_states(
            &db.db,
            &[state("zone-002", 0, 25.0), state("zone-003", 0, 26.0)],
            &[],
        )
        .await
        .unwrap();
        assert_eq!(all_answered(&db).await, expected.len() as i64 + 2, "{}", db.url);

        let (states, sps) = bridge::zone_history(&db.db, "zone-001", 10).await.unwrap();
        assert_eq!(
            states.len(),
            1,
            "{}: an undecodable row is left out of the history",
            db.url
        );
        for (zone_id, slot, reason) in &expected {
            let sp = sps.iter().find(|s| s.slot_idx == *slot).unwrap();
            assert!(sp.is_fallback, "{sp:?}");
            assert_eq!(
                sp.decided_by,
                bridge_loop::quarantined_by(reason),
                "{}: {zone_id}",
                db.url
            );
        }
        for z in ["zone-002", "zone-003"] {
            let (_, sps) = bridge::zone_history(&db.db, z, 10).await.unwrap();
            assert!(
                !sps[0].is_fallback && sps[0].decided_by.starts_with("fixed@"),
                "{sps:?}"
            );
        }
        let metrics = controller.state.metrics.render();
        let line = metrics
            .lines()
            .find(|l| l.starts_with("setpoint_setpoint_decisions_total") && l.contains("reason=\"bad_row\""))
            .unwrap_or_else(|| panic!("no bad_row decisions in\n{metrics}"));
        assert!(line.ends_with(&format!(" {}", expected.len())), "{line}");
        let history = common::call(
            &controller.state,
            "GET",
            "/zones/zone-001/history",
            None,
            Some(common::TOKEN),
        )
        .await;
        assert_eq!(history.status, 200, "{}: {}", db.url, history.body);
        controller.stop().await;
        db.drop_db().await;
    }
}

/// A policy that switches the HVAC off while nobody is in.
struct OffWhenEmpty(PolicyInfo);

impl Policy for OffWhenEmpty {
    fn info(&self) -> &PolicyInfo {
        &self.0
    }

    fn decide(&self, inputs: &[PolicyInput]) -> Result<Vec<Decision>, PolicyError> {
        Ok(inputs
            .iter()
            .map(|i| Decision {
                setpoint: SetPoint {
                    t_set_c: 24.0,
                    rh_set_pct: 60.0,
                },
                hvac_on: i.occupants.is_some_and(|n| n > 0.0),
            })
            .collect())
    }
}

/// A served decision with the HVAC off reaches the building through `setpoint.hvac_on`, and the
/// building runs neither fan nor coil in that slot; with it on, the HVAC runs.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_policy_that_switches_the_hvac_off_is_obeyed_by_the_building() {
    for db in TestDb::all("hvac_off").await {
        let controller = Controller::start(&db);
        controller.state.policy.swap(Box::new(OffWhenEmpty(PolicyInfo {
            name: "off-when-empty".into(),
            version: "1".into(),
            kind: "fixed".into(),
            features: vec!["occupants".into()],
        })));
        let config = RunConfig {
            zones: 1,
            slots: 48,
            setpoint_timeout: Duration::from_secs(10),
            ..RunConfig::default()
        };
        let outcome = run::run(&db.db, &template(), &config).await.unwrap();
        assert_eq!(outcome.held, 0, "{}", db.url);
        all_answered(&db).await;
        let (states, sps) = bridge::zone_history(&db.db, "zone-001", 100).await.unwrap();
        let state_at = |slot: i64| states.iter().find(|s| s.slot_idx == slot).unwrap();
        let (mut off, mut on) = (0, 0);
        for sp in sps.iter().filter(|sp| sp.slot_idx < 48) {
            let occupied = state_at(sp.slot_idx).occupants > 0;
            assert_eq!(sp.hvac_on, occupied, "{}: slot {}", db.url, sp.slot_idx);
            assert!(!sp.is_fallback);
            // The next state row carries this slot's energy.
            let kwh = state_at(sp.slot_idx + 1).hvac_kwh;
            if sp.hvac_on {
                on += 1;
                assert!(kwh > 0.0, "{}: slot {} ran", db.url, sp.slot_idx);
            } else {
                off += 1;
                assert_eq!(kwh, 0.0, "{}: slot {} was off", db.url, sp.slot_idx);
            }
        }
        assert!(off > 0 && on > 0, "{}: {off} off and {on} on slots", db.url);
        controller.stop().await;
        db.drop_db().await;
    }
}

/// The rows' timestamps carry the zone's own calendar: the local weekday and hour the service
/// derives from `slot_start_unix_s` (its working-day and hour features) are the ones the
/// simulator's occupancy followed.
#[tokio::test]
async fn the_rows_calendar_is_the_one_the_zone_lives_by() {
    let db = TestDb::sqlite().await;
    let config = RunConfig {
        zones: 1,
        slots: 48 * 3,
        start_slot: 48 * 40,
        ..RunConfig::default()
    };
    run_with_echo(&db, &config).await;
    let (states, _) = bridge::zone_history(&db.db, "zone-001", 1000).await.unwrap();
    let mut zone = template();
    let offset = setpoint::config::ServiceConfig::default().bridge.utc_offset_h;
    for row in &states {
        let o = zone.reset(row.slot_idx as u64);
        assert_eq!(local_weekday(row.slot_start_unix_s, offset), o.weekday, "{row:?}");
        assert_eq!(local_hour(row.slot_start_unix_s, offset), o.hour_of_day, "{row:?}");
    }
    assert_eq!(states.len(), 48 * 3 + 1);
    db.drop_db().await;
}
