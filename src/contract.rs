//! The message contract: the bytes other processes, in any language, exchange with faultmon.
//!
//! Every type is `#[repr(C)]`, native endianness, with an explicit iceoryx2 type name (iceoryx2
//! compares the name, size and alignment only — never the fields — so the layout below is the
//! whole contract; `include/faultmon.h` mirrors it for C and C++). Stamps are CLOCK_MONOTONIC
//! nanoseconds, shared by every process on the robot. Size checks at the bottom of this file
//! fail the build if a layout drifts.

use iceoryx2::prelude::ZeroCopySend;

/// Most wheels a sample carries.
pub const MAX_WIRE_WHEELS: usize = 8;

/// `"faultmon.EncoderSample.v1"` on `robot/encoders` (88 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("faultmon.EncoderSample.v1")]
#[repr(C)]
pub struct EncoderSample {
    /// Time of the measurement (CLOCK_MONOTONIC ns).
    pub stamp_ns: u64,
    /// +1 per sample; a gap means samples were lost.
    pub seq: u64,
    /// How many entries of `position_rad` are valid (must match the config).
    pub wheel_count: u32,
    /// 0.
    pub _reserved: u32,
    /// Cumulative angle of each wheel (rad), in the config's wheel order.
    pub position_rad: [f64; MAX_WIRE_WHEELS],
}

/// `"faultmon.PoseSample.v1"` on `robot/pose` (48 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("faultmon.PoseSample.v1")]
#[repr(C)]
pub struct PoseSample {
    /// Time the pose refers to, not when it was published (ns).
    pub stamp_ns: u64,
    /// +1 per sample.
    pub seq: u64,
    /// Map x (m).
    pub x_m: f64,
    /// Map y (m).
    pub y_m: f64,
    /// Heading (rad), any real number (differenced modulo 2π).
    pub theta_rad: f64,
    /// Bit 0: discontinuity (relocalized; do not difference across it). Other bits: 0.
    pub flags: u32,
    /// 0.
    pub _reserved: u32,
}

/// `PoseSample::flags` bit 0.
pub const POSE_FLAG_DISCONTINUITY: u32 = 1;

/// State values of [`SafetyState::state`].
pub mod state {
    /// Motion allowed.
    pub const OK: u32 = 0;
    /// Statistical fault, latched until reset.
    pub const FAULT: u32 = 1;
    /// An input is missing or invalid beyond its deadline.
    pub const STALE: u32 = 2;
}

/// Bits of [`SafetyState::cause`].
pub mod cause {
    /// Fault on x.
    pub const FAULT_X: u32 = 1 << 0;
    /// Fault on y.
    pub const FAULT_Y: u32 = 1 << 1;
    /// Fault on θ.
    pub const FAULT_THETA: u32 = 1 << 2;
    /// Encoders silent or invalid beyond their deadline.
    pub const ENCODERS_STALE: u32 = 1 << 3;
    /// Pose silent or invalid beyond its deadline.
    pub const POSE_STALE: u32 = 1 << 4;
    /// The stale input did send, but nothing valid (with bit 3 or 4).
    pub const INVALID_INPUT: u32 = 1 << 5;
    /// The wheel-space detector found a wheel outside its margin (see the status service for which).
    pub const FAULT_WHEEL: u32 = 1 << 6;
    /// A reset request was accepted within the last `reset_ack_ms` (what `faultmon reset` waits for).
    pub const RESET_ACK: u32 = 1 << 7;
    /// The daemon is shutting down (the last publication before it exits).
    pub const SHUTDOWN: u32 = 1 << 8;

    /// Every bit with its name, in bit order.
    pub const NAMES: [(u32, &str); 9] = [
        (FAULT_X, "x"),
        (FAULT_Y, "y"),
        (FAULT_THETA, "theta"),
        (ENCODERS_STALE, "encoders-stale"),
        (POSE_STALE, "pose-stale"),
        (INVALID_INPUT, "invalid-input"),
        (FAULT_WHEEL, "wheel"),
        (RESET_ACK, "reset-ack"),
        (SHUTDOWN, "shutdown"),
    ];

    /// The names of the bits set in `c`, joined by `sep` (`none` when empty).
    pub fn names(c: u32, sep: &str) -> String {
        let v: Vec<&str> = NAMES
            .iter()
            .filter(|(b, _)| c & b != 0)
            .map(|(_, n)| *n)
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(sep)
        }
    }
}

