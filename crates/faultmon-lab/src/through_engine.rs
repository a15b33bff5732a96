//! The lab's one way into the monitor: the daemon's own engine, fed wire samples at their
//! arrival, its event stream read back. Every study, table and replay therefore sees the
//! verdicts — and the attribution they carry — exactly as the daemon's recorder keeps them
//! (`faultmon_engine::events`), never through a second path that could drift from it.

use faultmon_config::Config;
use faultmon_contract as wire;
use faultmon_core::align::{ImuSample, PoseSample};
use faultmon_core::monitor::{Monitor, Verdict};
use faultmon_engine::events::Event;
use faultmon_engine::Engine;

/// An engine and what the lab reads of its stream.
pub struct ThroughEngine {
    engine: Engine,
}

impl ThroughEngine {
    /// A fresh engine for `cfg` (started at 0: no reset of the lab's acts before its stamp).
    pub fn new(cfg: &Config) -> ThroughEngine {
        ThroughEngine {
            engine: Engine::new(cfg.clone(), 0),
        }
    }

    /// The core behind it (its counters).
    pub fn monitor(&self) -> &Monitor {
        self.engine.monitor()
    }

    /// An encoder sample (`angles`: the configured wheels' cumulative angles) arriving at
    /// `at_ns`; `each` gets every verdict it completes.
    pub fn encoder(
        &mut self,
        stamp_ns: u64,
        seq: u64,
        angles: &[f64],
        at_ns: u64,
        each: &mut impl FnMut(&Verdict),
    ) {
        let n = angles.len().min(wire::MAX_WIRE_WHEELS);
        let mut position_rad = [0.0; wire::MAX_WIRE_WHEELS];
        position_rad[..n].copy_from_slice(&angles[..n]);
        let s = wire::EncoderSample {
            stamp_ns,
            seq,
            wheel_count: n as u32,
            _reserved: 0,
            position_rad,
        };
        self.engine.on_encoder(&s, at_ns);
        self.verdicts(each);
    }

    /// A pose sample arriving at `at_ns`.
    pub fn pose(&mut self, p: &PoseSample, at_ns: u64, each: &mut impl FnMut(&Verdict)) {
        let s = wire::PoseSample {
            stamp_ns: p.stamp_ns,
            seq: p.seq,
            x_m: p.x_m,
            y_m: p.y_m,
            theta_rad: p.theta_rad,
            flags: if p.discontinuity {
                wire::POSE_FLAG_DISCONTINUITY
            } else {
                0
            },
            _reserved: 0,
        };
        self.engine.on_pose(&s, at_ns);
        self.verdicts(each);
    }

    /// An IMU sample arriving at `at_ns`.
    pub fn imu(&mut self, s: &ImuSample, at_ns: u64, each: &mut impl FnMut(&Verdict)) {
        let w = wire::ImuSample {
            stamp_ns: s.stamp_ns,
            seq: s.seq,
            angular_velocity_rad_s: s.angular_velocity_rad_s,
            linear_acceleration_m_s2: s.linear_acceleration_m_s2,
            flags: 0,
            _reserved: 0,
        };
        self.engine.on_imu(&w, at_ns);
        self.verdicts(each);
    }

    fn verdicts(&mut self, each: &mut impl FnMut(&Verdict)) {
        self.engine.take_events(|e| {
            if let Event::Verdict(v) = &e.event {
                each(v);
            }
        });
    }
}
