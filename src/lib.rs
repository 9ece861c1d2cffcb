//! setpoint: energy-efficient thermal-comfort control for buildings with deep reinforcement
//! learning.
//!
//! The crate is the controller side of the system: the comfort models, the control agents,
//! training, the service and the command-line interface. The building physics and the SQL bridge
//! live in the `setpoint_sim` crate, which this crate depends on and which never depends on this
//! one. The layers, lowest first: `plot`; `comfort`; `env`; `agent`; `train` and `config`;
//! `experiment` and `service`; `api`; `cli`. A module imports only from layers below it
//! (`tests/it/architecture.rs` checks this).

pub mod agent;
pub mod api;
pub mod cli;
pub mod comfort;
pub mod config;
pub mod env;
pub mod experiment;
pub mod plot;
pub mod service;
pub mod train;

pub use setpoint_sim as sim;
