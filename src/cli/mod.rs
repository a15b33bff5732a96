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

pub use args::{BagArgs, Cli, Command, StreamArg};

impl BagArgs {
    /// The source these arguments and `data` name: the bags, mapped by the config's
    /// `[recording.ros]` with the overrides applied (and validated like the file), or `data`.
    pub fn source(
        &self,
        cfg: &crate::config::Config,
        data: std::path::PathBuf,
    ) -> Result<replay::Source, LabError> {
        let mapping_flags = self.joint_states_topic.is_some()
            || self.pose_topic.is_some()
            || self.odom_topic.is_some()
            || self.imu_topic.is_some()
            || self.map_frame.is_some()
            || self.base_frame.is_some()
            || !self.joint.is_empty();
        if self.bag.is_empty() {
            if mapping_flags {
                return Err(LabError::Argument {
                    flag: "--pose-topic/--joint/…",
                    value: "given".into(),
                    allowed: "map the topics of a bag: give the bag with --bag",
                });
            }
            return Ok(replay::Source::Dir(data));
        }
        let mut raw = cfg.recording.clone();
        let ros = &mut raw.ros;
        for (slot, v) in [
            (&mut ros.joint_states_topic, &self.joint_states_topic),
            (&mut ros.pose_topic, &self.pose_topic),
            (&mut ros.odom_topic, &self.odom_topic),
            (&mut ros.imu_topic, &self.imu_topic),
            (&mut ros.map_frame, &self.map_frame),
            (&mut ros.base_frame, &self.base_frame),
        ] {
            if let Some(v) = v {
                slot.clone_from(v);
            }
        }
        for j in &self.joint {
            let Some((wheel, joint)) = j.split_once('=') else {
                return Err(LabError::Argument {
                    flag: "--joint",
                    value: j.clone(),
                    allowed: "WHEEL=JOINT, e.g. front_left=front_left_wheel_joint",
                });
            };
            ros.joints.insert(wheel.to_string(), joint.to_string());
        }
        let checked = crate::config::Config::check_recording(&raw, &cfg.wheels)?;
        Ok(replay::Source::Bags(self.bag.clone(), checked.ros))
    }
}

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
            if let Some(p) = &cfg.daemon.state_file {
                crate::daemon::latch::check_location(p, "daemon.state_file")
                    .map_err(crate::daemon::DaemonError::from)?;
            }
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
                    StreamArg::Imu => mock::Streams::Imu,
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
            recording: Some(file),
            ..
        } => return Ok(crate::lab::black_box::replay_recording(&file)?),
        Command::Replay {
            config,
            data,
            bags,
            recording: None,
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
            replay::replay_sessions(&cfg, &bags.source(&cfg, data)?, &session, &opts)?;
        }
        Command::Experiment {
            config,
            runs,
            fa_hours,
            long_onset_s,
            after_s,
            real,
            bags,
            real_config,
            imu_config,
            real_imu_config,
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
                study::attribution_sim(&load(&imu_config)?, &cfg, &robot, &size)?;
            }
            let real_cfg = load(&real_config)?;
            let source = bags.source(&real_cfg, real.clone())?;
            if !bags.bag.is_empty() || real.exists() {
                // Read once, for both studies (the two configs describe the same robot).
                let recs = replay::load_recordings(
                    &real_cfg,
                    &source,
                    &[],
                    0.0,
                    crate::lab::bag::Purpose::Monitor,
                )?;
                study::real_study_on(&real_cfg, &recs, &source.describe(), &real_config);
                let real_imu = load(&real_imu_config)?;
                study::attribution_real(&real_imu, &real_cfg, &recs, &real_imu_config)?;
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
            bags,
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
            let source = bags.source(&cfg, data)?;
            tune::tune(&cfg, &source, &session, false_alarms_per_hour, holdout)?;
        }
        Command::Calibrate { config, data, bags } => {
            let cfg = load(&config)?;
            calibrate::calibrate(&cfg, &bags.source(&cfg, data)?)?;
        }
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
