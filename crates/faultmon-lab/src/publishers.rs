//! `faultmon-lab sim`: the simulated robot's encoders, poses and (with `[imu]`) IMU samples,
//! published in real time on the contract's services — the mock publishers of the integration
//! tests and the demo.
//!
//! Two processes given the same seed and `--epoch-ns` simulate the same robot, so the encoders
//! and the pose can come from separate processes, and a publisher restarted mid-run (it
//! fast-forwards the simulation to the present without publishing) stays consistent with the
//! other.

use crate::error::LabError;
use crate::fault_spec::FaultSpec;
use crate::sim::{Fault, SimEvent, SimParams, Simulator};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self as shm, input_limits, IpcError, Publishers, Sender};
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use faultmon_contract::{EncoderSample, ImuSample, PoseSample, MAX_WIRE_WHEELS};
use std::time::Duration;

/// Which streams to publish.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Streams {
    /// Encoders and pose, and the IMU when the config has `[imu]`.
    Both,
    /// Encoders only.
    Encoders,
    /// Pose only.
    Pose,
    /// The IMU only.
    Imu,
}

/// Options of a simulated run.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// Robot noise and rates.
    pub params: SimParams,
    /// Faults, onsets relative to the epoch.
    pub faults: Vec<Fault>,
    /// Simulated time zero (CLOCK_MONOTONIC ns); `None`: now.
    pub epoch_ns: Option<u64>,
    /// Stop after this many seconds from the epoch; `None`: until signalled.
    pub duration_s: Option<f64>,
    /// Which streams.
    pub streams: Streams,
    /// Notify after each send (a real publisher should; tests turn it off).
    pub notify: bool,
    /// Simulated seconds per wall-clock second (1: real time; 10: the soak). Stamps are wall
    /// clock, so the daemon sees a robot whose every rate is this many times higher.
    pub time_scale: f64,
    /// Publish this many encoder samples per simulated one, interpolated between them: a flood
    /// of consistent data (the robot, its noise and the pose stream are unchanged).
    pub oversample: u32,
}

/// What a run published.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimReport {
    /// Encoder samples published.
    pub encoders: u64,
    /// Poses published.
    pub poses: u64,
    /// IMU samples published.
    pub imu: u64,
}

/// What `faultmon-lab sim` was asked for, as given (checked by [`sim`]).
#[derive(Clone, Debug)]
pub struct SimRequest {
    /// Simulator seed.
    pub seed: u64,
    /// How the robot drives.
    pub profile: crate::sim::MotionProfile,
    /// Faults to inject ([`FaultSpec`]s, onsets from the epoch).
    pub faults: Vec<FaultSpec>,
    /// Simulated time zero (CLOCK_MONOTONIC ns); `None`: now.
    pub epoch_ns: Option<u64>,
    /// Seconds from the epoch to stop after; `None`: until signalled (one hour when recording).
    pub duration_s: Option<f64>,
    /// Which streams.
    pub streams: Streams,
    /// Notify after each send.
    pub notify: bool,
    /// Encoder rate (Hz).
    pub encoder_hz: f64,
    /// Pose rate (Hz).
    pub pose_hz: f64,
    /// Simulated seconds per wall-clock second.
    pub time_scale: f64,
    /// Encoder samples published per simulated one.
    pub oversample: u32,
    /// Write the run to this directory as faultmon CSV instead of publishing it.
    pub record: Option<std::path::PathBuf>,
    /// The robot stands still this long after the epoch before it drives (s).
    pub still_s: f64,
}

