//! Command-line interface: parses the arguments and dispatches each subcommand to the library
//! function that does its work; a failure becomes one line on stderr and the exit code its
//! error type assigns ([`Exit`]). Nothing here decides anything else.

use crate::daemon::{self, RunOptions};
use crate::exit::Exit;
use crate::lab::error::{load, signals, LabError};
use crate::lab::{calibrate, demo, mock, replay, soak, study, tune};
use crate::watch::Watch;
use clap::Parser;
use std::process::ExitCode;
use std::time::Duration;

mod args;

pub use args::{Cli, Command, StreamArg};

/// Entry point used by the binary.
pub fn main() -> ExitCode {
    crate::daemon::signals::die_with_parent_if_asked();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // `--help` and `--version` are answers; every other parse failure is a usage error,
            // exit 64 like a bad config (clap's own would be 2, which systemd would restart).
            let _ = e.print();
            return if e.use_stderr() {
                Exit::Usage.into()
            } else {
                Exit::Success.into()
            };
        }
    };
    match run(cli.command) {
        Ok(code) => code.into(),
        Err(e) => {
            eprintln!("faultmon: {e}");
            e.exit().into()
        }
    }
}

/// Every failure a subcommand can end in, each keeping its own type (and exit code).
#[derive(Debug, thiserror::Error)]
enum Failure {
    #[error(transparent)]
    Lab(#[from] LabError),
    #[error(transparent)]
    Daemon(#[from] daemon::DaemonError),
    #[error(transparent)]
    Ipc(#[from] crate::shm::IpcError),
    #[error(transparent)]
    Install(#[from] crate::install::InstallError),
    #[error(transparent)]
    Top(#[from] crate::top::TopError),
}

impl Failure {
    fn exit(&self) -> Exit {
        match self {
            Failure::Lab(e) => e.exit(),
            Failure::Daemon(e) => e.exit(),
            Failure::Ipc(e) => crate::lab::error::ipc_exit(e),
            Failure::Install(_) => Exit::CantCreate,
            Failure::Top(crate::top::TopError::Ipc(e)) => crate::lab::error::ipc_exit(e),
            Failure::Top(crate::top::TopError::Terminal(_)) => Exit::Software,
        }
    }
}

fn run(cmd: Command) -> Result<Exit, Failure> {
    match cmd {
        Command::CheckConfig { file } => {
            let cfg = load(&file)?;
            // Exactly what `run` checks before it touches shared memory.
            crate::shm::domain_config(&cfg.daemon)?;
            print!("{}", cfg.to_effective_toml());
        }
        Command::Run { config } => {
            crate::logging::init();
            let signals = signals()?;
            let mut hooks = crate::daemon::notify::SystemdHooks::from_env();
            let opts = RunOptions {
                config_path: config,
            };
            daemon::run(&opts, &signals, &mut hooks).inspect_err(|e| tracing::error!("{e}"))?;
        }
        Command::Sim {
            config,
            seed,
            profile,
            fault,
            epoch_ns,
            duration,
            streams,
            no_notify,
            encoder_hz,
            pose_hz,
            time_scale,
            oversample,
            record,
        } => {
            crate::logging::init();
            let cfg = load(&config)?;
            let request = mock::SimRequest {
                seed,
                profile,
                faults: fault,
                epoch_ns,
                duration_s: duration,
                streams: match streams {
                    StreamArg::Both => mock::Streams::Both,
                    StreamArg::Encoders => mock::Streams::Encoders,
                    StreamArg::Pose => mock::Streams::Pose,
                },
                notify: !no_notify,
                encoder_hz,
                pose_hz,
                time_scale,
                oversample,
                record,
            };
            mock::sim(&cfg, &request, &signals()?)?;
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
        Command::Top { config, timeout_ms } => {
            let cfg = load(&config)?;
            crate::top::top(&cfg, Duration::from_millis(timeout_ms), &signals()?)?;
        }
        Command::Reset { config, timeout_ms } => {
            let cfg = load(&config)?;
            return Ok(crate::watch::reset(
                &cfg,
                Duration::from_millis(timeout_ms),
            )?);
        }
        Command::Demo {
            config,
            fault,
            duration,
        } => return Ok(demo::demo(&config, &fault, duration)?),
        Command::Replay {
            config,
            data,
            session,
            inject,
            pose_lag_s,
            every,
            plot,
        } => {
            let cfg = load(&config)?;
            let opts = replay::ReplayOptions {
                inject,
                pose_lag_s,
                every_s: every,
                plot,
            };
            replay::replay_sessions(&cfg, &data, &session, &opts)?;
        }
        Command::Experiment {
            config,
            runs,
            fa_hours,
            long_onset_s,
            after_s,
            real,
            real_config,
            figure,
            profile,
            suite,
        } => {
            let cfg = load(&config)?;
            let size = study::Study {
                runs,
                fa_hours,
                long_onset_s,
                after_s,
            };
            if suite {
                crate::lab::suite::suite(&cfg, &size)?;
            } else {
                let robot = crate::sim::SimParams {
                    profile,
                    ..crate::sim::SimParams::default()
                };
                study::experiment(&cfg, &robot, &size, Some(&figure))?;
            }
            if real.exists() {
                study::real_study(&load(&real_config)?, &real, &real_config)?;
            } else {
                println!("\nreal-data study SKIPPED: {} not found", real.display());
            }
        }
        Command::Soak {
            config,
            minutes,
            speed,
        } => return Ok(soak::soak(&config, minutes, speed)?),
        Command::Tune {
            config,
            data,
            session,
            false_alarms_per_hour,
            holdout,
        } => {
            let cfg = load(&config)?;
            let holdout = if holdout {
                tune::LeaveOneOut::Run
            } else {
                tune::LeaveOneOut::Skip
            };
            tune::tune(&cfg, &data, &session, false_alarms_per_hour, holdout)?;
        }
        Command::Calibrate { data } => calibrate::calibrate(&data)?,
        Command::InstallUnit {
            root,
            uninstall,
            purge,
        } => {
            use crate::install::{Action, Configs};
            let action = match (uninstall, purge) {
                (false, _) => Action::Install,
                (true, false) => Action::Uninstall(Configs::Keep),
                (true, true) => Action::Uninstall(Configs::Purge),
            };
            crate::install::install_unit(&root, action)?;
        }
    }
    Ok(Exit::Success)
}
