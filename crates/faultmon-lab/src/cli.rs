//! The lab's command line: parses the arguments and dispatches each subcommand to the library
//! function that does its work (the daemon's commands to the daemon's own dispatch); a failure
//! becomes one line on stderr and the exit code its error type assigns. Nothing here decides
//! anything else.

use crate::error::{load, signals, LabError};
use crate::experiment::{driver, study};
use crate::{calibrate, demo, publishers, replay, soak, tune};
use faultmon_config::exit::Exit;
use std::process::ExitCode;

pub use crate::cli_args::{BagArgs, Cli, Command, StreamArg};
use crate::cli_args::{ExperimentArgs, PlayArgs, ReplayArgs, SimArgs, TuneArgs};

impl BagArgs {
    /// The source these arguments and `data` name (see [`replay::source`]).
    pub fn source(
        &self,
        cfg: &faultmon_config::Config,
        data: std::path::PathBuf,
    ) -> Result<replay::Source, LabError> {
        let overrides = crate::bag::RosOverrides {
            joint_states_topic: self.joint_states_topic.clone(),
            pose_topic: self.pose_topic.clone(),
            odom_topic: self.odom_topic.clone(),
            imu_topic: self.imu_topic.clone(),
            map_frame: self.map_frame.clone(),
            base_frame: self.base_frame.clone(),
            joints: self.joint.clone(),
        };
        replay::source(cfg, data, &self.bag, &overrides)
    }
}

