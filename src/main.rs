//! The `setpoint` command-line interface and service entry point.

use clap::Parser;

/// Energy-efficient thermal-comfort control for buildings with deep reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "setpoint", version, about)]
struct Cli {}

fn main() -> anyhow::Result<()> {
    let _cli = Cli::parse();
    Ok(())
}
