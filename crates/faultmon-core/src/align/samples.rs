//! The alignment's vocabulary: the samples it takes, the observations it makes, why it rejects
//! what it rejects, and the counters that account for every sample.

use crate::kinematics::MAX_WHEELS;
use crate::se2::Se2;
use thiserror::Error;

/// One encoder reading: cumulative wheel angles at a time.
#[derive(Clone, Copy, Debug)]
pub struct EncoderSample<'a> {
    /// Time of the measurement (ns, CLOCK_MONOTONIC on a robot).
    pub stamp_ns: u64,
    /// +1 per sample at the publisher.
    pub seq: u64,
    /// Cumulative angle of each wheel (rad), in the config's wheel order.
    pub position_rad: &'a [f64],
}

/// One localization estimate in the map frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// Time the pose refers to (ns).
    pub stamp_ns: u64,
    /// +1 per sample at the publisher.
    pub seq: u64,
    /// Map x (m).
    pub x_m: f64,
    /// Map y (m).
    pub y_m: f64,
    /// Heading (rad), any real number.
    pub theta_rad: f64,
    /// The localization relocalized: do not difference across this pose.
    pub discontinuity: bool,
}

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, Error, PartialEq, Eq)]
pub enum Rejection {
    /// The stamp is not after the previous accepted one.
    #[error("stamp does not increase")]
    StampNotIncreasing,
    /// A value is NaN or infinite.
    #[error("non-finite value")]
    NonFinite,
    /// The wheel count differs from the config's.
    #[error("wheel count {got} does not match the config's {expected}")]
    WheelCount {
        /// Entries in the sample.
        got: usize,
        /// Wheels in the config.
        expected: usize,
    },
    /// A wheel moved faster than `alignment.max_wheel_rate_rad_s` allows.
    #[error("wheel step faster than the plausible maximum")]
    ImplausibleStep,
    /// The seq repeats the previous one, or went backwards again within
    /// [`MIN_RESTART_INTERVAL_NS`](super::MIN_RESTART_INTERVAL_NS) of the last restart.
    #[error("duplicate seq, or publisher restarts too often")]
    Seq,
}

/// Every count the aligner keeps; nothing is dropped without being counted here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Encoder samples accepted.
    pub encoder_accepted: u64,
    /// Encoder samples whose stamp did not increase.
    pub encoder_stamp_rejected: u64,
    /// Encoder samples with a non-finite angle.
    pub encoder_nonfinite: u64,
    /// Encoder samples with the wrong wheel count.
    pub encoder_wheel_count: u64,
    /// Encoder samples with an implausibly fast step.
    pub encoder_implausible: u64,
    /// Encoder samples with a duplicate seq, or a seq going backwards again too soon after a
    /// restart.
    pub encoder_seq_rejected: u64,
    /// Encoder samples missing by seq.
    pub encoder_lost: u64,
    /// Encoder publisher restarts (seq went backwards).
    pub encoder_restarts: u64,
    /// Re-anchorings after several implausible steps in a row (the reference itself was bad,
    /// or the counters jumped): the stream is not differenced across them.
    pub encoder_resyncs: u64,
    /// Pose samples accepted.
    pub pose_accepted: u64,
    /// Poses whose stamp did not increase.
    pub pose_stamp_rejected: u64,
    /// Poses with a non-finite value.
    pub pose_nonfinite: u64,
    /// Poses with a duplicate seq, or a seq going backwards again too soon after a restart.
    pub pose_seq_rejected: u64,
    /// Poses missing by seq.
    pub pose_lost: u64,
    /// Pose publisher restarts (seq went backwards).
    pub pose_restarts: u64,
    /// Exact repeats merged into the next interval.
    pub pose_repeats_merged: u64,
    /// Poses flagged as a discontinuity.
    pub pose_discontinuities: u64,
    /// Waiting poses dropped because the queue was full.
    pub pose_queue_overflow: u64,
    /// Observations produced.
    pub observations: u64,
    /// Intervals longer than `max_pose_interval_ms`.
    pub interval_too_long: u64,
    /// Intervals across an encoder gap.
    pub interval_encoder_gap: u64,
    /// Intervals starting before the encoder history.
    pub interval_no_encoder_coverage: u64,
    /// Intervals whose motion was not finite (absurd values).
    pub interval_nonfinite: u64,
}

impl Counters {
    /// Encoder samples the core rejected, every reason together.
    pub fn encoder_rejected(&self) -> u64 {
        self.encoder_stamp_rejected
            + self.encoder_nonfinite
            + self.encoder_wheel_count
            + self.encoder_implausible
            + self.encoder_seq_rejected
    }

    /// Pose samples the core rejected, every reason together.
    pub fn pose_rejected(&self) -> u64 {
        self.pose_stamp_rejected + self.pose_nonfinite + self.pose_seq_rejected
    }

    /// Intervals rejected, every reason together.
    pub fn intervals_rejected(&self) -> u64 {
        self.interval_too_long
            + self.interval_encoder_gap
            + self.interval_no_encoder_coverage
            + self.interval_nonfinite
    }

    /// Samples and intervals rejected, all kinds together.
    pub fn rejected_total(&self) -> u64 {
        self.encoder_rejected()
            + self.pose_rejected()
            + self.interval_too_long
            + self.interval_encoder_gap
            + self.interval_no_encoder_coverage
            + self.interval_nonfinite
    }
}

/// One aligned observation over a pose interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Interval start (ns).
    pub t0_ns: u64,
    /// Interval end (ns).
    pub t1_ns: u64,
    /// Encoder motion in the robot frame at `t0`.
    pub encoder: Se2,
    /// Localization motion in the robot frame at `t0`.
    pub localization: Se2,
    /// `encoder − localization` per dimension (θ wrapped).
    pub residual: [f64; 3],
    /// Wheels in use.
    pub wheel_count: usize,
    /// Each wheel's travel by its encoder (m).
    pub wheel_travel_m: [f64; MAX_WHEELS],
    /// Each wheel's travel implied by the localization motion, `r·(J·log Δloc)` (m).
    pub wheel_implied_m: [f64; MAX_WHEELS],
}