/// Entry point of the `faultmon-lab` binary.
pub fn main() -> ExitCode {
    let cli = match faultmon_config::cli::parse_or_exit::<Cli>() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    faultmon_config::cli::report("faultmon-lab", run(cli.command))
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

impl From<StreamArg> for publishers::Streams {
    fn from(s: StreamArg) -> publishers::Streams {
        match s {
            StreamArg::Both => publishers::Streams::Both,
            StreamArg::Encoders => publishers::Streams::Encoders,
            StreamArg::Pose => publishers::Streams::Pose,
            StreamArg::Imu => publishers::Streams::Imu,
        }
    }
}

/// A `--…-ms` flag in ns: finite, 0 to 10 s.
fn ms(flag: &'static str, v: f64) -> Result<u64, LabError> {
    if v.is_finite() && (0.0..=10_000.0).contains(&v) {
        Ok((v * 1e6).round() as u64)
    } else {
        Err(LabError::Argument {
            flag,
            value: v.to_string(),
            allowed: "between 0 and 10000 ms",
        })
    }
}

/// `play`'s delivery model from its flags, each checked.
fn delivery(
    pose_latency_ms: Option<f64>,
    pose_jitter_ms: f64,
    encoder_latency_ms: f64,
    imu_latency_ms: f64,
    batch: usize,
    seed: u64,
) -> Result<replay::Delivery, LabError> {
    if !(1..=1000).contains(&batch) {
        return Err(LabError::Argument {
            flag: "--batch",
            value: batch.to_string(),
            allowed: "between 1 and 1000 samples",
        });
    }
    Ok(replay::Delivery {
        pose_latency_ns: pose_latency_ms
            .map(|l| ms("--pose-latency-ms", l))
            .transpose()?,
        pose_jitter_ns: ms("--pose-jitter-ms", pose_jitter_ms)?,
        encoder_latency_ns: ms("--encoder-latency-ms", encoder_latency_ms)?,
        imu_latency_ns: ms("--imu-latency-ms", imu_latency_ms)?,
        batch,
        seed,
        ties: replay::Delivery::RECORDED.ties,
    })
}

/// `faultmon-lab play`: the one session named, in real time.
fn play(
    cfg: &faultmon_config::Config,
    data: std::path::PathBuf,
    session: Option<String>,
    inject: Option<&crate::fault_spec::FaultSpec>,
    delivery: &replay::Delivery,
    lead: std::time::Duration,
) -> Result<(), LabError> {
    let names: Vec<String> = session.into_iter().collect();
    let recs = replay::load_recordings(
        cfg,
        &replay::Source::Dir(data),
        &names,
        0.0,
        crate::bag::Purpose::Monitor,
    )?;
    let [rec] = recs.as_slice() else {
        return Err(LabError::Argument {
            flag: "--session",
            value: names.join(","),
            allowed: "one session: name it",
        });
    };
    let inj = inject
        .map(|spec| spec.for_recording(rec, cfg.kinematics.names()))
        .transpose()?;
    let faulty = inj.as_ref().map(|i| replay::inject(rec, i));
    let rec = faulty.as_ref().unwrap_or(rec);
    if let Some(i) = &inj {
        // Where the fault begins on the wire: the play moves the recording's time zero to now.
        println!(
            "injected {i:?}, {:.3} s after the session's first stamp",
            i.onset_ns().saturating_sub(rec.span_ns().0) as f64 * 1e-9
        );
    }
    let r = crate::play::play(cfg, rec, delivery, lead, &signals()?)?;
    println!(
        "played {}: {} encoder samples, {} poses, {} IMU samples; worst lateness {:.1} ms",
        rec.name,
        r.encoders,
        r.poses,
        r.imu,
        r.worst_lateness_ns as f64 * 1e-6
    );
    Ok(())
}

/// Runs one subcommand.
pub fn run(cmd: Command) -> Result<Exit, Failure> {
    match cmd {
        Command::Daemon(c) => return Ok(faultmon::cli::run(c)?),
        Command::Sim(a) => sim(a)?,
        Command::Play(a) => play_session(a)?,
        Command::Demo {
            config,
            fault,
            duration,
        } => return Ok(demo::demo(&config, &fault, duration)?),
        Command::Replay(ReplayArgs {
            recording: Some(file),
            ..
        }) => return Ok(crate::black_box::replay_recording(&file)?),
        Command::Replay(a) => replay_data(a)?,
        Command::Experiment(a) => experiment(a)?,
        Command::Soak {
            config,
            minutes,
            speed,
        } => return Ok(soak::soak(&config, minutes, speed)?),
        Command::Tune(a) => tune_data(a)?,
        Command::Calibrate { config, data, bags } => {
            let cfg = load(&config)?;
            calibrate::calibrate(&cfg, &bags.source(&cfg, data)?)?;
        }
    }
    Ok(Exit::Success)
}

/// `faultmon-lab sim`: the simulated robot on the config's services until stopped.
fn sim(a: SimArgs) -> Result<(), LabError> {
    faultmon_config::logging::init();
    let cfg = load(&a.config)?;
    let request = publishers::SimRequest {
        seed: a.seed,
        profile: a.profile,
        faults: a.fault,
        epoch_ns: a.epoch_ns,
        duration_s: a.duration,
        streams: a.streams.into(),
        notify: !a.no_notify,
        encoder_hz: a.encoder_hz,
        pose_hz: a.pose_hz,
        time_scale: a.time_scale,
        oversample: a.oversample,
        record: a.record,
        still_s: a.still_s,
    };
    publishers::sim(&cfg, &request, &signals()?)
}

/// `faultmon-lab play`: one recorded session, live, as the delivery model delivers it.
fn play_session(a: PlayArgs) -> Result<(), LabError> {
    faultmon_config::logging::init();
    let cfg = load(&a.config)?;
    let delivery = delivery(
        a.pose_latency_ms,
        a.pose_jitter_ms,
        a.encoder_latency_ms,
        a.imu_latency_ms,
        a.batch,
        a.seed,
    )?;
    let lead = std::time::Duration::from_nanos(ms("--lead-ms", a.lead_ms)?);
    play(&cfg, a.data, a.session, a.inject.as_ref(), &delivery, lead)
}

/// `faultmon-lab replay` of sessions (CSV or bags), with injected faults.
fn replay_data(a: ReplayArgs) -> Result<(), LabError> {
    let cfg = load(&a.config)?;
    let opts = replay::ReplayOptions {
        inject: a.inject,
        pose_lag_s: a.pose_lag_s,
        every_s: a.every,
        plot: a.plot,
    };
    replay::replay_sessions(&cfg, &a.bags.source(&cfg, a.data)?, &a.session, &opts)
}

/// `faultmon-lab experiment`: the studies and their tables.
fn experiment(a: ExperimentArgs) -> Result<(), LabError> {
    let real_source = a.bags.source(&load(&a.real_config)?, a.real.clone())?;
    driver::run_experiment(&driver::ExperimentRequest {
        config: a.config,
        size: study::Study {
            runs: a.runs,
            fa_hours: a.fa_hours,
            long_onset_s: a.long_onset_s,
            after_s: a.after_s,
        },
        profile: a.profile,
        suite: a.suite,
        rates: a.rates,
        bias: a.bias,
        latency: a.latency,
        figure: a.figure,
        imu_config: a.imu_config,
        real_config: a.real_config,
        real_imu_config: a.real_imu_config,
        real_source: (!a.bags.bag.is_empty() || a.real.exists()).then_some(real_source),
        real: a.real,
        markdown: a.markdown,
    })
}

/// `faultmon-lab tune`: a proposed config from recordings of normal driving.
fn tune_data(a: TuneArgs) -> Result<(), LabError> {
    let cfg = load(&a.config)?;
    let holdout = if a.holdout {
        tune::LeaveOneOut::Run
    } else {
        tune::LeaveOneOut::Skip
    };
    let source = a.bags.source(&cfg, a.data)?;
    tune::tune(
        &cfg,
        &source,
        &a.session,
        a.false_alarms_per_hour,
        holdout,
        a.min_fault,
    )
}
