//! The integration tests, one binary with a module per area, against real SQLite and MariaDB (a
//! fresh database per test, `common`) and the reference data sets where present
//! (`$SETPOINT_DATA_DIR` or `./data`; tests that need them print `SKIPPED: …` without them).

mod agents;
mod api;
mod api_hardening;
mod architecture;
mod bridge;
mod browser;
mod building;
mod comfort;
mod common;
mod dashboard;
mod e2e;
mod energyplus;
mod experiments;
mod fault;
mod openapi;
mod parsers;
mod support;