/// `faultmon-lab sim`: checks the request against the config, then publishes the simulated robot
/// until stopped (or records it, as fast as the machine goes).
pub fn sim(cfg: &Config, req: &SimRequest, signals: &Signals) -> Result<(), LabError> {
    let faults = req
        .faults
        .iter()
        .map(|f| f.for_sim(cfg.kinematics.names()))
        .collect::<Result<Vec<_>, _>>()?;
    for (flag, v) in [("--encoder-hz", req.encoder_hz), ("--pose-hz", req.pose_hz)] {
        if !(v.is_finite() && v > 0.0 && v <= 100_000.0) {
            return Err(LabError::Argument {
                flag,
                value: v.to_string(),
                allowed: "must be > 0 and ≤ 100000",
            });
        }
    }
    if !(req.still_s.is_finite() && (0.0..=3600.0).contains(&req.still_s)) {
        return Err(LabError::Argument {
            flag: "--still-s",
            value: req.still_s.to_string(),
            allowed: "must be ≥ 0 and ≤ 3600",
        });
    }
    if req.streams == Streams::Imu && cfg.imu.is_none() {
        return Err(LabError::Argument {
            flag: "--streams",
            value: "imu".into(),
            allowed: "needs an [imu] section in the config (the service to publish on)",
        });
    }
    let opts = SimOptions {
        params: SimParams {
            seed: req.seed,
            profile: req.profile,
            encoder_hz: req.encoder_hz,
            pose_hz: req.pose_hz,
            still_at_start_s: req.still_s,
            ..SimParams::default()
        },
        faults,
        epoch_ns: req.epoch_ns,
        duration_s: req.duration_s,
        streams: req.streams,
        notify: req.notify,
        time_scale: req.time_scale,
        oversample: req.oversample,
    };
    if let Some(dir) = &req.record {
        let secs = req.duration_s.unwrap_or(3600.0);
        let rec = record(cfg, &opts.params, &opts.faults, secs);
        crate::recording::write_faultmon(&rec, dir).map_err(|source| LabError::Write {
            path: dir.clone(),
            source,
        })?;
        println!(
            "recorded {secs} s: {} encoder samples, {} poses in {}",
            rec.encoders.len(),
            rec.poses.len(),
            dir.display()
        );
        return Ok(());
    }
    tracing::info!(seed = req.seed, faults = ?opts.faults, "simulated robot publishing");
    let r = run(cfg, &opts, signals)?;
    tracing::info!(
        encoders = r.encoders,
        poses = r.poses,
        "simulated robot stopped"
    );
    Ok(())
}

/// Publishes the simulated robot until the duration ends or a stop is requested.
pub fn run(cfg: &Config, opts: &SimOptions, signals: &Signals) -> Result<SimReport, IpcError> {
    let domain = faultmon_config::ipc::domain_config(&cfg.daemon)?;
    let name = match opts.streams {
        Streams::Both => "faultmon-sim",
        Streams::Encoders => "faultmon-sim-encoders",
        Streams::Pose => "faultmon-sim-pose",
        Streams::Imu => "faultmon-sim-imu",
    };
    let node = shm::node(&domain, name)?;
    let epoch = opts.epoch_ns.unwrap_or_else(monotonic_ns);
    let scale = if opts.time_scale.is_finite() && opts.time_scale > 0.0 {
        opts.time_scale
    } else {
        1.0
    };
    // Wall clock → simulated clock and back (identity in real time).
    let to_sim = |wall: u64| epoch + (wall.saturating_sub(epoch) as f64 * scale) as u64;
    let to_wall = |sim: u64| epoch + (sim.saturating_sub(epoch) as f64 / scale) as u64;
    let mut sim = Simulator::new(
        &cfg.kinematics,
        opts.params.clone(),
        opts.faults.clone(),
        epoch,
    );
    let mut out = Outputs::open(&node, cfg, opts, sim.wheel_count())?;
    let end = opts.duration_s.map(|d| epoch + (d * 1e9 / scale) as u64);
    // Fast-forward to the present without publishing (a restarted publisher rejoins the run).
    sim.run_until(to_sim(monotonic_ns()), &mut |e| out.skip(e));
    let mut failure: Option<IpcError> = None;
    while !signals.stop_requested() && failure.is_none() {
        let now = monotonic_ns();
        let until = end.map_or(now, |e| now.min(e));
        sim.run_until(to_sim(until), &mut |e| {
            if let Err(e) = out.send(e, &to_wall) {
                failure.get_or_insert(e);
            }
        });
        if end.is_some_and(|e| now >= e) {
            break;
        }
        std::thread::sleep(Duration::from_micros((500.0 / scale).max(50.0) as u64));
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(out.report),
    }
}

