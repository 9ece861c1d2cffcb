//! Building thermal simulator and the SQL bridge it speaks.
//!
//! The physics ([`psychro`], [`solar`], [`thermal`], [`hvac`], [`env`]) is pure computation and
//! does no I/O; [`weather`] and [`building`] read their files once, up front. Only `bridge` knows
//! SQL. The bridge, the lockstep loop (`run`), the benchmark (`bench`) and the process lifecycle
//! (`lifecycle`) need tokio and sqlx and come with the `bridge` feature (on by default); without
//! it the crate is the physics alone.

#[cfg(feature = "bridge")]
pub mod bench;
#[cfg(feature = "bridge")]
pub mod bridge;
pub mod building;
pub mod calibrate;
pub mod data_path;
pub mod energyplus;
pub mod engine;
pub mod env;
pub mod hvac;
#[cfg(feature = "bridge")]
pub mod lifecycle;
pub mod psychro;
#[cfg(feature = "bridge")]
pub mod run;
pub mod simulate;
pub mod solar;
pub mod thermal;
pub mod weather;

pub use building::BuildingConfig;
pub use energyplus::{EnergyPlusConfig, EnergyPlusEngine, EnergyPlusError};
pub use engine::Engine;
pub use env::{Environment, Observation, SetPoint, SlotReport};
pub use weather::Weather;
