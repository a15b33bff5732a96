//! `faultmon-ros --config FILE`: the ROS 2 adapter (see the library's docs).
#![forbid(unsafe_code)]

use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// The ROS 2 adapter of faultmon: feeds the daemon from the robot's topics ([ros] of the
/// config) and publishes the twist_mux lock, /diagnostics and the reset service.
#[derive(Parser, Debug)]
#[command(name = "faultmon-ros", version)]
struct Args {
    /// The daemon's config file ([ros] and [ros.adapter] are this adapter's sections).
    #[arg(long, short, default_value = "/etc/faultmon/faultmon.toml")]
    config: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    faultmon_config::logging::init();
    faultmon_config::signals::die_with_parent_if_asked();
    let run = || -> Result<(), faultmon_ros::error::AdapterError> {
        let cfg = faultmon_config::Config::from_file(&args.config)?;
        let signals = faultmon_config::signals::Signals::install()
            .map_err(faultmon_ros::error::AdapterError::Signals)?;
        faultmon_ros::adapter::run(&cfg, &signals)
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            eprintln!("faultmon-ros: {e}");
            ExitCode::from(e.exit() as u8)
        }
    }
}