/// The simulator's events as samples on the daemon's input services (those of `streams`),
/// numbered as they come, skipped ones too.
struct Outputs {
    enc: Option<Sender<EncoderSample>>,
    pose: Option<Sender<PoseSample>>,
    imu: Option<Sender<ImuSample>>,
    notify: bool,
    oversample: u32,
    wheels: usize,
    enc_seq: u64,
    pose_seq: u64,
    imu_seq: u64,
    /// The previous encoder sample (wall stamp, angles), to interpolate an oversampled flood.
    last_enc: Option<(u64, [f64; faultmon_core::kinematics::MAX_WHEELS])>,
    report: SimReport,
}

impl Outputs {
    fn open(
        node: &iceoryx2::node::Node<iceoryx2::service::ipc::Service>,
        cfg: &Config,
        opts: &SimOptions,
        wheels: usize,
    ) -> Result<Outputs, IpcError> {
        let d = &cfg.daemon;
        let enc = match opts.streams {
            Streams::Pose | Streams::Imu => None,
            _ => Some(input_sender(
                node,
                &d.domain.encoder_service,
                d.input_buffer,
            )?),
        };
        let pose = match opts.streams {
            Streams::Encoders | Streams::Imu => None,
            _ => Some(input_sender(node, &d.domain.pose_service, d.input_buffer)?),
        };
        let imu = match (opts.streams, &cfg.imu) {
            (Streams::Both | Streams::Imu, Some(i)) => {
                Some(input_sender(node, &i.service, d.input_buffer)?)
            }
            _ => None,
        };
        Ok(Outputs {
            enc,
            pose,
            imu,
            notify: opts.notify,
            oversample: opts.oversample.max(1),
            wheels,
            enc_seq: 0,
            pose_seq: 0,
            imu_seq: 0,
            last_enc: None,
            report: SimReport::default(),
        })
    }

    /// An event of the time before the publisher started: numbered, not sent.
    fn skip(&mut self, e: &SimEvent) {
        match e {
            SimEvent::Encoder { .. } => self.enc_seq += 1,
            SimEvent::Pose { .. } => self.pose_seq += 1,
            SimEvent::Imu { .. } => self.imu_seq += 1,
        }
    }

    /// One event, its stamp moved to the wall clock by `to_wall`; the first failure of a send.
    fn send(&mut self, e: &SimEvent, to_wall: &dyn Fn(u64) -> u64) -> Result<(), IpcError> {
        match e {
            SimEvent::Encoder {
                stamp_ns,
                position_rad,
            } => self.encoder(to_wall(*stamp_ns), *position_rad),
            SimEvent::Imu {
                stamp_ns,
                angular_velocity_rad_s,
                linear_acceleration_m_s2,
            } => {
                self.imu_seq += 1;
                let Some(s) = &self.imu else { return Ok(()) };
                self.report.imu += 1;
                let v = ImuSample {
                    stamp_ns: to_wall(*stamp_ns),
                    seq: self.imu_seq,
                    angular_velocity_rad_s: *angular_velocity_rad_s,
                    linear_acceleration_m_s2: *linear_acceleration_m_s2,
                    flags: 0,
                    _reserved: 0,
                };
                publish(s, v, self.notify).map(|_| ())
            }
            SimEvent::Pose {
                stamp_ns,
                pose: est,
                ..
            } => {
                self.pose_seq += 1;
                let Some(s) = &self.pose else { return Ok(()) };
                self.report.poses += 1;
                let v = PoseSample {
                    stamp_ns: to_wall(*stamp_ns),
                    seq: self.pose_seq,
                    x_m: est.x,
                    y_m: est.y,
                    theta_rad: est.theta,
                    flags: 0,
                    _reserved: 0,
                };
                publish(s, v, self.notify).map(|_| ())
            }
        }
    }

