//! `setpoint train`: trains an agent on the building decision problem and writes its policy,
//! configuration and training curve.

/// Times DDPG with the paper's settings on `slots` building slots; `None` until the building
/// environment is available in this build.
pub fn bench_building(_slots: usize, _seed: u64, _threads: i32) -> anyhow::Result<Option<super::bench::RunTiming>> {
    Ok(None)
}
