//! Command-line interface of the daemon binary: parses the arguments and dispatches each
//! subcommand to the library function that does its work; a failure becomes one line on stderr
//! and the exit code its error type assigns ([`Exit`]). Nothing here decides anything else.

use crate::daemon::{self, RunOptions};
use crate::watch::Watch;
use faultmon_config::cli::{parse_or_exit, report};
use faultmon_config::exit::Exit;
use faultmon_config::signals::Signals;
use faultmon_config::{Config, ConfigError};
use std::process::ExitCode;
use std::time::Duration;

mod args;

pub use args::{Cli, Command};

/// The lab's commands, which moved to their own binary: asked of the daemon's, it says where.
pub const LAB_COMMANDS: [&str; 8] = [
    "sim",
    "play",
    "demo",
    "replay",
    "tune",
    "calibrate",
    "experiment",
    "soak",
];

/// Entry point of the `faultmon` binary.
pub fn main() -> ExitCode {
    if let Some(cmd) = std::env::args()
        .nth(1)
        .filter(|a| LAB_COMMANDS.contains(&a.as_str()))
    {
        eprintln!(
            "faultmon: `{cmd}` is a lab command, not the daemon's: run `faultmon-lab {cmd}` (from the repository: cargo run --release -p faultmon-lab -- {cmd}); `top` is `faultmon-top`"
        );
        return Exit::Usage.into();
    }
    let cli = match parse_or_exit::<Cli>() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    report("faultmon", run(cli.command))
}

/// Every failure a daemon subcommand can end in, each keeping its own type (and exit code).
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// The config file is invalid.
    #[error("invalid config: {0}")]
    Config(#[from] ConfigError),
    /// The daemon stopped with an error.
    #[error(transparent)]
    Daemon(#[from] daemon::DaemonError),
    /// A port could not be opened.
    #[error(transparent)]
    Ipc(#[from] faultmon_client::ports::IpcError),
    /// The installation failed.
    #[error(transparent)]
    Install(#[from] crate::install::InstallError),
    /// The signal handlers could not be installed.
    #[error("cannot install the signal handlers: {0}")]
    Signals(#[source] std::io::Error),
}

impl From<&Failure> for Exit {
    fn from(f: &Failure) -> Exit {
        match f {
            Failure::Config(_) => Exit::Usage,
            Failure::Daemon(e) => e.exit(),
            Failure::Ipc(e) => faultmon_config::ipc::exit_of(e),
            Failure::Install(_) => Exit::CantCreate,
            Failure::Signals(_) => Exit::Software,
        }
    }
}

/// The config file, validated.
pub fn load(path: &std::path::Path) -> Result<Config, ConfigError> {
    Config::from_file(path)
}

/// The signal handlers, for a command that runs until stopped.
pub fn signals() -> Result<Signals, Failure> {
    Signals::install().map_err(Failure::Signals)
}

/// Runs one daemon subcommand.
pub fn run(cmd: Command) -> Result<Exit, Failure> {
    match cmd {
        Command::CheckConfig { file } => {
            let cfg = load(&file)?;
            // Exactly what `run` checks before it touches shared memory.
            if let Some(p) = &cfg.daemon.state_file {
                crate::daemon::latch::check_location(p, "daemon.state_file")?;
            }
            faultmon_config::ipc::domain_config(&cfg.daemon)?;
            print!("{}", cfg.to_effective_toml());
        }
        Command::Run { config } => {
            faultmon_config::logging::init();
            let signals = signals()?;
            let mut hooks = crate::daemon::notify::SystemdHooks::from_env();
            let opts = RunOptions {
                config_path: config,
            };
            daemon::run(&opts, &signals, &mut hooks).inspect_err(|e| tracing::error!("{e}"))?;
        }
        Command::Watch {
            config,
            timeout_ms,
            once,
            duration,
        } => {
            let cfg = load(&config)?;
            let timeout = Duration::from_millis(timeout_ms);
            let mode = if once {
                Watch::Once
            } else {
                Watch::Follow(duration)
            };
            return Ok(crate::watch::watch(&cfg, timeout, mode, &signals()?)?);
        }
        Command::Reset { config, timeout_ms } => {
            let cfg = load(&config)?;
            return Ok(crate::watch::reset(
                &cfg,
                Duration::from_millis(timeout_ms),
            )?);
        }
        Command::InstallUnit {
            root,
            uninstall,
            purge,
            ros,
            fleet,
        } => {
            use crate::install::{Action, Configs};
            let action = match (uninstall, purge) {
                (false, _) => Action::Install { ros, fleet },
                (true, false) => Action::Uninstall(Configs::Keep),
                (true, true) => Action::Uninstall(Configs::Purge),
            };
            crate::install::install_unit(&root, action)?;
        }
    }
    Ok(Exit::Success)
}
