//! setpoint: energy-efficient thermal-comfort control for buildings with deep reinforcement
//! learning.
//!
//! The crate is the controller side of the system: the comfort models, the control agents, the
//! service and the command-line interface. The building physics and the SQL bridge live in the
//! `setpoint_sim` crate, which this crate depends on and which never depends on this one.

pub mod agent;
pub mod cli;
pub mod comfort;
pub mod env;
pub mod experiment;

pub use setpoint_sim as sim;
pub mod api;
pub mod config;
pub mod plot;
pub mod service;
