//! Building thermal simulator and the SQL bridge it speaks.
//!
//! The physics ([`psychro`], [`solar`], [`thermal`], [`hvac`], [`env`]) is pure computation and
//! does no I/O; [`weather`] and [`building`] read their files once, up front. Only [`bridge`]
//! knows SQL.

pub mod bench;
pub mod bridge;
pub mod building;
pub mod data_path;
pub mod env;
pub mod hvac;
pub mod psychro;
pub mod run;
pub mod simulate;
pub mod solar;
pub mod thermal;
pub mod weather;

pub use building::BuildingConfig;
pub use env::{Environment, Observation, SetPoint, SlotReport};
pub use weather::Weather;
