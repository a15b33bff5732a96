//! `faultmon-top`: the dashboard's command line.
#![forbid(unsafe_code)]

use clap::Parser;
use faultmon_config::exit::Exit;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// faultmon-top: a live terminal dashboard of the monitor (ratatui): the state, each detector
/// against its threshold, the wheels, the inputs and the daemon's latency. Keys: q quit, r reset,
/// p pause.
#[derive(Debug, Parser)]
#[command(name = "faultmon-top", version)]
struct Args {
    /// The TOML config file (services, wheel names).
    #[arg(long, short, default_value = "config/faultmon.toml")]
    config: PathBuf,
    /// A state older than this means the monitor is dead (ms).
    #[arg(long, default_value_t = 100)]
    timeout_ms: u64,
}

fn main() -> ExitCode {
    let args = match faultmon_config::cli::parse_or_exit::<Args>() {
        Ok(a) => a,
        Err(code) => return code,
    };
    let run = || -> Result<Exit, faultmon_top::TopError> {
        let cfg = faultmon_config::Config::from_file(&args.config)?;
        let signals = faultmon_config::signals::Signals::install()
            .map_err(faultmon_top::TopError::Terminal)?;
        faultmon_top::top(&cfg, Duration::from_millis(args.timeout_ms), &signals)?;
        Ok(Exit::Success)
    };
    faultmon_config::cli::report("faultmon-top", run())
}
