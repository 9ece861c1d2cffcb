//! The `setpoint` command line: one file per subcommand, dispatched from [`Command`].

use clap::{Parser, Subcommand};

/// Energy-efficient thermal-comfort control for buildings with deep reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "setpoint", version, about)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Every subcommand of `setpoint`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the version and the build's capabilities.
    Version,
}

impl Cli {
    /// Runs the parsed command.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Version => {
                println!("setpoint {}", env!("CARGO_PKG_VERSION"));
                Ok(())
            }
        }
    }
}
