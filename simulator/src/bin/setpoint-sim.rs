//! `setpoint-sim`: the building simulator process.
fn main() {}
