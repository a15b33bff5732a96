//! The lab's command line: parses the arguments and dispatches each subcommand to the library
//! function that does its work (the daemon's commands to the daemon's own dispatch); a failure
//! becomes one line on stderr and the exit code its error type assigns. Nothing here decides
//! anything else.

use crate::error::{load, signals, LabError};
use crate::{calibrate, demo, mock, replay, soak, study, tune};
use faultmon::exit::Exit;
use std::process::ExitCode;

pub use crate::cli_args::{BagArgs, Cli, Command, StreamArg};

impl BagArgs {
    /// The source these arguments and `data` name: the bags, mapped by the config's
    /// `[recording.ros]` with the overrides applied (and validated like the file), or `data`.
    pub fn source(
        &self,
        cfg: &faultmon::config::Config,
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
        let checked = faultmon::config::Config::check_recording(&raw, &cfg.wheels)?;
        Ok(replay::Source::Bags(self.bag.clone(), checked.ros))
    }
}

/// Entry point of the `faultmon-lab` binary.
pub fn main() -> ExitCode {
    let cli = match faultmon::cli::parse_or_exit::<Cli>() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    faultmon::cli::report("faultmon-lab", run(cli.command))
}

/// Every failure a subcommand can end in, each keeping its own type (and exit code).
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// A lab command failed.
    #[error(transparent)]
    Lab(#[from] LabError),
    /// A daemon command failed.
    #[error(transparent)]
    Daemon(#[from] faultmon::cli::Failure),
}

impl From<&Failure> for Exit {
    fn from(f: &Failure) -> Exit {
        match f {
            Failure::Lab(e) => e.exit(),
            Failure::Daemon(e) => e.into(),
        }
    }
}

/// Runs one subcommand.
pub fn run(cmd: Command) -> Result<Exit, Failure> {
    match cmd {
        Command::Daemon(c) => return Ok(faultmon::cli::run(c)?),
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
            faultmon::logging::init();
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
        Command::Demo {
            config,
            fault,
            duration,
        } => return Ok(demo::demo(&config, &fault, duration)?),
        Command::Replay {
            recording: Some(file),
            ..
        } => return Ok(crate::black_box::replay_recording(&file)?),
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
            markdown,
        } => {
            let cfg = load(&config)?;
            let size = study::Study {
                runs,
                fa_hours,
                long_onset_s,
                after_s,
            };
            if suite {
                crate::suite::suite(&cfg, &size)?;
            } else {
                let robot = faultmon_core::sim::SimParams {
                    profile,
                    ..faultmon_core::sim::SimParams::default()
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
                    crate::bag::Purpose::Monitor,
                )?;
                let table =
                    study::real_study_markdown(&real_cfg, &recs, &source.describe(), &real_config);
                print!("\n{table}");
                if let Some(dir) = &markdown {
                    let path = dir.join("real-data.md");
                    std::fs::create_dir_all(dir)
                        .and_then(|()| {
                            std::fs::write(
                                &path,
                                format!(
                                    "{}{table}",
                                    study::generated_header("the real-data study")
                                ),
                            )
                        })
                        .map_err(|source| LabError::Write {
                            path: path.clone(),
                            source,
                        })?;
                    println!("written to {}", path.display());
                }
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
    }
    Ok(Exit::Success)
}
