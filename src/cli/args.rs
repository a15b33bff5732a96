//! The daemon's command line: argument types only (clap derive); `faultmon --help` prints them.
//! The lab (`faultmon-lab`) and the dashboard (`faultmon-top`) are binaries of their own; the
//! lab's command line embeds these commands, so `faultmon-lab run` is this daemon.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// faultmon: stops a mobile robot when its wheel odometry and its localization disagree.
#[derive(Debug, Parser)]
#[command(name = "faultmon", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The daemon's subcommands: what an operator on the robot needs.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a config file and print the effective config (exit 64 if invalid).
    CheckConfig {
        /// The TOML config file.
        file: PathBuf,
    },
    /// Run the monitor daemon on the config's shared-memory services.
    Run {
        /// The TOML config file (re-read on SIGHUP).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
    },
    /// Print every safety-state transition (reference consumer).
    Watch {
        /// The TOML config file (services).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// A state older than this means the monitor is dead (ms).
        #[arg(long, default_value_t = 100)]
        timeout_ms: u64,
        /// Print the current state once and exit: 0 when motion is allowed, 1 otherwise.
        #[arg(long)]
        once: bool,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Ask the daemon to release a latched fault; waits until it confirms.
    Reset {
        /// The TOML config file (services).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// How long to wait for the confirmation (ms).
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Install the binary, the systemd unit, sysusers and tmpfiles files and the configs under a
    /// root (default /), or remove them.
    InstallUnit {
        /// Install under this root instead of / (staging, packaging).
        #[arg(long, default_value = "/")]
        root: PathBuf,
        /// Remove the installed files instead (configs are kept unless --purge).
        #[arg(long)]
        uninstall: bool,
        /// With --uninstall: remove the configs too.
        #[arg(long)]
        purge: bool,
        /// Also the ROS 2 adapter (faultmon-ros, from beside this binary) and its unit.
        #[arg(long)]
        ros: bool,
        /// Also the fleet sidecar (faultmon-fleet, from beside this binary) and its unit.
        #[arg(long)]
        fleet: bool,
    },
}