    /// An encoder sample at wall time `t1` — with `oversample` k, k samples interpolated from
    /// the previous one (a flood at k times the rate along the same motion).
    fn encoder(
        &mut self,
        t1: u64,
        a1: [f64; faultmon_core::kinematics::MAX_WHEELS],
    ) -> Result<(), IpcError> {
        let (t0, a0) = self.last_enc.unwrap_or((t1, a1));
        self.last_enc = Some((t1, a1));
        let steps = if t1 > t0 { self.oversample } else { 1 };
        let mut out = Ok(());
        for j in 1..=steps {
            self.enc_seq += 1;
            let f = f64::from(j) / f64::from(steps);
            let mut p = [0.0; MAX_WIRE_WHEELS];
            for i in 0..self.wheels {
                p[i] = a0[i] + (a1[i] - a0[i]) * f;
            }
            let stamp = t0 + ((t1 - t0) as f64 * f) as u64;
            if let Some(s) = &self.enc {
                self.report.encoders += 1;
                let v = EncoderSample {
                    stamp_ns: stamp,
                    seq: self.enc_seq,
                    wheel_count: self.wheels as u32,
                    _reserved: 0,
                    position_rad: p,
                };
                if let Err(e) = publish(s, v, self.notify) {
                    out = Err(e);
                }
            }
        }
        out
    }
}

/// A publisher of one of the daemon's inputs, opened as a robot's publisher opens it: beside
/// other publishers (a restarted one next to its dead predecessor), creating the service with
/// the daemon's buffer when it comes first.
pub fn input_sender<T: std::fmt::Debug + Copy + iceoryx2::prelude::ZeroCopySend + 'static>(
    node: &iceoryx2::node::Node<iceoryx2::service::ipc::Service>,
    service: &str,
    buffer: usize,
) -> Result<Sender<T>, IpcError> {
    Sender::open(
        node,
        service,
        None,
        input_limits(buffer),
        Publishers::Shared,
    )
}

/// One sample out, with a notification when the run notifies (a real publisher should).
fn publish<T: std::fmt::Debug + Copy + iceoryx2::prelude::ZeroCopySend + 'static>(
    s: &Sender<T>,
    v: T,
    notify: bool,
) -> Result<usize, IpcError> {
    if notify {
        s.send(v)
    } else {
        s.send_silently(v)
    }
}

/// Records `seconds` of the simulated robot (simulated time, no shared memory, as fast as the
/// machine goes) as a [`Recording`](crate::recording::Recording): `faultmon-lab sim --record DIR`
/// writes it as faultmon CSV, for `replay` and `tune`.
pub fn record(
    cfg: &Config,
    params: &SimParams,
    faults: &[Fault],
    seconds: f64,
) -> crate::recording::Recording {
    let start = 1_000_000_000;
    let mut sim = Simulator::new(&cfg.kinematics, params.clone(), faults.to_vec(), start);
    let n = sim.wheel_count();
    let mut rec = crate::recording::Recording {
        name: format!("sim-seed{}", params.seed),
        wheel_names: cfg.kinematics.names().to_vec(),
        ..Default::default()
    };
    let with_imu = cfg.imu.is_some();
    sim.run_until(start + (seconds * 1e9) as u64, &mut |e| match e {
        SimEvent::Imu {
            stamp_ns,
            angular_velocity_rad_s,
            linear_acceleration_m_s2,
        } => {
            if with_imu {
                rec.imu.push(crate::recording::RecordedImu {
                    stamp_ns: *stamp_ns,
                    angular_velocity_rad_s: *angular_velocity_rad_s,
                    linear_acceleration_m_s2: *linear_acceleration_m_s2,
                });
            }
        }
        SimEvent::Encoder {
            stamp_ns,
            position_rad,
        } => {
            let mut a = [0.0; faultmon_core::kinematics::MAX_WHEELS];
            a[..n].copy_from_slice(&position_rad[..n]);
            rec.encoders.push(crate::recording::RecordedEncoders {
                stamp_ns: *stamp_ns,
                angles_rad: a,
            });
        }
        SimEvent::Pose {
            stamp_ns,
            publish_ns,
            pose,
        } => rec.poses.push(crate::recording::RecordedPose {
            stamp_ns: *stamp_ns,
            arrival_ns: *publish_ns,
            pose: [pose.x, pose.y, pose.theta],
            flags: 0,
        }),
    });
    rec
}