/// `"faultmon.SafetyState.v1"` on `faultmon/safety` (40 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("faultmon.SafetyState.v1")]
#[repr(C)]
pub struct SafetyState {
    /// Daemon's clock when published (ns).
    pub stamp_ns: u64,
    /// +1 per publication.
    pub seq: u64,
    /// Stamp of the input sample whose arrival caused this publication (on a heartbeat: of the
    /// last input processed); what latency is measured from.
    pub input_stamp_ns: u64,
    /// [`state`]: 0 OK, 1 FAULT, 2 STALE.
    pub state: u32,
    /// [`cause`] bits.
    pub cause: u32,
    /// Smallest probability of "normal" the active detectors report; 1.0 before any evidence.
    pub min_probability: f64,
}

/// `"faultmon.ResetRequest.v1"` on `faultmon/reset` (16 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("faultmon.ResetRequest.v1")]
#[repr(C)]
pub struct ResetRequest {
    /// Sender's clock (ns); requests older than `reset_max_age_ms` are ignored.
    pub stamp_ns: u64,
    /// Sender's sequence; each new (stamp, seq) acts once.
    pub seq: u64,
}

/// Indices of [`Status::counters`].
pub mod counter {
    /// Encoder samples accepted.
    pub const ENCODER_ACCEPTED: usize = 0;
    /// Encoder samples rejected (stamp, non-finite, wheel count, implausible, future, reserved).
    pub const ENCODER_REJECTED: usize = 1;
    /// Encoder samples lost (seq gaps).
    pub const ENCODER_LOST: usize = 2;
    /// Pose samples accepted.
    pub const POSE_ACCEPTED: usize = 3;
    /// Pose samples rejected.
    pub const POSE_REJECTED: usize = 4;
    /// Pose samples lost (seq gaps).
    pub const POSE_LOST: usize = 5;
    /// Observations evaluated.
    pub const OBSERVATIONS: usize = 6;
    /// Intervals rejected (too long, encoder gap, no coverage, non-finite).
    pub const INTERVALS_REJECTED: usize = 7;
    /// Repeated poses merged.
    pub const POSE_REPEATS: usize = 8;
    /// Pose discontinuities.
    pub const POSE_DISCONTINUITIES: usize = 9;
    /// Publisher restarts seen (encoders + pose).
    pub const RESTARTS: usize = 10;
    /// Resets accepted.
    pub const RESETS: usize = 11;
    /// Reset requests ignored (repeated or too old).
    pub const RESETS_IGNORED: usize = 12;
    /// Samples rejected because their stamp is in the daemon's future.
    pub const FUTURE_STAMPS: usize = 13;
    /// Config reloads applied.
    pub const RELOADS: usize = 14;
    /// Config reloads refused.
    pub const RELOADS_REFUSED: usize = 15;
}

/// Number of [`Status::counters`].
pub const STATUS_COUNTERS: usize = 16;

/// `"faultmon.Status.v1"` on `faultmon/status`: diagnostics, every `status_ms` (416 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("faultmon.Status.v1")]
#[repr(C)]
pub struct Status {
    /// Daemon's clock (ns).
    pub stamp_ns: u64,
    /// +1 per publication.
    pub seq: u64,
    /// As in [`SafetyState`].
    pub state: u32,
    /// As in [`SafetyState`].
    pub cause: u32,
    /// Observations since the last reset (the paper's n).
    pub n: u64,
    /// Mean residual since reset per dimension (x, y, θ).
    pub mean: [f64; 3],
    /// The paper's P per dimension.
    pub p_paper: [f64; 3],
    /// The sliding window's P per dimension.
    pub p_window: [f64; 3],
    /// The CUSUM statistic max(S⁺, S⁻) per dimension.
    pub cusum: [f64; 3],
    /// Wheel-space ε̂ per wheel (NaN: not evaluated).
    pub wheel_scale_error: [f64; MAX_WIRE_WHEELS],
    /// Wheel-space standard errors beyond the margin per wheel (NaN: not evaluated).
    pub wheel_z: [f64; MAX_WIRE_WHEELS],
    /// Likely faulty wheel (index), −1 when none.
    pub isolated_wheel: i32,
    /// Wheels configured.
    pub wheel_count: u32,
    /// Encoder samples per second over the last status interval.
    pub encoder_rate_hz: f64,
    /// Pose samples per second over the last status interval.
    pub pose_rate_hz: f64,
    /// Stamp of the last reset accepted (0: none).
    pub last_reset_stamp_ns: u64,
    /// See [`counter`].
    pub counters: [u64; STATUS_COUNTERS],
}

const _: () = assert!(core::mem::size_of::<EncoderSample>() == 88);
const _: () = assert!(core::mem::size_of::<PoseSample>() == 48);
const _: () = assert!(core::mem::size_of::<SafetyState>() == 40);
const _: () = assert!(core::mem::size_of::<ResetRequest>() == 16);
const _: () = assert!(core::mem::size_of::<Status>() == 416);
