//! What a replay is about, as plain data: the fault injected into a recording, and what a
//! replay yields. Its own module, below the replay, the plots and the fault specs, so that none
//! of them needs another to name these (the lab's modules import each other in one direction).

use faultmon_core::monitor::Verdict;
use faultmon_core::params::DetectorKind;

/// A fault injected into a recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Injection {
    /// From `onset_ns` on, wheel `wheel` reports (1 + ε) of its travel.
    Scale {
        /// Wheel index.
        wheel: usize,
        /// Relative error.
        eps: f64,
        /// Onset (ns, recording time).
        onset_ns: u64,
    },
    /// As `Scale`, but the wheels stay consistent: the fault's share of the travel no rigid motion
    /// explains is taken out of every wheel (`shares[k]`: wheel `k`'s angle per angle of the
    /// faulty wheel's extra, from [`consistency_shares`](crate::replay::consistency_shares)).
    /// The encoders then report a rigid motion — the wrong one — as they do when the wheel's
    /// controller closes its loop on the scaled reading, or when a tyre's radius is off: the
    /// same body-space evidence as `Scale`, none in the encoders' consistency.
    RigidScale {
        /// Wheel index.
        wheel: usize,
        /// Relative error.
        eps: f64,
        /// Onset (ns, recording time).
        onset_ns: u64,
        /// The residual's shares on each wheel.
        shares: [f64; faultmon_core::kinematics::MAX_WHEELS],
    },
    /// From `onset_ns` on, the pose stays where it was (the robot "stuck" while the wheels turn).
    FreezePose {
        /// Onset (ns).
        onset_ns: u64,
    },
    /// From `onset_ns` on, the localization is `dx_m` off along map x.
    Jump {
        /// Jump (m).
        dx_m: f64,
        /// Onset (ns).
        onset_ns: u64,
    },
    /// From `onset_ns` on, the localization's heading is `dtheta_rad` off.
    YawJump {
        /// Jump (rad).
        dtheta_rad: f64,
        /// Onset (ns).
        onset_ns: u64,
    },
    /// From `onset_ns` on, the localization drifts along map x.
    Drift {
        /// Rate (m/s).
        rate_m_s: f64,
        /// Onset (ns).
        onset_ns: u64,
    },
    /// From `onset_ns` on, the gyro's z reads `rate_rad_s` more.
    GyroBias {
        /// Added bias (rad/s).
        rate_rad_s: f64,
        /// Onset (ns).
        onset_ns: u64,
    },
    /// From `onset_ns` on, the gyro's z reads (1 + ε) of what it read.
    GyroScale {
        /// Relative error.
        eps: f64,
        /// Onset (ns).
        onset_ns: u64,
    },
}

impl Injection {
    /// The onset.
    pub fn onset_ns(&self) -> u64 {
        match *self {
            Injection::Scale { onset_ns, .. }
            | Injection::RigidScale { onset_ns, .. }
            | Injection::FreezePose { onset_ns }
            | Injection::Jump { onset_ns, .. }
            | Injection::YawJump { onset_ns, .. }
            | Injection::Drift { onset_ns, .. }
            | Injection::GyroBias { onset_ns, .. }
            | Injection::GyroScale { onset_ns, .. } => onset_ns,
        }
    }

    /// The source a right attribution names (`None`: no single source, e.g. a stuck robot).
    pub fn source(&self) -> Option<faultmon_core::detect::heading::Attribution> {
        use faultmon_core::detect::heading::Attribution;
        match self {
            Injection::Scale { .. } | Injection::RigidScale { .. } => Some(Attribution::Encoders),
            Injection::Jump { .. } | Injection::YawJump { .. } | Injection::Drift { .. } => {
                Some(Attribution::Localization)
            }
            Injection::GyroBias { .. } | Injection::GyroScale { .. } => Some(Attribution::Imu),
            Injection::FreezePose { .. } => None,
        }
    }
}

/// Everything a replay yields.
#[derive(Clone, Debug)]
pub struct ReplayResult {
    /// Every verdict, in order.
    pub verdicts: Vec<Verdict>,
    /// The core's counters at the end.
    pub counters: faultmon_core::align::Counters,
    /// First and last stamp of the recording.
    pub span_ns: (u64, u64),
    /// When each verdict came out, in the delivery's arrival time (empty when the run had no
    /// delivery model: a simulation evaluates in stamp order).
    pub arrival_ns: Vec<u64>,
}

impl ReplayResult {
    /// The first verdict at or after `from_ns` in which detector `kind` fired (active or not).
    pub fn first_fire(&self, kind: DetectorKind, from_ns: u64) -> Option<&Verdict> {
        self.verdicts
            .iter()
            .find(|v| v.observation.t1_ns >= from_ns && v.fired & kind.bit() != 0)
    }

    /// The first fault (by the active detectors) at or after `from_ns`.
    pub fn first_fault(&self, from_ns: u64) -> Option<&Verdict> {
        self.verdicts
            .iter()
            .find(|v| v.observation.t1_ns >= from_ns && v.fault)
    }
}
