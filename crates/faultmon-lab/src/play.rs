//! `faultmon-lab play`: one recorded session published live on the contract's services, its
//! stamps moved to the present, each sample sent when the delivery model says it arrives — the
//! model [`replay_delivered`](crate::replay::replay_delivered) uses, so that a live run through
//! the daemon and a replay through the core see the samples in the same order.

use crate::publishers::input_sender;
use crate::recording::Recording;
use crate::replay::{schedule, Delivery, Stream};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self as shm, IpcError, Sender};
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use faultmon_contract::{EncoderSample, ImuSample, PoseSample, MAX_WIRE_WHEELS};
use std::time::Duration;

/// What a play published.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlayReport {
    /// Encoder samples sent.
    pub encoders: u64,
    /// Poses sent.
    pub poses: u64,
    /// IMU samples sent.
    pub imu: u64,
    /// The most a sample went out after its planned arrival (ns): how well the machine kept
    /// the model's timing.
    pub worst_lateness_ns: u64,
}

/// Publishes `rec` on the services of `cfg`, starting `lead` from now, until it ends or a stop
/// is requested. The IMU is published when the config has `[imu]` and the recording has one.
pub fn play(
    cfg: &Config,
    rec: &Recording,
    delivery: &Delivery,
    lead: Duration,
    signals: &Signals,
) -> Result<PlayReport, IpcError> {
    let domain = faultmon_config::ipc::domain_config(&cfg.daemon)?;
    let node = shm::node(&domain, "faultmon-play")?;
    let (d, buffer) = (&cfg.daemon.domain, cfg.daemon.input_buffer);
    let enc: Sender<EncoderSample> = input_sender(&node, &d.encoder_service, buffer)?;
    let pose: Sender<PoseSample> = input_sender(&node, &d.pose_service, buffer)?;
    let imu: Option<Sender<ImuSample>> = match &cfg.imu {
        Some(i) if !rec.imu.is_empty() => Some(input_sender(&node, &i.service, buffer)?),
        _ => None,
    };
    let order = schedule(rec, delivery);
    // The recording's time zero: its earliest stamp or arrival, mapped to now + lead.
    let first = order
        .iter()
        .map(|&(a, _, _)| a)
        .chain(rec.poses.iter().map(|p| p.stamp_ns))
        .chain(rec.encoders.iter().map(|e| e.stamp_ns))
        .min()
        .unwrap_or(0);
    let epoch = monotonic_ns() + lead.as_nanos() as u64;
    let at = |t: u64| epoch + t.saturating_sub(first);
    let n = rec.wheel_names.len().min(MAX_WIRE_WHEELS);
    let mut report = PlayReport::default();
    for (arrival, stream, k) in order {
        if signals.stop_requested() {
            break;
        }
        let due = at(arrival);
        let now = monotonic_ns();
        if due > now {
            std::thread::sleep(Duration::from_nanos(due - now));
        }
        report.worst_lateness_ns = report
            .worst_lateness_ns
            .max(monotonic_ns().saturating_sub(due));
        match stream {
            Stream::Encoders => {
                let e = &rec.encoders[k];
                let mut position_rad = [0.0; MAX_WIRE_WHEELS];
                position_rad[..n].copy_from_slice(&e.angles_rad[..n]);
                enc.send(EncoderSample {
                    stamp_ns: at(e.stamp_ns),
                    seq: k as u64 + 1,
                    wheel_count: n as u32,
                    _reserved: 0,
                    position_rad,
                })?;
                report.encoders += 1;
            }
            Stream::Pose => {
                let p = &rec.poses[k];
                pose.send(PoseSample {
                    stamp_ns: at(p.stamp_ns),
                    seq: k as u64 + 1,
                    x_m: p.pose[0],
                    y_m: p.pose[1],
                    theta_rad: p.pose[2],
                    flags: p.flags,
                    _reserved: 0,
                })?;
                report.poses += 1;
            }
            Stream::Imu => {
                if let Some(s) = &imu {
                    let r = &rec.imu[k];
                    s.send(ImuSample {
                        stamp_ns: at(r.stamp_ns),
                        seq: k as u64 + 1,
                        angular_velocity_rad_s: r.angular_velocity_rad_s,
                        linear_acceleration_m_s2: r.linear_acceleration_m_s2,
                        flags: 0,
                        _reserved: 0,
                    })?;
                    report.imu += 1;
                }
            }
        }
    }
    Ok(report)
}
