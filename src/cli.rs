//! Command-line interface: parses arguments and dispatches to the library. Errors become one
//! clear line on stderr and a distinct exit code (64 for a bad config, as systemd's
//! `RestartPreventExitStatus=64` expects).

use crate::config::{Config, EXIT_CONFIG};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// faultmon: stops a mobile robot when its wheel odometry and its localization disagree.
#[derive(Debug, Parser)]
#[command(name = "faultmon", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a config file and print the effective config (exit 64 if invalid).
    CheckConfig {
        /// The TOML config file.
        file: PathBuf,
    },
}

/// Entry point used by the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::CheckConfig { file } => match Config::from_file(&file) {
            Ok(cfg) => {
                print!("{}", cfg.to_effective_toml());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("faultmon: invalid config: {e}");
                ExitCode::from(EXIT_CONFIG)
            }
        },
    }
}
